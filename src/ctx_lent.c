/*
 * Lent contexts: the build contexts an application that owns its context
 * (AS_BACKEND_CURRENT) makes for the renderer
 * (as_renderer_desc.build_context_create), handed out as the shared
 * contexts of the program builder's workers (gl_build.c) in place of the
 * EGL or OSMesa contexts a renderer with a context of its own creates.
 * They are made only when the builder first starts its workers, so a
 * frame whose programs come from the cache costs nothing more.
 *
 * Ownership: the application makes and destroys the GL contexts, when the
 * lender asks, on the renderer's thread; the lender owns its record of
 * them and, per worker, the as_ctx that binds one. A slot is taken and
 * given back under the lender's lock, by the worker's thread.
 */
#include "gl_internal.h"

#include <pthread.h>
#include <stdlib.h>

typedef struct lender {
    /* made by the application, written before the workers start */
    void *contexts[AS_BUILD_MAX_WORKERS];
    int n;
    void *(*create)(void *user);
    void (*destroy)(void *user, void *context);
    int (*make_current)(void *user, void *context);
    void *user;
    pthread_mutex_t lock;
    unsigned char taken[AS_BUILD_MAX_WORKERS];
} lender;

typedef struct lent {
    lender *from;
    int slot;
} lent;

static as_status lent_make_current(as_ctx *c)
{
    lent *l = c->impl;
    lender *p = l->from;
    if (as__ctx_current == c)
        return AS_OK;
    if (p->make_current(p->user, p->contexts[l->slot]) != 0) {
        as__ctx_current = NULL;
        return as__fail(AS_ERR_GL, "cannot make lent build context %d "
                        "current (its make_current failed)", l->slot);
    }
    as__ctx_current = c;
    return AS_OK;
}

/* Release the context on this thread and give its slot back. */
static void lent_destroy(as_ctx *c)
{
    lent *l = c->impl;
    lender *p = l->from;
    p->make_current(p->user, NULL);
    if (as__ctx_current == c)
        as__ctx_current = NULL;
    pthread_mutex_lock(&p->lock);
    p->taken[l->slot] = 0;
    pthread_mutex_unlock(&p->lock);
    free(l);
    free(c);
}

/* A free slot's context, made current on the calling thread. */
static as_status lender_take(as_ctx *c, as_ctx **out)
{
    lender *p = c->impl;
    *out = NULL;
    int slot = -1;
    pthread_mutex_lock(&p->lock);
    for (int i = 0; i < p->n && slot < 0; i++)
        if (!p->taken[i])
            slot = i;
    if (slot >= 0)
        p->taken[slot] = 1;
    pthread_mutex_unlock(&p->lock);
    if (slot < 0)
        return as__fail(AS_ERR_GL, "all %d lent build contexts are in use",
                        p->n);
    as_ctx *w = calloc(1, sizeof *w);
    lent *l = calloc(1, sizeof *l);
    if (!w || !l) {
        free(w);
        free(l);
        pthread_mutex_lock(&p->lock);
        p->taken[slot] = 0;
        pthread_mutex_unlock(&p->lock);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    *l = (lent){.from = p, .slot = slot};
    *w = (as_ctx){.name = "lent", .make_current = lent_make_current,
                  .destroy = lent_destroy, .impl = l, .debug = c->debug};
    as_status st = lent_make_current(w);
    if (st != AS_OK) {
        lent_destroy(w);
        return st;
    }
    *out = w;
    return AS_OK;
}

/* The lender itself is no context of its own: the renderer never makes
 * it current. */
static as_status lender_make_current(as_ctx *c)
{
    (void)c;
    return as__fail(AS_ERR_GL, "the lent build contexts are not the "
                    "renderer's context");
}

/* On the builder's calling thread: up to n contexts (fewer if the
 * application cannot make more). */
static int lender_prepare(as_ctx *c, int n)
{
    lender *p = c->impl;
    n = AS_MIN(n, AS_BUILD_MAX_WORKERS);
    while (p->n < n) {
        void *ctx = p->create(p->user);
        if (!ctx)
            break;
        p->contexts[p->n++] = ctx;
    }
    return p->n;
}

static void lender_destroy(as_ctx *c)
{
    lender *p = c->impl;
    for (int i = 0; i < p->n; i++)
        p->destroy(p->user, p->contexts[i]);
    pthread_mutex_destroy(&p->lock);
    free(p);
    free(c);
}

as_status as__ctx_lent(const as_renderer_desc *d, as_ctx **out)
{
    *out = NULL;
    if (!d->build_context_destroy || !d->make_current)
        return as__fail(AS_ERR_ARG, "build_context_create needs "
                        "build_context_destroy and make_current");
    as_ctx *c = calloc(1, sizeof *c);
    lender *p = calloc(1, sizeof *p);
    if (!c || !p) {
        free(c);
        free(p);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    *p = (lender){.create = d->build_context_create,
                  .destroy = d->build_context_destroy,
                  .make_current = d->make_current, .user = d->build_user};
    pthread_mutex_init(&p->lock, NULL);
    *c = (as_ctx){.name = "lent", .make_current = lender_make_current,
                  .destroy = lender_destroy, .create_shared = lender_take,
                  .prepare_shared = lender_prepare, .impl = p,
                  .debug = d->debug};
    *out = c;
    return AS_OK;
}
