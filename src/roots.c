/*
 * Smallest root in [0,1] of a polynomial in Bernstein form (double).
 *
 * AS_ROOT_KNOT is the method of Moerken & Reimers (Math. Comp. 76, 2007):
 * view the polynomial as a spline with knots 0^(d+1) 1^(d+1), find the
 * first zero of its control polygon (control points at the Greville
 * abscissae), insert it as a knot, repeat. A spline whose control polygon
 * has no sign change on a knot interval has no zero there, so the first
 * sign change is never skipped; convergence to a simple root is quadratic.
 *
 * How fast: with a single knot per step the error after a step is about
 * the square of the error d-2 steps before (the blossom of the polygon
 * segment's coefficients has d-1 arguments from earlier steps), so the
 * error squares every d-1 steps; for cubics that is the seed's table.
 *
 * Near a root of multiplicity m (or a cluster of m roots closer than the
 * precision) the iterates crawl. The control polygon then shows m zeros
 * within a few steps' length of each other: that count is the
 * multiplicity estimate. The (m-1)-th derivative has a simple root there;
 * it is found on that neighbourhood and accepted if the polynomial itself
 * vanishes there to rounding. Otherwise the iteration goes on, so nothing
 * is given up: every iterate is still the first zero of a refined polygon.
 *
 * AS_ROOT_BEZIER emulates Bezier subdivision: split at the control
 * polygon's first zero (d knots at once), continue in the left piece if
 * its polygon changes sign, else in the right piece; right pieces set
 * aside are revisited if the left turns out to have no root.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

#define ITER_CAP 128
#define NCTRL (AS_MAX_DEGREE + 1 + ITER_CAP)

static int sign_of(double v)
{
    return (v > 0) - (v < 0);
}

/* First zero of the control polygon with points (xi[i], c[i]), i < n.
 * Returns 1 and sets *x and the width of its segment, or 0 if the polygon
 * has no zero. */
static int polygon_first_zero(int n, const double *c, const double *xi,
                              double *x, double *seg)
{
    *seg = 0;
    if (c[0] == 0) {
        *x = xi[0];
        return 1;
    }
    for (int i = 0; i + 1 < n; i++) {
        *seg = xi[i + 1] - xi[i];
        if (c[i + 1] == 0) {
            *x = xi[i + 1];
            return 1;
        }
        if (sign_of(c[i]) != sign_of(c[i + 1])) {
            double x0 = xi[i], x1 = xi[i + 1];
            double s = c[i] / (c[i] - c[i + 1]); /* in (0, 1) */
            *x = x0 + s * (x1 - x0);
            return 1;
        }
    }
    return 0;
}

/* Converged when the error still to go, estimated from the last two steps
 * as for a linearly converging sequence, is below tol: a slow crawl with
 * small steps does not count. */
static int converged(double x, double prev, double step, double tol)
{
    double d = fabs(x - prev);
    if (!(prev >= 0))
        return 0;
    double ratio = step != 0 ? fmin(d / fabs(step), 0.99) : 0;
    return d * (1 + ratio / (1 - ratio)) <= tol;
}

static double max_abs(int n, const double *c)
{
    double m = 0;
    for (int i = 0; i < n; i++)
        m = fmax(m, fabs(c[i]));
    return m;
}

typedef struct spline {
    int d, n;                 /* degree, number of control points */
    double t[NCTRL + AS_MAX_DEGREE + 1];
    double c[NCTRL];
    double xi[NCTRL];
} spline;

static void spline_from_bernstein(spline *s, int d, const double *c)
{
    s->d = d;
    s->n = d + 1;
    for (int i = 0; i <= d; i++) {
        s->t[i] = 0;
        s->t[d + 1 + i] = 1;
        s->c[i] = c[i];
    }
}

static void spline_greville(spline *s)
{
    int d = s->d;
    double sum = 0;
    for (int k = 1; k <= d; k++)
        sum += s->t[k];
    for (int i = 0; i < s->n; i++) {
        s->xi[i] = sum / d;
        sum += s->t[i + d + 1] - s->t[i + 1];
    }
}

/* Boehm's algorithm: insert knot x, t[d] <= x < t[n]. */
static void spline_insert(spline *s, double x)
{
    int d = s->d, n = s->n, mu = d;
    while (mu + 1 < n && s->t[mu + 1] <= x)
        mu++;
    double c[NCTRL];
    memcpy(c, s->c, (size_t)n * sizeof *c);
    for (int i = mu + 1; i <= n; i++)
        s->c[i] = c[i - 1];
    for (int i = mu; i >= mu - d + 1; i--) {
        double lam = (x - s->t[i]) / (s->t[i + d] - s->t[i]);
        s->c[i] = lam * c[i] + (1 - lam) * c[i - 1];
    }
    memmove(&s->t[mu + 2], &s->t[mu + 1],
            (size_t)(n + d - mu) * sizeof *s->t);
    s->t[mu + 1] = x;
    s->n = n + 1;
}

static void record(const as_root_opts *o, int k, double x)
{
    if (o && o->trace && k < o->max_iter)
        o->trace[k] = x;
}

/* Zeros of the control polygon from the first one, x1, to x1 + reach:
 * their number m (at least 1) and the last of them. */
static int polygon_cluster(int n, const double *c, const double *xi,
                           double x1, double reach, double *last)
{
    int m = 0;
    *last = x1;
    for (int i = 0; i + 1 < n; i++) {
        if (c[i] == 0 || c[i + 1] == 0 || sign_of(c[i]) == sign_of(c[i + 1]))
            continue;
        double x = xi[i] + c[i] / (c[i] - c[i + 1]) * (xi[i + 1] - xi[i]);
        if (x > x1 + reach)
            break;
        *last = x;
        m++;
    }
    return AS_MAX(m, 1);
}

static as_root_result root_bezier(int d, const double *c,
                                  const as_root_opts *o, double tol,
                                  int max_iter, double *root,
                                  as_root_info *info);

/* The last failed multiple_root of a search: multiplicity m (0: none),
 * window [a, b] and the derivative's root x tried there (NAN: none). */
typedef struct mult_memo {
    int m;
    double a, b, x;
} mult_memo;

/* Whether multiple_root for m on [a, b] must fail as the memo's did: the
 * window lies inside the failed one, so the derivative's first root in it
 * is the one tried there (or it has none). Saves the repeated attempts
 * while the iterates crawl through a cluster of distinct roots. */
static int memo_fails(const mult_memo *mm, int m, double a, double b)
{
    return mm->m == m && a >= mm->a && b <= mm->b &&
           (isnan(mm->x) || (mm->x >= a && mm->x <= b));
}

/* A root of multiplicity m near [a, b]: the first root of the (m-1)-th
 * derivative there, if the polynomial vanishes at it to within its
 * evaluation error (a small multiple of d eps sum |c_i| B_i(x)). A failure
 * is kept in mm, and an attempt that must fail the same way is skipped. */
static int multiple_root(int d, const double *c, int m, double a, double b,
                         double tol, mult_memo *mm, double *root)
{
    double dc[AS_MAX_DEGREE + 1], w[AS_MAX_DEGREE + 1];
    int k = d;
    a = fmax(0, a);
    b = fmin(1, b);
    if (!(b > a) || memo_fails(mm, m, a, b))
        return 0;
    *mm = (mult_memo){m, a, b, NAN};
    memcpy(dc, c, (size_t)(d + 1) * sizeof *dc);
    for (int r = 1; r < m && k > 1; r++, k--) {
        as_bern_derivative(k, dc, w);
        memcpy(dc, w, (size_t)k * sizeof *dc);
    }
    as_bern_restrict(k, dc, a, b, w);
    as_root_opts plain = {.method = AS_ROOT_BEZIER, .no_multiplicity = 1};
    as_root_info info;
    double t;
    if (root_bezier(k, w, &plain, tol / (b - a), 64, &t, &info) !=
        AS_ROOT_FOUND)
        return 0;
    double x = a + t * (b - a), ac[AS_MAX_DEGREE + 1];
    mm->x = x;
    for (int i = 0; i <= d; i++)
        ac[i] = fabs(c[i]);
    if (!(fabs(as_bern_eval(d, c, x)) <= 8.0 * d * 2.2e-16 *
                                             as_bern_eval(d, ac, x)))
        return 0;
    *root = x;
    return 1;
}

/* After an iterate x that moved by `step`: is it crawling towards a
 * multiple root? x, step and the polygon (cp at xi) are in local
 * coordinates s of the piece a0 + span*s of c's interval [0,1]. Returns the
 * estimated multiplicity, and the root if the derivative confirms it. */
static int try_multiple(int d, const double *c, int n, const double *cp,
                        const double *xi, double a0, double span, double x,
                        double step, double ratio, double tol, mult_memo *mm,
                        double *root, int *found)
{
    /* Distance still to go if the steps keep shrinking by `ratio`. */
    double reach = 8 * fabs(step) / (1 - fmin(fmax(ratio, 0), 0.95)), last;
    int m = polygon_cluster(n, cp, xi, x, reach, &last);
    *found = 0;
    if (m < 2)
        return 1;
    m = AS_MIN(m, d);
    double pad = 4 * fabs(step) + (last - x);
    *found = multiple_root(d, c, m, a0 + span * (x - pad),
                           a0 + span * (last + pad), tol, mm, root);
    return m;
}

static as_root_result root_knot(int d, const double *c, const as_root_opts *o,
                                double tol, int max_iter, double *root,
                                as_root_info *info)
{
    spline s;
    mult_memo mm = {0};
    spline_from_bernstein(&s, d, c);
    double x = 0, prev = NAN, step = NAN;
    for (int it = 0; it < max_iter; it++) {
        double seg;
        spline_greville(&s);
        if (!polygon_first_zero(s.n, s.c, s.xi, &x, &seg)) {
            info->iterations = it;
            return AS_ROOT_NONE;
        }
        record(o, it, x);
        info->iterations = it + 1;
        /* Steps alone can mislead here: early on the iterates may creep.
         * Converged once the knots around the zero are tol apart: then the
         * polygon lies within O(tol^2) of the polynomial there. */
        if (x <= 0 || x >= 1 || seg <= tol) {
            *root = fmin(fmax(x, 0), 1);
            return AS_ROOT_FOUND;
        }
        if (x == prev)
            break; /* no progress is possible in this precision */
        if (!o->no_multiplicity && isfinite(prev)) {
            int found;
            info->multiplicity =
                try_multiple(d, c, s.n, s.c, s.xi, 0, 1, x, x - prev,
                             fabs((x - prev) / step), tol, &mm, root, &found);
            if (found)
                return AS_ROOT_FOUND;
        }
        step = x - prev;
        prev = x;
        if (s.n >= NCTRL - 1)
            break;
        spline_insert(&s, x);
    }
    *root = x;
    return AS_ROOT_UNCERTAIN;
}

static int has_sign_change(int d, const double *c)
{
    for (int i = 0; i < d; i++)
        if (c[i] == 0 || sign_of(c[i]) != sign_of(c[i + 1]))
            return 1;
    return c[d] == 0;
}

static as_root_result root_bezier(int d, const double *c,
                                  const as_root_opts *o, double tol,
                                  int max_iter, double *root,
                                  as_root_info *info)
{
    enum { STACK = 64 };
    double stack[STACK][2], cc[AS_MAX_DEGREE + 1], xi[AS_MAX_DEGREE + 1];
    double l[AS_MAX_DEGREE + 1], r[AS_MAX_DEGREE + 1];
    int sp = 0, k = 0;
    double a = 0, b = 1, prev = NAN, step = NAN, x = 0;
    mult_memo mm = {0};
    for (int i = 0; i <= d; i++)
        xi[i] = (double)i / d;
    memcpy(cc, c, (size_t)(d + 1) * sizeof *cc);
    for (int it = 0; it < max_iter; it++) {
        info->iterations = it + 1;
        double xl, seg;
        if (!polygon_first_zero(d + 1, cc, xi, &xl, &seg)) {
            if (sp == 0) {
                info->iterations = it;
                return AS_ROOT_NONE;
            }
            sp--;
            a = stack[sp][0];
            b = stack[sp][1];
            as_bern_restrict(d, c, a, b, cc);
            prev = NAN;
            continue;
        }
        x = a + xl * (b - a);
        record(o, k++, x);
        if (xl <= 0 || xl >= 1 || converged(x, prev, step, tol) ||
            b - a <= tol) {
            *root = x;
            return AS_ROOT_FOUND;
        }
        if (!o->no_multiplicity && isfinite(prev)) {
            int found;
            info->multiplicity =
                try_multiple(d, c, d + 1, cc, xi, a, b - a, xl,
                             (x - prev) / (b - a), fabs((x - prev) / step),
                             tol, &mm, root, &found);
            if (found)
                return AS_ROOT_FOUND;
        }
        step = x - prev;
        prev = x;
        as_bern_subdivide(d, cc, xl, l, r);
        if (has_sign_change(d, l)) {
            if (sp < STACK) {
                stack[sp][0] = x;
                stack[sp][1] = b;
                sp++;
            }
            b = x;
            memcpy(cc, l, sizeof l);
        } else {
            a = x;
            memcpy(cc, r, sizeof r);
        }
    }
    *root = x;
    return AS_ROOT_UNCERTAIN;
}

as_root_result as_root_first(int d, const double *c, const as_root_opts *opts,
                             double *root, as_root_info *info)
{
    as_root_info dummy;
    if (!info)
        info = &dummy;
    memset(info, 0, sizeof *info);
    info->multiplicity = 1;
    *root = -1;
    if (d < 1 || d > AS_MAX_DEGREE)
        return AS_ROOT_UNCERTAIN;
    double scale = max_abs(d + 1, c);
    if (scale == 0 || !isfinite(scale)) {
        /* Identically zero, or not a number: no trustworthy answer. */
        return AS_ROOT_UNCERTAIN;
    }
    double tol = opts && opts->tol > 0 ? opts->tol : 1e-13;
    int max_iter = opts && opts->max_iter > 0 ? opts->max_iter : ITER_CAP;
    max_iter = AS_MIN(max_iter, ITER_CAP);
    as_root_opts o = opts ? *opts : (as_root_opts){0};
    o.max_iter = max_iter;

    as_root_result res =
        o.method == AS_ROOT_BEZIER
            ? root_bezier(d, c, &o, tol, max_iter, root, info)
            : root_knot(d, c, &o, tol, max_iter, root, info);
    if (res == AS_ROOT_NONE) {
        *root = -1;
        return res;
    }
    /* Residual check on every exit that claims a root. */
    info->residual = fabs(as_bern_eval(d, c, *root)) / scale;
    double bound = 8.0 * d * (tol + 1e-15) + 64.0 * d * 2.2e-16;
    if (res == AS_ROOT_FOUND && !(info->residual <= bound))
        res = AS_ROOT_UNCERTAIN;
    if (res == AS_ROOT_UNCERTAIN && info->residual <= bound)
        res = AS_ROOT_FOUND; /* ran out of steps, but sits on a root */
    return res;
}
