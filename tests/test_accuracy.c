/*
 * The GPU path against the certified renderer, through EGL and OSMesa, at
 * 256x256 with default options, with Bezier subdivision (the default) and
 * with knot insertion (own clips only): a subset of the accuracy test of `make accuracy`
 * (docs/DESIGN.md, "Right at every pixel"), a few gallery surfaces for
 * each kind of clip region — their own, the default sphere of radius 2
 * and a sphere of radius 3 — among them those where the default path once
 * drew hits on a later sheet. On the pixels the certified renderer does
 * not call ambiguous, hit/miss must agree on 99.95%, |dw| <= 1e-4 hold on
 * 99.95% of the common hits, and (by default) no hit lie more than 1e-4
 * behind the certified one nor a certified hit be missed.
 */
#include "util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SIZE 256
#define REQUIRE 0.9995
#define TOL 1e-4

enum { CLIP_OWN, CLIP_DEFAULT, CLIP_R3 };
static const char *const clip_names[] = {"own", "default", "r3"};

typedef struct scene_case {
    const char *file;
    int clip;
} scene_case;

static const scene_case cases[] = {
    {"eistuete.surf", CLIP_OWN},      {"chmutov8.surf", CLIP_OWN},
    {"barth6.surf", CLIP_OWN},        {"miau.surf", CLIP_DEFAULT},
    {"crixxi.surf", CLIP_DEFAULT},    {"tuelle.surf", CLIP_DEFAULT},
    {"daisy.surf", CLIP_R3},          {"seepferdchen.surf", CLIP_R3},
    {"barth6.surf", CLIP_R3}};
#define NCASES ((int)(sizeof cases / sizeof cases[0]))

typedef struct certified {
    double w[SIZE * SIZE];
    uint8_t status[SIZE * SIZE];
} certified;

/* Case k's scene, with its clip region. */
static void load_case(int k, as_scene *s)
{
    tu_load_surface(s, cases[k].file);
    if (cases[k].clip != CLIP_OWN) {
        memset(&s->clip, 0, sizeof s->clip);
        s->clip.kind = AS_CLIP_SPHERE;
        s->clip.radius = cases[k].clip == CLIP_R3 ? 3 : 2;
    }
}

/* The certified frame of case k, computed once for every run. */
static certified *cache[NCASES];

static const certified *certified_frame(int k, const as_scene *s)
{
    if (!cache[k]) {
        cache[k] = malloc(sizeof *cache[k]);
        assert_non_null(cache[k]);
        as_exact_stats st;
        TU_OK(as_exact_render(s, SIZE, SIZE, NULL, cache[k]->w, NULL, NULL,
                              cache[k]->status, &st));
        assert_true(st.isolated > 1000);
    }
    return cache[k];
}

static int free_cache(void **state)
{
    (void)state;
    for (int k = 0; k < NCASES; k++)
        free(cache[k]);
    return 0;
}

/* The certified hits that depth misses. */
static int lost_hits(const certified *c, const float *depth)
{
    int n = 0;
    for (int i = 0; i < SIZE * SIZE; i++)
        n += c->status[i] == AS_EXACT_HIT && depth[i] < 0;
    return n;
}

/* Knot insertion is held to the shares on the scenes with their own clip
 * regions (cases 0-2); the default Bezier subdivision to everything. */
static void against_certified(as_backend b, as_root_method m)
{
    int ncases = m == AS_ROOT_KNOT ? 3 : NCASES;
    as_renderer_desc d = {.backend = b, .debug = 1};
    as_renderer *r = NULL;
    if (as_renderer_create(&d, &r) != AS_OK)
        fail_msg("no renderer: %s", as_error_message());
    float *depth = malloc(SIZE * SIZE * sizeof *depth);
    assert_non_null(depth);
    int short_of = 0;
    for (int k = 0; k < ncases; k++) {
        as_scene s;
        load_case(k, &s);
        as_render_opts o = {.method = m};
        as_render_stats st;
        TU_OK(as_renderer_draw(r, &s, SIZE, SIZE, &o, &st));
        TU_OK(as_renderer_read(r, NULL, depth));
        const certified *c = certified_frame(k, &s);
        as_agreement a;
        as_exact_compare(SIZE * SIZE, c->status, c->w, depth, TOL, &a);
        int lost = lost_hits(c, depth);
        int ok = a.hitmiss >= REQUIRE && a.depth >= REQUIRE &&
                 (m == AS_ROOT_KNOT || (!a.behind && !lost));
        printf("    %-17s %-7s %d ambiguous; hit/miss %.3f%%, |dw| <= 1e-4 "
               "on %.3f%% of %d hits, %d behind, %d lost, %.2f%% re-traced"
               "%s\n", cases[k].file, clip_names[cases[k].clip], a.ambiguous,
               100 * a.hitmiss, 100 * a.depth, a.common_hits, a.behind, lost,
               100.0 * st.uncertain_pixels / (SIZE * SIZE),
               ok ? "" : "  << short");
        short_of += !ok;
        as_scene_free(&s);
    }
    free(depth);
    as_renderer_destroy(r);
    if (short_of)
        fail_msg("%d scenes short of %.2f%% or behind", short_of,
                 100 * REQUIRE);
}

/* One frame against the certified renderer: the agreement, the frame's
 * statistics, the certified hits it misses and the hits it draws where
 * the certified renderer proves a miss. */
typedef struct certified_check {
    as_agreement a;
    as_render_stats st;
    int lost, wrong;
} certified_check;

/* *c for file's scene at size x size, drawn with o through EGL. */
static void check_frame(const char *file, int size, const as_render_opts *o,
                        certified_check *c)
{
    as_renderer_desc d = {.backend = AS_BACKEND_EGL_SURFACELESS};
    as_renderer *r = NULL;
    TU_OK(as_renderer_create(&d, &r));
    as_scene s;
    tu_load_surface(&s, file);
    size_t np = (size_t)size * size;
    float *depth = malloc(np * sizeof *depth);
    double *w = malloc(np * sizeof *w);
    uint8_t *status = malloc(np);
    assert_true(depth && w && status);
    TU_OK(as_renderer_draw(r, &s, size, size, o, &c->st));
    TU_OK(as_renderer_read(r, NULL, depth));
    TU_OK(as_exact_render(&s, size, size, NULL, w, NULL, NULL, status, NULL));
    as_exact_compare((int)np, status, w, depth, TOL, &c->a);
    c->lost = c->wrong = 0;
    for (size_t i = 0; i < np; i++) {
        c->lost += status[i] == AS_EXACT_HIT && depth[i] < 0;
        c->wrong += status[i] == AS_EXACT_MISS && depth[i] >= 0;
    }
    free(depth);
    free(w);
    free(status);
    as_scene_free(&s);
    as_renderer_destroy(r);
}

/* The comparison sees a frame that is wrong: the Barth decic in float32
 * with one depth slab, which test_gl's probe test shows to be off. */
static void test_sees_float_error(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_render_opts o = {.precision = AS_PRECISION_FLOAT, .slabs = 1};
    certified_check c;
    check_frame("barth10.surf", 128, &o, &c);
    printf("    barth10.surf in float, one slab: |dw| <= 1e-4 on %.3f%% of "
           "hits, %d behind\n", 100 * c.a.depth, c.a.behind);
    assert_true(c.a.depth < REQUIRE);
}

/* --precision double vouches for itself: Seepferdchen in its own clip at
 * 96x96 without antialiasing, where double alone once drew a hit on a
 * pixel the certified renderer proves a miss (its slabs' interpolation
 * error is far above double's rounding), agrees with the certified
 * renderer on every pixel it does not call ambiguous, with its uncertain
 * pixels listed and traced again. */
static void test_double_vouches(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    as_render_opts o = {.precision = AS_PRECISION_DOUBLE,
                        .no_antialias = 1};
    certified_check c;
    check_frame("seepferdchen.surf", 96, &o, &c);
    printf("    seepferdchen.surf in double: %d uncertain, %d traced again; "
           "%d lost, %d drawn where none, %d behind, |dw| <= 1e-4 on "
           "%.3f%%\n", c.st.uncertain_pixels, c.st.retraced_pixels, c.lost,
           c.wrong, c.a.behind, 100 * c.a.depth);
    assert_int_equal(c.st.precision, AS_PRECISION_DOUBLE);
    assert_true(c.st.uncertain_pixels > 0);
    assert_int_equal(c.st.retraced_pixels, c.st.uncertain_pixels);
    assert_int_equal(c.lost + c.wrong + c.a.behind, 0);
    assert_true(c.a.depth >= REQUIRE);
}

static void test_certified_egl(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    against_certified(AS_BACKEND_EGL_SURFACELESS, AS_ROOT_BEZIER);
}

static void test_certified_osmesa(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    against_certified(AS_BACKEND_OSMESA, AS_ROOT_BEZIER);
}

static void test_certified_knot_egl(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    against_certified(AS_BACKEND_EGL_SURFACELESS, AS_ROOT_KNOT);
}

static void test_certified_knot_osmesa(void **state)
{
    (void)state;
    TU_NEEDS_GL();
    against_certified(AS_BACKEND_OSMESA, AS_ROOT_KNOT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_certified_egl),
        cmocka_unit_test(test_certified_osmesa),
        cmocka_unit_test(test_certified_knot_egl),
        cmocka_unit_test(test_certified_knot_osmesa),
        cmocka_unit_test(test_sees_float_error),
        cmocka_unit_test(test_double_vouches),
    };
    return tu_gl_exit(cmocka_run_group_tests(tests, NULL, free_cache));
}
