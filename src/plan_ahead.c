/*
 * The first frame's octree, built ahead on a thread of its own.
 *
 * A one-picture process spends its first tens of milliseconds starting
 * the GL context (EGL loads and relocates the driver and LLVM: one core
 * busy) and then plans the frame, whose largest part on a first frame is
 * the octree (src/octree.c). The octree depends on the equation, the
 * clip region and, below degree 5, the image's size and view, all known
 * before the context: as_renderer_create builds it here, beside the
 * context, and the first frame's plan adopts it where its key matches
 * (as__plan_octree_id), so the picture is the one it would be without.
 * Up to AS_OCTREE_SPLIT_MAX_DEGREE, where cells split from their parents
 * make the octree about as long as the context, this one thread builds
 * it; above, the octree from samples takes far longer, and this thread
 * runs it on a pool of the frame's thread count, which keeps every core
 * busy while the context keeps only one. docs/DESIGN.md ("The octree
 * built ahead") gives the measurements.
 */
#include "internal.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

struct as__plan_ahead {
    pthread_t thread;
    /* the inputs, copied from the scene */
    char *source;
    as_param params[AS_MAX_PARAMS];
    int nparams;
    as_camera camera;
    as_clip clip;
    int width, height, threads;
    /* the outputs */
    as_octree oct;
    uint64_t key;
    int built; /* nonzero: oct and key hold the octree */
};

/* The thread: the equation parsed from the copied text, the frame's
 * frustum and the octree the plan would build for it. Any failure leaves
 * built 0 (the first frame builds its own and reports what goes wrong). */
static void *ahead_main(void *arg)
{
    as__plan_ahead *a = arg;
    as_equation *eq = NULL;
    as_frustum fr;
    as_clip clip;
    int levels;
    if (as_equation_parse(a->source, "", 1, a->params, a->nparams, &eq) ==
            AS_OK &&
        as_equation_degree(eq) > 0 && !as_equation_is_zero(eq) &&
        as_frustum_fit(&a->camera, &a->clip, a->width, a->height, &fr) ==
            AS_OK) {
        as_clip_resolve(&a->clip, &clip);
        a->key = as__plan_octree_id(eq, &fr, &clip, &levels);
        /* from samples, on a pool; split from parents, on this thread
         * (a pool did not pay there: DESIGN.md) */
        as__pool *pool = as_equation_degree(eq) > AS_OCTREE_SPLIT_MAX_DEGREE
                             ? as__pool_create(as__threads_resolve(a->threads))
                             : NULL;
        a->built = as__octree_build(eq, &clip, levels, pool, &a->oct) ==
                   AS_OK;
        as__pool_destroy(pool);
    }
    as_equation_destroy(eq);
    as__error_clear(); /* this thread's message, if any, is no one's */
    return NULL;
}

void as__plan_ahead_start(const as_scene *scene, int width, int height,
                          int threads, as__plan_ahead **out)
{
    *out = NULL;
    if (!scene || !scene->source || width < 1 || height < 1)
        return;
    as__plan_ahead *a = calloc(1, sizeof *a);
    size_t n = strlen(scene->source) + 1;
    if (!a || !(a->source = malloc(n))) {
        free(a);
        return;
    }
    memcpy(a->source, scene->source, n);
    a->nparams = AS_MIN(AS_MAX(scene->nparams, 0), AS_MAX_PARAMS);
    memcpy(a->params, scene->params, (size_t)a->nparams * sizeof *a->params);
    a->camera = scene->camera;
    a->clip = scene->clip;
    a->width = width;
    a->height = height;
    a->threads = threads;
    if (pthread_create(&a->thread, NULL, ahead_main, a) != 0) {
        free(a->source);
        free(a);
        return;
    }
    *out = a;
}

void as__plan_ahead_finish(as__plan_ahead *a, as_plan *p)
{
    if (!a)
        return;
    pthread_join(a->thread, NULL);
    if (a->built && p)
        as__plan_adopt_octree(p, &a->oct, a->key);
    as__octree_free(&a->oct);
    free(a->source);
    free(a);
}
