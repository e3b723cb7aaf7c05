/*
 * Root isolation in ball arithmetic, shared by the certified renderer
 * (exact.c) and the ball fall-back of the re-trace (exact_ray.c): the
 * first root in [0, 1] of a polynomial given by ball coefficients, with
 * the proof described at the top of exact.c (Bernstein sign counts,
 * halving, bisection on certified signs).
 */
#include "exact.h"

#include <arb_poly.h>
#include <math.h>

/* Most subintervals one ray may visit before it is called ambiguous. */
#define MAX_NODES 20000
/* Deepest bisection: 2^-MAX_LEVEL is below any tolerance accepted. */
#define MAX_LEVEL 64

/* C(i,k)/C(d,k): monomial on [0,1] to Bernstein. */
static void bern_matrix(as__isolator *I, slong prec)
{
    int n = I->d + 1;
    I->bern = _arb_vec_init((slong)n * n);
    fmpq_t q;
    fmpz_t a, b;
    fmpq_init(q);
    fmpz_init(a);
    fmpz_init(b);
    for (int i = 0; i < n; i++)
        for (int k = 0; k <= i; k++) {
            fmpz_bin_uiui(a, (ulong)i, (ulong)k);
            fmpz_bin_uiui(b, (ulong)I->d, (ulong)k);
            fmpq_set_fmpz_frac(q, a, b);
            arb_set_fmpq(I->bern + (slong)i * n + k, q, prec);
        }
    fmpq_clear(q);
    fmpz_clear(a);
    fmpz_clear(b);
}

void as__iso_init(as__isolator *I, int d, slong bern_prec)
{
    int n = d + 1;
    I->d = d;
    I->q = _arb_vec_init(n);
    I->B = _arb_vec_init(n);
    I->lvl = _arb_vec_init((slong)2 * (MAX_LEVEL + 2) * n);
    I->tmp = _arb_vec_init(n);
    arb_init(I->x);
    arb_init(I->y);
    bern_matrix(I, bern_prec);
}

void as__iso_clear(as__isolator *I)
{
    int n = I->d + 1;
    _arb_vec_clear(I->q, n);
    _arb_vec_clear(I->B, n);
    _arb_vec_clear(I->lvl, (slong)2 * (MAX_LEVEL + 2) * n);
    _arb_vec_clear(I->tmp, n);
    _arb_vec_clear(I->bern, (slong)n * n);
    arb_clear(I->x);
    arb_clear(I->y);
}

/* Sign of a ball: +1, -1, or 0 when it contains zero. */
static int ball_sign(const arb_t x)
{
    return arb_is_positive(x) ? 1 : arb_is_negative(x) ? -1 : 0;
}

/* Sign of q at t. */
static int sign_at(as__isolator *I, double t, slong prec)
{
    arb_set_d(I->x, t);
    _arb_poly_evaluate(I->y, I->q, I->d + 1, I->x, prec);
    return ball_sign(I->y);
}

/* Exactly one root in (lo, hi) with sign(q(lo)) = slo: bisect on signs. */
static void refine(as__isolator *I, double lo, double hi, int slo,
                   double tol_t, slong prec, as__iso_result *r)
{
    while (hi - lo > tol_t) {
        double mid = 0.5 * (lo + hi);
        int s = sign_at(I, mid, prec);
        if (s == 0) { /* within the ball of the root: bracket it closely */
            double a = fmax(lo, mid - 0.5 * tol_t), b = fmin(hi, mid +
                                                               0.5 * tol_t);
            int sa = a == lo ? slo : sign_at(I, a, prec);
            int sb = b == hi ? -slo : sign_at(I, b, prec);
            if (sa == slo && sb == -slo) {
                lo = a;
                hi = b;
                break;
            }
            *r = (as__iso_result){AS_EXACT_AMBIGUOUS, lo, hi};
            return;
        }
        if (s == slo)
            lo = mid;
        else
            hi = mid;
    }
    *r = (as__iso_result){AS_EXACT_HIT, lo, hi};
}

/* Halves of the Bernstein coefficients B (degree d) at 1/2. */
static void split_half(int d, arb_srcptr B, arb_ptr left, arb_ptr right,
                       arb_ptr tmp, slong prec)
{
    _arb_vec_set(tmp, B, d + 1);
    for (int r = 0; r <= d; r++) {
        arb_set(left + r, tmp);
        arb_set(right + d - r, tmp + d - r);
        for (int i = 0; i < d - r; i++) {
            arb_add(tmp + i, tmp + i, tmp + i + 1, prec);
            arb_mul_2exp_si(tmp + i, tmp + i, -1);
        }
    }
}

/* The tiny interval [t0, t1] is not excluded and all before it is. */
static void tiny(as__isolator *I, arb_srcptr B, double t0, double t1,
                 double tol_t, slong prec, as__iso_result *r)
{
    int d = I->d, s0 = ball_sign(B), s1 = ball_sign(B + d);
    if (s0 != 0 && s1 == -s0) {
        *r = (as__iso_result){AS_EXACT_HIT, t0, t1};
        return;
    }
    double t2 = fmin(1, t0 + tol_t);
    if (s0 != 0 && t2 > t1 && sign_at(I, t2, prec) == -s0) {
        *r = (as__iso_result){AS_EXACT_HIT, t0, t2};
        return;
    }
    *r = (as__iso_result){AS_EXACT_AMBIGUOUS, t0, t1};
}

/* First root in [t0, t1] from Bernstein coefficients B at level lv;
 * 0 if certainly none, 1 with r filled. */
static int first_root(as__isolator *I, arb_srcptr B, int lv, double t0,
                      double t1, double tol_t, slong prec, as__iso_result *r)
{
    int d = I->d, n = d + 1, pos = 1, neg = 1, known = 1, var = 0, last = 0;
    for (int i = 0; i <= d; i++) {
        int s = ball_sign(B + i);
        pos &= s > 0;
        neg &= s < 0;
        known &= s != 0;
        if (s && last && s != last)
            var++;
        if (s)
            last = s;
    }
    if (pos || neg)
        return 0;
    if (known && var == 1) {
        refine(I, t0, t1, ball_sign(B), tol_t, prec, r);
        return 1;
    }
    if (t1 - t0 <= tol_t) {
        tiny(I, B, t0, t1, tol_t, prec, r);
        return 1;
    }
    if (lv >= MAX_LEVEL || ++I->nodes > MAX_NODES) { /* too costly to say */
        *r = (as__iso_result){AS_EXACT_AMBIGUOUS, t0, t1};
        return 1;
    }
    arb_ptr left = I->lvl + (slong)2 * lv * n, right = left + n;
    split_half(d, B, left, right, I->tmp, prec);
    double tm = 0.5 * (t0 + t1);
    if (first_root(I, left, lv + 1, t0, tm, tol_t, prec, r))
        return 1;
    return first_root(I, right, lv + 1, tm, t1, tol_t, prec, r);
}

void as__iso_solve(as__isolator *I, double tol_t, slong prec,
                   as__iso_result *r)
{
    int n = I->d + 1;
    for (int i = 0; i < n; i++)
        arb_dot(I->B + i, NULL, 0, I->bern + (slong)i * n, 1, I->q, 1,
                i + 1, prec);
    I->nodes = 0;
    if (!first_root(I, I->B, 0, 0, 1, tol_t, prec, r))
        *r = (as__iso_result){AS_EXACT_MISS, 0, 0};
}
