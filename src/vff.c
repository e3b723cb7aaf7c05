/*
 * The view frustum form: Bernstein coefficients of g = f o L on the unit
 * cube, by interpolation at a tensor grid of Chebyshev points, and the ray
 * coefficients c_k(u, v) = sum_ij g_ijk B_i(u) B_j(v).
 *
 * With Omega[p][i] = B_i(t_p), the values V = f(L(t_p, t_q, t_r)) satisfy
 * V = (Omega x Omega x Omega) g, so g is Omega^-1 applied along each of
 * the three axes in turn: three passes of (d+1)^4 multiply-adds instead of
 * a dense (d+1)^3 x (d+1)^3 solve.
 */
#include "internal.h"

#include <string.h>

size_t as_vff_work_size(const as_equation *eq)
{
    int d = AS_MAX(eq->poly.deg, 1);
    /* x, y, z, values, one transposition buffer, program stack */
    return 5 * as__cube(d) + as__program_work_size(&eq->prog);
}

/* out[c][x][y] = sum_k inv[c][k] in[x][y][k]: inv along the last axis,
 * which then becomes the first. Applying it three times applies inv along
 * every axis and restores the order. Four c at a time, one sum in each
 * lane of a vector (AVX2 where the CPU has it), each in the order of k
 * from 0 as one c at a time: the same bits, with four chains of additions
 * in flight instead of one. */
AS_AVX2_CLONES static void apply_last_axis_rotate(int n, const double *inv,
                                                  const double *in,
                                                  double *out)
{
    enum { NP = (AS_MAX_DEGREE + 1 + 3) / 4 * 4 };
    double invt[(AS_MAX_DEGREE + 1) * NP]; /* invt[k][c] = inv[c][k] */
    int np = (n + 3) / 4 * 4;
    for (int k = 0; k < n; k++)
        for (int c = 0; c < np; c++)
            invt[k * np + c] = c < n ? inv[(size_t)c * n + k] : 0;
    size_t nn = (size_t)n * n;
    for (int x = 0; x < n; x++)
        for (int y = 0; y < n; y++) {
            const double *row = in + ((size_t)x * n + y) * n;
            double *o = out + (size_t)x * n + y;
            for (int c = 0; c < n; c += 4) {
                as__v4d s = AS_V4_SPLAT(0.0);
                for (int k = 0; k < n; k++)
                    s += AS_V4_SPLAT(row[k]) * AS_V4(invt + k * np + c);
                for (int l = 0; l < 4 && c + l < n; l++)
                    o[(size_t)(c + l) * nn] = s[l];
            }
        }
}

as_status as_vff_compute(const as_equation *eq, const as_trilinear *L,
                         double *work, double *g)
{
    int d = eq->poly.deg;
    if (d < 1)
        return as__fail(AS_ERR_ARG, "the view frustum form needs degree >= 1 "
                        "(the equation is constant)");
    const as_colloc *col = as_colloc_get(d);
    if (!col)
        return as__fail(AS_ERR_LIMIT, "degree %d exceeds the limit %d", d,
                        AS_MAX_DEGREE);
    int n = d + 1;
    size_t n3 = as__cube(d);
    double *x = work, *y = x + n3, *z = y + n3, *val = z + n3,
           *tmp = val + n3, *pwork = tmp + n3;
    /* Grid points, index (p*n + q)*n + r for (t_p, t_q, t_r). */
    for (int p = 0; p < n; p++)
        for (int q = 0; q < n; q++) {
            double lo[3], hi[3];
            as_trilinear_eval(L, col->t[p], col->t[q], 0, lo);
            as_trilinear_eval(L, col->t[p], col->t[q], 1, hi);
            for (int r = 0; r < n; r++) {
                size_t idx = ((size_t)p * n + q) * n + r;
                double w = col->t[r];
                x[idx] = lo[0] + w * (hi[0] - lo[0]);
                y[idx] = lo[1] + w * (hi[1] - lo[1]);
                z[idx] = lo[2] + w * (hi[2] - lo[2]);
            }
        }
    as__equation_eval_points(eq, (int)n3, x, y, z, pwork, val);
    /* [p][q][r] -> [k][p][q] -> [j][k][p] -> [i][j][k] */
    apply_last_axis_rotate(n, col->inv, val, tmp);
    apply_last_axis_rotate(n, col->inv, tmp, val);
    apply_last_axis_rotate(n, col->inv, val, g);
    return AS_OK;
}

void as_vff_ray(int d, const double *g, double u, double v, double *c)
{
    double bu[AS_MAX_DEGREE + 1], bv[AS_MAX_DEGREE + 1];
    int n = d + 1;
    as_bern_basis(d, u, bu);
    as_bern_basis(d, v, bv);
    memset(c, 0, (size_t)n * sizeof *c);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = bu[i] * bv[j];
            const double *gij = g + ((size_t)i * n + j) * n;
            for (int k = 0; k < n; k++)
                c[k] += s * gij[k];
        }
}

void as_vff_rays(int d, const double *g, int np, const double *M, int nq,
                 const double *N, double *work, double *out)
{
    int n = d + 1;
    size_t n2 = (size_t)n * n;
    /* H[p][j][k] = sum_i M[p][i] g[i][j][k] */
    for (int p = 0; p < np; p++) {
        double *h = work + (size_t)p * n2;
        memset(h, 0, n2 * sizeof *h);
        for (int i = 0; i < n; i++) {
            double m = M[(size_t)p * n + i];
            const double *gi = g + (size_t)i * n2;
            for (size_t jk = 0; jk < n2; jk++)
                h[jk] += m * gi[jk];
        }
    }
    /* out[q][p][k] = sum_j N[q][j] H[p][j][k] */
    for (int q = 0; q < nq; q++)
        for (int p = 0; p < np; p++) {
            double *o = out + ((size_t)q * np + p) * n;
            const double *h = work + (size_t)p * n2;
            memset(o, 0, (size_t)n * sizeof *o);
            for (int j = 0; j < n; j++) {
                double s = N[(size_t)q * n + j];
                for (int k = 0; k < n; k++)
                    o[k] += s * h[(size_t)j * n + k];
            }
        }
}
