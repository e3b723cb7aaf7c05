/*
 * The CPU ray caster (as_cpu_renderer_*, src/cpu_trace.c) against
 * independent answers: the certified renderer (hit/miss and depth on
 * scenes of degree 3 to 24 (odd and even: the subdivision kernels are
 * compiled for each degree up to 16), with their own clips and the
 * default sphere:
 * among them the Barth decic, where float is wrong without its re-trace,
 * and three where double's first answer is wrong on some pixels and only
 * the re-trace of its uncertain pixels puts them right: crixxi and
 * Chmutov 24 in the default sphere, Seepferdchen in its own clip),
 * the double-precision reference renderer's pictures (the same shading
 * from another root finder and normal), the GL renderer's golden images,
 * a supersampled picture for its antialiasing, and itself on other thread
 * counts (the same picture). Then its contracts: bad options, constants,
 * the identically zero equation. No GL.
 */
#include "util.h"
#include "internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define REQUIRE 0.9995
#define TOL 1e-4

typedef struct scene_case {
    const char *file;
    int default_clip; /* the default sphere of radius 2, not the file's */
    int size;
} scene_case;

static const scene_case cases[] = {
    {"barth6.surf", 0, 128},      {"barth10.surf", 0, 128},
    {"chmutov8.surf", 0, 128},    {"chmutov12.surf", 0, 96},
    {"kummer.surf", 0, 128},      {"crixxi.surf", 1, 128},
    {"daisy.surf", 1, 128},       {"seepferdchen.surf", 1, 96},
    {"sarti12.surf", 0, 96},      {"chmutov16.surf", 0, 64},
    {"crixxi.surf", 1, 96},       {"seepferdchen.surf", 0, 96},
    {"chmutov24.surf", 1, 64},    {"cayley.surf", 0, 96},
    {"quintic15.surf", 0, 96},    {"labs7.surf", 0, 96}};
#define NCASES ((int)(sizeof cases / sizeof cases[0]))

static void load_case(const scene_case *c, as_scene *s)
{
    tu_load_surface(s, c->file);
    if (c->default_clip) {
        memset(&s->clip, 0, sizeof s->clip);
        s->clip.kind = AS_CLIP_SPHERE;
        s->clip.radius = 2;
    }
}

/* A frame of the caster: colours and depth, fails the test on error. */
static void draw(as_cpu_renderer *r, const as_scene *s, int w, int h,
                 const as_render_opts *o, uint8_t *rgba, float *depth,
                 as_render_stats *st)
{
    TU_OK(as_cpu_renderer_draw(r, s, w, h, o, rgba, depth, st));
}

/* The gallery surface surfaces/BASE.surf into *s. */
static void load_gallery(as_scene *s, const char *base)
{
    char name[256];
    snprintf(name, sizeof name, "%s.surf", base);
    tu_load_surface(s, name);
}

/* Every case against the certified renderer: hit/miss and |dw| <= 1e-4
 * on 99.95% of the pixels it is sure of, no hit behind its hit and no
 * certified hit lost. */
static void test_certified(void **state)
{
    (void)state;
    as_cpu_renderer *r;
    TU_OK(as_cpu_renderer_create(&r));
    int short_of = 0;
    for (int k = 0; k < NCASES; k++) {
        const scene_case *c = &cases[k];
        size_t np = (size_t)c->size * c->size;
        float *depth = malloc(np * sizeof *depth);
        uint8_t *rgba = malloc(4 * np), *status = malloc(np);
        double *w = malloc(np * sizeof *w);
        assert_true(depth && rgba && status && w);
        as_scene s;
        load_case(c, &s);
        as_render_stats st;
        as_render_opts o = {.no_antialias = 1};
        draw(r, &s, c->size, c->size, &o, rgba, depth, &st);
        TU_OK(as_exact_render(&s, c->size, c->size, NULL, w, NULL, NULL,
                              status, NULL));
        as_agreement a;
        as_exact_compare((int)np, status, w, depth, TOL, &a);
        int lost = 0;
        for (size_t i = 0; i < np; i++)
            lost += status[i] == AS_EXACT_HIT && depth[i] < 0;
        int ok = a.hitmiss >= REQUIRE && a.depth >= REQUIRE && !a.behind &&
                 !lost && a.common_hits > 0;
        printf("    %-18s %-7s %d ambiguous; hit/miss %.3f%%, |dw| <= 1e-4 "
               "on %.3f%% of %d hits, %d behind, %d lost, %d traced again"
               "%s\n", c->file, c->default_clip ? "default" : "own",
               a.ambiguous, 100 * a.hitmiss, 100 * a.depth, a.common_hits,
               a.behind, lost, st.retraced_pixels, ok ? "" : "  << short");
        short_of += !ok;
        assert_int_equal(st.precision, AS_PRECISION_DOUBLE);
        assert_int_equal(st.retraced_pixels, st.uncertain_pixels);
        as_scene_free(&s);
        free(depth);
        free(rgba);
        free(status);
        free(w);
    }
    as_cpu_renderer_destroy(r);
    if (short_of)
        fail_msg("%d scenes short of %.2f%% or behind", short_of,
                 100 * REQUIRE);
}

/* Pixels whose colour differs by more than tol in some channel. */
static int pixels_differing(size_t np, const uint8_t *a, const uint8_t *b,
                            int tol)
{
    int n = 0;
    for (size_t i = 0; i < np; i++) {
        int bad = 0;
        for (int ch = 0; ch < 4; ch++)
            bad |= abs(a[4 * i + ch] - b[4 * i + ch]) > tol;
        n += bad;
    }
    return n;
}

/* Without antialiasing the caster's picture is the reference renderer's
 * (its own root finder along each ray from f, the normal from f's
 * gradient): within 8 levels on all but 0.1% of the pixels. With
 * antialiasing only silhouette pixels change. */
static void test_matches_reference(void **state)
{
    (void)state;
    static const char *const files[] = {"barth6.surf", "kummer.surf",
                                        "chmutov8.surf", "clebsch.surf"};
    enum { W = 97, H = 61 }; /* odd, not square, not whole tiles */
    as_cpu_renderer *r;
    TU_OK(as_cpu_renderer_create(&r));
    for (int k = 0; k < 4; k++) {
        as_scene s;
        tu_load_surface(&s, files[k]);
        static uint8_t fast[4 * W * H], aa[4 * W * H], ref[4 * W * H];
        static float depth[W * H], rdepth[W * H], normal[3 * W * H];
        as_render_stats st;
        draw(r, &s, W, H, &(as_render_opts){.no_antialias = 1}, fast, depth,
             &st);
        assert_int_equal(st.aa_pixels, 0);
        TU_OK(as_reference_render(&s, W, H, NULL, rdepth, normal, NULL));
        as_frustum fr;
        TU_OK(as_frustum_fit(&s.camera, &s.clip, W, H, &fr));
        as_shade_reference(&s, &fr, rdepth, normal, ref);
        int off = pixels_differing(W * H, fast, ref, 8);
        printf("    %-14s %d of %d pixels differ from the reference\n",
               files[k], off, W * H);
        assert_true(off <= W * H / 1000);
        draw(r, &s, W, H, NULL, aa, depth, &st);
        assert_true(st.aa_pixels > 0);
        int changed = pixels_differing(W * H, fast, aa, 0);
        assert_true(changed > 0 && changed <= st.aa_pixels);
        as_scene_free(&s);
    }
    as_cpu_renderer_destroy(r);
}

/* The GL renderer's golden images (tests/golden/, test_gl's gallery at
 * 160x160 with default options) drawn by the caster: within test_gl's
 * tolerance of 8 levels on all but 0.3% of the pixels, silhouettes
 * included (both form their samples' rays exactly; at most 9 pixels
 * differ, float against double); a failure writes the caster's picture
 * and a diff image to build/test-out. */
static void test_golden_images(void **state)
{
    (void)state;
    static const char *const files[] = {
        "sphere", "torus", "clebsch", "kummer", "barth6", "chmutov8",
        "barth10", "chmutov12", "chmutov16", "chmutov20", "cayley",
        "togliatti", "tanglecube", "sarti12"};
    enum { SIZE = 160, TOL_LEVELS = 8 };
    as_cpu_renderer *r;
    TU_OK(as_cpu_renderer_create(&r));
    static uint8_t rgba[4 * SIZE * SIZE], diff[4 * SIZE * SIZE];
    int failed = 0;
    for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
        char name[256];
        as_scene s;
        load_gallery(&s, files[k]);
        draw(r, &s, SIZE, SIZE, NULL, rgba, NULL, NULL);
        snprintf(name, sizeof name, "tests/golden/%s.png", files[k]);
        int w, h;
        uint8_t *want;
        TU_OK(as_read_png(name, &w, &h, &want));
        assert_true(w == SIZE && h == SIZE);
        int bad = 0;
        for (int i = 0; i < SIZE * SIZE; i++) {
            int off = 0;
            for (int c = 0; c < 4; c++)
                off |= abs(rgba[4 * i + c] - want[4 * i + c]) > TOL_LEVELS;
            bad += off;
            diff[4 * i] = off ? 255 : rgba[4 * i] / 3;
            diff[4 * i + 1] = off ? 0 : rgba[4 * i + 1] / 3;
            diff[4 * i + 2] = off ? 0 : rgba[4 * i + 2] / 3;
            diff[4 * i + 3] = 255;
        }
        printf("    %-10s %d of %d pixels differ from the golden image\n",
               files[k], bad, SIZE * SIZE);
        if (bad > 0.003 * SIZE * SIZE) {
            const char *dir = getenv("ALGSURF_TEST_OUT");
            dir = dir && *dir ? dir : "build/test-out";
            mkdir(dir, 0755);
            snprintf(name, sizeof name, "%s/caster-%s-diff.png", dir,
                     files[k]);
            as_write_png(name, SIZE, SIZE, 4, diff, NULL, 0);
            snprintf(name, sizeof name, "%s/caster-%s-got.png", dir,
                     files[k]);
            as_write_png(name, SIZE, SIZE, 4, rgba, NULL, 0);
            printf("    << more than 0.3%%: see %s\n", name);
            failed++;
        }
        free(want);
        as_scene_free(&s);
    }
    as_cpu_renderer_destroy(r);
    if (failed)
        fail_msg("%d golden images not matched", failed);
}

/* Silhouette antialiasing against an independent truth: each pixel the
 * pass changes is the mean of its four samples, which are the pixels of
 * a picture of twice the size without the pass (the samples' rays at
 * +-1/4 pixel). The samples' rays are formed exactly, so every changed
 * pixel lies within 16 levels of that mean and the mean error stays
 * under one level (rays formed to first order in u, as both passes did
 * before, gave 3.4 on the sextic and 10.7 on Chmutov 16 here). Chmutov
 * 16 has several slabs a tile, so samples that miss one slab go on to
 * the next, and Chmutov 24 has samples in doubt that are traced again
 * from f. */
static void test_aa_samples(void **state)
{
    (void)state;
    static const char *const files[] = {"barth6", "chmutov16",
                                        "chmutov24"};
    enum { W = 128, BIG = 2 * W };
    static uint8_t aa[4 * W * W], plain[4 * W * W], sup[4 * BIG * BIG];
    as_cpu_renderer *r;
    TU_OK(as_cpu_renderer_create(&r));
    int doubts = 0;
    for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
        as_scene s;
        load_gallery(&s, files[f]);
        as_render_stats st;
        draw(r, &s, W, W, NULL, aa, NULL, &st);
        as_render_opts o = {.no_antialias = 1};
        draw(r, &s, W, W, &o, plain, NULL, NULL);
        draw(r, &s, BIG, BIG, &o, sup, NULL, NULL);
        tu_aa_check c;
        tu_aa_vs_supersampled(W, aa, plain, sup, 0, 16, &c);
        printf("    %-9s %d slabs, %d pixels antialiased (%d samples "
               "traced again): %d changed, %d within 16 of the "
               "supersampled mean; mean error %.2f (without the pass "
               "%.2f)\n", files[f], st.slabs, st.aa_pixels, st.aa_retraced,
               c.changed, c.close, c.err_aa, c.err_plain);
        assert_true(c.changed > W && c.changed <= st.aa_pixels);
        assert_true(c.close >= 0.99 * c.changed);
        assert_true(c.err_aa < 1.0 && c.err_aa < 0.1 * c.err_plain);
        if (f == 1)
            assert_true(st.slabs > 1);
        doubts += st.aa_retraced;
        as_scene_free(&s);
    }
    assert_true(doubts > 0);
    as_cpu_renderer_destroy(r);
}

/* The same picture and depth on one thread and on three, and from a
 * renderer that drew another frame before (its octree, pool and buffers
 * reused). */
static void test_threads_same(void **state)
{
    (void)state;
    enum { W = 120, H = 90 };
    static uint8_t a[4 * W * H], b[4 * W * H];
    static float da[W * H], db[W * H];
    as_cpu_renderer *r1, *r3;
    TU_OK(as_cpu_renderer_create(&r1));
    TU_OK(as_cpu_renderer_create(&r3));
    as_scene s, other;
    tu_load_surface(&s, "barth10.surf");
    tu_load_surface(&other, "kummer.surf");
    draw(r3, &other, 40, 30, &(as_render_opts){.threads = 3}, a, da, NULL);
    draw(r1, &s, W, H, &(as_render_opts){.threads = 1}, a, da, NULL);
    draw(r3, &s, W, H, &(as_render_opts){.threads = 3}, b, db, NULL);
    assert_memory_equal(a, b, sizeof a);
    assert_memory_equal(da, db, sizeof da);
    as_scene_free(&s);
    as_scene_free(&other);
    as_cpu_renderer_destroy(r1);
    as_cpu_renderer_destroy(r3);
}

/* The ray pass's four rays in vector lanes (roots4, degrees up to 8)
 * draw what one ray at a time draws, bit for bit: every gallery surface
 * of those degrees in its own clip and in the default sphere (its
 * searches without hints, and its misses), at a size whose last group of
 * rows is short and whose tiles end inside a group; then with several
 * tiles and slabs, on three threads, without antialiasing. */
static void test_lanes_same(void **state)
{
    (void)state;
    enum { W = 67, H = 53 };
    static const char *files[] = {
        "barth6", "barth6cusps", "calypso", "cayley", "chair", "chmutov8",
        "clebsch", "cube", "cyclide", "daisy", "diabolo", "dingdong",
        "distel", "doublecone", "dullo", "eistuete", "endrass8", "heart",
        "helix", "himmel", "kolibri", "kreisel", "kummer", "labs7",
        "leopold", "miau", "nepali", "octdong", "pilzchen", "polsterzipf",
        "quaste", "roman", "seepferdchen", "sphere", "tanglecube",
        "togliatti", "torus", "tuelle", "twilight", "visavis", "whitney",
        "zeck", "zitrus"};
    static uint8_t a[4 * W * H], b[4 * W * H];
    static float da[W * H], db[W * H];
    const as_render_opts opts[] = {
        {.threads = 1},
        {.threads = 3, .tiles = 3, .slabs = 3, .no_antialias = 1}};
    as_cpu_renderer *lanes, *one;
    TU_OK(as_cpu_renderer_create(&lanes));
    TU_OK(as_cpu_renderer_create(&one));
    as__cpu_one_ray(one, 1);
    int n = 0;
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++)
        for (int clip = 0; clip < 2; clip++)
            for (int k = 0; k < 2; k++) {
                scene_case c = {NULL, clip, 0};
                char name[64];
                snprintf(name, sizeof name, "%s.surf", files[i]);
                c.file = name;
                as_scene s;
                load_case(&c, &s);
                draw(lanes, &s, W, H, &opts[k], a, da, NULL);
                draw(one, &s, W, H, &opts[k], b, db, NULL);
                if (memcmp(a, b, sizeof a) || memcmp(da, db, sizeof da))
                    fail_msg("%s (%s clip, options %d): lanes and one ray "
                             "differ", name, clip ? "default" : "own", k);
                as_scene_free(&s);
                n++;
            }
    assert_int_equal(n, 4 * (int)(sizeof files / sizeof files[0]));
    as_cpu_renderer_destroy(lanes);
    as_cpu_renderer_destroy(one);
}

/* Bad options and scenes: AS_ERR_ARG with a message, nothing drawn. */
/* A random unit vector, or (one in eight) an awkward one: zero, NaN,
 * or a copy of `like` (a view along the normal) or its negation. */
static void odd_vector(unsigned *seed, const double like[3], double v[3])
{
    int kind = rand_r(seed) % 16;
    for (int i = 0; i < 3; i++)
        v[i] = 2.0 * rand_r(seed) / RAND_MAX - 1;
    if (kind == 0)
        v[0] = v[1] = v[2] = 0;
    else if (kind == 1)
        v[rand_r(seed) % 3] = NAN;
    else if (kind == 2 || kind == 3)
        for (int i = 0; i < 3; i++)
            v[i] = kind == 2 ? like[i] : -like[i];
    else
        as__unit3(v);
}

/* The four-lane lighting (as__shade_lit4, the caster's shading of four
 * hits at once) gives each lane the bits of the one-hit code
 * (as__shade_lit), on random and awkward normals and views, for whole
 * and fractional shininess and one to four lights. */
static void test_shade_lanes(void **state)
{
    (void)state;
    unsigned seed = 7;
    for (int trial = 0; trial < 4000; trial++) {
        as_style st;
        as_style_default(&st);
        st.shininess = trial % 3 == 0 ? 17.5f : trial % 3 == 1 ? 40 : 1;
        st.nlights = 1 + trial % AS_MAX_LIGHTS;
        double L[AS_MAX_LIGHTS][3], n[4][3], v[4][3];
        for (int l = 0; l < st.nlights; l++) {
            for (int i = 0; i < 3; i++) {
                L[l][i] = 2.0 * rand_r(&seed) / RAND_MAX - 1;
                st.light[l].color[i] = (float)rand_r(&seed) / RAND_MAX;
            }
            as__unit3(L[l]);
        }
        as__v4d nv[3], vv[3];
        for (int k = 0; k < 4; k++) {
            double up[3] = {0, 0, 1};
            odd_vector(&seed, up, n[k]);
            odd_vector(&seed, n[k], v[k]);
            for (int i = 0; i < 3; i++)
                nv[i][k] = n[k][i], vv[i][k] = v[k][i];
        }
        float lanes[4][3], one[3];
        as__shade_lit4(&st, (const double(*)[3])L, nv, vv, lanes);
        for (int k = 0; k < 4; k++) {
            as__shade_lit(&st, (const double(*)[3])L, n[k], v[k], one);
            if (memcmp(one, lanes[k], sizeof one) != 0)
                fail_msg("trial %d lane %d: %.9g %.9g %.9g against %.9g "
                         "%.9g %.9g", trial, k, lanes[k][0], lanes[k][1],
                         lanes[k][2], one[0], one[1], one[2]);
        }
    }
}

static void test_contracts(void **state)
{
    (void)state;
    as_cpu_renderer *r;
    TU_OK(as_cpu_renderer_create(&r));
    as_scene s;
    tu_load_surface(&s, "sphere.surf");
    uint8_t rgba[4 * 16 * 16];
    float depth[16 * 16];
    as_render_opts sing = {.singularities = AS_SING_MARK};
    assert_int_equal(as_cpu_renderer_draw(r, &s, 16, 16, &sing, rgba, depth,
                                          NULL),
                     AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "singularit"));
    as_render_opts threads = {.threads = -1};
    assert_int_equal(as_cpu_renderer_draw(r, &s, 16, 16, &threads, rgba,
                                          depth, NULL),
                     AS_ERR_ARG);
    assert_int_equal(as_cpu_renderer_draw(r, &s, 0, 16, NULL, rgba, depth,
                                          NULL),
                     AS_ERR_ARG);
    assert_int_equal(as_cpu_renderer_draw(r, &s, 16, AS_MAX_IMAGE_SIDE + 1,
                                          NULL, rgba, depth, NULL),
                     AS_ERR_ARG);
    as_scene empty;
    as_scene_init(&empty);
    assert_int_equal(as_cpu_renderer_draw(r, &empty, 16, 16, NULL, rgba,
                                          depth, NULL),
                     AS_ERR_ARG);
    /* the identically zero equation: every point is on it */
    TU_OK(as_scene_set_equation(&empty, "x - x", NULL));
    TU_OK(as_scene_compile(&empty));
    assert_int_equal(as_cpu_renderer_draw(r, &empty, 16, 16, NULL, rgba,
                                          depth, NULL),
                     AS_ERR_ARG);
    /* a nonzero constant: nothing to hit, the background everywhere */
    TU_OK(as_scene_set_equation(&empty, "3", NULL));
    TU_OK(as_scene_compile(&empty));
    as_render_stats st;
    TU_OK(as_cpu_renderer_draw(r, &empty, 16, 16, NULL, rgba, NULL, &st));
    for (int i = 0; i < 16 * 16; i++)
        assert_int_equal(rgba[4 * i + 3],
                         (uint8_t)lrintf(255 * empty.style.background[3]));
    /* a sphere drawn after all that: the renderer still works */
    TU_OK(as_cpu_renderer_draw(r, &s, 16, 16, NULL, rgba, depth, NULL));
    assert_true(depth[8 * 16 + 8] >= 0 && depth[0] < 0);
    as_scene_free(&empty);
    as_scene_free(&s);
    as_cpu_renderer_destroy(r);
    as_cpu_renderer_destroy(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shade_lanes),
        cmocka_unit_test(test_lanes_same),
        cmocka_unit_test(test_contracts),
        cmocka_unit_test(test_threads_same),
        cmocka_unit_test(test_matches_reference),
        cmocka_unit_test(test_golden_images),
        cmocka_unit_test(test_aa_samples),
        cmocka_unit_test(test_certified),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
