/* algsurf-accuracy: how right the renderers are, against the certified
 * renderer (--backend exact), for a list of surface files, each with its
 * own clip region, the default clip sphere and a sphere of radius 3. */
#include "cli.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: algsurf-accuracy [options] SURFACE_FILE...\n"
    "Render each surface with the certified renderer and with the other\n"
    "paths, and print a table of their agreement: hit/miss on the pixels\n"
    "that are not ambiguous, and the share of common hits whose w is within\n"
    "the tolerance of the certified root.\n"
    "\n"
    "  -s, --size WxH        image size (default 256x256)\n"
    "      --clips LIST      of own, default (the sphere of radius 2), r3\n"
    "                        (a sphere of radius 3); default all three\n"
    "      --paths LIST      of gpu (float or as chosen: the default\n"
    "                        options), double (--precision double), cpu\n"
    "                        (the double reference renderer), fast (the\n"
    "                        CPU ray caster, --backend cpu-fast); default\n"
    "                        gpu, double and cpu\n"
    "  -b, --backend NAME    GL back end: auto (default), egl, egl-device,\n"
    "                        egl-surfaceless, osmesa\n"
    "      --reference R     exact (the certified renderer, default) or\n"
    "                        double (--precision double on the GPU: fast,\n"
    "                        for sweeps; then gpu is compared with it)\n"
    "      --cache DIR       keep certified frames in DIR, keyed by the\n"
    "                        file's text, the clip and the size, and read\n"
    "                        them back on later runs\n"
    "      --tol T           depth tolerance in w (default 1e-4)\n"
    "      --require P       percentage both shares must reach (default\n"
    "                        99.95)\n"
    "      --no-aa           draw without the silhouette pass\n"
    "      --no-behind       a gpu row with any hit behind the reference's\n"
    "                        (by more than the tolerance) falls short\n"
    "      --strict          exit 5 if any row falls short\n"
    "  -h, --help            this text\n"
    "\n"
    "Exit status: 0 done (and with --strict every row passed), 1 bad usage,\n"
    "2 a bad surface file, 3 rendering failed, 5 a row fell short.\n";

enum { CLIP_OWN, CLIP_DEFAULT, CLIP_R3, NCLIPS };
enum { PATH_GPU, PATH_DOUBLE, PATH_CPU, PATH_FAST, NPATHS };
enum { REF_EXACT, REF_DOUBLE, NREFS };
static const char *const ref_names[NREFS] = {"exact", "double"};
static const char *const clip_names[NCLIPS] = {"own", "default", "r3"};
static const char *const path_names[NPATHS] = {"gpu", "double", "cpu",
                                               "fast"};

typedef struct settings {
    int w, h, strict, reference, no_behind, no_aa;
    const char *cache;
    int clips[NCLIPS], paths[NPATHS];
    double tol, require;
    as_backend backend;
} settings;

/* A comma-separated list of names into flags; 0 or EXIT_USAGE. */
static int parse_list(const char *opt, const char *s,
                      const char *const *names, int n, int *flags)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", s);
    memset(flags, 0, (size_t)n * sizeof *flags);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        int v, r = cli_parse_choice(opt, tok, names, n, &v);
        if (r)
            return r;
        flags[v] = 1;
    }
    return 0;
}

static int parse_double(const char *opt, const char *s, double lo, double hi,
                        double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end || !(v >= lo && v <= hi))
        return cli_fail(EXIT_USAGE, "%s wants a number in %g..%g, not '%s'",
                        opt, lo, hi, s);
    *out = v;
    return 0;
}

static int parse_args(int argc, char **argv, settings *S)
{
    enum { O_CLIPS = 256, O_PATHS, O_TOL, O_REQUIRE, O_STRICT, O_REF,
           O_CACHE, O_NO_BEHIND, O_NO_AA };
    static const struct option longopts[] = {
        {"size", required_argument, 0, 's'},
        {"clips", required_argument, 0, O_CLIPS},
        {"paths", required_argument, 0, O_PATHS},
        {"backend", required_argument, 0, 'b'},
        {"tol", required_argument, 0, O_TOL},
        {"require", required_argument, 0, O_REQUIRE},
        {"strict", no_argument, 0, O_STRICT},
        {"reference", required_argument, 0, O_REF},
        {"cache", required_argument, 0, O_CACHE},
        {"no-behind", no_argument, 0, O_NO_BEHIND},
        {"no-aa", no_argument, 0, O_NO_AA},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    cli_scene_opts sc = {0};
    int c, r = 0, v;
    opterr = 0;
    while (!r && (c = getopt_long(argc, argv, ":s:b:h", longopts, NULL)) !=
                     -1) {
        switch (c) {
        case O_CLIPS:
            r = parse_list("--clips", optarg, clip_names, NCLIPS, S->clips);
            break;
        case O_PATHS:
            r = parse_list("--paths", optarg, path_names, NPATHS, S->paths);
            break;
        case 'b':
            if (!(r = cli_parse_choice("--backend", optarg, cli_gl_backends,
                                       CLI_NGL_BACKENDS, &v)))
                S->backend = (as_backend)v;
            break;
        case O_TOL: r = parse_double("--tol", optarg, 0, 1, &S->tol); break;
        case O_REQUIRE:
            r = parse_double("--require", optarg, 0, 100, &S->require);
            break;
        case O_STRICT: S->strict = 1; break;
        case O_REF:
            r = cli_parse_choice("--reference", optarg, ref_names, NREFS,
                                 &S->reference);
            break;
        case O_CACHE: S->cache = optarg; break;
        case O_NO_BEHIND: S->no_behind = 1; break;
        case O_NO_AA: S->no_aa = 1; break;
        default: /* -s, -h, and the messages for bad options */
            r = cli_scene_option(c, argv, usage, &sc);
        }
    }
    if (sc.width) {
        S->w = sc.width;
        S->h = sc.height;
    }
    if (!r && optind >= argc)
        r = cli_fail(EXIT_USAGE, "give one or more surface files");
    return r;
}

/* The scene of a file with the clip region of variant `clip`. */
static int load(const char *path, int clip, as_scene *s)
{
    as_scene_init(s);
    if (as_scene_load_file(s, path) != AS_OK)
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    if (clip != CLIP_OWN) {
        memset(&s->clip, 0, sizeof s->clip);
        s->clip.kind = AS_CLIP_SPHERE;
        s->clip.radius = clip == CLIP_R3 ? 3 : 2;
    }
    if (as_scene_compile(s) != AS_OK)
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    return 0;
}

/* The renderers of the paths, made on first use. */
typedef struct renderers {
    as_renderer *gl;
    as_cpu_renderer *caster;
} renderers;

/* The depth of one path (and the GPU's stats); 0 or EXIT_RENDER. */
static int render_path(renderers *R, const settings *S, const as_scene *s,
                       int path, float *depth, as_render_stats *st)
{
    as_renderer **r = &R->gl;
    memset(st, 0, sizeof *st);
    if (path == PATH_FAST) {
        size_t n = (size_t)S->w * S->h;
        uint8_t *rgba = malloc(n * 4);
        as_render_opts o = {.no_antialias = S->no_aa};
        as_status rs = rgba ? AS_OK : AS_ERR_NOMEM;
        if (rs == AS_OK && !R->caster)
            rs = as_cpu_renderer_create(&R->caster);
        if (rs == AS_OK)
            rs = as_cpu_renderer_draw(R->caster, s, S->w, S->h, &o, rgba,
                                      depth, st);
        free(rgba);
        return rs == AS_OK ? 0
                           : cli_fail(EXIT_RENDER, "%s", as_error_message());
    }
    if (path == PATH_CPU) {
        as_ref_desc d = {0};
        if (as_reference_render(s, S->w, S->h, &d, depth, NULL, NULL) !=
            AS_OK)
            return cli_fail(EXIT_RENDER, "%s", as_error_message());
        return 0;
    }
    as_renderer_desc rd = {.backend = S->backend};
    if (!*r && as_renderer_create(&rd, r) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    as_render_opts o = {.no_antialias = S->no_aa};
    if (path == PATH_DOUBLE)
        o.precision = AS_PRECISION_DOUBLE;
    if (as_renderer_draw(*r, s, S->w, S->h, &o, st) != AS_OK ||
        as_renderer_read(*r, NULL, depth) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    return 0;
}

/* The whole text of a file, owned by the caller; NULL if unreadable. */
static char *read_text(const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return NULL;
    size_t len = 0, cap = 4096;
    char *buf = malloc(cap);
    while (buf) {
        len += fread(buf + len, 1, cap - 1 - len, fp);
        if (len < cap - 1)
            break;
        char *b = realloc(buf, 2 * cap);
        if (!b)
            free(buf);
        buf = b;
        cap *= 2;
    }
    fclose(fp);
    if (buf)
        buf[len] = 0;
    return buf;
}

/* The reference frame of one surface and clip: the certified one (or
 * the GPU's in double with --reference double). */
typedef struct ref_frame {
    double *w;
    uint8_t *status;
    int degree;
    double ms; /* its wall time, as measured when it was made */
} ref_frame;

/* The cache file's name for a file's text, clip variant and size:
 * FNV-1a of all of them (and of the format's version). */
static void cache_name(const settings *S, const char *text, int clip,
                       char *out, size_t size)
{
    uint64_t h = 1469598103934665603u;
    char tail[64];
    snprintf(tail, sizeof tail, "|exact-v1|%d|%dx%d", clip, S->w, S->h);
    for (const char *p = text; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211u;
    for (const char *p = tail; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211u;
    snprintf(out, size, "%s/%016llx.exact", S->cache, (unsigned long long)h);
}

static const char cache_magic[8] = "ASEXACT1";

/* Read a cached certified frame; 1 if it was there and whole. */
static int cache_read(const char *name, size_t n, ref_frame *f)
{
    FILE *fp = fopen(name, "rb");
    if (!fp)
        return 0;
    char magic[8];
    int size[3];
    int ok = fread(magic, 1, 8, fp) == 8 && !memcmp(magic, cache_magic, 8) &&
             fread(size, sizeof *size, 3, fp) == 3 &&
             (size_t)size[0] * (size_t)size[1] == n &&
             fread(&f->ms, sizeof f->ms, 1, fp) == 1 &&
             fread(f->w, sizeof *f->w, n, fp) == n &&
             fread(f->status, 1, n, fp) == n && fgetc(fp) == EOF;
    fclose(fp);
    f->degree = size[2];
    return ok;
}

/* Write it, whole or not at all (a temporary file renamed). */
static void cache_write(const char *name, const settings *S,
                        const ref_frame *f)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp", name);
    FILE *fp = fopen(tmp, "wb");
    if (!fp)
        return;
    size_t n = (size_t)S->w * S->h;
    int size[3] = {S->w, S->h, f->degree};
    int ok = fwrite(cache_magic, 1, 8, fp) == 8 &&
             fwrite(size, sizeof *size, 3, fp) == 3 &&
             fwrite(&f->ms, sizeof f->ms, 1, fp) == 1 &&
             fwrite(f->w, sizeof *f->w, n, fp) == n &&
             fwrite(f->status, 1, n, fp) == n;
    ok = !fclose(fp) && ok;
    if (!ok || rename(tmp, name))
        remove(tmp);
}

/* The reference of scene s (loaded from file `path`); 0 or EXIT_RENDER. */
static int reference(renderers *r, const settings *S, const char *path,
                     int clip, const as_scene *s, float *depth, ref_frame *f)
{
    size_t n = (size_t)S->w * S->h;
    if (S->reference == REF_DOUBLE) {
        as_render_stats st;
        int rc = render_path(r, S, s, PATH_DOUBLE, depth, &st);
        for (size_t i = 0; i < n && !rc; i++) {
            f->w[i] = depth[i];
            f->status[i] = depth[i] >= 0 ? AS_EXACT_HIT : AS_EXACT_MISS;
        }
        f->degree = as_equation_degree(s->eq);
        f->ms = st.t_setup_ms + st.t_gpu_ms;
        return rc;
    }
    char name[4096] = "";
    char *text = S->cache ? read_text(path) : NULL;
    if (text) {
        cache_name(S, text, clip, name, sizeof name);
        free(text);
        if (cache_read(name, n, f))
            return 0;
    }
    as_exact_stats st;
    if (as_exact_render(s, S->w, S->h, NULL, f->w, NULL, NULL, f->status,
                        &st) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s: %s", path, as_error_message());
    f->degree = st.degree;
    f->ms = st.t_total_ms;
    if (*name)
        cache_write(name, S, f);
    return 0;
}

/* One table row per path for one surface and clip; *bad counts rows that
 * fall short. */
static int rows(renderers *r, const settings *S, const char *path,
                int clip, int *bad)
{
    as_scene s;
    int rc = load(path, clip, &s);
    size_t n = (size_t)S->w * S->h;
    ref_frame ref = {malloc(n * sizeof(double)), malloc(n), 0, 0};
    float *depth = malloc(n * sizeof *depth);
    if (!rc && (!ref.w || !ref.status || !depth))
        rc = cli_fail(EXIT_RENDER, "out of memory");
    if (!rc)
        rc = reference(r, S, path, clip, &s, depth, &ref);
    const char *name = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    for (int p = 0; p < NPATHS && !rc; p++) {
        as_render_stats st;
        if (!S->paths[p] || (rc = render_path(r, S, &s, p, depth, &st)))
            continue;
        as_agreement a;
        as_exact_compare((int)n, ref.status, ref.w, depth, S->tol, &a);
        int ok = 100 * a.hitmiss >= S->require && 100 * a.depth >= S->require;
        int lost = 0; /* hits of the reference the path misses */
        for (size_t i = 0; i < n; i++)
            lost += ref.status[i] == AS_EXACT_HIT && depth[i] < 0;
        if (S->no_behind && p == PATH_GPU && a.behind + lost)
            ok = 0;
        *bad += !ok;
        printf("| %-18s | %2d | %-7s | %-6s | %5d | %8.3f%% | %8.3f%% | "
               "%5d | %5d | %6.2f%% | %5.1f s | %s |\n", name, ref.degree,
               clip_names[clip], path_names[p], a.ambiguous, 100 * a.hitmiss,
               100 * a.depth, a.behind, lost,
               100.0 * st.uncertain_pixels / n,
               ref.ms / 1000, ok ? "pass" : "FAIL");
        fflush(stdout);
    }
    free(ref.w);
    free(ref.status);
    free(depth);
    as_scene_free(&s);
    return rc;
}

int main(int argc, char **argv)
{
    cli_program = "algsurf-accuracy";
    settings S = {.w = 256, .h = 256, .tol = 1e-4, .require = 99.95,
                  .clips = {1, 1, 1}, .paths = {1, 1, 1, 0}};
    int rc = parse_args(argc, argv, &S), bad = 0;
    if (rc)
        return rc;
    printf("| surface            | d  | clip    | path   | ambig | hit/miss  | "
           "dw<=%.0e | behind | lost | re-traced | %-7s | %.2f%% |\n", S.tol,
           ref_names[S.reference], S.require);
    printf("|--------------------|----|---------|--------|-------|-----------|"
           "-----------|-------|------|-----------|---------|--------|\n");
    renderers r = {0};
    for (int i = optind; i < argc && !rc; i++)
        for (int c = 0; c < NCLIPS && !rc; c++)
            if (S.clips[c])
                rc = rows(&r, &S, argv[i], c, &bad);
    as_renderer_destroy(r.gl);
    as_cpu_renderer_destroy(r.caster);
    if (rc)
        return rc;
    printf("%d rows fall short of %.2f%%\n", bad, S.require);
    return S.strict && bad ? 5 : 0;
}
