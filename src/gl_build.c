/*
 * Shader programs built on worker threads.
 *
 * Why: a cold first frame spends seconds in Mesa's GLSL front end and
 * linker, one program after another, while the CPU plan and the other
 * cores wait (docs/DESIGN.md, "Cold compiles, the program cache and
 * start-up"). Program objects are shared between contexts of one share
 * group, and Mesa compiles and links in several shared contexts at once,
 * so each worker owns a context sharing the renderer's objects and
 * builds whole programs in it; the renderer's thread plans the frame
 * meanwhile and then builds what no worker has taken. A job may ask for a
 * warm-up (gl_warm.c): the program used once where it was built, so that
 * llvmpipe's code generation runs there too.
 *
 * Ownership: the builder owns its threads; each thread creates, uses and
 * destroys its own context. A job is touched by one thread at a time:
 * whoever takes it from the queue (under the lock) until it is marked
 * done, and by the caller after as__builder_wait.
 */
#include "gl_internal.h"

#include <assert.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

struct as_builder {
    as_ctx *ctx;             /* shared with; NULL: none          */
    const as_gl *gl;
    const as_pcache *cache;
    const char *glsl_dir;
    int strict;
    int want;                /* workers to start at the first job */
    int started;             /* threads created                   */
    pthread_t threads[AS_BUILD_MAX_WORKERS];
    pthread_mutex_t lock;
    pthread_cond_t work;     /* a job is queued, or quit          */
    pthread_cond_t done;     /* a worker finished a job, or ended */
    as_build_job *jobs;
    int order[32];           /* job indices, heaviest first       */
    int njobs;
    int next, last;          /* order[next..last) are queued      */
    int busy;                /* workers building                  */
    int idle;                /* workers starting or waiting       */
    int attempted;           /* jobs workers have run             */
    int quit;
};

/* Threads runnable at one moment, the caller among them: the fourth field
 * of /proc/loadavg, "R/T", counts the running and runnable ones. -1 where
 * it cannot be read (not Linux). */
static long runnable_now(void)
{
    FILE *f = fopen("/proc/loadavg", "r");
    long r = -1, t;
    if (f) {
        if (fscanf(f, "%*f %*f %*f %ld/%ld", &r, &t) != 2)
            r = -1;
        fclose(f);
    }
    return r;
}

/* Threads of other work runnable besides the caller: the least of a few
 * samples 2 ms apart (one sample often catches a thread that is about to
 * sleep again), or -1. Only a frame that compiles from source asks. */
static long others_runnable(void)
{
    long least = -1;
    for (int i = 0; i < 5; i++) {
        long r = runnable_now();
        if (r < 1)
            return -1;
        least = least < 0 || r - 1 < least ? r - 1 : least;
        if (least == 0)
            break;
        nanosleep(&(struct timespec){0, 2000000}, NULL);
    }
    return least;
}

/* Whether other work keeps every core but the caller's busy now. The
 * count of runnable threads says so at this moment; the one-minute load
 * average, the fall-back, lags by about a minute, so that a first frame
 * just after a busy spell (a benchmark's previous case) found no idle
 * core that was there (docs/DESIGN.md). */
static int cores_busy(long cores)
{
    long others = others_runnable();
    double load;
    if (others >= 0)
        return others >= cores - 1;
    return getloadavg(&load, 1) == 1 && load > cores - 0.5;
}

/* Workers to start: $ALGSURF_BUILD_THREADS (a count; anything else is
 * ignored), else one fewer than the cores (the calling thread plans the
 * frame and then builds too) -- but none while other work keeps the
 * other cores busy (cores_busy): on a saturated machine the threads only
 * share the same cores (docs/DESIGN.md). */
static int workers_wanted(void)
{
    const char *env = getenv("ALGSURF_BUILD_THREADS");
    char *end = NULL;
    long n = env && *env ? strtol(env, &end, 10) : -1;
    if (!end || *end || n < 0) {
        long cores = sysconf(_SC_NPROCESSORS_ONLN);
        n = cores_busy(cores) ? 0 : cores - 1;
    }
    return (int)AS_MAX(0, AS_MIN(n, AS_BUILD_MAX_WORKERS));
}

/* Build one job; on a worker also wait until the program is complete, so
 * that the renderer's context sees it whole. */
static void run_job(const as_builder *b, as_build_job *j, int worker)
{
    j->status = as__gl_program_build(b->gl, b->cache, b->glsl_dir,
                                     j->defines, j->kernels, j->vert,
                                     j->frag, j->comp, b->strict, j->out,
                                     &j->from_cache);
    if (j->status == AS_OK && j->warm)
        as__gl_warm(b->gl, *j->out, j->warm);
    if (worker) {
        b->gl->Finish();
        GLenum e = b->gl->GetError();
        if (j->status == AS_OK && e != GL_NO_ERROR)
            j->status = as__fail(AS_ERR_GL, "GL error 0x%04x while building "
                                 "a program on a worker thread", e);
    }
    if (j->status != AS_OK)
        snprintf(j->message, sizeof j->message, "%s", as_error_message());
}

/* Workers take the heaviest queued job, the calling thread the lightest
 * (lock held; something must be queued). */
static as_build_job *take_heaviest(as_builder *b)
{
    return &b->jobs[b->order[b->next++]];
}

static as_build_job *take_lightest(as_builder *b)
{
    return &b->jobs[b->order[--b->last]];
}

static void *worker_main(void *arg)
{
    as_builder *b = arg;
    as_ctx *ctx = NULL;
    as_status st = b->ctx->create_shared(b->ctx, &ctx);
    pthread_mutex_lock(&b->lock);
    if (st != AS_OK) { /* the calling thread builds what it would have */
        b->idle--;
        pthread_cond_broadcast(&b->done);
        pthread_mutex_unlock(&b->lock);
        return NULL;
    }
    for (;;) {
        while (!b->quit && b->next == b->last)
            pthread_cond_wait(&b->work, &b->lock);
        if (b->quit)
            break;
        as_build_job *j = take_heaviest(b);
        b->idle--;
        b->busy++;
        b->attempted++;
        pthread_mutex_unlock(&b->lock);
        run_job(b, j, 1);
        pthread_mutex_lock(&b->lock);
        b->busy--;
        b->idle++;
        pthread_cond_broadcast(&b->done);
    }
    pthread_mutex_unlock(&b->lock);
    ctx->destroy(ctx);
    return NULL;
}

as_status as__builder_create(as_ctx *ctx, const as_gl *gl,
                             const as_pcache *cache, const char *glsl_dir,
                             int strict, as_builder **out)
{
    as_builder *b = calloc(1, sizeof *b);
    if (!b)
        return as__fail(AS_ERR_NOMEM, "out of memory");
    b->ctx = ctx;
    b->gl = gl;
    b->cache = cache;
    b->glsl_dir = glsl_dir;
    b->strict = strict;
    b->want = ctx && ctx->create_shared ? workers_wanted() : 0;
    pthread_mutex_init(&b->lock, NULL);
    pthread_cond_init(&b->work, NULL);
    pthread_cond_init(&b->done, NULL);
    *out = b;
    return AS_OK;
}

void as__builder_destroy(as_builder *b)
{
    if (!b)
        return;
    pthread_mutex_lock(&b->lock);
    b->quit = 1;
    pthread_cond_broadcast(&b->work);
    pthread_mutex_unlock(&b->lock);
    for (int i = 0; i < b->started; i++)
        pthread_join(b->threads[i], NULL);
    pthread_cond_destroy(&b->done);
    pthread_cond_destroy(&b->work);
    pthread_mutex_destroy(&b->lock);
    free(b);
}

/* Start the workers, once (a thread that cannot be created is left out:
 * the calling thread builds instead); contexts an application lends are
 * made first, here on the calling thread, no more threads than them. */
static void start_workers(as_builder *b)
{
    if (b->started < b->want && b->ctx->prepare_shared) /* lent contexts */
        b->want = b->ctx->prepare_shared(b->ctx, b->want);
    while (b->started < b->want &&
           pthread_create(&b->threads[b->started], NULL, worker_main, b) == 0) {
        b->started++;
        b->idle++;
    }
    b->want = b->started;
}

void as__builder_start(as_builder *b, as_build_job *jobs, int n)
{
    assert(n >= 0 && n <= (int)(sizeof b->order / sizeof b->order[0]));
    pthread_mutex_lock(&b->lock);
    assert(b->next == b->last && b->busy == 0); /* none in flight */
    for (int i = 0; i < n; i++) { /* heaviest first (insertion sort) */
        int k = i;
        for (; k > 0 && jobs[b->order[k - 1]].weight < jobs[i].weight; k--)
            b->order[k] = b->order[k - 1];
        b->order[k] = i;
        jobs[i].status = AS_OK;
    }
    b->jobs = jobs;
    b->njobs = b->last = n;
    b->next = 0;
    if (n > 0)
        start_workers(b);
    pthread_cond_broadcast(&b->work);
    pthread_mutex_unlock(&b->lock);
}

as_status as__builder_wait(as_builder *b)
{
    pthread_mutex_lock(&b->lock);
    /* build here what the idle workers will not take; the heaviest queued
     * jobs are left to them */
    while (b->next < b->last || b->busy > 0) {
        if (b->last - b->next > b->idle) {
            as_build_job *j = take_lightest(b);
            pthread_mutex_unlock(&b->lock);
            run_job(b, j, 0);
            pthread_mutex_lock(&b->lock);
        } else {
            pthread_cond_wait(&b->done, &b->lock);
        }
    }
    as_build_job *jobs = b->jobs;
    int n = b->njobs;
    b->jobs = NULL;
    b->njobs = b->next = b->last = 0;
    pthread_mutex_unlock(&b->lock);
    for (int i = 0; i < n; i++)
        if (jobs[i].status != AS_OK)
            return as__fail(jobs[i].status, "%s", jobs[i].message);
    return AS_OK;
}

int as__builder_worker_jobs(const as_builder *b)
{
    return b->attempted; /* read between frames: no worker is running */
}
