/* Trivariate polynomials in monomial form, dense by total degree. */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

as_status as__poly_alloc(as_poly *p, int deg)
{
    p->deg = deg;
    p->c = calloc(as__cube(deg), sizeof *p->c);
    if (!p->c)
        return as__fail(AS_ERR_NOMEM, "out of memory for a degree %d "
                        "polynomial", deg);
    return AS_OK;
}

void as__poly_free(as_poly *p)
{
    free(p->c);
    p->c = NULL;
    p->deg = 0;
}

as_status as__poly_const(as_poly *p, double v)
{
    as_status s = as__poly_alloc(p, 0);
    if (s == AS_OK)
        p->c[0] = v;
    return s;
}

as_status as__poly_var(as_poly *p, int axis)
{
    as_status s = as__poly_alloc(p, 1);
    if (s != AS_OK)
        return s;
    int e[3] = {0, 0, 0};
    e[axis] = 1;
    p->c[as__poly_index(1, e[0], e[1], e[2])] = 1.0;
    return AS_OK;
}

as_status as__poly_copy(as_poly *dst, const as_poly *src)
{
    as_status s = as__poly_alloc(dst, src->deg);
    if (s == AS_OK)
        memcpy(dst->c, src->c, as__cube(src->deg) * sizeof *dst->c);
    return s;
}

as_status as__poly_add_to(as_poly *acc, double s, const as_poly *b)
{
    if (b->deg > acc->deg) {
        /* Re-lay acc out at b's degree first. */
        as_poly g;
        as_status st = as__poly_alloc(&g, b->deg);
        if (st != AS_OK)
            return st;
        for (int i = 0; i <= acc->deg; i++)
            for (int j = 0; i + j <= acc->deg; j++)
                for (int k = 0; i + j + k <= acc->deg; k++)
                    g.c[as__poly_index(b->deg, i, j, k)] =
                        acc->c[as__poly_index(acc->deg, i, j, k)];
        as__poly_free(acc);
        *acc = g;
    }
    for (int i = 0; i <= b->deg; i++)
        for (int j = 0; i + j <= b->deg; j++) {
            const double *cb = &b->c[as__poly_index(b->deg, i, j, 0)];
            double *ca = &acc->c[as__poly_index(acc->deg, i, j, 0)];
            for (int k = 0; i + j + k <= b->deg; k++)
                ca[k] += s * cb[k];
        }
    return AS_OK;
}

as_status as__poly_mul(const as_poly *a, const as_poly *b, as_poly *out)
{
    int d = a->deg + b->deg;
    as_status st = as__poly_alloc(out, d);
    if (st != AS_OK)
        return st;
    for (int i = 0; i <= a->deg; i++)
        for (int j = 0; i + j <= a->deg; j++)
            for (int k = 0; i + j + k <= a->deg; k++) {
                double ca = a->c[as__poly_index(a->deg, i, j, k)];
                if (ca == 0)
                    continue;
                for (int l = 0; l <= b->deg; l++)
                    for (int m = 0; l + m <= b->deg; m++) {
                        const double *cb =
                            &b->c[as__poly_index(b->deg, l, m, 0)];
                        double *co =
                            &out->c[as__poly_index(d, i + l, j + m, k)];
                        int nk = b->deg - l - m;
                        for (int n = 0; n <= nk; n++)
                            co[n] += ca * cb[n];
                    }
            }
    return AS_OK;
}

/* Only the coefficients i+j+k <= deg: the rest of the cube stays zero
 * (and a pass over a sixth of the cube is cheaper). */
void as__poly_scale(as_poly *p, double s)
{
    int d = p->deg;
    for (int i = 0; i <= d; i++)
        for (int j = 0; i + j <= d; j++) {
            double *c = &p->c[as__poly_index(d, i, j, 0)];
            for (int k = 0; i + j + k <= d; k++)
                c[k] *= s;
        }
}

as_status as__poly_pow(const as_poly *a, int n, as_poly *out)
{
    /* Square and multiply; `acc` and `sq` are always owned here. */
    as_poly acc, sq, tmp;
    as_status st = as__poly_const(&acc, 1.0);
    if (st != AS_OK)
        return st;
    st = as__poly_copy(&sq, a);
    if (st != AS_OK) {
        as__poly_free(&acc);
        return st;
    }
    while (n > 0) {
        if (n & 1) {
            st = as__poly_mul(&acc, &sq, &tmp);
            if (st != AS_OK)
                break;
            as__poly_free(&acc);
            acc = tmp;
        }
        n >>= 1;
        if (n > 0) {
            st = as__poly_mul(&sq, &sq, &tmp);
            if (st != AS_OK)
                break;
            as__poly_free(&sq);
            sq = tmp;
        }
    }
    as__poly_free(&sq);
    if (st != AS_OK) {
        as__poly_free(&acc);
        return st;
    }
    *out = acc;
    return AS_OK;
}

as_status as__poly_diff(const as_poly *a, int axis, as_poly *out)
{
    int d = a->deg > 0 ? a->deg - 1 : 0;
    as_status st = as__poly_alloc(out, d);
    if (st != AS_OK || a->deg == 0)
        return st;
    for (int i = 0; i <= a->deg; i++)
        for (int j = 0; i + j <= a->deg; j++)
            for (int k = 0; i + j + k <= a->deg; k++) {
                int e[3] = {i, j, k};
                if (e[axis] == 0)
                    continue;
                double c = a->c[as__poly_index(a->deg, i, j, k)] * e[axis];
                e[axis]--;
                out->c[as__poly_index(d, e[0], e[1], e[2])] = c;
            }
    return AS_OK;
}

as_status as__poly_trim(as_poly *p)
{
    int td = 0;
    for (int i = 0; i <= p->deg; i++)
        for (int j = 0; i + j <= p->deg; j++)
            for (int k = 0; i + j + k <= p->deg; k++)
                if (p->c[as__poly_index(p->deg, i, j, k)] != 0 &&
                    i + j + k > td)
                    td = i + j + k;
    if (td == p->deg)
        return AS_OK;
    as_poly q;
    as_status st = as__poly_alloc(&q, td);
    if (st != AS_OK)
        return st;
    for (int i = 0; i <= td; i++)
        for (int j = 0; i + j <= td; j++)
            for (int k = 0; i + j + k <= td; k++)
                q.c[as__poly_index(td, i, j, k)] =
                    p->c[as__poly_index(p->deg, i, j, k)];
    as__poly_free(p);
    *p = q;
    return AS_OK;
}

/* Nested Horner: sum_i x^i (sum_j y^j (sum_k z^k c_ijk)), on |c_ijk|
 * when `mag`. */
static double poly_horner(const as_poly *p, double x, double y, double z,
                          int mag)
{
    int d = p->deg;
    double fx = 0;
    for (int i = d; i >= 0; i--) {
        double fy = 0;
        for (int j = d - i; j >= 0; j--) {
            const double *c = &p->c[as__poly_index(d, i, j, 0)];
            double fz = 0;
            for (int k = d - i - j; k >= 0; k--)
                fz = fz * z + (mag ? fabs(c[k]) : c[k]);
            fy = fy * y + fz;
        }
        fx = fx * x + fy;
    }
    return fx;
}

double as__poly_eval(const as_poly *p, double x, double y, double z)
{
    return poly_horner(p, x, y, z, 0);
}

double as__poly_eval_abs(const as_poly *p, double x, double y, double z)
{
    return poly_horner(p, x, y, z, 1);
}

int as__poly_finite(const as_poly *p)
{
    int d = p->deg;
    for (int i = 0; i <= d; i++)
        for (int j = 0; i + j <= d; j++) {
            const double *c = &p->c[as__poly_index(d, i, j, 0)];
            for (int k = 0; i + j + k <= d; k++)
                if (!isfinite(c[k]))
                    return 0;
        }
    return 1;
}
