/*
 * The GL renderer through both offscreen back ends: golden images, depth
 * against the double-precision reference renderer, the precision and root
 * finder variants, size limits and the depth/camera export contract. GL
 * debug output is on: any medium or high severity message fails a draw.
 *
 * Golden images live in tests/golden/NAME.png; ALGSURF_GOLDEN_UPDATE=1
 * rewrites them (`make golden`). A mismatch writes the image and a diff
 * image (red where a channel differs by more than the tolerance) to
 * ALGSURF_TEST_OUT (default build/test-out).
 *
 * Where no GL back end starts, every test is skipped and the program exits
 * with TU_EXIT_SKIPPED (77), which tests/run.sh reports as skipped.
 */
#include "util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define SIZE 160
/* Golden images: per-channel tolerance, and the share of pixels that may
 * exceed it (llvmpipe on other CPUs may round a few pixels differently). */
#define GOLDEN_TOL 8
#define GOLDEN_MAX_BAD 0.003

typedef struct gallery_item {
    const char *file;
    int degree;
} gallery_item;

static const gallery_item gallery[] = {
    {"sphere.surf", 2},     {"torus.surf", 4},      {"clebsch.surf", 3},
    {"kummer.surf", 4},     {"barth6.surf", 6},     {"chmutov8.surf", 8},
    {"barth10.surf", 10},   {"chmutov12.surf", 12}, {"chmutov16.surf", 16},
    {"chmutov20.surf", 20}, {"cayley.surf", 3},     {"togliatti.surf", 5},
    {"tanglecube.surf", 4}, {"sarti12.surf", 12},
};
#define NGALLERY ((int)(sizeof gallery / sizeof gallery[0]))

static const as_backend backends[] = {AS_BACKEND_EGL_SURFACELESS,
                                      AS_BACKEND_OSMESA};

static as_renderer *open_renderer(as_backend b)
{
    as_renderer_desc d = {.backend = b, .debug = 1};
    as_renderer *r = NULL;
    if (as_renderer_create(&d, &r) != AS_OK)
        fail_msg("no renderer: %s", as_error_message());
    return r;
}

static const char *out_dir(void)
{
    const char *d = getenv("ALGSURF_TEST_OUT");
    d = d && *d ? d : "build/test-out";
    mkdir(d, 0755);
    return d;
}

static void render(as_renderer *r, const as_scene *s, const as_render_opts *o,
                   int w, int h, uint8_t *rgba, float *depth)
{
    as_render_stats st;
    if (as_renderer_draw(r, s, w, h, o, &st) != AS_OK)
        fail_msg("draw failed: %s", as_error_message());
    TU_OK(as_renderer_read(r, rgba, depth));
    assert_int_equal(st.nonfinite_pixels, 0);
}

/* ---- golden images ---- */

static void write_diff(const char *name, const uint8_t *got,
                       const uint8_t *want, int n)
{
    uint8_t *diff = malloc((size_t)n * 4);
    assert_non_null(diff);
    for (int i = 0; i < n; i++) {
        int bad = 0;
        for (int c = 0; c < 4; c++)
            bad |= abs(got[4 * i + c] - want[4 * i + c]) > GOLDEN_TOL;
        diff[4 * i + 0] = bad ? 255 : got[4 * i] / 3;
        diff[4 * i + 1] = bad ? 0 : got[4 * i + 1] / 3;
        diff[4 * i + 2] = bad ? 0 : got[4 * i + 2] / 3;
        diff[4 * i + 3] = 255;
    }
    char path[1024];
    snprintf(path, sizeof path, "%s/%s-diff.png", out_dir(), name);
    as_write_png(path, SIZE, SIZE, 4, diff, NULL, 0);
    snprintf(path, sizeof path, "%s/%s-got.png", out_dir(), name);
    as_write_png(path, SIZE, SIZE, 4, got, NULL, 0);
    free(diff);
}

static void check_golden(const char *name, const uint8_t *rgba)
{
    char path[512];
    snprintf(path, sizeof path, "tests/golden/%s.png", name);
    const char *update = getenv("ALGSURF_GOLDEN_UPDATE");
    if (update && *update == '1') {
        TU_OK(as_write_png(path, SIZE, SIZE, 4, rgba, NULL, 0));
        printf("    wrote %s\n", path);
        return;
    }
    int w, h;
    uint8_t *want;
    if (as_read_png(path, &w, &h, &want) != AS_OK)
        fail_msg("%s (make golden writes the references)",
                 as_error_message());
    assert_int_equal(w, SIZE);
    assert_int_equal(h, SIZE);
    int bad = 0, n = SIZE * SIZE;
    for (int i = 0; i < n; i++) {
        int off = 0;
        for (int c = 0; c < 4; c++)
            off |= abs(rgba[4 * i + c] - want[4 * i + c]) > GOLDEN_TOL;
        bad += off;
    }
    if (bad > GOLDEN_MAX_BAD * n) {
        write_diff(name, rgba, want, n);
        free(want);
        fail_msg("%s: %d of %d pixels differ by more than %d (limit %.1f%%); "
                 "see %s/%s-diff.png", name, bad, n, GOLDEN_TOL,
                 100 * GOLDEN_MAX_BAD, out_dir(), name);
    }
    free(want);
}

static void golden_for(int bi)
{
    as_renderer *r = open_renderer(backends[bi]);
    uint8_t *rgba = malloc(SIZE * SIZE * 4);
    assert_non_null(rgba);
    for (int i = 0; i < NGALLERY; i++) {
        as_scene s;
        tu_load_surface(&s, gallery[i].file);
        assert_int_equal(as_equation_degree(s.eq), gallery[i].degree);
        as_render_opts o = {0};
        render(r, &s, &o, SIZE, SIZE, rgba, NULL);
        char name[64];
        snprintf(name, sizeof name, "%.*s", (int)(strlen(gallery[i].file) - 5),
                 gallery[i].file);
        check_golden(name, rgba);
        as_scene_free(&s);
    }
    free(rgba);
    as_renderer_destroy(r);
}

static void test_golden_egl(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    golden_for(0);
}

static void test_golden_osmesa(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    golden_for(1);
}

/* ---- against the reference renderer ---- */

/* A pixel is on a silhouette if a neighbour differs from it in hit/miss
 * or jumps in depth (in the reference). */
static int near_silhouette(const float *d, int w, int h, int p, int q)
{
    float c = d[q * w + p];
    for (int dq = -1; dq <= 1; dq++)
        for (int dp = -1; dp <= 1; dp++) {
            int pp = p + dp, qq = q + dq;
            if (pp < 0 || qq < 0 || pp >= w || qq >= h)
                continue;
            float e = d[qq * w + pp];
            if ((c >= 0) != (e >= 0) || (c >= 0 && fabsf(c - e) > 0.01f))
                return 1;
        }
    return 0;
}

typedef struct agreement {
    double hitmiss;  /* share of pixels off silhouettes that agree */
    double depth;    /* share of common hits with |dw| <= tol       */
    int hits;
} agreement;

static agreement compare(const float *gpu, const float *ref, int w, int h,
                         double tol)
{
    int off = 0, agree = 0, common = 0, close = 0, hits = 0;
    for (int q = 0; q < h; q++)
        for (int p = 0; p < w; p++) {
            float a = gpu[q * w + p], b = ref[q * w + p];
            hits += b >= 0;
            if (a >= 0 && b >= 0) {
                common++;
                close += fabsf(a - b) <= tol;
            }
            if (near_silhouette(ref, w, h, p, q))
                continue;
            off++;
            agree += (a >= 0) == (b >= 0);
        }
    agreement r = {off ? (double)agree / off : 1,
                   common ? (double)close / common : 1, hits};
    return r;
}

#define REF_SIZE 192

/* The reference depth of gallery item i, computed once. */
static const float *reference_depth(int i, const as_scene *s)
{
    static float *cache[NGALLERY];
    if (!cache[i]) {
        cache[i] = malloc(REF_SIZE * REF_SIZE * sizeof(float));
        assert_non_null(cache[i]);
        as_ref_desc desc = {.method = AS_ROOT_BEZIER};
        TU_OK(as_reference_render(s, REF_SIZE, REF_SIZE, &desc, cache[i],
                                  NULL, NULL));
    }
    return cache[i];
}

static void agree_with_reference_path(as_backend b, as_precision prec,
                                      as_root_method m, as_coeff_path path,
                                      as_precondition pc, int max_degree,
                                      double tol)
{
    as_renderer *r = open_renderer(b);
    int w = REF_SIZE, h = REF_SIZE;
    float *gpu = malloc((size_t)w * h * sizeof *gpu);
    assert_non_null(gpu);
    for (int i = 0; i < NGALLERY; i++) {
        if (gallery[i].degree > max_degree)
            continue;
        as_scene s;
        tu_load_surface(&s, gallery[i].file);
        as_render_opts o = {.precision = prec, .method = m, .coeffs = path,
                            .no_antialias = 1, .precondition = pc};
        render(r, &s, &o, w, h, NULL, gpu);
        const float *ref = reference_depth(i, &s);
        agreement a = compare(gpu, ref, w, h, tol);
        printf("    %-15s %s, hit/miss %.4f%%, |dw| <= %.0e on %.4f%% of hits\n",
               gallery[i].file,
               pc == AS_PRECOND_ON ? "preconditioned" : "plain",
               100 * a.hitmiss, tol, 100 * a.depth);
        assert_true(a.hits > 500); /* the surface is in view */
        if (a.hitmiss < 0.999 || a.depth < 0.999)
            fail_msg("%s: agreement below 99.9%%", gallery[i].file);
        as_scene_free(&s);
    }
    free(gpu);
    as_renderer_destroy(r);
}

/* Without and with preconditioning. */
static void agree_with_reference(as_backend b, as_precision prec,
                                 as_root_method m, int max_degree, double tol)
{
    for (int pc = AS_PRECOND_ON; pc <= AS_PRECOND_OFF; pc++)
        agree_with_reference_path(b, prec, m, AS_COEFFS_COLUMNS_GPU,
                                  (as_precondition)pc, max_degree, tol);
}

/* Float alone to degree 16; the default (float with the uncertain pixels
 * traced again in double) to degree 20. */
static void test_reference_float_egl(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    agree_with_reference(AS_BACKEND_EGL_SURFACELESS, AS_PRECISION_FLOAT,
                         AS_ROOT_BEZIER, 16, 1e-4);
    agree_with_reference(AS_BACKEND_EGL_SURFACELESS, AS_PRECISION_AUTO,
                         AS_ROOT_BEZIER, 20, 1e-4);
}

static void test_reference_float_osmesa(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    agree_with_reference(AS_BACKEND_OSMESA, AS_PRECISION_FLOAT,
                         AS_ROOT_BEZIER, 16, 1e-4);
    agree_with_reference(AS_BACKEND_OSMESA, AS_PRECISION_AUTO,
                         AS_ROOT_BEZIER, 20, 1e-4);
}

static void test_reference_double(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    agree_with_reference(AS_BACKEND_EGL_SURFACELESS, AS_PRECISION_DOUBLE,
                         AS_ROOT_BEZIER, 16, 1e-6);
}

/* Knot insertion at Bezier's thresholds, every gallery surface: float
 * alone to degree 16, the default (uncertain pixels traced again) to 20. */
static void knot_with_reference(as_backend b)
{
    agree_with_reference(b, AS_PRECISION_FLOAT, AS_ROOT_KNOT, 16, 1e-4);
    agree_with_reference(b, AS_PRECISION_AUTO, AS_ROOT_KNOT, 20, 1e-4);
}

static void test_reference_knot_egl(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    knot_with_reference(AS_BACKEND_EGL_SURFACELESS);
}

static void test_reference_knot_osmesa(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    knot_with_reference(AS_BACKEND_OSMESA);
}

/* With profiling the ray pass counts the root finder's iterations: every
 * pixel of the sphere in view costs at least one and at most the two
 * budgets (knot insertion, then Bezier subdivision); without, none are
 * counted. */
static void test_iteration_count(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_scene s;
    tu_load_surface(&s, "sphere.surf");
    float *depth = malloc(64 * 64 * sizeof *depth);
    assert_non_null(depth);
    for (int m = 0; m < 2; m++) {
        as_render_opts o = {.method = m ? AS_ROOT_KNOT : AS_ROOT_BEZIER,
                            .no_antialias = 1, .profile = 1};
        as_render_stats st;
        TU_OK(as_renderer_draw(r, &s, 64, 64, &o, &st));
        TU_OK(as_renderer_read(r, NULL, depth));
        int hits = 0;
        for (int i = 0; i < 64 * 64; i++)
            hits += depth[i] >= 0;
        printf("    %s: %.2f iterations per pixel, %d of %d pixels hit\n",
               m ? "knot" : "bezier", st.iterations_per_pixel, hits, 64 * 64);
        assert_true(st.iterations_per_pixel * 64 * 64 >= hits);
        assert_true(st.iterations_per_pixel <= 4 * 2 + 24 + 40);
        o.profile = 0;
        TU_OK(as_renderer_draw(r, &s, 64, 64, &o, &st));
        assert_true(st.iterations_per_pixel == 0);
    }
    free(depth);
    as_scene_free(&s);
    as_renderer_destroy(r);
}

/* Preconditioning starts each ray at its neighbours' first root; it must
 * never make a ray hit another sheet. Off silhouettes (of the reference),
 * every pixel where the preconditioned frame is off the double reference
 * by more than 1e-3 in w (a miss for a hit, another sheet, a hit for a
 * miss) must be off the same way without preconditioning, for both root
 * finders on every gallery surface to degree 20 (the default precision). */
static void test_precondition_sheets(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    int w = REF_SIZE, h = REF_SIZE;
    float *d[2];
    for (int k = 0; k < 2; k++)
        assert_non_null(d[k] = malloc((size_t)w * h * sizeof(float)));
    for (int i = 0; i < NGALLERY; i++)
        for (int m = 0; m < 2 && gallery[i].degree <= 20; m++) {
            as_scene s;
            tu_load_surface(&s, gallery[i].file);
            for (int k = 0; k < 2; k++) {
                as_render_opts o = {.method = (as_root_method)m,
                                    .no_antialias = 1,
                                    .precondition = k ? AS_PRECOND_ON
                                                      : AS_PRECOND_OFF};
                render(r, &s, &o, w, h, NULL, d[k]);
            }
            const float *ref = reference_depth(i, &s);
            int wrong[2] = {0, 0}, new_wrong = 0;
            for (int q = 0; q < h; q++)
                for (int p = 0; p < w; p++) {
                    if (near_silhouette(ref, w, h, p, q))
                        continue;
                    float b = ref[q * w + p];
                    int off[2];
                    for (int k = 0; k < 2; k++) {
                        float a = d[k][q * w + p];
                        off[k] = (a >= 0) != (b >= 0) ||
                                 (b >= 0 && fabsf(a - b) > 1e-3f);
                        wrong[k] += off[k];
                    }
                    new_wrong += off[1] && !off[0];
                }
            printf("    %-15s %-6s pixels off the reference: %d plain, %d "
                   "preconditioned, %d of them new\n", gallery[i].file,
                   m ? "knot" : "bezier", wrong[0], wrong[1], new_wrong);
            if (new_wrong)
                fail_msg("%s: preconditioning changed the sheet of %d pixels",
                         gallery[i].file, new_wrong);
            as_scene_free(&s);
        }
    for (int k = 0; k < 2; k++)
        free(d[k]);
    as_renderer_destroy(r);
}

/* The ray coefficients computed on the CPU, or in full per pixel, give the
 * same surfaces. */
static void test_coefficient_paths(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    agree_with_reference_path(AS_BACKEND_EGL_SURFACELESS, AS_PRECISION_FLOAT,
                              AS_ROOT_BEZIER, AS_COEFFS_COLUMNS_CPU,
                              AS_PRECOND_AUTO, 10, 1e-4);
    agree_with_reference_path(AS_BACKEND_EGL_SURFACELESS, AS_PRECISION_FLOAT,
                              AS_ROOT_BEZIER, AS_COEFFS_FULL_PIXEL,
                              AS_PRECOND_AUTO, 8, 1e-4);
}

/* Uncertain pixels: drawn in float, the Chmutov surface of degree 16 in
 * the default clip sphere has pixels whose control polygon comes within
 * its rounding bound of zero; forced float lists them and stops there,
 * AS_PRECISION_AUTO lists those its sharper bound per coefficient still
 * doubts (so no more than float's scalar bound does) and traces them
 * again in double, and the pictures differ at no more pixels than that.
 * (default_clip checks the AUTO picture against the reference.) */
static void test_precision_auto(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    int w = 160, h = 160, n = w * h;
    as_scene s;
    tu_load_surface(&s, "chmutov16.surf");
    memset(&s.clip, 0, sizeof s.clip);
    float *df = malloc((size_t)n * sizeof *df), *da = malloc(n * sizeof *da);
    assert_non_null(df);
    assert_non_null(da);
    as_render_stats sf, sa;
    as_render_opts o = {.precision = AS_PRECISION_FLOAT, .no_antialias = 1};
    TU_OK(as_renderer_draw(r, &s, w, h, &o, &sf));
    TU_OK(as_renderer_read(r, NULL, df));
    o.precision = AS_PRECISION_AUTO;
    TU_OK(as_renderer_draw(r, &s, w, h, &o, &sa));
    TU_OK(as_renderer_read(r, NULL, da));
    int differ = 0;
    for (int i = 0; i < n; i++)
        differ += df[i] != da[i];
    printf("    float: %d pixels uncertain, none traced again; auto: %d "
           "traced again, %d of them changed\n", sf.uncertain_pixels,
           sa.retraced_pixels, differ);
    assert_int_equal(sf.precision, AS_PRECISION_FLOAT);
    assert_int_equal(sa.precision, AS_PRECISION_FLOAT);
    assert_true(sf.uncertain_pixels > 0);
    assert_int_equal(sf.retraced_pixels, 0);
    assert_true(sa.uncertain_pixels > 0);
    assert_true(sa.uncertain_pixels <= sf.uncertain_pixels);
    assert_int_equal(sa.retraced_pixels, sa.uncertain_pixels);
    assert_true(differ <= sa.retraced_pixels);
    free(df);
    free(da);
    as_scene_free(&s);
    as_renderer_destroy(r);
}

/* Scene s drawn on one CPU thread and on three (the plan and the double
 * re-trace on a pool, src/pool.c), default options: colour, depth and
 * the plan's statistics identical; the first draw's statistics into
 * *st. */
static void same_on_threads(as_renderer *r, const as_scene *s,
                            as_render_stats *out)
{
    int w = 128, h = 120;
    size_t n = (size_t)w * h;
    uint8_t *rgba[2];
    float *depth[2];
    as_render_stats st[2];
    for (int k = 0; k < 2; k++) {
        rgba[k] = malloc(4 * n);
        depth[k] = malloc(n * sizeof *depth[k]);
        assert_non_null(rgba[k]);
        assert_non_null(depth[k]);
        as_render_opts o = {.threads = k ? 3 : 1};
        TU_OK(as_renderer_draw(r, s, w, h, &o, &st[k]));
        TU_OK(as_renderer_read(r, rgba[k], depth[k]));
    }
    printf("    %d pixels traced again (%d in balls), %d slabs split\n",
           st[0].retraced_pixels, st[0].ball_pixels, st[0].slabs_split);
    assert_memory_equal(rgba[0], rgba[1], 4 * n);
    assert_memory_equal(depth[0], depth[1], n * sizeof *depth[0]);
    assert_int_equal(st[0].retraced_pixels, st[1].retraced_pixels);
    assert_int_equal(st[0].ball_pixels, st[1].ball_pixels);
    assert_int_equal(st[0].slabs_split, st[1].slabs_split);
    assert_int_equal(st[0].slabs_empty, st[1].slabs_empty);
    assert_int_equal(st[0].octree_cells, st[1].octree_cells);
    assert_int_equal(st[0].aa_pixels, st[1].aa_pixels);
    for (int k = 0; k < 2; k++) {
        free(rgba[k]);
        free(depth[k]);
    }
    *out = st[0];
}

/* The same frame on one thread and on three: surf's degree-16 scene,
 * where many pixels are traced again in double, and two spheres 1e-6
 * apart in w, whose hits double cannot vouch for (no sign change across
 * its 1e-5 bracket), so they are traced in ball arithmetic on the
 * workers; and a negative count refused. */
static void test_threads_same_frame(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_scene s;
    as_render_stats st;
    as_scene_init(&s);
    TU_OK(as_scene_load_file(&s, "bench/scenes/chmutov_pn_16.surf"));
    TU_OK(as_scene_compile(&s));
    same_on_threads(r, &s, &st);
    assert_true(st.retraced_pixels > 100);
    as_render_opts bad = {.threads = -1};
    assert_int_equal(as_renderer_draw(r, &s, 16, 16, &bad, NULL), AS_ERR_ARG);
    TU_OK(as_scene_set_equation(&s, "(x^2 + y^2 + z^2 - 1)^2 - 1e-12", NULL));
    TU_OK(as_scene_compile(&s));
    same_on_threads(r, &s, &st);
    assert_true(st.ball_pixels > 20); /* measured 112 */
    as_scene_free(&s);
    as_renderer_destroy(r);
}

/* High-degree surfaces with the default clip sphere (radius 2) instead of
 * their own box, as a user's own equation is drawn, default options:
 * hit/miss on >= 99.95% of all pixels, |dw| <= 1e-4 on >= 99.95% of
 * common hits, and no more than 0.05% of hits on a sheet behind the
 * reference's. */
static void default_clip(as_backend b)
{
    static const char *const files[] = {"chmutov12.surf", "chmutov16.surf"};
    int w = 160, h = 160;
    as_renderer *r = open_renderer(b);
    float *gpu = malloc((size_t)w * h * sizeof *gpu);
    float *ref = malloc((size_t)w * h * sizeof *ref);
    assert_non_null(gpu);
    assert_non_null(ref);
    for (int f = 0; f < 2; f++) {
        as_scene s;
        tu_load_surface(&s, files[f]);
        memset(&s.clip, 0, sizeof s.clip); /* the default sphere */
        as_render_stats st;
        as_render_opts o = {.no_antialias = 1};
        TU_OK(as_renderer_draw(r, &s, w, h, &o, &st));
        TU_OK(as_renderer_read(r, NULL, gpu));
        as_ref_desc desc = {.method = AS_ROOT_BEZIER};
        TU_OK(as_reference_render(&s, w, h, &desc, ref, NULL, NULL));
        int n = w * h, hm = 0, common = 0, close = 0, behind = 0, hits = 0;
        for (int i = 0; i < n; i++) {
            hits += ref[i] >= 0;
            hm += (gpu[i] >= 0) == (ref[i] >= 0);
            if (gpu[i] >= 0 && ref[i] >= 0) {
                common++;
                close += fabsf(gpu[i] - ref[i]) <= 1e-4f;
                behind += gpu[i] > ref[i] + 1e-4f;
            }
        }
        printf("    %s, sphere 2: hit/miss %.3f%%, |dw| <= 1e-4 on %.3f%%, "
               "%d behind; %d cells, %d of %d pixels traced again\n",
               files[f], 100.0 * hm / n, 100.0 * close / common, behind,
               st.octree_cells, st.retraced_pixels, n);
        assert_true(hits > n / 10);
        assert_true(hm >= 0.9995 * n);
        assert_true(close >= 0.9995 * common);
        assert_true(behind <= 0.0005 * common);
        as_scene_free(&s);
    }
    free(gpu);
    free(ref);
    as_renderer_destroy(r);
}

static void test_default_clip_egl(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    default_clip(AS_BACKEND_EGL_SURFACELESS);
}

static void test_default_clip_osmesa(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    default_clip(AS_BACKEND_OSMESA);
}

static void test_sizes(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_scene s;
    tu_load_surface(&s, "sphere.surf");
    int max = as_renderer_max_size(r);
    assert_true(max >= 4096);
    int bad[][2] = {{0, 10}, {10, 0}, {max + 1, 10}, {100000, 100000}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(as_renderer_draw(r, &s, bad[i][0], bad[i][1], NULL,
                                          NULL),
                         AS_ERR_LIMIT);
        char limit[32];
        snprintf(limit, sizeof limit, "%d", max);
        assert_non_null(strstr(as_error_message(), limit));
    }
    /* one-pixel images work and hit the sphere in the middle */
    uint8_t px[4];
    float d;
    as_render_opts o = {0};
    render(r, &s, &o, 1, 1, px, &d);
    assert_true(d > 0 && d < 1);
    as_scene_free(&s);
    as_renderer_destroy(r);
}

/* Read the 4+4 corners of the camera JSON written by the library. */
static void read_corners(const char *path, double n[4][3], double f[4][3])
{
    char *text = NULL;
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    text = calloc(1, 1 << 16);
    assert_non_null(text);
    size_t len = fread(text, 1, (1 << 16) - 1, fp);
    fclose(fp);
    assert_true(len > 0);
    const char *keys[2] = {"\"near\":[", "\"far\":["};
    double (*out[2])[3] = {n, f};
    for (int k = 0; k < 2; k++) {
        const char *p = strstr(text, keys[k]);
        assert_non_null(p);
        p += strlen(keys[k]);
        for (int c = 0; c < 4; c++) {
            int used = 0;
            assert_int_equal(sscanf(p, " [%lf,%lf,%lf]%n", &out[k][c][0],
                                    &out[k][c][1], &out[k][c][2], &used),
                             3);
            p += used;
            if (*p == ',')
                p++;
        }
    }
    free(text);
}

/* The exported depth and corners put every hit on the surface. */
static void test_depth_contract(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_scene s;
    tu_load_surface(&s, "torus.surf");
    int w = 64, h = 48;
    float depth[64 * 48];
    as_render_opts o = {0};
    render(r, &s, &o, w, h, NULL, depth);
    char pfm[1024], json[1024];
    snprintf(pfm, sizeof pfm, "%s/contract.pfm", out_dir());
    snprintf(json, sizeof json, "%s/contract.json", out_dir());
    TU_OK(as_write_pfm(pfm, w, h, depth));
    TU_OK(as_write_camera_json(json, as_renderer_frustum(r), &s.clip));
    int rw, rh;
    float *back;
    TU_OK(as_read_pfm(pfm, &rw, &rh, &back));
    assert_int_equal(rw, w);
    assert_int_equal(rh, h);
    assert_memory_equal(back, depth, sizeof depth);
    double n[4][3], f[4][3];
    read_corners(json, n, f);
    int hits = 0;
    for (int q = 0; q < h; q++)
        for (int p = 0; p < w; p++) {
            float wv = back[q * w + p];
            if (wv < 0)
                continue;
            hits++;
            double u = p / (w - 1.0), v = q / (h - 1.0), x[3], g[3];
            for (int i = 0; i < 3; i++) {
                double ni = (1 - v) * ((1 - u) * n[0][i] + u * n[1][i]) +
                            v * ((1 - u) * n[2][i] + u * n[3][i]);
                double fi = (1 - v) * ((1 - u) * f[0][i] + u * f[1][i]) +
                            v * ((1 - u) * f[2][i] + u * f[3][i]);
                x[i] = (1 - wv) * ni + wv * fi;
            }
            /* |f| / |grad f| approximates the distance to the surface */
            double val = as_equation_gradient(s.eq, x, g);
            double dist = fabs(val) / sqrt(g[0] * g[0] + g[1] * g[1] +
                                            g[2] * g[2]);
            if (!(dist < 1e-3))
                fail_msg("pixel (%d,%d): w %g is %g away from the surface",
                         p, q, wv, dist);
        }
    assert_true(hits > 200);
    free(back);
    as_scene_free(&s);
    as_renderer_destroy(r);
}

static void test_constant_and_zero(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_set_equation(&s, "x - x", NULL));
    TU_OK(as_scene_compile(&s));
    assert_int_equal(as_renderer_draw(r, &s, 8, 8, NULL, NULL), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "identically zero"));
    TU_OK(as_scene_set_equation(&s, "3", NULL));
    TU_OK(as_scene_compile(&s));
    float d[64];
    uint8_t px[256];
    as_render_opts o = {0};
    render(r, &s, &o, 8, 8, px, d);
    for (int i = 0; i < 64; i++)
        assert_true(d[i] == -1);
    as_scene_free(&s);
    as_renderer_destroy(r);
}

/* ---- several renderers in one thread ---- */

#define TWO_SIZE 64
#define TWO_PIXELS (TWO_SIZE * TWO_SIZE)

typedef struct picture {
    uint8_t rgba[4 * TWO_PIXELS];
    float depth[TWO_PIXELS];
} picture;

static void draw_picture(as_renderer *r, const as_scene *s)
{
    as_render_opts o = {0};
    as_render_stats st;
    if (as_renderer_draw(r, s, TWO_SIZE, TWO_SIZE, &o, &st) != AS_OK)
        fail_msg("draw failed: %s", as_error_message());
}

/* The renderer's last frame equals the picture drawn alone. */
static void assert_picture(as_renderer *r, const picture *want,
                           const char *what)
{
    static picture got;
    TU_OK(as_renderer_read(r, got.rgba, got.depth));
    int bad = 0;
    for (int i = 0; i < 4 * TWO_PIXELS; i++)
        bad += abs(got.rgba[i] - want->rgba[i]) > GOLDEN_TOL;
    for (int i = 0; i < TWO_PIXELS; i++)
        bad += !(fabsf(got.depth[i] - want->depth[i]) <= 1e-6f);
    if (bad)
        fail_msg("%s: %d values differ from the picture drawn alone", what,
                 bad);
}

/* Two renderers (same or different back ends) drawn and read interleaved,
 * one destroyed while the other goes on: each gives the picture it gives
 * alone. Without make-current the second context stays current and the
 * first reads and draws with the other context's object names. */
static void two_renderers(as_backend b1, as_backend b2)
{
    as_scene sphere, torus;
    tu_load_surface(&sphere, "sphere.surf");
    tu_load_surface(&torus, "torus.surf");
    static picture want[2][2]; /* [renderer][scene] */
    as_backend bs[2] = {b1, b2};
    for (int k = 0; k < 2; k++) {
        as_renderer *r = open_renderer(bs[k]);
        draw_picture(r, &sphere);
        TU_OK(as_renderer_read(r, want[k][0].rgba, want[k][0].depth));
        draw_picture(r, &torus);
        TU_OK(as_renderer_read(r, want[k][1].rgba, want[k][1].depth));
        as_renderer_destroy(r);
    }
    assert_true(memcmp(want[0][0].rgba, want[0][1].rgba,
                       sizeof want[0][0].rgba) != 0);
    as_renderer *r1 = open_renderer(b1), *r2 = open_renderer(b2);
    draw_picture(r1, &sphere);
    draw_picture(r2, &torus);
    assert_picture(r1, &want[0][0], "first, sphere");
    assert_picture(r2, &want[1][1], "second, torus");
    draw_picture(r1, &torus);
    draw_picture(r2, &sphere);
    assert_picture(r2, &want[1][0], "second, sphere");
    assert_picture(r1, &want[0][1], "first, torus");
    as_renderer_destroy(r1);
    draw_picture(r2, &torus);
    assert_picture(r2, &want[1][1], "second after the first's destroy");
    as_renderer_destroy(r2);
    as_scene_free(&sphere);
    as_scene_free(&torus);
}

static void test_two_renderers(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    two_renderers(AS_BACKEND_EGL_SURFACELESS, AS_BACKEND_EGL_SURFACELESS);
    two_renderers(AS_BACKEND_EGL_SURFACELESS, AS_BACKEND_OSMESA);
    two_renderers(AS_BACKEND_OSMESA, AS_BACKEND_OSMESA);
}

/* A renderer told its first frame's scene (desc.first_scene, whose
 * octree it builds while its context starts) draws exactly the picture
 * of one told nothing: the scene its first frame was told, freed right
 * after as_renderer_create (the renderer keeps a copy); a first frame of
 * another scene, or of another size, than it was told; and the frames
 * after. Degree 2 and 4 (the octree's levels depend on the image size),
 * 6 (cells split from their parents) and 8 (nothing built ahead). */
static void first_scene(as_backend b, const char *told, const char *drawn,
                        int told_size)
{
    static picture want, got;
    as_scene s, t;
    tu_load_surface(&s, drawn);
    tu_load_surface(&t, told);
    as_renderer *r = open_renderer(b);
    draw_picture(r, &s);
    TU_OK(as_renderer_read(r, want.rgba, want.depth));
    as_renderer_destroy(r);
    as_renderer_desc d = {.backend = b, .debug = 1, .first_scene = &t,
                          .first_width = told_size,
                          .first_height = told_size};
    if (as_renderer_create(&d, &r) != AS_OK)
        fail_msg("no renderer: %s", as_error_message());
    as_scene_free(&t);
    for (int frame = 0; frame < 2; frame++) {
        draw_picture(r, &s);
        TU_OK(as_renderer_read(r, got.rgba, got.depth));
        if (memcmp(got.rgba, want.rgba, sizeof got.rgba) ||
            memcmp(got.depth, want.depth, sizeof got.depth))
            fail_msg("told %s at %d, drew %s: frame %d differs from the "
                     "picture of a renderer told nothing", told, told_size,
                     drawn, frame);
    }
    as_renderer_destroy(r);
    as_scene_free(&s);
}

static void test_first_scene(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    static const char *const names[] = {"sphere.surf", "torus.surf",
                                        "barth6.surf", "chmutov8.surf"};
    for (int i = 0; i < 4; i++) {
        first_scene(AS_BACKEND_EGL_SURFACELESS, names[i], names[i], TWO_SIZE);
        first_scene(AS_BACKEND_OSMESA, names[i], names[i], TWO_SIZE);
    }
    first_scene(AS_BACKEND_EGL_SURFACELESS, "torus.surf", "sphere.surf",
                TWO_SIZE);
    first_scene(AS_BACKEND_EGL_SURFACELESS, "torus.surf", "torus.surf",
                4 * TWO_SIZE);
    /* no size told and none in the file: nothing built ahead */
    first_scene(AS_BACKEND_EGL_SURFACELESS, "barth6.surf", "barth6.surf", 0);
}

/* A draft frame (as_render_opts.draft) after a parameter move builds a
 * coarse octree: fewer cells, and the same picture as a full frame of a
 * renderer of its own, within the golden tolerance (hits and misses,
 * colours, depths); a draft frame after a full one keeps its octree. */
static void test_draft_frame(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    enum { DW = 96, DH = 80, NP = DW * DH };
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_renderer *fresh = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    as_scene s;
    tu_load_surface(&s, "endrass8.surf");
    uint8_t *img[2] = {malloc(4 * NP), malloc(4 * NP)};
    float *dep[2] = {malloc(4 * NP), malloc(4 * NP)};
    for (int k = 0; k < 2; k++) {
        assert_non_null(img[k]);
        assert_non_null(dep[k]);
    }
    as_render_opts full = {.no_antialias = 1}, draft = full;
    draft.draft = 1;
    as_render_stats st[2];
    TU_OK(as_renderer_draw(r, &s, DW, DH, &full, &st[0]));
    TU_OK(as_renderer_draw(r, &s, DW, DH, &draft, &st[1]));
    assert_int_equal(st[1].octree_cells, st[0].octree_cells); /* kept */
    TU_OK(as_scene_set_param(&s, "a", 1.1));
    TU_OK(as_scene_compile(&s));
    TU_OK(as_renderer_draw(r, &s, DW, DH, &draft, &st[1]));
    TU_OK(as_renderer_read(r, img[1], dep[1]));
    TU_OK(as_renderer_draw(fresh, &s, DW, DH, &full, &st[0]));
    TU_OK(as_renderer_read(fresh, img[0], dep[0]));
    assert_true(st[1].octree_cells < st[0].octree_cells / 4);
    int hitmiss = 0, colour = 0, hits = 0;
    for (int i = 0; i < NP; i++) {
        hits += dep[0][i] >= 0;
        if ((dep[0][i] >= 0) != (dep[1][i] >= 0)) {
            hitmiss++;
            continue;
        }
        if (dep[0][i] >= 0)
            assert_true(fabsf(dep[0][i] - dep[1][i]) <= 1e-4f);
        for (int c = 0; c < 3; c++)
            if (abs(img[0][4 * i + c] - img[1][4 * i + c]) > GOLDEN_TOL) {
                colour++;
                break;
            }
    }
    printf("    draft: %d cells against %d, %d hits, %d hit/miss and %d "
           "colour differences\n", st[1].octree_cells, st[0].octree_cells,
           hits, hitmiss, colour);
    assert_true(hits > NP / 10);
    assert_true(hitmiss <= NP / 1000);
    assert_true(colour <= NP / 1000);
    for (int k = 0; k < 2; k++) {
        free(img[k]);
        free(dep[k]);
    }
    as_scene_free(&s);
    as_renderer_destroy(fresh);
    as_renderer_destroy(r);
}

/* The silhouette pass against an independent supersampling: a pixel's
 * 2x2 samples at +-1/4 pixel are the pixels (2p + i, 2q + j) of a picture
 * twice the size (the image's corner rays pass through pixel edges), so
 * each pixel the pass changes should be the mean of those four pixels of
 * the ray pass, up to float's rounding: the samples' rays come from
 * column tables at their own half-pixel columns. With rays formed to
 * first order in u instead, as the pass did before, Chmutov 16 at
 * 16-pixel tiles had a mean error of 10.7 levels and 637 pixels off by
 * more than 24; now 0.4 and none (docs/DESIGN.md). Chmutov 16 has several
 * slabs a tile, so later slabs trace only the samples their predecessor
 * passed on. */
static void aa_vs_supersampled(as_renderer *r, const char *file,
                               as_precision precision, tu_aa_check *c,
                               as_render_stats *st)
{
    int w = 128, big = 2 * w;
    as_scene s;
    tu_load_surface(&s, file);
    uint8_t *aa = malloc((size_t)w * w * 4), *plain = malloc((size_t)w * w * 4);
    uint8_t *sup = malloc((size_t)big * big * 4);
    assert_non_null(aa);
    assert_non_null(plain);
    assert_non_null(sup);
    as_render_opts o = {.precision = precision};
    TU_OK(as_renderer_draw(r, &s, w, w, &o, st));
    TU_OK(as_renderer_read(r, aa, NULL));
    o.no_antialias = 1;
    render(r, &s, &o, w, w, plain, NULL);
    render(r, &s, &o, big, big, sup, NULL);
    tu_aa_vs_supersampled(w, aa, plain, sup, GOLDEN_TOL, 2 * GOLDEN_TOL, c);
    printf("    %s: %d slabs, %d pixels changed by the pass, %d within %d of "
           "the supersampled mean; mean error %.2f (without the pass "
           "%.2f)\n", file, st->slabs, c->changed, c->close, 2 * GOLDEN_TOL,
           c->err_aa, c->err_plain);
    assert_true(c->changed > w);
    assert_true(c->close >= 0.99 * c->changed);
    assert_true(c->err_aa < 1.0 && c->err_aa < 0.1 * c->err_plain);
    free(aa);
    free(plain);
    free(sup);
    as_scene_free(&s);
}

/* The silhouette pass against an independent supersampling (above), on
 * the GPU at degree 16 (in float) and, at degree 24, with the samples
 * traced from f on the CPU (renderer.c, AA_CPU_DEGREE): there the GPU
 * pass's mean error was 4.4 levels against 6.5 without antialiasing. */
static void test_aa_samples(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_renderer *r = open_renderer(AS_BACKEND_EGL_SURFACELESS);
    tu_aa_check c;
    as_render_stats st;
    aa_vs_supersampled(r, "chmutov16.surf", AS_PRECISION_FLOAT, &c, &st);
    assert_true(st.slabs > 1);
    assert_int_equal(st.aa_retraced, 0);
    aa_vs_supersampled(r, "chmutov24.surf", AS_PRECISION_AUTO, &c, &st);
    assert_int_equal(st.aa_retraced, 4 * st.aa_pixels);
    as_renderer_destroy(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_golden_egl),
        cmocka_unit_test(test_golden_osmesa),
        cmocka_unit_test(test_reference_float_egl),
        cmocka_unit_test(test_reference_float_osmesa),
        cmocka_unit_test(test_reference_double),
        cmocka_unit_test(test_reference_knot_egl),
        cmocka_unit_test(test_reference_knot_osmesa),
        cmocka_unit_test(test_iteration_count),
        cmocka_unit_test(test_precondition_sheets),
        cmocka_unit_test(test_coefficient_paths),
        cmocka_unit_test(test_precision_auto),
        cmocka_unit_test(test_threads_same_frame),
        cmocka_unit_test(test_default_clip_egl),
        cmocka_unit_test(test_default_clip_osmesa),
        cmocka_unit_test(test_sizes),
        cmocka_unit_test(test_depth_contract),
        cmocka_unit_test(test_constant_and_zero),
        cmocka_unit_test(test_two_renderers),
        cmocka_unit_test(test_first_scene),
        cmocka_unit_test(test_draft_frame),
        cmocka_unit_test(test_aa_samples),
    };
    return tu_gl_exit(cmocka_run_group_tests(tests, NULL, NULL));
}
