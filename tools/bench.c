/* algsurf-bench: frame times of the GL renderer, printed as a table.
 *
 * Each case renders a surface repeatedly while the camera turns a little
 * every frame (so every frame recomputes the view frustum form, as when a
 * user drags the mouse) and reports medians of the steady state, after two
 * warm-up frames. Times are wall-clock: CPU set-up (frustum, tiles, VFF
 * interpolation), upload, and GPU work until glFinish returns.
 *
 * Frames with antialiasing are what a still picture costs; frames without
 * are what the viewer draws while the mouse drags the surface.
 *
 *   algsurf-bench [--backend NAME] [--frames N] [--quick] [--variants] ...
 */
#include "cli.h"

#include "algsurf_advanced.h" /* as_coeff_path */

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct bench_case {
    const char *file;
    int size;
    as_precision precision;
    as_root_method method;
    as_coeff_path coeffs;
    int no_aa;
} bench_case;

static double now_ms(void)
{
    return cli_clock_ms(CLOCK_MONOTONIC);
}

/* Turn the camera about the z axis through its target by `deg`. */
static void turn(const as_camera *base, double deg, as_camera *out)
{
    *out = *base;
    double a = deg * M_PI / 180, c = cos(a), s = sin(a);
    double dx = base->eye[0] - base->target[0];
    double dy = base->eye[1] - base->target[1];
    out->eye[0] = base->target[0] + c * dx - s * dy;
    out->eye[1] = base->target[1] + s * dx + c * dy;
}

static const char *const coeff_names[] = {"gpu", "cpu", "full"};
/* What the command line sets for every case. */
typedef struct bench_opts {
    as_renderer_desc desc;
    int frames, quick, variants, profile, tiles, slabs, roots_only;
    int threads; /* CPU threads of a frame (0: one per CPU) */
    int singular; /* each case again with --singularities mark */
    const char *only;
} bench_opts;

/* surfaces/FILE, compiled, and its camera. */
static int load_case(const char *file, as_scene *s, as_camera *base)
{
    as_scene_init(s);
    char path[512];
    snprintf(path, sizeof path, "surfaces/%s", file);
    if (as_scene_load_file(s, path) != AS_OK ||
        as_scene_compile(s) != AS_OK) {
        as_scene_free(s);
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    }
    as_camera_resolve(&s->camera, &s->clip, base);
    return 0;
}

/* One row of the table: the medians of a case's frames in one mode. */
typedef struct bench_row {
    double *setup, *upl, *gpu, *total;
    double compile;
    int active, tiles, slabs;
    double retraced; /* share of pixels traced again, last frame */
} bench_row;

static void print_row(const bench_case *bc, bench_row *w, int frames,
                      int mark)
{
    printf("| %-14s | %4d | %-3s | %-6s | %-6s | %-4s | %3d/%-4d x%d | "
           "%8.1f | %6.1f | %6.2f | %7.1f | %7.1f | %6.2f%% |\n",
           bc->file, bc->size,
           bc->no_aa ? (mark ? "off+m" : "off") : (mark ? "on+m" : "on"),
           bc->precision == AS_PRECISION_DOUBLE  ? "double"
           : bc->precision == AS_PRECISION_AUTO ? "auto"
                                                : "float",
           bc->method == AS_ROOT_KNOT ? "knot" : "bezier",
           coeff_names[bc->coeffs], w->active, w->tiles, w->slabs,
           w->compile, cli_median(w->setup, frames),
           cli_median(w->upl, frames), cli_median(w->gpu, frames),
           cli_median(w->total, frames), 100 * w->retraced);
}

/* Frames of one case; with --singularities each frame is drawn without
 * and then with marking, so the two rows are measured side by side. */
static int run_case(as_renderer *r, const bench_case *bc,
                    const bench_opts *b)
{
    int frames = b->quick ? 2 : b->frames, modes = 1 + b->singular;
    as_scene s;
    as_camera base;
    if (load_case(bc->file, &s, &base))
        return EXIT_INPUT;
    as_render_opts o = {.precision = bc->precision, .method = bc->method,
                        .coeffs = bc->coeffs, .no_antialias = bc->no_aa,
                        .profile = b->profile, .slabs = b->slabs,
                        .tiles = b->tiles, .threads = b->threads};
    bench_row rows[2] = {{0}};
    double *mem = calloc((size_t)frames * 4 * modes, sizeof *mem);
    int rc = mem ? 0 : cli_fail(EXIT_RENDER, "out of memory");
    for (int m = 0; m < modes && mem; m++) {
        double *p = mem + (size_t)m * 4 * frames;
        rows[m].setup = p;
        rows[m].upl = p + frames;
        rows[m].gpu = p + 2 * frames;
        rows[m].total = p + 3 * frames;
    }
    for (int f = -2; f < frames && !rc; f++)
        for (int m = 0; m < modes && !rc; m++) {
            as_render_stats st;
            bench_row *w = &rows[m];
            o.singularities = m ? AS_SING_MARK : AS_SING_OFF;
            turn(&base, 0.5 * (f + 2), &s.camera);
            double t0 = now_ms();
            if (as_renderer_draw(r, &s, bc->size, bc->size, &o, &st) !=
                AS_OK) {
                rc = cli_fail(EXIT_RENDER, "%s: %s", bc->file,
                              as_error_message());
                break;
            }
            double t = now_ms() - t0;
            if (f == -2)
                w->compile = st.t_compile_ms;
            if (f >= 0) {
                w->setup[f] = st.t_setup_ms;
                w->upl[f] = st.t_upload_ms;
                w->gpu[f] = st.t_gpu_ms;
                w->total[f] = t;
            }
            if (b->profile && f >= 0)
                fprintf(stderr, "  %s %d: passes %.1f %.1f %.1f ms\n",
                        bc->file, bc->size, st.t_pass_ms[0], st.t_pass_ms[1],
                        st.t_pass_ms[2]);
            w->active = st.tiles_active;
            w->tiles = st.tiles_total;
            w->slabs = st.slabs;
            w->retraced = (double)st.retraced_pixels /
                          ((double)bc->size * bc->size);
        }
    for (int m = 0; m < modes && !rc; m++)
        print_row(bc, &rows[m], frames, m);
    fflush(stdout);
    free(mem);
    as_scene_free(&s);
    return rc;
}

static const char usage[] =
    "usage: algsurf-bench [options]\n"
    "Print ms per frame of the GL renderer for the Barth sextic and a\n"
    "degree-16 Chmutov surface at 512x512 and 1024x1024, then knot\n"
    "insertion against Bezier subdivision, each without and with\n"
    "preconditioning (frame ms and root-finder iterations per pixel), run\n"
    "from the source tree (it reads surfaces/).\n"
    "\n"
    "  -b, --backend NAME   auto (default), egl, egl-device, egl-surfaceless\n"
    "                       or osmesa\n"
    "  -n, --frames N       frames per case after 2 warm-up frames (7)\n"
    "  -q, --quick          512x512 only, 2 frames each\n"
    "  -v, --variants       also knot root finder, CPU and per-pixel ray\n"
    "                       coefficients, double precision, Barth decic,\n"
    "                       --precision auto against float\n"
    "  -p, --profile        wait for each pass and print its time\n"
    "  -o, --only NAME      only the surfaces whose file name contains NAME\n"
    "  -r, --roots          only the knot against Bezier table\n"
    "  -s, --singularities  each case also marking singular points (AA\n"
    "                       column +m, the next row), frames interleaved\n"
    "      --tiles K        K x K tiles instead of the default by degree\n"
    "      --slabs S        S depth slabs instead of the default by degree\n"
    "      --threads N      CPU threads of a frame's set-up and re-trace\n"
    "                       (default 0: one per CPU)\n"
    "      --glsl-dir DIR   load shaders from DIR\n"
    "  -h, --help           this text\n";

/* The table's rows: default settings with and without antialiasing, then
 * (--variants) one change at a time. */
static const bench_case main_cases[] = {
    {"barth6.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 0},
    {"barth6.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 1},
    {"barth6.surf", 1024, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 0},
    {"barth6.surf", 1024, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 1},
    {"chmutov16.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 0},
    {"chmutov16.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 1},
    {"chmutov16.surf", 1024, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 0},
    {"chmutov16.surf", 1024, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 1},
};
static const bench_case variant_cases[] = {
    {"barth6.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_KNOT, 0, 0},
    {"barth6.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 1, 0},
    {"barth6.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 2, 0},
    {"barth6.surf", 512, AS_PRECISION_DOUBLE, AS_ROOT_BEZIER, 0, 0},
    {"chmutov16.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_KNOT, 0, 0},
    {"chmutov16.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 1, 0},
    {"chmutov16.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 2, 0},
    {"chmutov16.surf", 512, AS_PRECISION_DOUBLE, AS_ROOT_BEZIER, 0, 0},
    {"barth10.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 0},
    {"barth10.surf", 512, AS_PRECISION_DOUBLE, AS_ROOT_BEZIER, 0, 0},
    /* the default precision: float with uncertain pixels traced again */
    {"barth6.surf", 512, AS_PRECISION_AUTO, AS_ROOT_BEZIER, 0, 0},
    {"chmutov8.surf", 512, AS_PRECISION_FLOAT, AS_ROOT_BEZIER, 0, 0},
    {"chmutov8.surf", 512, AS_PRECISION_AUTO, AS_ROOT_BEZIER, 0, 0},
    {"chmutov16.surf", 512, AS_PRECISION_AUTO, AS_ROOT_BEZIER, 0, 0},
};

static int parse_args(int argc, char **argv, bench_opts *b)
{
    enum { O_TILES = 256, O_SLABS, O_GLSL, O_THREADS };
    static const struct option longopts[] = {
        {"backend", required_argument, 0, 'b'},
        {"frames", required_argument, 0, 'n'},
        {"quick", no_argument, 0, 'q'},
        {"variants", no_argument, 0, 'v'},
        {"profile", no_argument, 0, 'p'},
        {"only", required_argument, 0, 'o'},
        {"roots", no_argument, 0, 'r'},
        {"singularities", no_argument, 0, 's'},
        {"tiles", required_argument, 0, O_TILES},
        {"slabs", required_argument, 0, O_SLABS},
        {"threads", required_argument, 0, O_THREADS},
        {"glsl-dir", required_argument, 0, O_GLSL},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    /* in the order of the enum */
    static const char *const backends[] = {"auto", "egl", "egl-device",
                                           "egl-surfaceless", "osmesa"};
    int c, v = 0, r = 0;
    opterr = 0;
    while (!r && (c = getopt_long(argc, argv, ":b:n:qvpso:rh", longopts,
                                  NULL)) != -1) {
        switch (c) {
        case 'b':
            r = cli_parse_choice("--backend", optarg, backends, 5, &v);
            b->desc.backend = (as_backend)v;
            break;
        case 'n': r = cli_parse_int("--frames", optarg, 1, 1000, &b->frames);
            break;
        case 'q': b->quick = 1; break;
        case 'v': b->variants = 1; break;
        case 'p': b->profile = 1; break;
        case 'o': b->only = optarg; break;
        case 'r': b->roots_only = 1; break;
        case 's': b->singular = 1; break;
        case O_TILES: r = cli_parse_int("--tiles", optarg, 1, 64, &b->tiles);
            break;
        case O_SLABS: r = cli_parse_int("--slabs", optarg, 1, 16, &b->slabs);
            break;
        case O_THREADS:
            r = cli_parse_int("--threads", optarg, 0, AS_MAX_THREADS,
                              &b->threads);
            break;
        case O_GLSL: b->desc.glsl_dir = optarg; break;
        case 'h': fputs(usage, stdout); exit(0);
        case ':':
            r = cli_fail(EXIT_USAGE, "option %s needs an argument",
                         argv[optind - 1]);
            break;
        default:
            r = cli_fail(EXIT_USAGE, "unknown option '%s' (see --help)",
                         argv[optind - 1]);
        }
    }
    if (!r && optind < argc)
        r = cli_fail(EXIT_USAGE, "no operands, not '%s'", argv[optind]);
    return r;
}

/* Knot insertion against Bezier subdivision, each without and with
 * preconditioning, their frames interleaved (the load of a shared machine
 * then falls on both alike); then one more frame each with profiling on
 * to count the root finder's iterations in the ray pass, the coarse
 * pass's included (profiling waits for each pass, so it is not timed).
 * Wall and CPU time (all threads, steadier on a loaded machine) per
 * frame. ms: wall [0] without, [1] with, CPU [2], [3]; it: [0], [1]. */
static int root_case(as_renderer *r, const char *file, as_root_method m,
                     const bench_opts *b, double ms[4], double it[2])
{
    int frames = b->quick ? 2 : b->frames;
    as_scene s;
    as_camera base;
    if (load_case(file, &s, &base))
        return EXIT_INPUT;
    double *total = calloc(4 * (size_t)frames, sizeof *total);
    int rc = total ? 0 : cli_fail(EXIT_RENDER, "out of memory");
    for (int f = -2; f <= frames && !rc; f++) {
        turn(&base, 0.5 * (f + 2), &s.camera);
        for (int k = 0; k < 2 && !rc; k++) {
            as_render_opts o = {.method = m, .slabs = b->slabs,
                                .tiles = b->tiles, .threads = b->threads,
                                .profile = f == frames,
                                .precondition = k ? AS_PRECOND_ON
                                                  : AS_PRECOND_OFF};
            as_render_stats st;
            double t0 = now_ms();
            double c0 = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID);
            if (as_renderer_draw(r, &s, 512, 512, &o, &st) != AS_OK)
                rc = cli_fail(EXIT_RENDER, "%s: %s", file,
                              as_error_message());
            else if (f >= 0 && f < frames) {
                total[k * frames + f] = now_ms() - t0;
                total[(k + 2) * frames + f] =
                    cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0;
            }
            it[k] = st.iterations_per_pixel;
        }
    }
    if (!rc) {
        for (int k = 0; k < 4; k++)
            ms[k] = cli_median(total + k * frames, frames);
        printf("| %-14s | %-6s | %8.1f | %8.1f | %6.2f | %8.1f | %8.1f | "
               "%6.2f | %6.2f |",
               file, m == AS_ROOT_KNOT ? "knot" : "bezier", ms[0], ms[2],
               it[0], ms[1], ms[3], it[1], ms[1] / ms[0]);
    }
    free(total);
    as_scene_free(&s);
    return rc;
}

static int root_table(as_renderer *r, const bench_opts *b)
{
    static const char *const files[] = {"barth6.surf", "chmutov16.surf"};
    printf("\nRoot finders, 512x512 with antialiasing: frame ms (median) and "
           "iterations per pixel of the ray pass, without and with "
           "preconditioning; CPU ms: all threads\n\n"
           "| surface        | roots  | ms, off  | CPU, off | it/px  "
           "| ms, on   | CPU, on  | it/px  | on/off "
           "| knot/bezier, off | knot/bezier, on | CPU, off | CPU, on |\n"
           "|----------------|--------|----------|----------|--------"
           "|----------|----------|--------|--------"
           "|------------------|-----------------|----------|---------|\n");
    int rc = 0;
    for (int i = 0; i < 2 && !rc; i++) {
        if (b->only && !strstr(files[i], b->only))
            continue;
        double bez[4], knot[4], it[2];
        rc = root_case(r, files[i], AS_ROOT_BEZIER, b, bez, it);
        if (!rc)
            printf("                  |                 |          |         |\n");
        if (!rc && !(rc = root_case(r, files[i], AS_ROOT_KNOT, b, knot, it)))
            printf(" %16.2f | %15.2f | %8.2f | %7.2f |\n", knot[0] / bez[0],
                   knot[1] / bez[1], knot[2] / bez[2], knot[3] / bez[3]);
        fflush(stdout);
    }
    return rc;
}

static int run_cases(as_renderer *r, const bench_case *cases, int n,
                     const bench_opts *b)
{
    int rc = 0;
    for (int i = 0; i < n && !rc; i++)
        if (!b->only || strstr(cases[i].file, b->only))
            if (!b->quick || cases[i].size == 512)
                rc = run_case(r, &cases[i], b);
    return rc;
}

int main(int argc, char **argv)
{
    bench_opts b = {.frames = 7};
    cli_program = "algsurf-bench";
    int rc = parse_args(argc, argv, &b);
    if (rc)
        return rc;
    as_renderer *r;
    if (as_renderer_create(&b.desc, &r) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    printf("algsurf %s on %s (%s); median of %d frames after 2 warm-up "
           "frames, the camera turning 0.5 degrees a frame\n\n",
           AS_VERSION, as_renderer_backend_name(r), as_renderer_gl_string(r),
           b.quick ? 2 : b.frames);
    if (!b.roots_only) {
        printf("| surface        | size | AA  | prec.  | roots  | H on "
               "| tiles x slabs | compile ms | set-up | upload | gpu ms  "
               "| frame ms | re-traced |\n"
               "|----------------|------|-----|--------|--------|------"
               "|---------------|------------|--------|--------|---------"
               "|----------|-----------|\n");
        int nm = (int)(sizeof main_cases / sizeof *main_cases);
        int nv = (int)(sizeof variant_cases / sizeof *variant_cases);
        rc = run_cases(r, main_cases, nm, &b);
        if (!rc && b.variants)
            rc = run_cases(r, variant_cases, nv, &b);
    }
    if (!rc)
        rc = root_table(r, &b);
    as_renderer_destroy(r);
    return rc;
}
