/*
 * Lent contexts: the build contexts an application that owns its context
 * (AS_BACKEND_CURRENT) lends the renderer (as_renderer_desc.build_contexts),
 * handed out as the shared contexts of the program builder's workers
 * (gl_build.c) in place of the EGL or OSMesa contexts a renderer with a
 * context of its own creates.
 *
 * Ownership: the caller owns the GL contexts; the lender owns its record
 * of them and, per worker, the as_ctx that binds one. A slot is taken and
 * given back under the lender's lock, by the worker's thread.
 */
#include "gl_internal.h"

#include <pthread.h>
#include <stdlib.h>

typedef struct lender {
    void *contexts[AS_BUILD_MAX_WORKERS]; /* copied from the desc */
    int n;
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

static void lender_destroy(as_ctx *c)
{
    lender *p = c->impl;
    pthread_mutex_destroy(&p->lock);
    free(p);
    free(c);
}

as_status as__ctx_lent(void *const *contexts, int n,
                       int (*make_current)(void *user, void *context),
                       void *user, int debug, as_ctx **out)
{
    *out = NULL;
    if (n < 0 || (n > 0 && (!contexts || !make_current)))
        return as__fail(AS_ERR_ARG, "build_context_count %d needs %s", n,
                        n < 0 ? "to be 0 or more"
                              : "build_contexts and make_current");
    for (int i = 0; i < n; i++)
        if (!contexts[i])
            return as__fail(AS_ERR_ARG, "build_contexts[%d] is NULL", i);
    as_ctx *c = calloc(1, sizeof *c);
    lender *p = calloc(1, sizeof *p);
    if (!c || !p) {
        free(c);
        free(p);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    *p = (lender){.n = AS_MIN(n, AS_BUILD_MAX_WORKERS),
                  .make_current = make_current, .user = user};
    for (int i = 0; i < p->n; i++)
        p->contexts[i] = contexts[i];
    pthread_mutex_init(&p->lock, NULL);
    *c = (as_ctx){.name = "lent", .make_current = lender_make_current,
                  .destroy = lender_destroy, .create_shared = lender_take,
                  .impl = p, .debug = debug, .max_shared = p->n};
    *out = c;
    return AS_OK;
}
