/* Build contexts lent by the application (as_renderer_desc.build_contexts):
 * with AS_BACKEND_CURRENT the renderer's threads compile programs in the
 * caller's shared contexts, and those programs draw the picture of a
 * serial build. The test owns its contexts: EGL surfaceless, one current
 * on this thread as "the application's", and two sharing its objects. */
#include "util.h"
#include "gl_internal.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define SIZE 64
#define NPIX (SIZE * SIZE * 4)
#define NLENT 2

typedef struct fixture {
    EGLDisplay dpy;
    EGLContext main, lent[NLENT];
    as_scene scene;
    pthread_t main_thread;
    pthread_mutex_t lock;
    int binds, releases, off_main; /* calls of the callback */
    int refuse;                    /* nonzero: every bind fails */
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
    int refuse = f->refuse && context;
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
    for (int i = 0; i < NLENT; i++)
        f.lent[i] = core_context(f.dpy, f.main);
    for (int i = 0; i < NLENT; i++)
        if (f.lent[i] == EGL_NO_CONTEXT)
            return -1;
    if (f.main == EGL_NO_CONTEXT ||
        !eglMakeCurrent(f.dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, f.main))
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
        for (int i = 0; i < NLENT; i++)
            eglDestroyContext(f->dpy, f->lent[i]);
        eglDestroyContext(f->dpy, f->main);
        eglTerminate(f->dpy);
    }
    pthread_mutex_destroy(&f->lock);
    return 0;
}

static as_renderer_desc current_desc(fixture *f, int nlent)
{
    return (as_renderer_desc){.backend = AS_BACKEND_CURRENT,
                              .get_proc = proc, .no_cache = 1,
                              .build_contexts = (void *const *)f->lent,
                              .build_context_count = nlent,
                              .make_current = lend_bind,
                              .make_current_user = f};
}

/* One frame, cache off, with `nlent` lent contexts and
 * ALGSURF_BUILD_THREADS=threads; *workers: the jobs the renderer's
 * worker threads ran. */
static void render(fixture *f, int nlent, const char *threads,
                   uint8_t *rgba, int *workers)
{
    as_renderer_desc d = current_desc(f, nlent);
    as_renderer *r = NULL;
    setenv("ALGSURF_BUILD_THREADS", threads, 1);
    TU_OK(as_renderer_create(&d, &r));
    unsetenv("ALGSURF_BUILD_THREADS");
    as_render_stats st;
    TU_OK(as_renderer_draw(r, &f->scene, SIZE, SIZE, NULL, &st));
    assert_true(st.programs_built > 0);
    assert_int_equal(st.programs_loaded, 0);
    TU_OK(as_renderer_read(r, rgba, NULL));
    *workers = as__renderer_worker_jobs(r);
    as_renderer_destroy(r);
    /* the application's context is current again for its own use */
    assert_true(eglGetCurrentContext() == f->main);
}

static void reset_counts(fixture *f)
{
    f->binds = f->releases = f->off_main = 0;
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
    reset_counts(f);
    render(f, 0, "2", serial, &workers);
    assert_int_equal(workers, 0);
    assert_int_equal(f->binds + f->releases, 0);
    render(f, NLENT, "2", lent, &workers);
    assert_true(workers >= 1);
    assert_int_equal(f->binds, NLENT);
    assert_int_equal(f->releases, NLENT);
    assert_int_equal(f->off_main, 2 * NLENT);
    assert_memory_equal(lent, serial, NPIX);
    /* the sphere is on it: not one colour throughout */
    int differ = 0;
    for (int i = 4; i < NPIX; i++)
        differ |= serial[i] != serial[i % 4];
    assert_true(differ);
}

/* No more threads than lent contexts, and none with
 * ALGSURF_BUILD_THREADS=0. */
static void test_threads_bounded(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    static uint8_t rgba[NPIX];
    int workers;
    reset_counts(f);
    render(f, 1, "4", rgba, &workers);
    assert_int_equal(f->binds, 1);
    assert_int_equal(f->releases, 1);
    reset_counts(f);
    render(f, NLENT, "0", rgba, &workers);
    assert_int_equal(workers, 0);
    assert_int_equal(f->binds, 0);
}

/* Contexts that cannot be made current: the calling thread builds
 * everything, and the picture is the same. */
static void test_refused_bind_builds_serially(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    static uint8_t serial[NPIX], refused[NPIX];
    int workers;
    render(f, 0, "0", serial, &workers);
    reset_counts(f);
    f->refuse = 1;
    render(f, NLENT, "2", refused, &workers);
    f->refuse = 0;
    assert_int_equal(workers, 0);
    assert_int_equal(f->binds, NLENT);
    assert_memory_equal(refused, serial, NPIX);
}

/* The hook's misuse is refused with a message. */
static void test_bad_desc(void **state)
{
    fixture *f = *state;
    if (!f->dpy)
        skip();
    as_renderer *r = NULL;
    as_renderer_desc d = current_desc(f, NLENT);
    d.make_current = NULL;
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "make_current"));
    assert_null(r);
    d = current_desc(f, -1);
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    void *none[1] = {NULL};
    d = current_desc(f, 1);
    d.build_contexts = none;
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "build_contexts[0]"));
    d = current_desc(f, NLENT);
    d.backend = AS_BACKEND_OSMESA;
    assert_int_equal(as_renderer_create(&d, &r), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "AS_BACKEND_CURRENT"));
    assert_null(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lent_equals_serial),
        cmocka_unit_test(test_threads_bounded),
        cmocka_unit_test(test_refused_bind_builds_serially),
        cmocka_unit_test(test_bad_desc),
    };
    return tu_gl_exit(cmocka_run_group_tests(tests, setup, teardown));
}
