/*
 * A small thread pool for the CPU side of a frame (the octree, the
 * tiles' slabs, the double re-trace): the calling thread and the pool's
 * own threads take chunks of a loop's items from a shared counter until
 * none are left. Which thread runs which chunk varies from run to run, so
 * a loop's body writes only its own items' results (and per-worker
 * scratch): the outcome is then the same for any thread count.
 *
 * The pool's threads sleep on a condition variable between runs. A run
 * waits at its end only for the threads that joined it: one that wakes
 * after the items are gone finds the run closed and sleeps again, so a
 * descheduled thread on a busy machine never holds up a frame.
 * docs/DESIGN.md ("The CPU side on all cores").
 */
#include "internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <unistd.h>

struct as__pool {
    pthread_mutex_t mu;
    pthread_cond_t wake, idle;
    pthread_t th[AS_MAX_THREADS];
    int nthreads;          /* workers, the calling thread included       */
    int started;           /* pool threads running (nthreads - 1)        */
    unsigned long gen;     /* runs so far                                */
    int open;              /* the current run still takes workers        */
    int busy;              /* pool threads inside the current run        */
    int quit;
    as__pool_loop loop;    /* the current run's loop                     */
    atomic_size_t next;    /* its next unclaimed item                    */
};

int as__threads_resolve(int asked)
{
    if (asked > 0)
        return AS_MIN(asked, AS_MAX_THREADS);
    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    return cpus > 1 ? (int)AS_MIN(cpus, AS_DEFAULT_MAX_THREADS) : 1;
}

/* Chunks of the loop until none are left, then its finish. */
static void run_chunks(as__pool *p, const as__pool_loop *l, int worker)
{
    size_t chunk = l->chunk > 0 ? l->chunk : 1;
    for (;;) {
        size_t b = atomic_fetch_add(&p->next, chunk);
        if (b >= l->n)
            break;
        l->body(l->arg, worker, b, AS_MIN(l->n, b + chunk));
    }
    if (l->finish)
        l->finish(l->arg, worker);
}

typedef struct worker_arg {
    as__pool *pool;
    int index;
} worker_arg;

static void *worker_main(void *arg)
{
    as__pool *p = ((worker_arg *)arg)->pool;
    int index = ((worker_arg *)arg)->index;
    free(arg);
    unsigned long seen = 0;
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (!p->quit && (p->gen == seen || !p->open))
            pthread_cond_wait(&p->wake, &p->mu);
        if (p->quit)
            break;
        seen = p->gen;
        p->busy++;
        as__pool_loop l = p->loop;
        pthread_mutex_unlock(&p->mu);
        run_chunks(p, &l, index);
        pthread_mutex_lock(&p->mu);
        if (--p->busy == 0)
            pthread_cond_signal(&p->idle);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

as__pool *as__pool_create(int threads)
{
    threads = AS_MAX(1, AS_MIN(threads, AS_MAX_THREADS));
    if (threads == 1)
        return NULL;
    as__pool *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->wake, NULL);
    pthread_cond_init(&p->idle, NULL);
    atomic_init(&p->next, 0);
    /* A thread that cannot start only leaves the pool smaller. */
    while (p->started < threads - 1) {
        worker_arg *a = malloc(sizeof *a);
        if (a)
            *a = (worker_arg){p, p->started + 1};
        if (!a || pthread_create(&p->th[p->started], NULL, worker_main, a)) {
            free(a);
            break;
        }
        p->started++;
    }
    p->nthreads = p->started + 1;
    if (p->started == 0) {
        as__pool_destroy(p);
        return NULL;
    }
    return p;
}

void as__pool_destroy(as__pool *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&p->mu);
    p->quit = 1;
    pthread_cond_broadcast(&p->wake);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->started; i++)
        pthread_join(p->th[i], NULL);
    pthread_cond_destroy(&p->idle);
    pthread_cond_destroy(&p->wake);
    pthread_mutex_destroy(&p->mu);
    free(p);
}

int as__pool_threads(const as__pool *p)
{
    return p ? p->nthreads : 1;
}

void as__pool_run(as__pool *p, const as__pool_loop *l)
{
    if (l->n == 0)
        return;
    if (!p) {
        l->body(l->arg, 0, 0, l->n);
        if (l->finish)
            l->finish(l->arg, 0);
        return;
    }
    pthread_mutex_lock(&p->mu);
    p->loop = *l;
    atomic_store(&p->next, 0);
    p->gen++;
    p->open = 1;
    pthread_cond_broadcast(&p->wake);
    pthread_mutex_unlock(&p->mu);
    run_chunks(p, l, 0);
    pthread_mutex_lock(&p->mu);
    p->open = 0; /* a thread that wakes from here on sits this run out */
    while (p->busy > 0)
        pthread_cond_wait(&p->idle, &p->mu);
    pthread_mutex_unlock(&p->mu);
}
