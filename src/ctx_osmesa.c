/* OSMesa back end: Mesa's off-screen library, a core context made current
 * on a 1x1 buffer; the renderer draws into its own framebuffer.
 *
 * The library is opened when this back end is asked for, not linked: it
 * carries its own copy of Mesa and LLVM's relocations, which every
 * process would otherwise pay for at start-up whether it draws through
 * OSMesa or not (docs/DESIGN.md, start-up). */
#include "gl_internal.h"

#include <GL/osmesa.h>
#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#define OSMESA_FUNCS(X)                                                       \
    X(OSMesaCreateContextAttribs)                                             \
    X(OSMesaMakeCurrent)                                                      \
    X(OSMesaGetCurrentContext)                                                \
    X(OSMesaGetProcAddress)                                                   \
    X(OSMesaDestroyContext)

static struct {
#define OSMESA_MEMBER(name) __typeof__(&name) name;
    OSMESA_FUNCS(OSMESA_MEMBER)
#undef OSMESA_MEMBER
} osm;

/* Open libOSMesa once (it stays open: Mesa is not made to be unloaded). */
static as_status osmesa_open(void)
{
    static void *lib;
    if (lib)
        return AS_OK;
    void *h = dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_LOCAL);
    if (!h)
        h = dlopen("libOSMesa.so", RTLD_NOW | RTLD_LOCAL);
    if (!h)
        return as__fail(AS_ERR_GL, "osmesa: cannot open libOSMesa: %s",
                        dlerror());
#define OSMESA_LOAD(name)                                                     \
    if (!(*(void **)&osm.name = dlsym(h, #name)))                             \
        return as__fail(AS_ERR_GL, "osmesa: libOSMesa lacks %s", #name);
    OSMESA_FUNCS(OSMESA_LOAD)
#undef OSMESA_LOAD
    lib = h;
    return AS_OK;
}

typedef struct osmesa_impl {
    OSMesaContext ctx;
    uint8_t pixel[4];
} osmesa_impl;

static void *osmesa_proc(const char *name)
{
    OSMESAproc f = osm.OSMesaGetProcAddress(name);
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}

static as_status osmesa_make_current(as_ctx *c)
{
    osmesa_impl *o = c->impl;
    if (as__ctx_current == c && osm.OSMesaGetCurrentContext() == o->ctx)
        return AS_OK;
    if (!osm.OSMesaMakeCurrent(o->ctx, o->pixel, GL_UNSIGNED_BYTE, 1, 1)) {
        as__ctx_current = NULL;
        return as__fail(AS_ERR_GL, "osmesa: cannot make the context current");
    }
    as__ctx_current = c;
    return AS_OK;
}

static void osmesa_destroy(as_ctx *c)
{
    if (!c)
        return;
    osmesa_impl *o = c->impl;
    if (as__ctx_current == c)
        as__ctx_current = NULL;
    if (o) {
        if (osm.OSMesaGetCurrentContext() == o->ctx)
            osm.OSMesaMakeCurrent(NULL, NULL, 0, 0, 0);
        osm.OSMesaDestroyContext(o->ctx);
        free(o);
    }
    free(c);
}

/* Mesa's OSMesa (22.3) dereferences a null screen, and crashes, when
 * GALLIUM_DRIVER names a driver it was not built with; it has only the
 * software rasterizers. NULL if the variable is fine. */
static const char *bad_gallium_driver(void)
{
    const char *g = getenv("GALLIUM_DRIVER");
    if (!g || !*g || strcmp(g, "llvmpipe") == 0 || strcmp(g, "softpipe") == 0)
        return NULL;
    return g;
}

static as_status osmesa_create(int debug, OSMesaContext share, as_ctx **out);

static as_status osmesa_create_shared(as_ctx *c, as_ctx **out)
{
    osmesa_impl *o = c->impl;
    return osmesa_create(c->debug, o->ctx, out);
}

/* A core context sharing objects with `share` (NULL: none), current on
 * the calling thread. */
static as_status osmesa_create(int debug, OSMesaContext share, as_ctx **out)
{
    static const int versions[2][2] = {{4, 5}, {4, 3}};
    OSMesaContext ctx = NULL;
    for (int v = 0; v < 2 && !ctx; v++) {
        const int attrs[] = {OSMESA_FORMAT, OSMESA_RGBA,
                             OSMESA_DEPTH_BITS, 0,
                             OSMESA_STENCIL_BITS, 0,
                             OSMESA_ACCUM_BITS, 0,
                             OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                             OSMESA_CONTEXT_MAJOR_VERSION, versions[v][0],
                             OSMESA_CONTEXT_MINOR_VERSION, versions[v][1],
                             0};
        ctx = osm.OSMesaCreateContextAttribs(attrs, share);
    }
    if (!ctx)
        return as__fail(AS_ERR_GL, "osmesa: no OpenGL 4.3+ core context");
    as_ctx *c = calloc(1, sizeof *c);
    osmesa_impl *o = calloc(1, sizeof *o);
    if (!c || !o) {
        free(c);
        free(o);
        osm.OSMesaDestroyContext(ctx);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    o->ctx = ctx;
    if (!osm.OSMesaMakeCurrent(ctx, o->pixel, GL_UNSIGNED_BYTE, 1, 1)) {
        free(c);
        free(o);
        osm.OSMesaDestroyContext(ctx);
        return as__fail(AS_ERR_GL, "osmesa: cannot make the context current");
    }
    c->name = "osmesa";
    c->impl = o;
    c->get_proc = osmesa_proc;
    c->make_current = osmesa_make_current;
    c->destroy = osmesa_destroy;
    c->create_shared = osmesa_create_shared;
    c->debug = debug; /* OSMesa takes no debug flag; KHR_debug still works */
    as__ctx_current = c;
    *out = c;
    return AS_OK;
}

as_status as__ctx_osmesa(int debug, as_ctx **out)
{
    const char *bad = bad_gallium_driver();
    if (bad)
        return as__fail(AS_ERR_GL, "osmesa: GALLIUM_DRIVER=%s is not one of "
                        "its drivers (llvmpipe, softpipe)", bad);
    as_status st = osmesa_open();
    if (st != AS_OK)
        return st;
    return osmesa_create(debug, NULL, out);
}
