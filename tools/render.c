/* algsurf-render: render a surface file or an equation to PNG (and depth,
 * camera) offscreen, on the GPU through EGL or OSMesa, or on the CPU. */
#include "cli.h"


#include <assert.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* The GL renderer's limit on an image, kept by every back end. */
#define MAX_PIXELS AS_MAX_IMAGE_PIXELS

static const char usage[] =
    "usage: algsurf-render [SURFACE_FILE] -o OUT.png [options]\n"
    "Render the algebraic surface f(x,y,z) = 0 of a surface file (or of\n"
    "--equation) by ray casting; see docs/FORMAT.md for the file format.\n"
    "SURFER/jsurf files (.jsurf) and surf scripts (.pic) are read too.\n"
    "\n"
    "  -o, --output FILE       PNG to write (8-bit RGBA); without it, the\n"
    "                          PNG a surf script's save_color_image names;\n"
    "                          with --sweep a name with one frame number,\n"
    "                          %d or %0Nd (f%02d.png: f00.png, f01.png ...)\n"
    "  -e, --equation EXPR     the equation (replaces the file's, or alone)\n"
    "  -s, --size WxH          image size (default: the file's, else 512x512)\n"
    "  -p, --param NAME=VALUE  set a parameter (repeatable)\n"
    "      --sweep NAME=FROM:TO:N  N frames (1..10000) in one process, NAME\n"
    "                          going from FROM to TO in equal steps (both\n"
    "                          ends included); repeatable, the parameters\n"
    "                          moving together (the same N for all)\n"
    "      --turn FROM:TO:N    N frames (with --sweep: the same N) of the\n"
    "                          surface turned from FROM to TO degrees about\n"
    "                          the up direction through the target\n"
    "      --turn DEG          the picture (every frame) turned by DEG\n"
    "  -b, --backend NAME      auto (default), egl, egl-device,\n"
    "                          egl-surfaceless, osmesa, cpu (the double-\n"
    "                          precision reference renderer, no GL needed),\n"
    "                          exact (certified in ball arithmetic on\n"
    "                          the CPU, slow; no GL needed), cpu-fast\n"
    "                          (the GL path's ray casting on the CPU's\n"
    "                          cores in double, no GL needed) or gl (the\n"
    "                          first GL back end that starts: EGL device,\n"
    "                          EGL surfaceless, OSMesa); auto takes\n"
    "                          cpu-fast on a machine without a GPU up to\n"
    "                          800,000 pixels, else gl\n"
    "      --precision P       auto (default: float, and the pixels float\n"
    "                          cannot be sure of traced again in double),\n"
    "                          float (alone) or double (the same with\n"
    "                          double on the GPU)\n"
    "      --root-finder M     knot (Moerken-Reimers) or bezier (default)\n"
    "      --threads N         CPU threads for the frame's set-up, the\n"
    "                          double re-trace and --backend exact: 0\n"
    "                          (default) one per CPU, 1 to 64; the picture\n"
    "                          is the same for any N\n"
    "      --tiles K           K x K screen tiles (default: by degree and\n"
    "                          size)\n"
    "      --slabs S           depth slabs per tile (default: by degree)\n"
    "      --no-aa             no silhouette antialiasing\n"
    "      --draft             quicker --sweep previews from degree 5 (GL\n"
    "                          back ends): a frame whose parameters moved\n"
    "                          gets coarse object-space bounds (more pixels\n"
    "                          traced again in double); the first frame's\n"
    "                          are built in full while the context starts\n"
    "      --precondition M    auto (default: on for knot, off for bezier),\n"
    "                          on or off: trace every 4th pixel first and\n"
    "                          start each ray at its neighbours' roots\n"
    "      --depth FILE.pfm    per-pixel ray parameter w of the first hit,\n"
    "                          -1 for a miss (docs/FORMAT.md)\n"
    "      --camera-json FILE  the frustum corners and clip region\n"
    "      --status-map FILE   with --backend exact: a greyscale PNG, per\n"
    "                          pixel 0 certified miss, 255 root isolated,\n"
    "                          128 ambiguous (tangency or node)\n"
    "      --singularities M   off (default) or mark: draw the pixels whose\n"
    "                          ray passes within about 2 pixels of a singular\n"
    "                          point (a node, a cusp, a singular line) in red\n"
    "      --singular-map FILE.pgm  an 8-bit mask of those pixels, 255 where\n"
    "                          flagged, 0 elsewhere (with any --singularities)\n"
    "      --glsl-dir DIR      load shaders from DIR instead of the built-in\n"
    "      --debug             GL debug output; any warning is an error\n"
    "      --stats             print timings and tile counts\n"
    "  -h, --help              this text\n"
    "  -V, --version           the version\n"
    "\n"
    "Exit status: 0 success, 1 bad usage, 2 bad surface file or equation,\n"
    "3 rendering failed (no GL back end, GL or shader error), 4 an output\n"
    "file could not be written. Outputs are written whole or not at all; a\n"
    "sweep that fails removes the frames it has written.\n";

enum { O_TILES = CLI_OPT_FREE, O_SLABS, O_NOAA, O_DEPTH, O_CAM, O_GLSL,
       O_DEBUG, O_STATS, O_STATUS, O_SING, O_SING_MAP, O_PRECOND, O_SWEEP,
       O_TURN, O_DRAFT };

typedef struct options {
    cli_scene_opts sc;
    const char *output, *depth, *camera_json, *glsl_dir, *status_map,
        *singular_map;
    int cpu, exact, caster, debug, stats, no_aa, tiles, slabs, mark_singular,
        draft;
    int backend_named; /* --backend given (else auto may pick the caster) */
    int precond; /* an as_precondition */
    as_backend backend;
    cli_sweep sweep; /* frames 0: one picture */
    as_camera turn_base; /* with --turn: the camera turned */
} options;

/* The program's own options; 0 or an exit status. */
static int own_option(int c, options *o)
{
    enum { CPU = 5, EXACT = 6, CASTER = 7, GL = 8 };
    static const char *const backends[] = {"auto",   "egl",      "egl-device",
                                           "egl-surfaceless", "osmesa", "cpu",
                                           "exact", "cpu-fast", "gl"};
    int v = 0, r;
    switch (c) {
    case 'o': o->output = optarg; return 0;
    case 'b':
        if ((r = cli_parse_choice("--backend", optarg, backends, 9, &v)))
            return r;
        o->cpu = v == CPU;
        o->exact = v == EXACT;
        o->caster = v == CASTER;
        o->backend_named = v != 0;
        o->backend = v >= CPU ? AS_BACKEND_AUTO : (as_backend)v;
        return 0;
    case O_TILES: return cli_parse_int("--tiles", optarg, 1, 64, &o->tiles);
    case O_SLABS: return cli_parse_int("--slabs", optarg, 1, 16, &o->slabs);
    case O_NOAA: o->no_aa = 1; return 0;
    case O_DRAFT: o->draft = 1; return 0;
    case O_DEPTH: o->depth = optarg; return 0;
    case O_CAM: o->camera_json = optarg; return 0;
    case O_GLSL: o->glsl_dir = optarg; return 0;
    case O_DEBUG: o->debug = 1; return 0;
    case O_STATS: o->stats = 1; return 0;
    case O_STATUS: o->status_map = optarg; return 0;
    case O_SING: {
        static const char *const modes[] = {"off", "mark"};
        return cli_parse_choice("--singularities", optarg, modes, 2,
                                &o->mark_singular);
    }
    case O_SING_MAP: o->singular_map = optarg; return 0;
    case O_SWEEP: return cli_parse_sweep(optarg, &o->sweep);
    case O_TURN: return cli_parse_turn(optarg, &o->sweep);
    case O_PRECOND: { /* in the order of as_precondition */
        static const char *const modes[] = {"auto", "on", "off"};
        return cli_parse_choice("--precondition", optarg, modes, 3,
                                &o->precond);
    }
    }
    assert(!"an option in longopts without a case");
    return EXIT_USAGE;
}

/* A sweep writes one PNG per frame, named by the -o pattern, and no other
 * output. */
static int check_sweep_args(const options *o)
{
    static const char *const opt[4] = {"--depth", "--camera-json",
                                       "--status-map", "--singular-map"};
    const char *path[4] = {o->depth, o->camera_json, o->status_map,
                           o->singular_map};
    if (!o->output)
        return cli_fail(EXIT_USAGE, "a sweep (--sweep, --turn FROM:TO:N) "
                        "needs -o with a frame number (-o frame%%02d.png)");
    for (int i = 0; i < 4; i++)
        if (path[i])
            return cli_fail(EXIT_USAGE, "%s: not in a sweep (a sweep "
                            "writes only the PNGs of -o)", opt[i]);
    return cli_check_pattern("-o", o->output);
}

static int parse_args(int argc, char **argv, options *o)
{
    static const struct option longopts[] = {
        CLI_LONGOPTS,
        {"output", required_argument, 0, 'o'},
        {"backend", required_argument, 0, 'b'},
        {"tiles", required_argument, 0, O_TILES},
        {"slabs", required_argument, 0, O_SLABS},
        {"no-aa", no_argument, 0, O_NOAA},
        {"draft", no_argument, 0, O_DRAFT},
        {"depth", required_argument, 0, O_DEPTH},
        {"camera-json", required_argument, 0, O_CAM},
        {"glsl-dir", required_argument, 0, O_GLSL},
        {"debug", no_argument, 0, O_DEBUG},
        {"stats", no_argument, 0, O_STATS},
        {"status-map", required_argument, 0, O_STATUS},
        {"singularities", required_argument, 0, O_SING},
        {"singular-map", required_argument, 0, O_SING_MAP},
        {"precondition", required_argument, 0, O_PRECOND},
        {"sweep", required_argument, 0, O_SWEEP},
        {"turn", required_argument, 0, O_TURN},
        {0, 0, 0, 0}};
    int c, r;
    opterr = 0;
    while ((c = getopt_long(argc, argv, CLI_SHORTOPTS "o:b:", longopts,
                            NULL)) != -1) {
        if ((r = cli_scene_option(c, argv, usage, &o->sc)) == -1)
            r = own_option(c, o);
        if (r)
            return r;
    }
    if ((r = cli_scene_operands(argc, argv, &o->sc)))
        return r;
    if (o->status_map && !o->exact)
        return cli_fail(EXIT_USAGE, "--status-map needs --backend exact");
    return o->sweep.frames ? check_sweep_args(o) : 0;
}

static int check_distinct(const options *o);

/* Without -o, the PNG the file itself names (a surf script's filename and
 * save_color_image), relative to the current directory. */
static int default_output(options *o, const as_scene *s)
{
    if (o->output)
        return 0;
    if (!s->output)
        return cli_fail(EXIT_USAGE, "give an output file with -o OUT.png");
    o->output = s->output;
    int rc = check_distinct(o);
    return rc ? rc : cli_check_writable("-o", o->output);
}

/* The same name, or two names of one existing file. */
static int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    if (strcmp(a, b) == 0)
        return 1;
    return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev &&
           sa.st_ino == sb.st_ino;
}

/* Before any work: the file of every frame of a sweep can be written, and
 * none is the surface file. */
static int check_frame_outputs(const options *o)
{
    char name[4096];
    for (int k = 0; k < o->sweep.frames; k++) {
        int rc = cli_frame_name(o->output, k, name, sizeof name);
        if (!rc && o->sc.input && same_file(name, o->sc.input))
            rc = cli_fail(EXIT_USAGE, "-o %s would overwrite the surface "
                          "file", name);
        if (rc || (rc = cli_check_writable("-o", name)))
            return rc;
    }
    return 0;
}

/* No output may replace the surface file or another output. */
static int check_distinct(const options *o)
{
    static const char *const opt[5] = {"-o", "--depth", "--camera-json",
                                       "--status-map", "--singular-map"};
    const char *path[5] = {o->output, o->depth, o->camera_json,
                           o->status_map, o->singular_map};
    for (int i = 0; i < 5; i++) {
        if (!path[i])
            continue;
        if (o->sc.input && same_file(path[i], o->sc.input))
            return cli_fail(EXIT_USAGE, "%s %s would overwrite the surface "
                            "file", opt[i], path[i]);
        for (int j = 0; j < i; j++)
            if (path[j] && same_file(path[i], path[j]))
                return cli_fail(EXIT_USAGE, "%s and %s name the same file '%s'",
                            opt[j], opt[i], path[i]);
    }
    return 0;
}

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* Huge camera or clip coordinates overflow the frustum into inf or NaN. */
static int frustum_finite(const as_frustum *fr)
{
    double d[2] = {fr->depth_near, fr->depth_far};
    for (int c = 0; c < 4; c++)
        if (!all_finite(fr->near[c], 3) || !all_finite(fr->far[c], 3))
            return 0;
    return all_finite(fr->eye, 3) && all_finite(fr->forward, 3) &&
           all_finite(d, 2);
}

/* Refuse, before any GL set-up, a scene with nothing to draw: an equation
 * that is zero everywhere, or a camera and clip region (from the surface
 * file) that give no view. Both are faults of the input: exit 2. */
static int check_scene(const options *o, const as_scene *s, int w, int h)
{
    const char *file = o->sc.input ? o->sc.input : s->source_name;
    as_frustum fr;
    if ((double)w * h > MAX_PIXELS) /* as the GL path, for every path */
        return o->sc.width ? cli_fail(EXIT_USAGE, "image size %dx%d: more "
                                      "than %d pixels", w, h, MAX_PIXELS)
                           : cli_fail(EXIT_INPUT, "%s: image size %dx%d: "
                                      "more than %d pixels", file, w, h,
                                      MAX_PIXELS);
    if (as_equation_is_zero(s->eq))
        return cli_fail(EXIT_INPUT, "%s: the equation is identically zero "
                    "(every point is on it)", s->source_name);
    if (as_frustum_fit(&s->camera, &s->clip, w, h, &fr) != AS_OK)
        return cli_fail(EXIT_INPUT, "%s: %s", file, as_error_message());
    if (!frustum_finite(&fr))
        return cli_fail(EXIT_INPUT, "%s: the camera and clip region give no "
                    "view (coordinates too large)", file);
    return 0;
}

typedef struct image {
    int w, h;
    uint8_t *rgba;
    float *depth;
    uint8_t *status; /* --backend exact: as_exact_result per pixel */
    uint8_t *singular; /* with --singularities or --singular-map: 255 where
                          flagged */
    int nsingular;
    as_frustum fr;
    as_cpu_renderer *caster; /* --backend cpu-fast: made for the first frame */
} image;

/* Milliseconds since main started, for --stats' phases. */
static double t_main;

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6 - t_main;
}

/* The start of each phase, printed with --stats: wall time, and the CPU
 * time of all threads (on a busy machine the steadier figure). */
enum { PH_SCENE, PH_CONTEXT, PH_DRAW, PH_READ, PH_WRITE, PH_FRAMES,
       PH_TEARDOWN, PH_END, NPHASES };
static double phase_at[NPHASES], phase_cpu[NPHASES];
/* 0 while the later frames of a sweep are drawn (phases: the first's). */
static int phases_on = 1;

static void phase(int i)
{
    if (!phases_on)
        return;
    phase_at[i] = now_ms();
    phase_cpu[i] = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID);
}

static int render_cpu(const options *o, const as_scene *s, image *img)
{
    float *normal = malloc((size_t)img->w * img->h * 3 * sizeof *normal);
    as_ref_desc desc = {.method = o->sc.method};
    if (!normal)
        return cli_fail(EXIT_RENDER, "out of memory");
    if (as_reference_render(s, img->w, img->h, &desc, img->depth, normal,
                            NULL) != AS_OK ||
        as_frustum_fit(&s->camera, &s->clip, img->w, img->h, &img->fr) !=
            AS_OK) {
        free(normal);
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    }
    as_shade_reference(s, &img->fr, img->depth, normal, img->rgba);
    free(normal);
    return 0;
}

static int render_exact(const options *o, const as_scene *s, image *img)
{
    size_t n = (size_t)img->w * img->h;
    float *normal = malloc(n * 3 * sizeof *normal);
    double *w = malloc(n * sizeof *w);
    free(img->status); /* the last frame's, in a sweep */
    img->status = malloc(n);
    as_exact_stats st;
    as_status rs;
    int rc = 0;
    if (!normal || !w || !img->status)
        rc = cli_fail(EXIT_RENDER, "out of memory");
    else if ((rs = as_exact_render(s, img->w, img->h,
                                   &(as_exact_desc){.threads = o->sc.threads},
                                   w, NULL, normal, img->status, &st)) !=
                 AS_OK ||
             (rs = as_frustum_fit(&s->camera, &s->clip, img->w, img->h,
                                  &img->fr)) != AS_OK)
        /* an equation the exact expansion refuses is the input's fault */
        rc = cli_fail(rs == AS_ERR_NUMERIC ? EXIT_INPUT : EXIT_RENDER, "%s",
                      as_error_message());
    if (!rc) {
        for (size_t i = 0; i < n; i++)
            img->depth[i] = (float)w[i];
        as_shade_reference(s, &img->fr, img->depth, normal, img->rgba);
        if (o->stats)
            fprintf(stderr, "backend exact (%d threads): %d isolated, %d "
                    "certified misses, %d ambiguous (%d solved again at "
                    "twice the precision); degree %d, %s coefficients, %d "
                    "bits; set-up %.1f ms, total %.1f ms\n", st.threads,
                    st.isolated, st.missed, st.ambiguous, st.retried,
                    st.degree, st.exact_coefficients ? "exact rational"
                                                     : "ball",
                    st.precision_bits, st.t_setup_ms, st.t_total_ms);
    }
    free(normal);
    free(w);
    return rc;
}

/* The singular pixels of a CPU frame from its depth, marked with
 * --singularities mark. */
static int singular_cpu(const options *o, const as_scene *s, image *img)
{
    if (as_reference_singular(s, img->w, img->h, img->depth, img->singular,
                              &img->nsingular) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    if (o->mark_singular)
        as_mark_singular((size_t)img->w * img->h, img->singular, img->rgba);
    return 0;
}

/* The status map: 0 miss, 255 isolated, 128 ambiguous, as grey RGB. */
static as_status write_status_map(const char *path, const image *img)
{
    size_t n = (size_t)img->w * img->h;
    static const uint8_t grey[3] = {0, 255, 128};
    uint8_t *rgb = malloc(n * 3);
    if (!rgb)
        return AS_ERR_NOMEM;
    for (size_t i = 0; i < n; i++)
        memset(rgb + 3 * i, grey[img->status[i] % 3], 3);
    as_status st = as_write_png(path, img->w, img->h, 3, rgb, NULL, 0);
    free(rgb);
    return st;
}

/* Say when the picture may not be what the equation says. */
static void warn_precision(const options *o, const as_render_stats *st)
{
    if (o->sc.precision == AS_PRECISION_FLOAT && st->uncertain_pixels > 0)
        cli_warn("warning: float32 may be wrong at %d pixels of this view "
                 "(try --precision auto or double)", st->uncertain_pixels);
    if (st->nonfinite_pixels > 0)
        cli_warn("warning: %d pixels were not finite numbers and are "
                 "drawn as misses", st->nonfinite_pixels);
}

/* --backend auto (or none given): the CPU ray caster for a scene whose
 * frame it draws sooner than llvmpipe on a machine without a GPU, unless
 * an option asks for what only the GL renderer has (float, the
 * preconditioning, its shaders, GL debugging). By the size alone, so
 * that a sweep's frames and their own runs are drawn alike. */
static void choose_backend(options *o, int w, int h)
{
    if (o->backend_named || o->cpu || o->exact || o->caster ||
        o->glsl_dir || o->debug || o->precond ||
        o->sc.precision == AS_PRECISION_FLOAT ||
        !cli_caster_fits(w, h))
        return;
    o->caster = !cli_gpu_present();
}

/* llvmpipe bins a frame into 64x64 tiles, one tile per rasterizer thread
 * at a time: a frame of one tile gains nothing from its threads, and
 * starting them and handing them every pass cost 1-7% of a 64x64
 * frame's whole-process CPU (docs/DESIGN.md, start-up). Such a frame is
 * drawn on this thread (Mesa's LP_NUM_THREADS, read when the driver
 * starts; other drivers ignore it), unless the environment sets it
 * already. The picture is the same either way. */
#define LP_TILE 64

static void one_tile_threads(int w, int h)
{
    if (w <= LP_TILE && h <= LP_TILE)
        setenv("LP_NUM_THREADS", "0", 0);
}

/* The GL renderer, made once for every frame (of img's size); the first
 * frame's octree (of s) is built while its context starts. */
static int gpu_create(const options *o, const as_scene *s, const image *img,
                      as_renderer **r)
{
    as_renderer_desc desc = {.backend = o->backend, .glsl_dir = o->glsl_dir,
                             .debug = o->debug, .first_scene = s,
                             .first_width = img->w, .first_height = img->h,
                             .first_threads = o->sc.threads};
    phase(PH_CONTEXT);
    one_tile_threads(img->w, img->h);
    if (as_renderer_create(&desc, r) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    return 0;
}

/* One frame's --stats line. */
static void print_stats(const char *backend, const char *gl,
                        const as_render_stats *st)
{
    fprintf(stderr, "backend %s (%s)\nset-up %.2f ms, upload %.2f ms, "
            "gpu %.2f ms, compile %.1f ms (%d programs from the cache, %d "
            "built); octree %d cells; tiles %d of %d active, %d slabs "
            "each (%d empty, %d split); max |g| %.3g, interpolation "
            "error %.2g; %s precision, %d "
            "pixels uncertain, %d traced again in double (%d in balls, %.1f "
            "ms); %d "
            "pixels antialiased\n",
            backend, gl, st->t_setup_ms, st->t_upload_ms, st->t_gpu_ms,
            st->t_compile_ms, st->programs_loaded, st->programs_built,
            st->octree_cells, st->tiles_active, st->tiles_total, st->slabs,
            st->slabs_empty, st->slabs_split, st->vff_max_coef,
            st->vff_max_err,
            st->precision == AS_PRECISION_DOUBLE ? "double" : "float",
            st->uncertain_pixels, st->retraced_pixels, st->ball_pixels,
            st->t_retrace_ms, st->aa_pixels);
}

/* --backend cpu-fast: the GL renderer's method on the CPU's cores. */
static int render_caster(const options *o, const as_scene *s, image *img)
{
    as_render_opts ro = {.method = o->sc.method, .tiles = o->tiles,
                         .slabs = o->slabs, .no_antialias = o->no_aa,
                         .draft = o->draft, .threads = o->sc.threads};
    as_render_stats st;
    as_status rs = AS_OK;
    if (!img->caster)
        rs = as_cpu_renderer_create(&img->caster);
    if (rs == AS_OK)
        rs = as_cpu_renderer_draw(img->caster, s, img->w, img->h, &ro,
                                  img->rgba, img->depth, &st);
    if (rs == AS_OK)
        rs = as_frustum_fit(&s->camera, &s->clip, img->w, img->h, &img->fr);
    phase(PH_READ);
    if (rs != AS_OK)
        return cli_fail(rs == AS_ERR_LIMIT || rs == AS_ERR_ARG ? EXIT_USAGE
                                                               : EXIT_RENDER,
                        "%s", as_error_message());
    if (o->stats)
        fprintf(stderr, "backend cpu-fast (the CPU ray caster, double)\n"
                "set-up %.2f ms, tracing %.2f ms; octree %d cells; tiles "
                "%d of %d active, %d slabs each (%d empty, %d split); max "
                "|g| %.3g, interpolation error %.2g; %d pixels uncertain, "
                "%d traced again from f (%d in balls, %.1f ms); %d pixels "
                "antialiased (%d samples traced again from f)\n",
                st.t_setup_ms, st.t_gpu_ms, st.octree_cells, st.tiles_active,
                st.tiles_total, st.slabs, st.slabs_empty, st.slabs_split,
                st.vff_max_coef, st.vff_max_err, st.uncertain_pixels,
                st.retraced_pixels, st.ball_pixels, st.t_retrace_ms,
                st.aa_pixels, st.aa_retraced);
    return 0;
}

static int render_gpu(const options *o, const as_scene *s, image *img,
                      as_renderer *r)
{
    as_render_opts ro = {.precision = o->sc.precision, .method = o->sc.method,
                         .tiles = o->tiles, .slabs = o->slabs,
                         .no_antialias = o->no_aa, .draft = o->draft,
                         .precondition = (as_precondition)o->precond,
                         .threads = o->sc.threads,
                         .singularities = o->mark_singular ? AS_SING_MARK
                                          : o->singular_map ? AS_SING_DETECT
                                                            : AS_SING_OFF};
    as_render_stats st;
    as_status rs = as_renderer_draw(r, s, img->w, img->h, &ro, &st);
    phase(PH_READ);
    if (rs == AS_OK)
        rs = as_renderer_read(r, img->rgba, o->depth ? img->depth : NULL);
    if (rs == AS_OK && img->singular) {
        rs = as_renderer_read_singular(r, img->singular);
        img->nsingular = st.singular_pixels;
    }
    if (rs != AS_OK) {
        int code = rs == AS_ERR_LIMIT || rs == AS_ERR_ARG ? EXIT_USAGE
                                                          : EXIT_RENDER;
        return cli_fail(code, "%s", as_error_message());
    }
    img->fr = *as_renderer_frustum(r);
    warn_precision(o, &st);
    if (o->stats)
        print_stats(as_renderer_backend_name(r), as_renderer_gl_string(r),
                    &st);
    return 0;
}

/* Every output, or none: on a failure the ones written are removed. */
static int write_outputs(const options *o, const as_scene *s, image *img)
{
    char params[CLI_PARAMS_TEXT];
    as_text_chunk text[4];
    int ntext = cli_png_text(s, params, text);
    const char *done[5];
    int ndone = 0;
    for (size_t i = 0; o->depth && i < (size_t)img->w * img->h; i++)
        if (img->depth[i] < 0)
            img->depth[i] = AS_DEPTH_MISS; /* AS_DEPTH_NONFINITE too */
    as_status st = as_write_png(o->output, img->w, img->h, 4, img->rgba, text,
                                ntext);
    if (st == AS_OK)
        done[ndone++] = o->output;
    if (st == AS_OK && o->depth &&
        (st = as_write_pfm(o->depth, img->w, img->h, img->depth)) == AS_OK)
        done[ndone++] = o->depth;
    if (st == AS_OK && o->camera_json &&
        (st = as_write_camera_json(o->camera_json, &img->fr, &s->clip)) ==
            AS_OK)
        done[ndone++] = o->camera_json;
    if (st == AS_OK && o->status_map &&
        (st = write_status_map(o->status_map, img)) == AS_OK)
        done[ndone++] = o->status_map;
    if (st == AS_OK && o->singular_map &&
        (st = as_write_pgm(o->singular_map, img->w, img->h,
                           img->singular)) == AS_OK)
        done[ndone++] = o->singular_map;
    if (st != AS_OK) {
        for (int i = 0; i < ndone; i++)
            unlink(done[i]);
        return cli_fail(EXIT_OUTPUT, "%s", as_error_message());
    }
    return 0;
}

/* Each phase that took place, up to the next one that did. */
static void print_phases(void)
{
    static const char *const names[PH_END] = {
        "options and scene", "GL context", "draw", "read-back",
        "output files", "later frames", "GL teardown"};
    fprintf(stderr, "phases (ms, wall/CPU): before main -/%.1f,",
            phase_cpu[PH_SCENE]);
    for (int i = 0; i < PH_END; i++) {
        int j = i + 1;
        while (j < PH_END && phase_at[j] <= 0)
            j++;
        if (phase_at[i] > 0)
            fprintf(stderr, " %s %.1f/%.1f,", names[i],
                    phase_at[j] - phase_at[i], phase_cpu[j] - phase_cpu[i]);
    }
    fprintf(stderr, " total in main %.1f/%.1f\n", phase_at[PH_END],
            phase_cpu[PH_END] - phase_cpu[PH_SCENE]);
}

/* One picture drawn (by r on the GPU, else on the CPU) and written. */
static int draw_frame(const options *o, const as_scene *s, image *img,
                      as_renderer *r)
{
    phase(PH_DRAW);
    int rc = o->exact    ? render_exact(o, s, img)
             : o->cpu    ? render_cpu(o, s, img)
             : o->caster ? render_caster(o, s, img)
                         : render_gpu(o, s, img, r);
    if (!rc && img->singular && (o->exact || o->cpu || o->caster))
        rc = singular_cpu(o, s, img);
    if (!rc && img->singular && o->stats)
        fprintf(stderr, "%d pixels flagged singular\n", img->nsingular);
    phase(PH_WRITE);
    return rc ? rc : write_outputs(o, s, img);
}

/* Frame k of the sweep: the parameters set, the picture drawn into the
 * frame's file; its wall and CPU time in *wall and *cpu (ms). */
static int sweep_frame(const options *o, as_scene *s, image *img,
                       as_renderer *r, int k, double *wall, double *cpu)
{
    double t0 = now_ms(), c0 = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID);
    options fo = *o;
    char name[4096];
    int rc = 0;
    if (k > 0 && o->sweep.turn)
        cli_turn_camera(&o->turn_base, cli_sweep_turn(&o->sweep, k),
                        &s->camera);
    if (k > 0 && ((rc = cli_sweep_frame(&o->sweep, k, s)) ||
                  (rc = check_scene(o, s, img->w, img->h))))
        return rc;
    if ((rc = cli_frame_name(o->output, k, name, sizeof name)))
        return rc;
    fo.output = name;
    if ((rc = draw_frame(&fo, s, img, r)))
        return rc;
    *wall = now_ms() - t0;
    *cpu = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0;
    if (o->stats) {
        fprintf(stderr, "frame %d:", k);
        for (int i = 0; i < o->sweep.n; i++) {
            char v[32];
            cli_format_double(cli_sweep_value(&o->sweep, i, k), v);
            fprintf(stderr, " %s=%s", o->sweep.p[i].name, v);
        }
        if (o->sweep.turn) {
            char v[32];
            cli_format_double(cli_sweep_turn(&o->sweep, k), v);
            fprintf(stderr, " turn=%s", v);
        }
        fprintf(stderr, ", %s, %.1f ms (CPU %.1f ms)\n", name, *wall, *cpu);
    }
    return 0;
}

/* The summary of --stats: the first frame (programs loaded or built) and
 * the median of the later ones (the same programs, new coefficients), in
 * wall and CPU time (ms; sorts the later ones). */
static void print_sweep_stats(double *wall, double *cpu, int n)
{
    double tw = 0, tc = 0;
    for (int k = 0; k < n; k++) {
        tw += wall[k];
        tc += cpu[k];
    }
    fprintf(stderr, "sweep: %d frames in %.1f ms (CPU %.1f ms); first frame "
            "%.1f ms (CPU %.1f)", n, tw, tc, wall[0], cpu[0]);
    if (n > 1)
        fprintf(stderr, ", later frames median %.1f ms (CPU %.1f)",
                cli_median(wall + 1, n - 1), cli_median(cpu + 1, n - 1));
    fputc('\n', stderr);
}

/* Every frame of the sweep, one renderer for all (the programs built or
 * loaded once, only the coefficients change). All or nothing: on a
 * failure the frames already written by this run are removed. */
static int run_sweep(const options *o, as_scene *s, image *img,
                     as_renderer *r)
{
    int n = o->sweep.frames, k = 0, rc = 0;
    double *ms = malloc((size_t)n * 2 * sizeof *ms); /* wall, then CPU */
    if (!ms)
        return cli_fail(EXIT_RENDER, "out of memory");
    for (; k < n && !rc; k++) {
        if (k == 1) {
            phase(PH_FRAMES);
            phases_on = 0;
        }
        rc = sweep_frame(o, s, img, r, k, &ms[k], &ms[n + k]);
    }
    phases_on = 1;
    if (rc) {
        char name[4096];
        for (int j = 0; j < k - 1; j++)
            if (cli_frame_name(o->output, j, name, sizeof name) == 0)
                unlink(name);
        if (k > 1)
            cli_warn("removed the frames written before frame %d (%s)",
                     k - 1, "a sweep is written whole or not at all");
    } else if (o->stats)
        print_sweep_stats(ms, ms + n, n);
    free(ms);
    return rc;
}

int main(int argc, char **argv)
{
    t_main = now_ms();
    phase(PH_SCENE);
    phase_at[PH_SCENE] = 1e-9;
    options o = {0};
    cli_program = "algsurf-render";
    int rc = parse_args(argc, argv, &o);
    if (rc)
        return rc;
    o.sc.sweep = &o.sweep;
    if (o.sweep.frames && (rc = check_frame_outputs(&o)))
        return rc;
    if ((rc = check_distinct(&o)) ||
        (!o.sweep.frames && (rc = cli_check_writable("-o", o.output))) ||
        (rc = cli_check_writable("--depth", o.depth)) ||
        (rc = cli_check_writable("--camera-json", o.camera_json)) ||
        (rc = cli_check_writable("--status-map", o.status_map)) ||
        (rc = cli_check_writable("--singular-map", o.singular_map)))
        return rc;
    as_scene s;
    if ((rc = cli_load_scene(&o.sc, &s)) || (rc = default_output(&o, &s))) {
        as_scene_free(&s);
        return rc;
    }
    if (s.antialias == 1) /* the file says: no antialiasing */
        o.no_aa = 1;
    if (o.sweep.turn) {
        as_camera_resolve(&s.camera, &s.clip, &o.turn_base);
        cli_turn_camera(&o.turn_base, cli_sweep_turn(&o.sweep, 0), &s.camera);
    }
    image img = {0};
    img.w = o.sc.width ? o.sc.width : s.width ? s.width : 512;
    img.h = o.sc.width ? o.sc.height : s.height ? s.height : 512;
    if ((rc = check_scene(&o, &s, img.w, img.h))) {
        as_scene_free(&s);
        return rc;
    }
    choose_backend(&o, img.w, img.h);
    img.rgba = malloc((size_t)img.w * img.h * 4);
    img.depth = malloc((size_t)img.w * img.h * sizeof *img.depth);
    if (o.mark_singular || o.singular_map)
        img.singular = malloc((size_t)img.w * img.h);
    as_renderer *r = NULL;
    if (!img.rgba || !img.depth ||
        (!img.singular && (o.mark_singular || o.singular_map)))
        rc = cli_fail(EXIT_RENDER, "out of memory for a %dx%d image", img.w,
                  img.h);
    else if (!o.cpu && !o.exact && !o.caster)
        rc = gpu_create(&o, &s, &img, &r);
    if (!rc)
        rc = o.sweep.frames ? run_sweep(&o, &s, &img, r)
                            : draw_frame(&o, &s, &img, r);
    if (r) {
        phase(PH_TEARDOWN);
        as_renderer_destroy(r);
    }
    free(img.rgba);
    free(img.depth);
    free(img.status);
    free(img.singular);
    as_cpu_renderer_destroy(img.caster);
    as_scene_free(&s);
    phase(PH_END);
    if (!rc && o.stats)
        print_phases();
    return rc;
}
