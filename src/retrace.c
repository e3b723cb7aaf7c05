/*
 * Uncertain pixels traced again in double, from f itself: the ray's part
 * inside the clip region and the tile's slabs is interpolated at d+1
 * Chebyshev points of each piece, and a piece whose interpolant misses f
 * at check points by more than a tolerance is halved (down to a limit)
 * before its first root is sought. docs/DESIGN.md ("Uncertain pixels").
 */
#include "internal.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Halvings of a piece at most (2^12 pieces per interval). */
#define RETRACE_DEPTH 12
/* Interpolation error allowed, relative to the piece's largest
 * coefficient. */
#define RETRACE_TOL 1e-9

size_t as__retrace_work_size(const as_equation *eq)
{
    int n = eq->poly.deg + 3; /* d+1 nodes and two check points */
    return 4 * (size_t)n + as__program_work_size(&eq->prog);
}

typedef struct ray_ctx {
    const as_equation *eq;
    double n[3], dir[3];
    double *work;
    as_root_opts ro;
} ray_ctx;

/* Bernstein coefficients of f on the ray's piece [a, b] (global w); the
 * return value is the interpolation error at two check points relative
 * to the largest coefficient. */
static double piece_coeffs(ray_ctx *R, double a, double b, double *c)
{
    int d = R->eq->poly.deg, n = d + 1, m = n + 2;
    const as_colloc *col = as_colloc_get(d);
    double *x = R->work, *y = x + m, *z = y + m, *v = z + m, *pw = v + m;
    double t[AS_MAX_DEGREE + 3];
    memcpy(t, col->t, (size_t)n * sizeof *t);
    t[n] = 0.25 * (col->t[0] + col->t[1]); /* off the nodes */
    t[n + 1] = 0.5 * (col->t[d / 2] + col->t[d / 2 + 1]);
    for (int r = 0; r < m; r++) {
        double w = a + t[r] * (b - a);
        x[r] = R->n[0] + w * R->dir[0];
        y[r] = R->n[1] + w * R->dir[1];
        z[r] = R->n[2] + w * R->dir[2];
    }
    as__equation_eval_points(R->eq, m, x, y, z, pw, v);
    double cmax = 0;
    for (int k = 0; k < n; k++) {
        double s = 0;
        for (int r = 0; r < n; r++)
            s += col->inv[k * n + r] * v[r];
        c[k] = s;
        cmax = fmax(cmax, fabs(s));
    }
    double e = 0;
    for (int r = n; r < m; r++)
        e = fmax(e, fabs(as_bern_eval(d, c, t[r]) - v[r]));
    if (!isfinite(e) || !isfinite(cmax))
        return INFINITY;
    return cmax > 0 ? e / cmax : 0;
}

/* First root in [a, b] (global w), or -1; halves pieces the interpolant
 * cannot follow. */
static double trace_piece(ray_ctx *R, double a, double b, int depth)
{
    int d = R->eq->poly.deg;
    double c[AS_MAX_DEGREE + 1], t;
    double err = piece_coeffs(R, a, b, c);
    if (err > RETRACE_TOL && depth < RETRACE_DEPTH) {
        double m = 0.5 * (a + b), w = trace_piece(R, a, m, depth + 1);
        return w >= 0 ? w : trace_piece(R, m, b, depth + 1);
    }
    if (as_root_first(d, c, &R->ro, &t, NULL) == AS_ROOT_NONE)
        return -1;
    return a + t * (b - a);
}

/* f's gradient at x, by whichever is cheaper: the program differentiated
 * forward, or the expanded gradient (three dense polynomials of degree
 * d-1, 2 multiply-adds a term). The two agree to rounding. */
static void ray_gradient(const as_equation *eq, const double x[3],
                         double *work, double g[3])
{
    int d = eq->poly.deg;
    size_t terms = (size_t)d * (d + 1) * (d + 2) / 6;
    if (as__program_gradient_cost(&eq->prog) < 6 * terms) {
        double fg[4];
        as__program_gradient(&eq->prog, x, work, fg);
        memcpy(g, fg + 1, 3 * sizeof *g);
        return;
    }
    for (int i = 0; i < 3; i++) /* without f itself */
        g[i] = as__poly_eval(&eq->grad[i], x[0], x[1], x[2]);
}

double as__retrace_ray(const as_equation *eq, const as_frustum *fr,
                       const as_clip *clip, double px, double py, int nint,
                       const double *wa, const double *wb, double *work,
                       double normal[3])
{
    ray_ctx R = {.eq = eq, .work = work, .ro = {.tol = 1e-12}};
    double f[3], a, b;
    as_frustum_ray(fr, px, py, R.n, f);
    for (int i = 0; i < 3; i++)
        R.dir[i] = f[i] - R.n[i];
    if (!as_clip_interval(clip, R.n, f, &a, &b))
        return -1;
    double w = -1;
    for (int k = 0; k < nint && w < 0; k++) {
        double lo = fmax(a, wa[k]), hi = fmin(b, wb[k]);
        if (hi > lo)
            w = trace_piece(&R, lo, hi, 0);
    }
    if (w < 0)
        return -1;
    double x[3];
    for (int i = 0; i < 3; i++)
        x[i] = R.n[i] + w * R.dir[i];
    ray_gradient(eq, x, work, normal);
    if (as__normalize(normal) == 0)
        for (int i = 0; i < 3; i++) /* singular point: face the viewer */
            normal[i] = -fr->forward[i];
    return w;
}

/* Pixel (p, q)'s patch: its tile's live slabs as the intervals. */
static void retrace_one(const as_plan *pl, const as_equation *eq,
                        const as_frustum *fr, const as_clip *clip,
                        const as_style *style, uint32_t pix, double *work,
                        uint32_t out[4])
{
    int p = (int)(pix & 0xffffu), q = (int)(pix >> 16);
    int first = pl->tile_slot[(q / pl->th) * pl->tx + p / pl->tw];
    double wa[AS_PLAN_MAX_SLABS], wb[AS_PLAN_MAX_SLABS], nrm[3];
    int ns = 0;
    for (int k = 0; k < pl->slabs && first >= 0; k++) {
        const float *sl = pl->slots + AS_PLAN_SLOT_FLOATS * (first + k);
        if (sl[4] < AS_SLAB_EMPTY_W0) {
            wa[ns] = sl[4];
            wb[ns++] = sl[5];
        }
    }
    double w = as__retrace_ray(eq, fr, clip, p, q, ns, wa, wb, work, nrm);
    float rgb[4] = {style->background[0], style->background[1],
                    style->background[2], style->background[3]};
    if (w >= 0) {
        double nn[3], ff[3], view[3];
        as_frustum_ray(fr, p, q, nn, ff);
        for (int i = 0; i < 3; i++)
            view[i] = nn[i] - ff[i];
        as__normalize(view);
        as__shade(style, fr, nrm, view, rgb);
        rgb[3] = 1;
    }
    float depth = (float)w;
    out[0] = pix;
    memcpy(&out[1], &depth, sizeof depth);
    out[2] = out[3] = 0;
    for (int i = 0; i < 4; i++)
        out[2] |= (uint32_t)lrintf(255 * fminf(1, fmaxf(0, rgb[i])))
                  << (8 * i);
}

/* One worker's share of the list: pixels first, first + stride, ... */
typedef struct retrace_job {
    const as_plan *pl;
    const as_equation *eq;
    const as_frustum *fr;
    const as_clip *clip;
    const as_style *style;
    const uint32_t *pixels;
    uint32_t *patches;
    size_t n, first, stride;
    double *work;
} retrace_job;

static void *retrace_worker(void *arg)
{
    retrace_job *j = arg;
    for (size_t i = j->first; i < j->n; i += j->stride)
        retrace_one(j->pl, j->eq, j->fr, j->clip, j->style, j->pixels[i],
                    j->work, j->patches + 4 * i);
    return NULL;
}

/* Workers for n pixels: one per online CPU (at most RETRACE_THREADS), but
 * none idle for want of work (a pixel costs 10-30 us, a thread ~50 us). */
#define RETRACE_THREADS 64
#define RETRACE_PIXELS_PER_THREAD 64
static int retrace_threads(size_t n)
{
    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    size_t t = cpus > 0 ? (size_t)cpus : 1;
    if (t > RETRACE_THREADS)
        t = RETRACE_THREADS;
    if (t > n / RETRACE_PIXELS_PER_THREAD)
        t = n / RETRACE_PIXELS_PER_THREAD;
    return t > 0 ? (int)t : 1;
}

as_status as__retrace_pixels(const as_plan *pl, const as_equation *eq,
                             const as_frustum *fr, const as_clip *clip,
                             const as_style *style, size_t n,
                             const uint32_t *pixels, uint32_t *patches)
{
    int nt = retrace_threads(n);
    size_t ws = as__retrace_work_size(eq);
    double *work = malloc((size_t)nt * ws * sizeof *work);
    if (!work)
        return as__fail(AS_ERR_NOMEM, "out of memory");
    (void)as_colloc_get(eq->poly.deg); /* built here, not in the workers */
    retrace_job job[RETRACE_THREADS];
    pthread_t th[RETRACE_THREADS];
    int running[RETRACE_THREADS] = {0};
    for (int t = 0; t < nt; t++)
        job[t] = (retrace_job){pl, eq, fr, clip, style, pixels, patches,
                               n, (size_t)t, (size_t)nt, work + t * ws};
    /* Worker 0, and any whose thread could not start, run here: a failed
     * start costs only time. */
    for (int t = 1; t < nt; t++)
        running[t] = pthread_create(&th[t], NULL, retrace_worker,
                                    &job[t]) == 0;
    for (int t = 0; t < nt; t++)
        if (!running[t])
            retrace_worker(&job[t]);
    for (int t = 1; t < nt; t++)
        if (running[t])
            pthread_join(th[t], NULL);
    free(work);
    return AS_OK;
}
