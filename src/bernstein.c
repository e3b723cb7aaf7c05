/* Univariate Bernstein toolkit and the Chebyshev collocation matrices. */
#include "internal.h"

#include <assert.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <string.h>

double as_bern_eval(int d, const double *c, double t)
{
    assert(d >= 0 && d <= AS_MAX_DEGREE);
    double b[AS_MAX_DEGREE + 1], s = 1 - t;
    memcpy(b, c, (size_t)(d + 1) * sizeof *b);
    for (int r = 1; r <= d; r++)
        for (int i = 0; i <= d - r; i++)
            b[i] = s * b[i] + t * b[i + 1];
    return b[0];
}

void as_bern_basis(int d, double t, double *out)
{
    double s = 1 - t;
    out[0] = 1;
    for (int k = 1; k <= d; k++) {
        out[k] = t * out[k - 1];
        for (int i = k - 1; i >= 1; i--)
            out[i] = s * out[i] + t * out[i - 1];
        out[0] *= s;
    }
}

void as_bern_subdivide(int d, const double *c, double t, double *left,
                       double *right)
{
    assert(d >= 0 && d <= AS_MAX_DEGREE);
    double b[AS_MAX_DEGREE + 1], s = 1 - t;
    memcpy(b, c, (size_t)(d + 1) * sizeof *b);
    for (int r = 0; r <= d; r++) {
        if (left)
            left[r] = b[0];
        if (right)
            right[d - r] = b[d - r];
        for (int i = 0; i < d - r; i++)
            b[i] = s * b[i] + t * b[i + 1];
    }
}

void as_bern_restrict(int d, const double *c, double a, double b,
                      double *out)
{
    assert(b > 0 && a < b);
    double tmp[AS_MAX_DEGREE + 1];
    as_bern_subdivide(d, c, b, tmp, NULL);   /* [0, b]            */
    as_bern_subdivide(d, tmp, a / b, NULL, out); /* [a, b] of that */
}

void as_bern_derivative(int d, const double *c, double *out)
{
    for (int i = 0; i < d; i++)
        out[i] = d * (c[i + 1] - c[i]);
}

void as_bern_elevate(int d, const double *c, double *out)
{
    out[0] = c[0];
    for (int i = 1; i <= d; i++) {
        double a = (double)i / (d + 1);
        out[i] = a * c[i - 1] + (1 - a) * c[i];
    }
    out[d + 1] = c[d];
}

void as_cheb_points(int d, double *out)
{
    for (int p = 0; p <= d; p++)
        out[p] = 0.5 * (1 - cos((2 * p + 1) * M_PI / (2 * d + 2)));
}

void as_colloc_matrix(int d, const double *t, double *out)
{
    for (int p = 0; p <= d; p++)
        as_bern_basis(d, t[p], out + p * (d + 1));
}

/* Gauss-Jordan elimination with partial pivoting on [A | I], in long
 * double (extended precision on x86), rounded once to double: for the
 * collocation matrix of degree 32 (cond 1e9) this keeps the residual of
 * Omega * inv near double rounding. */
as_status as_mat_inverse(int n, const double *a, long double *work,
                         double *out)
{
    int w = 2 * n;
    for (int r = 0; r < n; r++)
        for (int c = 0; c < w; c++)
            work[r * w + c] = c < n ? a[r * n + c] : (c - n == r);
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int r = col + 1; r < n; r++)
            if (fabsl(work[r * w + col]) > fabsl(work[piv * w + col]))
                piv = r;
        long double pv = work[piv * w + col];
        if (pv == 0 || !isfinite(pv))
            return as__fail(AS_ERR_NUMERIC, "singular %dx%d matrix", n, n);
        if (piv != col)
            for (int c = 0; c < w; c++) {
                long double t = work[col * w + c];
                work[col * w + c] = work[piv * w + c];
                work[piv * w + c] = t;
            }
        for (int c = 0; c < w; c++)
            work[col * w + c] /= pv;
        for (int r = 0; r < n; r++) {
            long double f = work[r * w + col];
            if (r == col || f == 0)
                continue;
            for (int c = 0; c < w; c++)
                work[r * w + c] -= f * work[col * w + c];
        }
    }
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++)
            out[r * n + c] = (double)work[r * w + n + c];
    return AS_OK;
}

double as_mat_norm_inf(int n, const double *a)
{
    double m = 0;
    for (int r = 0; r < n; r++) {
        double s = 0;
        for (int c = 0; c < n; c++)
            s += fabs(a[r * n + c]);
        m = fmax(m, s);
    }
    return m;
}

/* ---- the per-degree cache ---- */

static as_colloc colloc_table[AS_MAX_DEGREE + 1];
/* Each degree's table is built on first use (all 32 at once cost more
 * than a small frame's whole set-up); the lock guards the build and its
 * scratch, the flag lets later calls skip the lock. */
static pthread_mutex_t colloc_lock = PTHREAD_MUTEX_INITIALIZER;
static atomic_int colloc_ready[AS_MAX_DEGREE + 1];

static void colloc_build(int d)
{
    enum { N = AS_MAX_DEGREE + 1 };
    static double omega[N * N];
    static long double work[2 * N * N];
    as_colloc *c = &colloc_table[d];
    int n = d + 1;
    c->degree = d;
    as_cheb_points(d, c->t);
    as_colloc_matrix(d, c->t, omega);
    /* Chebyshev collocation matrices are nonsingular for every degree. */
    as_status st = as_mat_inverse(n, omega, work, c->inv);
    assert(st == AS_OK);
    (void)st;
    c->cond = as_mat_norm_inf(n, omega) * as_mat_norm_inf(n, c->inv);
}

const as_colloc *as_colloc_get(int d)
{
    if (d < 1 || d > AS_MAX_DEGREE)
        return NULL;
    if (!atomic_load_explicit(&colloc_ready[d], memory_order_acquire)) {
        pthread_mutex_lock(&colloc_lock);
        if (!atomic_load_explicit(&colloc_ready[d], memory_order_relaxed)) {
            colloc_build(d);
            atomic_store_explicit(&colloc_ready[d], 1, memory_order_release);
        }
        pthread_mutex_unlock(&colloc_lock);
    }
    return &colloc_table[d];
}
