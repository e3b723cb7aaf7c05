/*
 * The CPU side of a frame on several threads (src/pool.c): the pool runs
 * every item of a loop once and each thread's finish on that thread; the
 * octree, the frame plan and the double re-trace (with rays that go to
 * the ball fall-back) come out bit for bit the same on a pool as on the
 * calling thread alone; the first frame's octree built on a thread of its
 * own gives the plan the caller would have made.
 */
#include "util.h"

#include "internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* More workers than the build machine's cores, so that chunks really
 * interleave. */
#define THREADS 3

/* ---- the pool ---- */

typedef struct count_job {
    atomic_int *hits;            /* per item: times run             */
    atomic_int joined, finished; /* finish calls, on the right thread */
    atomic_int wrong;            /* a bad worker index or thread     */
    pthread_t self[AS_MAX_THREADS];
    int used[AS_MAX_THREADS];
} count_job;

/* (cmocka's asserts belong to the test's own thread: the workers count
 * what is wrong instead) */
static void count_body(void *arg, int w, size_t begin, size_t end)
{
    count_job *j = arg;
    if (w < 0 || w >= THREADS) {
        atomic_fetch_add(&j->wrong, 1);
        return;
    }
    if (!j->used[w]) {
        j->used[w] = 1;
        j->self[w] = pthread_self();
    }
    if (!pthread_equal(j->self[w], pthread_self()))
        atomic_fetch_add(&j->wrong, 1);
    for (size_t i = begin; i < end; i++)
        atomic_fetch_add(&j->hits[i], 1);
}

static void count_finish(void *arg, int w)
{
    count_job *j = arg;
    atomic_fetch_add(&j->joined, 1);
    if (!j->used[w] || pthread_equal(j->self[w], pthread_self()))
        atomic_fetch_add(&j->finished, 1);
}

/* Every item exactly once for several sizes and chunks, many runs on one
 * pool; with NULL (one thread) the caller does it all as worker 0. */
static void test_pool_runs_each_item_once(void **state)
{
    (void)state;
    as__pool *p = as__pool_create(THREADS);
    assert_non_null(p);
    assert_int_equal(as__pool_threads(p), THREADS);
    assert_null(as__pool_create(1));
    assert_int_equal(as__pool_threads(NULL), 1);
    const size_t sizes[] = {0, 1, 2, 7, 100, 1000};
    const size_t chunks[] = {0, 1, 3, 64};
    atomic_int *hits = malloc(1000 * sizeof *hits);
    assert_non_null(hits);
    for (int pass = 0; pass < 20; pass++)
        for (size_t a = 0; a < sizeof sizes / sizeof *sizes; a++)
            for (size_t b = 0; b < sizeof chunks / sizeof *chunks; b++)
                for (int pooled = 0; pooled < 2; pooled++) {
                    count_job j = {.hits = hits};
                    for (size_t i = 0; i < sizes[a]; i++)
                        atomic_init(&hits[i], 0);
                    as__pool_run(pooled ? p : NULL,
                                 &(as__pool_loop){sizes[a], chunks[b],
                                                  count_body, count_finish,
                                                  &j});
                    for (size_t i = 0; i < sizes[a]; i++)
                        assert_int_equal(atomic_load(&hits[i]), 1);
                    /* finish once per joined thread, on that thread */
                    int used = 0;
                    for (int w = 0; w < THREADS; w++)
                        used += j.used[w];
                    if (sizes[a] > 0) {
                        assert_true(j.joined >= used && j.joined >= 1);
                        assert_true(j.joined <= (pooled ? THREADS : 1));
                    }
                    assert_int_equal(j.finished, j.joined);
                    assert_int_equal(j.wrong, 0);
                    if (!pooled && sizes[a] > 0)
                        assert_true(j.used[0] && j.joined == 1);
                }
    free(hits);
    as__pool_destroy(p);
    as__pool_destroy(NULL);
}

static void test_threads_resolve(void **state)
{
    (void)state;
    assert_int_equal(as__threads_resolve(1), 1);
    assert_int_equal(as__threads_resolve(5), 5);
    assert_int_equal(as__threads_resolve(1000), AS_MAX_THREADS);
    int n = as__threads_resolve(0);
    assert_true(n >= 1 && n <= AS_DEFAULT_MAX_THREADS);
}

/* ---- the octree and the plan ---- */

static void load(const char *path, as_scene *s)
{
    as_scene_init(s);
    TU_OK(as_scene_load_file(s, path));
    TU_OK(as_scene_compile(s));
}

static void same_octree(const as_octree *a, const as_octree *b)
{
    assert_int_equal(a->valid, b->valid);
    assert_int_equal(a->ncells, b->ncells);
    assert_int_equal(a->level, b->level);
    assert_int_equal(a->evaluated, b->evaluated);
    assert_memory_equal(a->cells, b->cells,
                        (size_t)a->ncells * 6 * sizeof *a->cells);
}

/* Everything the renderer takes from a plan. */
static void same_plan(const as_plan *a, const as_plan *b)
{
    size_t nt = (size_t)a->tx * a->ty, nn = (size_t)(a->deg + 1) * (a->deg + 1);
    assert_int_equal(a->tx, b->tx);
    assert_int_equal(a->ty, b->ty);
    assert_int_equal(a->slabs, b->slabs);
    assert_int_equal(a->nslots, b->nslots);
    assert_int_equal(a->g_bytes, b->g_bytes);
    assert_int_equal(a->precision, b->precision);
    assert_memory_equal(a->tiles, b->tiles, nt * sizeof *a->tiles);
    assert_memory_equal(a->tile_slot, b->tile_slot,
                        nt * sizeof *a->tile_slot);
    assert_memory_equal(a->occ, b->occ, nt * sizeof *a->occ);
    assert_memory_equal(a->slots, b->slots,
                        (size_t)a->nslots * AS_PLAN_SLOT_FLOATS *
                            sizeof *a->slots);
    assert_memory_equal(a->g, b->g, a->g_bytes);
    assert_memory_equal(a->gmag, b->gmag,
                        (size_t)a->nslots * nn * sizeof *a->gmag);
    assert_memory_equal(&a->stats, &b->stats, sizeof a->stats);
    same_octree(&a->oct, &b->oct);
}

/* Surfaces whose plans split slabs (Chmutov 16, surf's degree-16 scene),
 * and small ones under the pool's work threshold (the sphere, Barth's
 * sextic), each in float and double, planned twice on the same plan (its
 * buffers reused) on the caller and on the pool. */
static void test_plan_same_on_pool(void **state)
{
    (void)state;
    static const char *const files[] = {
        "surfaces/chmutov16.surf", "bench/scenes/chmutov_pn_16.surf",
        "surfaces/barth6.surf", "surfaces/sphere.surf"};
    as__pool *pool = as__pool_create(THREADS);
    for (size_t f = 0; f < sizeof files / sizeof *files; f++) {
        as_scene s;
        load(files[f], &s);
        as_frustum fr;
        TU_OK(as_frustum_fit(&s.camera, &s.clip, 128, 112, &fr));
        for (int prec = 0; prec < 2; prec++) {
            as_plan a, b;
            as__plan_init(&a);
            as__plan_init(&b);
            as_plan_opts o = {.precision = prec ? AS_PRECISION_DOUBLE
                                                : AS_PRECISION_AUTO};
            for (int again = 0; again < 2; again++) {
                o.pool = NULL;
                TU_OK(as__plan_frame(&a, s.eq, &fr, &s.clip, &o));
                o.pool = pool;
                TU_OK(as__plan_frame(&b, s.eq, &fr, &s.clip, &o));
                same_plan(&a, &b);
            }
            if (prec == 0)
                printf("    %s: %d slots, %d split, %d cells\n", files[f],
                       a.nslots, a.stats.slabs_split, a.oct.ncells);
            as__plan_free(&a);
            as__plan_free(&b);
        }
        as_scene_free(&s);
    }
    as__pool_destroy(pool);
}

/* The octree alone, also where the cell budget stops a level part way
 * (degree 24: the budget is counted in cell order on the pool too). */
static void test_octree_same_on_pool(void **state)
{
    (void)state;
    static const char *const files[] = {"surfaces/chmutov24.surf",
                                        "surfaces/kummer.surf"};
    as__pool *pool = as__pool_create(THREADS);
    for (int f = 0; f < 2; f++) {
        as_scene s;
        load(files[f], &s);
        as_clip clip;
        as_clip_resolve(&s.clip, &clip);
        as_octree a, b;
        TU_OK(as__octree_build(s.eq, &clip, AS_OCTREE_LEVELS, NULL, &a));
        TU_OK(as__octree_build(s.eq, &clip, AS_OCTREE_LEVELS, pool, &b));
        printf("    %s: %d cells, level %d, %d forms\n", files[f], a.ncells,
               a.level, a.evaluated);
        same_octree(&a, &b);
        as__octree_free(&a);
        as__octree_free(&b);
        as_scene_free(&s);
    }
    as__pool_destroy(pool);
}

/* ---- the re-trace ---- */

/* surf's degree-16 scene at 64^2 and two spheres 1e-6 apart in w, every
 * pixel traced again: the spheres' hits go to the ball fall-back
 * (FLINT/Arb on each worker thread: double cannot vouch for them, no
 * sign change across its 1e-5 bracket); the patches and the count of
 * balled rays are the same on the pool. */
static void retrace_on_pool(const char *file, const char *equation,
                            size_t min_balled)
{
    enum { N = 64 };
    as_scene s;
    load(file, &s);
    if (equation) {
        TU_OK(as_scene_set_equation(&s, equation, NULL));
        TU_OK(as_scene_compile(&s));
    }
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, N, N, &fr));
    as_plan p;
    as__plan_init(&p);
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, NULL));
    as_clip clip;
    as_style style;
    as_clip_resolve(&s.clip, &clip);
    as_style_resolve(&s.style, &style);
    uint32_t *pix = malloc(N * N * 9 * sizeof *pix);
    assert_non_null(pix);
    uint32_t *one = pix + N * N, *many = one + 4 * N * N;
    for (int i = 0; i < N * N; i++)
        pix[i] = (uint32_t)(i % N) | (uint32_t)(i / N) << 16;
    as__pool *pool = as__pool_create(THREADS);
    size_t b1, bn;
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, NULL, N * N, pix,
                             one, &b1));
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, pool, N * N,
                             pix, many, &bn));
    int hits = 0;
    for (int i = 0; i < N * N; i++) {
        float w;
        memcpy(&w, &one[4 * i + 1], sizeof w);
        hits += w >= 0;
    }
    printf("    %d pixels, %d hits, %zu in balls\n", N * N, hits, b1);
    assert_true(b1 >= min_balled);
    assert_true(hits > N * N / 10);
    assert_int_equal(b1, bn);
    assert_memory_equal(one, many, 4 * N * N * sizeof *one);
    as__pool_destroy(pool);
    free(pix);
    as__plan_free(&p);
    as_scene_free(&s);
}

static void test_retrace_same_on_pool(void **state)
{
    (void)state;
    retrace_on_pool("bench/scenes/chmutov_pn_16.surf", NULL, 0);
    retrace_on_pool("surfaces/sphere.surf",
                    "(x^2 + y^2 + z^2 - 1)^2 - 1e-12", 100);
}

/* ---- the first frame's octree built ahead (plan_ahead.c) ---- */

#define W 96
#define H 80

/* The first frame's octree built ahead (plan_ahead.c) from a copy of the
 * scene, freed at once, on `threads` threads from degree 7 (on its own
 * thread below): the octree that as__octree_build gives for the frame's
 * key and levels, cell for cell, and a plan that adopts it equals one
 * that built its own; told another scene (or size), the plan builds the
 * right one itself. */
static void octree_ahead(const char *told, int tw, int th, const char *drawn,
                         int threads)
{
    as_scene s, t;
    tu_load_surface(&s, drawn);
    tu_load_surface(&t, told);
    as__plan_ahead *a;
    as__plan_ahead_start(&t, tw, th, threads, &a);
    as_scene_free(&t);
    assert_non_null(a);
    as_plan pa, pb;
    as__plan_init(&pa);
    as__plan_ahead_finish(a, &pa);
    assert_true(pa.oct_built);
    if (strcmp(told, drawn) == 0 && tw == W && th == H) {
        as_frustum fr;
        as_clip clip;
        as_octree o;
        int levels;
        TU_OK(as_frustum_fit(&s.camera, &s.clip, W, H, &fr));
        as_clip_resolve(&s.clip, &clip);
        uint64_t key = as__plan_octree_id(s.eq, &fr, &clip, &levels);
        TU_OK(as__octree_build(s.eq, &clip, levels, NULL, &o));
        assert_true(pa.oct_key == key);
        same_octree(&pa.oct, &o);
        as__octree_free(&o);
    }
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, W, H, &fr));
    TU_OK(as__plan_frame(&pa, s.eq, &fr, &s.clip, NULL));
    as__plan_init(&pb);
    TU_OK(as__plan_frame(&pb, s.eq, &fr, &s.clip, NULL));
    same_plan(&pa, &pb);
    as__plan_free(&pa);
    as__plan_free(&pb);
    as_scene_free(&s);
}

static void test_octree_ahead(void **state)
{
    (void)state;
    static const char *const names[] = {"sphere.surf", "torus.surf",
                                        "barth6.surf", "chmutov8.surf",
                                        "barth10.surf"};
    for (int i = 0; i < 5; i++)
        octree_ahead(names[i], W, H, names[i], 0);
    octree_ahead("chmutov8.surf", W, H, "chmutov8.surf", 1);
    octree_ahead("barth10.surf", W, H, "barth10.surf", 3);
    octree_ahead("torus.surf", W, H, "sphere.surf", 0);
    octree_ahead("barth10.surf", W, H, "chmutov8.surf", 2);
    octree_ahead("torus.surf", 4 * W, 4 * H, "torus.surf", 0);
    /* nothing to start: no size, no equation text; NULL finishes */
    as_scene s;
    as__plan_ahead *a;
    tu_load_surface(&s, "torus.surf");
    as__plan_ahead_start(&s, 0, H, 0, &a);
    assert_null(a);
    /* a text that does not parse: a thread, no octree */
    char *text = s.source;
    s.source = "x^2 +";
    as__plan_ahead_start(&s, W, H, 0, &a);
    assert_non_null(a);
    as_plan pc;
    as__plan_init(&pc);
    as__plan_ahead_finish(a, &pc);
    assert_false(pc.oct_built);
    as__plan_free(&pc);
    s.source = NULL;
    as__plan_ahead_start(&s, W, H, 0, &a);
    assert_null(a);
    s.source = text;
    as__plan_ahead_finish(NULL, NULL);
    as_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pool_runs_each_item_once),
        cmocka_unit_test(test_threads_resolve),
        cmocka_unit_test(test_plan_same_on_pool),
        cmocka_unit_test(test_octree_same_on_pool),
        cmocka_unit_test(test_retrace_same_on_pool),
        cmocka_unit_test(test_octree_ahead),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
