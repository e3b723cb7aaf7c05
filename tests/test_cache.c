/* The program cache: a render from cached programs equals one compiled
 * from source, and damaged or refused entries are rebuilt. Every test
 * uses its own temporary cache directory. */
#include "util.h"
#include "gl_internal.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define SIZE 64
#define NPIX (SIZE * SIZE * 4)

/* Programs per frame: column tables, ray pass, silhouette list,
 * antialiasing, blend, and the patch of pixels traced again. */
#define NPROG 6

typedef struct fixture {
    char dir[64];
    int unsupported; /* the driver offers no program binaries */
    as_scene scene;
    uint8_t want[NPIX]; /* rendered with the cache off */
} fixture;

static as_renderer *open_renderer_glsl(const char *dir, int off,
                                      const char *glsl_dir)
{
    as_renderer_desc d = {.backend = AS_BACKEND_EGL_SURFACELESS, .debug = 1,
                          .cache_dir = dir, .no_cache = off,
                          .glsl_dir = glsl_dir};
    as_renderer *r = NULL;
    if (as_renderer_create(&d, &r) != AS_OK)
        fail_msg("no renderer: %s", as_error_message());
    return r;
}

static as_renderer *open_renderer(const char *dir, int off)
{
    return open_renderer_glsl(dir, off, NULL);
}

/* Render once with a new renderer; return its stats. */
static as_render_stats render(fixture *f, int off, uint8_t *rgba)
{
    as_renderer *r = open_renderer(f->dir, off);
    as_render_stats st;
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, NULL, &st));
    TU_OK(as_renderer_read(r, rgba, NULL));
    as_renderer_destroy(r);
    return st;
}

/* The entries in the cache directory: count, and the paths of the first
 * `max` of them. */
static int entries(const fixture *f, char paths[][512], int max)
{
    DIR *d = opendir(f->dir);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (!strstr(e->d_name, ".bin"))
            continue;
        if (n < max)
            snprintf(paths[n], 512, "%s/%s", f->dir, e->d_name);
        n++;
    }
    closedir(d);
    return n;
}

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    snprintf(f->dir, sizeof f->dir, "/tmp/algsurf-cache-test-XXXXXX");
    if (!mkdtemp(f->dir))
        return -1;
    tu_load_surface(&f->scene, "barth6.surf");
    *state = f;
    if (!tu_gl_available()) { /* each test skips: no GL back end */
        f->unsupported = 1;
        return 0;
    }
    /* Mesa offers program binaries only with its own cache on */
    as_renderer *r = open_renderer(f->dir, 0);
    as_render_stats st;
    as_status s = as_renderer_draw(r, &f->scene, SIZE, SIZE, NULL, &st);
    as_renderer_destroy(r);
    if (s == AS_OK && st.programs_built + st.programs_loaded > 0 &&
        entries(f, NULL, 0) == 0) {
        fprintf(stderr, "    the driver offers no program binaries "
                "(MESA_SHADER_CACHE_DISABLE?): cache tests skipped\n");
        f->unsupported = 1;
    }
    render(f, 1, f->want);
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    char paths[16][512];
    int n = entries(f, paths, 16);
    for (int i = 0; i < n && i < 16; i++)
        unlink(paths[i]);
    rmdir(f->dir);
    as_scene_free(&f->scene);
    free(f);
    return 0;
}

static void test_cached_equals_uncached(void **state)
{
    fixture *f = *state;
    if (f->unsupported)
        skip();
    uint8_t got[NPIX];
    as_render_stats st = render(f, 0, got);
    assert_int_equal(st.programs_built, 0);
    assert_int_equal(st.programs_loaded, NPROG);
    assert_memory_equal(got, f->want, NPIX);
    /* switched off, the cache is not read */
    st = render(f, 1, got);
    assert_int_equal(st.programs_loaded, 0);
    assert_int_equal(st.programs_built, NPROG);
}

/* Programs are built when a frame first needs them: one without
 * antialiasing builds neither the antialiasing nor the blend program, a
 * later one with it builds just those two and draws what a renderer that
 * built all six at once drew. (The cache is off, so every program is
 * built and the counts are exact; this holds without program binaries.) */
static void test_programs_built_when_needed(void **state)
{
    fixture *f = *state;
    if (!tu_gl_available())
        skip();
    as_renderer *r = open_renderer(f->dir, 1);
    as_render_opts plain = {.no_antialias = 1};
    as_render_stats st;
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, &plain, &st));
    assert_int_equal(st.programs_built, NPROG - 2);
    assert_int_equal(st.aa_pixels, 0);
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, NULL, &st));
    assert_int_equal(st.programs_built, 2);
    assert_true(st.aa_pixels > 0);
    uint8_t got[NPIX];
    TU_OK(as_renderer_read(r, got, NULL));
    assert_memory_equal(got, f->want, NPIX);
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, &plain, &st));
    assert_int_equal(st.programs_built, 0);
    /* nothing compiled: no compile time (the viewer adapts its moving
     * resolution only on such frames) */
    assert_true(st.t_compile_ms == 0);
    as_renderer_destroy(r);
}

/* Writing a cache entry back (tu_slurp reads one). */
static void spill(const char *path, const unsigned char *buf, size_t len)
{
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(buf, 1, len, fp), len);
    fclose(fp);
}

/* After every entry was spoilt: the next render builds all the programs
 * again and draws the same picture. */
static void expect_rebuilt(fixture *f)
{
    uint8_t got[NPIX];
    as_render_stats st = render(f, 0, got);
    assert_int_equal(st.programs_loaded, 0);
    assert_int_equal(st.programs_built, NPROG);
    assert_memory_equal(got, f->want, NPIX);
}

/* Apply spoil() to every one of the entries. */
static void spoil_all(fixture *f,
                      void (*spoil)(int i, unsigned char *buf, size_t *len))
{
    char paths[16][512];
    int n = entries(f, paths, 16);
    assert_int_equal(n, NPROG);
    for (int i = 0; i < n; i++) {
        size_t len;
        unsigned char *buf = tu_slurp(paths[i], &len);
        spoil(i, buf, &len);
        spill(paths[i], buf, len);
        free(buf);
    }
}

/* A flipped payload byte, a truncation or a wrong header. */
static void damage(int i, unsigned char *buf, size_t *len)
{
    if (i % 3 == 0)
        buf[*len / 2] ^= 0x40;
    else if (i % 3 == 1)
        *len /= 2;
    else
        buf[0] = 'X';
}

/* Damage every entry; the next render rebuilds them all and the one after
 * reads the rewritten entries. */
static void test_damaged_entries_rebuilt(void **state)
{
    fixture *f = *state;
    if (f->unsupported)
        skip();
    spoil_all(f, damage);
    expect_rebuilt(f);
    uint8_t got[NPIX];
    as_render_stats st = render(f, 0, got);
    assert_int_equal(st.programs_loaded, NPROG);
    assert_memory_equal(got, f->want, NPIX);
}

/* FNV-1a, as docs/FORMAT.md gives it for the entries' checksums. */
static uint64_t fnv(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

/* A binary no driver accepts (the driver's own header overwritten) under
 * a correct checksum. */
static void foreign(int i, unsigned char *buf, size_t *len)
{
    (void)i;
    assert_true(*len > 32 + 64);
    for (size_t k = 0; k < 64; k++)
        buf[32 + k] = (unsigned char)(k * 37 + 11);
    uint64_t sum = fnv(buf + 32, *len - 32);
    for (int b = 0; b < 8; b++)
        buf[24 + b] = (unsigned char)(sum >> (8 * b));
}

/* An entry whose checksum is right but whose binary the driver refuses
 * (another driver's, say) is rebuilt too: the link status decides. */
static void test_refused_binary_rebuilt(void **state)
{
    fixture *f = *state;
    if (f->unsupported)
        skip();
    spoil_all(f, foreign);
    expect_rebuilt(f);
}

/* A renderer whose programs build on `threads` worker threads (each in
 * a context sharing the renderer's objects; 0: all on the renderer's
 * thread), from the shaders in glsl_dir (NULL: the built-in ones), with
 * the cache off; *workers: the jobs its workers ran. */
static as_status render_threads(fixture *f, const char *threads,
                                const char *glsl_dir,
                                const as_render_opts *opts, uint8_t *rgba,
                                as_render_stats *st, int *workers)
{
    setenv("ALGSURF_BUILD_THREADS", threads, 1);
    as_renderer *r = open_renderer_glsl(f->dir, 1, glsl_dir);
    unsetenv("ALGSURF_BUILD_THREADS");
    as_status s = as_renderer_draw(r, &f->scene, SIZE, SIZE, opts, st);
    if (s == AS_OK && rgba)
        TU_OK(as_renderer_read(r, rgba, NULL));
    *workers = as__renderer_worker_jobs(r);
    as_renderer_destroy(r);
    return s;
}

/* Programs built on a worker thread draw the same picture as programs
 * built one after another on the renderer's thread. The worker always
 * gets the heaviest program (the renderer's thread takes the lightest). */
static void test_concurrent_equals_serial(void **state)
{
    fixture *f = *state;
    if (!tu_gl_available())
        skip();
    uint8_t serial[NPIX], conc[NPIX];
    as_render_stats st;
    int workers;
    TU_OK(render_threads(f, "0", NULL, NULL, serial, &st, &workers));
    assert_int_equal(workers, 0);
    assert_int_equal(st.programs_built, NPROG);
    TU_OK(render_threads(f, "1", NULL, NULL, conc, &st, &workers));
    assert_true(workers >= 1);
    assert_int_equal(st.programs_built, NPROG);
    assert_memory_equal(conc, serial, NPIX);
    assert_memory_equal(serial, f->want, NPIX);
}

/* A renderer with the warm-up (gl_warm.c) $ALGSURF_WARMUP `warm` and
 * `threads` workers, the cache off: a frame without antialiasing, then
 * one with it, which builds (and warms up) the antialiasing programs
 * between frames; their pictures, and the jobs its workers ran. */
static void render_warm(fixture *f, const char *warm, const char *threads,
                        uint8_t *plain_rgba, uint8_t *aa_rgba, int *workers)
{
    setenv("ALGSURF_WARMUP", warm, 1);
    setenv("ALGSURF_BUILD_THREADS", threads, 1);
    as_renderer *r = open_renderer(f->dir, 1);
    unsetenv("ALGSURF_BUILD_THREADS");
    unsetenv("ALGSURF_WARMUP");
    as_render_opts plain = {.no_antialias = 1};
    as_render_stats st;
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, &plain, &st));
    assert_int_equal(st.programs_built, NPROG - 2);
    TU_OK(as_renderer_read(r, plain_rgba, NULL));
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, NULL, &st));
    assert_int_equal(st.programs_built, 2);
    TU_OK(as_renderer_read(r, aa_rgba, NULL));
    *workers = as__renderer_worker_jobs(r);
    as_renderer_destroy(r);
}

/* Programs used once where they were built, before the renderer's first
 * draw with them (the warm-up), draw what programs without it draw, byte
 * for byte, built on a worker or on the renderer's thread (whose state
 * the warm-up must leave as the frames expect; the renderer's GL debug
 * output is on, so a GL error fails too). Forced on, so that this runs
 * where Mesa's disk cache, and so the automatic warm-up, is off. */
static void test_warmup_same_pictures(void **state)
{
    fixture *f = *state;
    if (!tu_gl_available())
        skip();
    uint8_t want_plain[NPIX], want_aa[NPIX], plain[NPIX], aa[NPIX];
    int workers;
    render_warm(f, "0", "0", want_plain, want_aa, &workers);
    assert_memory_equal(want_aa, f->want, NPIX);
    static const char *const threads[2] = {"0", "1"};
    for (int i = 0; i < 2; i++) {
        render_warm(f, "1", threads[i], plain, aa, &workers);
        assert_int_equal(workers > 0, i);
        assert_memory_equal(plain, want_plain, NPIX);
        assert_memory_equal(aa, want_aa, NPIX);
    }
}

/* glsl/ copied into dir, with a line that cannot compile appended to
 * common.glsl, which every program includes. */
static void broken_shaders(const char *dir)
{
    DIR *d = opendir("glsl");
    assert_non_null(d);
    struct dirent *e;
    while ((e = readdir(d))) {
        if (!strstr(e->d_name, ".glsl"))
            continue;
        char from[512], to[512];
        size_t len;
        snprintf(from, sizeof from, "glsl/%s", e->d_name);
        snprintf(to, sizeof to, "%s/%s", dir, e->d_name);
        unsigned char *text = tu_slurp(from, &len);
        FILE *fp = fopen(to, "wb");
        assert_non_null(fp);
        assert_int_equal(fwrite(text, 1, len, fp), len);
        if (strcmp(e->d_name, "common.glsl") == 0)
            fputs("\nthis is not GLSL;\n", fp);
        assert_int_equal(fclose(fp), 0);
        free(text);
    }
    closedir(d);
}

static void remove_dir(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *e;
    while ((e = readdir(d))) {
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        if (e->d_name[0] != '.')
            unlink(path);
    }
    closedir(d);
    rmdir(dir);
}

/* A shader that fails to compile on a worker thread fails the draw with
 * AS_ERR_GL and the compiler's log, mapped to file:line, exactly as it
 * does compiled on the renderer's thread. With four workers and a frame
 * of few programs, the workers build them all. */
static void test_worker_compile_error(void **state)
{
    fixture *f = *state;
    if (!tu_gl_available())
        skip();
    char dir[64];
    snprintf(dir, sizeof dir, "/tmp/algsurf-glsl-test-XXXXXX");
    assert_non_null(mkdtemp(dir));
    broken_shaders(dir);
    as_render_opts few = {.no_antialias = 1,
                          .precision = AS_PRECISION_DOUBLE};
    as_render_stats st;
    int workers;
    as_status s = render_threads(f, "0", dir, &few, NULL, &st, &workers);
    char serial[2048];
    snprintf(serial, sizeof serial, "%s", as_error_message());
    assert_int_equal(s, AS_ERR_GL);
    assert_int_equal(workers, 0);
    assert_non_null(strstr(serial, "failed to compile"));
    assert_non_null(strstr(serial, "common.glsl:"));
    s = render_threads(f, "4", dir, &few, NULL, &st, &workers);
    assert_int_equal(s, AS_ERR_GL);
    assert_true(workers >= 1);
    assert_int_equal(st.programs_built, 0);
    assert_string_equal(as_error_message(), serial);
    remove_dir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cached_equals_uncached),
        cmocka_unit_test(test_programs_built_when_needed),
        cmocka_unit_test(test_damaged_entries_rebuilt),
        cmocka_unit_test(test_refused_binary_rebuilt),
        cmocka_unit_test(test_concurrent_equals_serial),
        cmocka_unit_test(test_warmup_same_pictures),
        cmocka_unit_test(test_worker_compile_error),
    };
    return tu_gl_exit(cmocka_run_group_tests(tests, setup, teardown));
}
