/* Build contexts lent by the application
 * (as_renderer_desc.build_context_create): with AS_BACKEND_CURRENT the
 * renderer's threads compile programs in shared contexts the application
 * makes, and those programs draw the picture of a serial build. The test
 * is the application: an EGL surfaceless context current on this thread,
 * and contexts sharing its objects made on request. */
#include "util.h"
#include "gl_internal.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define SIZE 64
#define NPIX (SIZE * SIZE * 4)
typedef struct fixture {
    EGLDisplay dpy;
    EGLContext main;
    as_scene scene;
    char cache[64];
    pthread_t main_thread;
    pthread_mutex_t lock;
    /* calls of the callbacks; create and destroy off the main thread */
    int creates, destroys, binds, releases, off_main, create_off_main;
    int refuse_bind, refuse_create; /* nonzero: they fail */
} fixture;

static void *proc(const char *name)
{
    __eglMustCastToProperFunctionPointerType f = eglGetProcAddress(name);
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}

/* The application's make_current: counts the calls and where they came
 * from. */
static int lend_bind(void *user, void *context)
{
    fixture *f = user;
    pthread_mutex_lock(&f->lock);
    if (context)
        f->binds++;
    else
        f->releases++;
    if (!pthread_equal(pthread_self(), f->main_thread))
        f->off_main++;
    int refuse = f->refuse_bind && context;
    pthread_mutex_unlock(&f->lock);
    if (refuse)
        return -1;
    return eglMakeCurrent(f->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE,
                          context ? (EGLContext)context : EGL_NO_CONTEXT)
               ? 0 : -1;
}

static EGLContext core_context(EGLDisplay dpy, EGLContext share)
{
    EGLint attrs[] = {EGL_CONTEXT_MAJOR_VERSION, 4,
                      EGL_CONTEXT_MINOR_VERSION, 3,
                      EGL_CONTEXT_OPENGL_PROFILE_MASK,
                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    return eglCreateContext(dpy, EGL_NO_CONFIG_KHR, share, attrs);
}

static void *create(void *user)
{
    fixture *f = user;
    f->create_off_main |= !pthread_equal(pthread_self(), f->main_thread);
    assert_true(eglGetCurrentContext() == f->main);
    if (f->refuse_create)
        return NULL;
    EGLContext c = core_context(f->dpy, f->main);
    assert_true(c != EGL_NO_CONTEXT);
    f->creates++;
    return c;
}

static void destroy(void *user, void *context)
{
    fixture *f = user;
    f->create_off_main |= !pthread_equal(pthread_self(), f->main_thread);
    f->destroys++;
    eglDestroyContext(f->dpy, (EGLContext)context);
}

static int setup(void **state)
{
    static fixture f;
    f.main_thread = pthread_self();
    pthread_mutex_init(&f.lock, NULL);
    tu_load_surface(&f.scene, "sphere.surf");
    /* The library's own surfaceless context first (and gone again): the
     * same platform this test's contexts use. */
    as_renderer_desc d = {.backend = AS_BACKEND_EGL_SURFACELESS};
    as_renderer *r = NULL;
    if (as_renderer_create(&d, &r) != AS_OK) {
        printf("skipped: no EGL surfaceless: %s\n", as_error_message());
        *state = &f;
        return 0;
    }
    as_renderer_destroy(r);
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)proc("eglGetPlatformDisplayEXT");
    f.dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY,
                        NULL);
    if (!eglInitialize(f.dpy, NULL, NULL) || !eglBindAPI(EGL_OPENGL_API))
        return -1;
    f.main = core_context(f.dpy, EGL_NO_CONTEXT);
    if (f.main == EGL_NO_CONTEXT ||
        !eglMakeCurrent(f.dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, f.main))
        return -1;
    snprintf(f.cache, sizeof f.cache, "/tmp/algsurf-lend-test-XXXXXX");
    if (!mkdtemp(f.cache))
        return -1;
    *state = &f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    as_scene_free(&f->scene);
    if (f->dpy) {
        eglMakeCurrent(f->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE,
                       EGL_NO_CONTEXT);
        eglDestroyContext(f->dpy, f->main);
        eglTerminate(f->dpy);
        char cmd[128];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", f->cache);
        if (system(cmd) != 0)
            return -1;
    }
    pthread_mutex_destroy(&f->lock);
    return 0;
}

/* lend: whether to offer build contexts */
static as_renderer_desc current_desc(fixture *f, int lend)
{
    return (as_renderer_desc){.backend = AS_BACKEND_CURRENT,
                              .get_proc = proc, .no_cache = 1,
                              .cache_dir = f->cache,
                              .build_context_create = lend ? create : NULL,
                              .build_context_destroy = destroy,
                              .make_current = lend_bind, .build_user = f};
}

static void reset_counts(fixture *f)
{
    f->creates = f->destroys = f->binds = f->releases = 0;
    f->off_main = f->create_off_main = 0;
}

/* One frame with ALGSURF_BUILD_THREADS=threads, contexts offered or not,
 * the program cache off unless `cached`; *workers: the jobs the
 * renderer's worker threads ran. Every context made is destroyed, on
 * this thread. */
static as_render_stats render(fixture *f, int lend, const char *threads,
                              int cached, uint8_t *rgba, int *workers)
{
    as_renderer_desc d = current_desc(f, lend);
    d.no_cache = !cached;
    as_renderer *r = NULL;
    reset_counts(f);
    setenv("ALGSURF_BUILD_THREADS", threads, 1);
    TU_OK(as_renderer_create(&d, &r));
    unsetenv("ALGSURF_BUILD_THREADS");
    as_render_stats st;
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, NULL, &st));
    TU_OK(as_renderer_read(r, rgba, NULL));
    *workers = as__renderer_worker_jobs(r);
    as_renderer_destroy(r);
    /* the application's context is current again for its own use */
    assert_true(eglGetCurrentContext() == f->main);
    assert_int_equal(f->destroys, f->creates);
    assert_int_equal(f->create_off_main, 0);
    return st;
}

/* Programs built by the renderer's threads in lent contexts draw the
 * picture of a build on the calling thread; every bind happened on a
 * worker thread and was released before as_renderer_destroy returned. */
static void test_lent_equals_serial(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    static uint8_t serial[NPIX], lent[NPIX];
    int workers;
    render(f, 0, "2", 0, serial, &workers);
    assert_int_equal(workers, 0);
    assert_int_equal(f->binds + f->releases, 0);
    as_render_stats st = render(f, 1, "2", 0, lent, &workers);
    assert_int_equal(st.programs_loaded, 0);
    assert_true(workers >= 1);
    assert_int_equal(f->creates, 2);
    assert_int_equal(f->binds, 2);
    assert_int_equal(f->releases, 2);
    assert_int_equal(f->off_main, 4);
    assert_memory_equal(lent, serial, NPIX);
    /* the sphere is on it: not one colour throughout */
    int differ = 0;
    for (int i = 4; i < NPIX; i++)
        differ |= serial[i] != serial[i % 4];
    assert_true(differ);
}

/* Contexts are made only for threads the renderer starts: as many as
 * ALGSURF_BUILD_THREADS says, none for 0, and none when every program
 * comes from the program cache. */
static void test_contexts_made_when_needed(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    static uint8_t rgba[NPIX], cached[NPIX];
    int workers;
    render(f, 1, "1", 0, rgba, &workers);
    assert_int_equal(f->creates, 1);
    assert_int_equal(f->binds, 1);
    render(f, 1, "0", 0, rgba, &workers);
    assert_int_equal(workers, 0);
    assert_int_equal(f->creates + f->binds, 0);
    render(f, 1, "1", 1, rgba, &workers); /* fills the cache */
    as_render_stats st = render(f, 1, "1", 1, cached, &workers);
    assert_int_equal(st.programs_built, 0);
    assert_true(st.programs_loaded > 0);
    assert_int_equal(f->creates + f->binds, 0);
    assert_memory_equal(cached, rgba, NPIX);
}

/* Contexts that cannot be made or bound: the calling thread builds
 * everything, and the picture is the same. */
static void test_refusals_build_serially(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    static uint8_t serial[NPIX], refused[NPIX];
    int workers;
    render(f, 0, "0", 0, serial, &workers);
    f->refuse_bind = 1;
    render(f, 1, "2", 0, refused, &workers);
    f->refuse_bind = 0;
    assert_int_equal(workers, 0);
    assert_int_equal(f->creates, 2);
    assert_int_equal(f->binds, 2);
    assert_memory_equal(refused, serial, NPIX);
    f->refuse_create = 1;
    render(f, 1, "2", 0, refused, &workers);
    f->refuse_create = 0;
    assert_int_equal(workers, 0);
    assert_int_equal(f->creates + f->binds, 0);
    assert_memory_equal(refused, serial, NPIX);
}

/* The hook's misuse is refused with a message. */
static void test_bad_desc(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    as_renderer *r = NULL;
    as_renderer_desc d = current_desc(f, 1);
    d.make_current = NULL;
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "make_current"));
    assert_null(r);
    d = current_desc(f, 1);
    d.build_context_destroy = NULL;
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "build_context_destroy"));
    d = current_desc(f, 1);
    d.backend = AS_BACKEND_OSMESA;
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "AS_BACKEND_CURRENT"));
    assert_null(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lent_equals_serial),
        cmocka_unit_test(test_contexts_made_when_needed),
        cmocka_unit_test(test_refusals_build_serially),
        cmocka_unit_test(test_bad_desc),
    };
    return tu_gl_exit(cmocka_run_group_tests(tests, setup, teardown));
}
