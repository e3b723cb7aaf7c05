/* EGL back ends: the device platform (EGL_EXT_platform_device, how a
 * headless GPU is reached) and Mesa's surfaceless platform. Both create a
 * configless core context and render into the renderer's framebuffer. */
#include "gl_internal.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct egl_impl {
    EGLDisplay dpy;
    EGLContext ctx;
} egl_impl;

static void *egl_proc(const char *name)
{
    __eglMustCastToProperFunctionPointerType f = eglGetProcAddress(name);
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}

/* A display is one per platform and device in the process, shared by all
 * contexts on it, and eglTerminate would end every one of them: each
 * context holds a reference, and the last one terminates the display. */
static pthread_mutex_t displays_lock = PTHREAD_MUTEX_INITIALIZER;
static struct {
    EGLDisplay dpy;
    int refs;
} displays[16];

/* Initialize dpy (if it is not yet) and count a reference; 0 on failure. */
static int display_ref(EGLDisplay dpy)
{
    EGLint major, minor;
    int ok = 0, slot = -1;
    pthread_mutex_lock(&displays_lock);
    for (int i = 0; i < 16; i++) {
        if (displays[i].refs > 0 && displays[i].dpy == dpy) {
            slot = i;
            break;
        }
        if (displays[i].refs == 0 && slot < 0)
            slot = i;
    }
    if (slot >= 0 && (displays[slot].refs > 0 ||
                      eglInitialize(dpy, &major, &minor))) {
        displays[slot].dpy = dpy;
        displays[slot].refs++;
        ok = 1;
    }
    pthread_mutex_unlock(&displays_lock);
    return ok;
}

static void display_unref(EGLDisplay dpy)
{
    pthread_mutex_lock(&displays_lock);
    for (int i = 0; i < 16; i++)
        if (displays[i].refs > 0 && displays[i].dpy == dpy) {
            if (--displays[i].refs == 0) {
                eglTerminate(dpy);
                eglReleaseThread();
            }
            break;
        }
    pthread_mutex_unlock(&displays_lock);
}

static as_status egl_make_current(as_ctx *c)
{
    egl_impl *e = c->impl;
    int egl_current = eglGetCurrentContext() == e->ctx;
    if (egl_current && as__ctx_current == c)
        return AS_OK;
    /* EGL still takes it for current, but an OSMesa context was bound
     * since, and EGL would skip the call: unbind first. */
    if (egl_current)
        eglMakeCurrent(e->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE,
                       EGL_NO_CONTEXT);
    if (!eglMakeCurrent(e->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, e->ctx)) {
        as__ctx_current = NULL;
        return as__fail(AS_ERR_GL, "%s: cannot make the context current "
                        "(EGL error 0x%x)", c->name, eglGetError());
    }
    as__ctx_current = c;
    return AS_OK;
}

static void egl_destroy(as_ctx *c)
{
    if (!c)
        return;
    egl_impl *e = c->impl;
    if (as__ctx_current == c)
        as__ctx_current = NULL;
    if (e) {
        eglMakeCurrent(e->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE,
                       EGL_NO_CONTEXT);
        if (e->ctx != EGL_NO_CONTEXT)
            eglDestroyContext(e->dpy, e->ctx);
        display_unref(e->dpy);
        free(e);
    }
    free(c);
}

static int has_ext(const char *list, const char *ext)
{
    size_t n = strlen(ext);
    for (const char *p = list; p && (p = strstr(p, ext)); p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0'))
            return 1;
    return 0;
}

/* A 4.5 core context, else 4.3, on an initialized display, sharing
 * objects with `share` (EGL_NO_CONTEXT: none). */
static EGLContext create_context(EGLDisplay dpy, int debug,
                                 EGLContext share)
{
    static const int versions[2][2] = {{4, 5}, {4, 3}};
    const char *exts = eglQueryString(dpy, EGL_EXTENSIONS);
    EGLConfig cfg = EGL_NO_CONFIG_KHR;
    if (!has_ext(exts, "EGL_KHR_no_config_context") &&
        !has_ext(exts, "EGL_MESA_configless_context")) {
        EGLint attrs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT,
                          EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
        EGLint n = 0;
        if (!eglChooseConfig(dpy, attrs, &cfg, 1, &n) || n < 1)
            return EGL_NO_CONTEXT;
    }
    if (!eglBindAPI(EGL_OPENGL_API))
        return EGL_NO_CONTEXT;
    for (int v = 0; v < 2; v++) {
        EGLint attrs[] = {EGL_CONTEXT_MAJOR_VERSION, versions[v][0],
                          EGL_CONTEXT_MINOR_VERSION, versions[v][1],
                          EGL_CONTEXT_OPENGL_PROFILE_MASK,
                          EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                          EGL_CONTEXT_OPENGL_DEBUG,
                          debug ? EGL_TRUE : EGL_FALSE, EGL_NONE};
        EGLContext ctx = eglCreateContext(dpy, cfg, share, attrs);
        if (ctx != EGL_NO_CONTEXT)
            return ctx;
    }
    return EGL_NO_CONTEXT;
}

static as_status egl_create_shared(as_ctx *c, as_ctx **out);

/* Initialize dpy, create a context (sharing share's objects, if any) and
 * make it current. */
static as_status finish(EGLDisplay dpy, int debug, EGLContext share,
                        const char *name, as_ctx **out)
{
    if (dpy == EGL_NO_DISPLAY || !display_ref(dpy))
        return as__fail(AS_ERR_GL, "%s: no EGL display (error 0x%x)", name,
                        eglGetError());
    EGLContext ctx = create_context(dpy, debug, share);
    if (ctx == EGL_NO_CONTEXT) {
        EGLint err = eglGetError();
        display_unref(dpy);
        return as__fail(AS_ERR_GL, "%s: no OpenGL 4.3+ core context (EGL "
                        "error 0x%x)", name, err);
    }
    if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
        EGLint err = eglGetError();
        eglDestroyContext(dpy, ctx);
        display_unref(dpy);
        return as__fail(AS_ERR_GL, "%s: cannot make the context current "
                        "without a surface (EGL error 0x%x)", name, err);
    }
    as_ctx *c = calloc(1, sizeof *c);
    egl_impl *e = calloc(1, sizeof *e);
    if (!c || !e) {
        free(c);
        free(e);
        eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        eglDestroyContext(dpy, ctx);
        display_unref(dpy);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    e->dpy = dpy;
    e->ctx = ctx;
    c->name = name;
    c->impl = e;
    c->get_proc = egl_proc;
    c->make_current = egl_make_current;
    c->destroy = egl_destroy;
    c->create_shared = egl_create_shared;
    c->debug = debug;
    as__ctx_current = c;
    *out = c;
    return AS_OK;
}

static as_status egl_create_shared(as_ctx *c, as_ctx **out)
{
    egl_impl *e = c->impl;
    return finish(e->dpy, c->debug, e->ctx, c->name, out);
}

as_status as__ctx_egl_surfaceless(int debug, as_ctx **out)
{
    const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!has_ext(client, "EGL_MESA_platform_surfaceless"))
        return as__fail(AS_ERR_GL, "egl-surfaceless: the EGL library lacks "
                        "EGL_MESA_platform_surfaceless");
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)egl_proc("eglGetPlatformDisplayEXT");
    if (!get_display)
        return as__fail(AS_ERR_GL, "egl-surfaceless: no "
                        "eglGetPlatformDisplayEXT");
    EGLDisplay dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA,
                                 EGL_DEFAULT_DISPLAY, NULL);
    return finish(dpy, debug, EGL_NO_CONTEXT, "egl-surfaceless", out);
}

as_status as__ctx_egl_device(int debug, int allow_software, as_ctx **out)
{
    const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!has_ext(client, "EGL_EXT_platform_device") ||
        !has_ext(client, "EGL_EXT_device_enumeration"))
        return as__fail(AS_ERR_GL, "egl-device: the EGL library lacks "
                        "EGL_EXT_platform_device");
    PFNEGLQUERYDEVICESEXTPROC query =
        (PFNEGLQUERYDEVICESEXTPROC)egl_proc("eglQueryDevicesEXT");
    PFNEGLQUERYDEVICESTRINGEXTPROC query_string =
        (PFNEGLQUERYDEVICESTRINGEXTPROC)egl_proc("eglQueryDeviceStringEXT");
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)egl_proc("eglGetPlatformDisplayEXT");
    EGLDeviceEXT devs[16];
    EGLint n = 0;
    if (!query || !get_display || !query(16, devs, &n) || n < 1)
        return as__fail(AS_ERR_GL, "egl-device: no EGL devices");
    /* Hardware devices first; Mesa's software device only if allowed. */
    for (int pass = 0; pass < (allow_software ? 2 : 1); pass++)
        for (EGLint i = 0; i < n; i++) {
            const char *ext = query_string
                                  ? query_string(devs[i], EGL_EXTENSIONS)
                                  : NULL;
            int software = has_ext(ext, "EGL_MESA_device_software");
            if (software != pass)
                continue;
            EGLDisplay dpy = get_display(EGL_PLATFORM_DEVICE_EXT, devs[i],
                                         NULL);
            if (finish(dpy, debug, EGL_NO_CONTEXT, "egl-device", out) ==
                AS_OK)
                return AS_OK;
        }
    return as__fail(AS_ERR_GL, "egl-device: %d device(s), none %s", n,
                    allow_software ? "gave a context"
                                   : "is a hardware GPU");
}
