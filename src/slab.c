/*
 * One depth slab's view frustum form, interpolated from f over the slab's
 * own domain (not subdivided from a tile-wide form, which would keep the
 * tile's absolute error), scaled to max |g| = 1, with an a-posteriori
 * estimate of its interpolation error and the scale of its coefficients
 * where they change sign. docs/DESIGN.md ("Per-slab precision") gives the
 * rule built on them and its measurements.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <string.h>

void as__slab_map(const as_frustum *fr, const as_tile *t, double wa,
                  double wb, as_trilinear *L)
{
    as_tile s = *t;
    s.w0 = wa;
    s.w1 = wb;
    as__tile_map(fr, &s, L);
}

/* Points off the Chebyshev grid where the interpolant is checked against
 * f: four (u, v) columns, four depths each. */
static const double check_uv[4][2] = {
    {0.13, 0.29}, {0.61, 0.17}, {0.37, 0.83}, {0.89, 0.55}};
static const double check_w[4] = {0.07, 0.41, 0.66, 0.95};

/* max |scale f - g| at the check points. */
static double check_error(const as_equation *eq, const as_trilinear *L,
                          const double *g, double scale, double *work)
{
    int d = eq->poly.deg;
    double x[16], y[16], z[16], fv[16], gv[16];
    for (int c = 0; c < 4; c++) {
        double ray[AS_MAX_DEGREE + 1];
        as_vff_ray(d, g, check_uv[c][0], check_uv[c][1], ray);
        for (int k = 0; k < 4; k++) {
            double p[3];
            as_trilinear_eval(L, check_uv[c][0], check_uv[c][1], check_w[k],
                              p);
            x[4 * c + k] = p[0];
            y[4 * c + k] = p[1];
            z[4 * c + k] = p[2];
            gv[4 * c + k] = as_bern_eval(d, ray, check_w[k]);
        }
    }
    as__equation_eval_points(eq, 16, x, y, z, work, fv);
    double e = 0;
    for (int i = 0; i < 16; i++)
        e = fmax(e, fabs(scale * fv[i] - gv[i]));
    return isfinite(e) ? e : INFINITY;
}

/* The coefficients' scale where rays cross zero: the smallest, over the
 * sign changes along w of the rows g_ij., of the larger neighbour. With
 * no such change, the smallest row maximum. */
static double zero_scale(int d, const double *g)
{
    int n = d + 1;
    double zs = INFINITY, rowmin = INFINITY;
    for (int ij = 0; ij < n * n; ij++) {
        const double *r = g + (size_t)ij * n;
        double m = 0;
        for (int k = 0; k < n; k++) {
            m = fmax(m, fabs(r[k]));
            if (k < d && (r[k] <= 0) != (r[k + 1] <= 0))
                zs = fmin(zs, fmax(fabs(r[k]), fabs(r[k + 1])));
        }
        rowmin = fmin(rowmin, m);
    }
    return isfinite(zs) ? zs : rowmin;
}

/* e's zero scale and liveness from the scaled coefficients g and e->err. */
static void classify(int d, const double *g, as_slab_est *e)
{
    size_t n3 = (size_t)(d + 1) * (d + 1) * (d + 1);
    e->zscale = zero_scale(d, g);
    /* g is a convex combination of its coefficients: all of one sign
     * beyond the interpolation's error, and the slab holds no root. */
    double margin = fmax(1e-9, 2 * e->err);
    int pos = 0, neg = 0;
    for (size_t k = 0; k < n3; k++) {
        pos |= g[k] > -margin;
        neg |= g[k] < margin;
    }
    e->live = pos && neg;
}

static double max_abs(size_t n, const double *g)
{
    double m = 0;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(g[k]));
    return m;
}

as_status as__slab_vff(const as_equation *eq, const as_trilinear *L,
                       double *work, double *g, as_slab_est *e)
{
    int d = eq->poly.deg, n = d + 1;
    size_t n3 = (size_t)n * n * n;
    as_status st = as_vff_compute(eq, L, work, g);
    if (st != AS_OK)
        return st;
    double m = max_abs(n3, g);
    memset(e, 0, sizeof *e);
    e->gmax = m;
    if (!(m > 0) || !isfinite(m)) {
        e->err = isfinite(m) ? 0 : INFINITY;
        e->zscale = 1;
        return AS_OK;
    }
    double s = 1.0 / m;
    for (size_t k = 0; k < n3; k++)
        g[k] *= s;
    e->err = check_error(eq, L, g, s, work);
    classify(d, g, e);
    return AS_OK;
}

void as__slab_half(int d, const double *g, const as_slab_est *e, int back,
                   double *out, as_slab_est *eo)
{
    int n = d + 1;
    size_t n3 = (size_t)n * n * n;
    for (int ij = 0; ij < n * n; ij++) {
        double l[AS_MAX_DEGREE + 1], r[AS_MAX_DEGREE + 1];
        as_bern_subdivide(d, g + (size_t)ij * n, 0.5, l, r);
        memcpy(out + (size_t)ij * n, back ? r : l, (size_t)n * sizeof *l);
    }
    /* the restriction's error is at most the whole slab's; halving adds
     * d roundings of an average, each within eps of max |g| = 1 */
    double m = max_abs(n3, out);
    *eo = (as_slab_est){.gmax = e->gmax * m, .zscale = 1};
    if (!(m > 0)) {
        eo->err = e->err;
        return;
    }
    for (size_t k = 0; k < n3; k++)
        out[k] /= m;
    eo->err = (e->err + (d + 1) * DBL_EPSILON) / m;
    classify(d, out, eo);
}
