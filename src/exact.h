/* Internal declarations of the certified module (exact*.c, built as
 * libalgsurf-exact.so): FLINT/Arb types, so kept out of internal.h. */
#ifndef ALGSURF_EXACT_H
#define ALGSURF_EXACT_H

#include "internal.h"

#include <arb.h>

/* Precision, in bits, of the balls of the expansion's irrational
 * constants and coefficients. */
#define AS_EXACT_EXPAND_PREC 512

/* The equation of `text` (with the parameter values, each taken as its
 * double exactly) expanded from the text itself: decimal literals as the
 * rationals they spell, arithmetic on rationals exact (FLINT fmpq_mpoly),
 * each irrational constant (pi, a function value, a non-integer power) a
 * symbol whose value is a ball. On success *coef holds the coefficients of
 * x^i y^j z^k at as__poly_index(*deg, i, j, k) (zero where i+j+k > deg),
 * owned by the caller (_arb_vec_clear(*coef, (deg+1)^3)); *exact is 1 when
 * every coefficient is an exact rational (a ball of radius zero or one
 * enclosing the rational at AS_EXACT_EXPAND_PREC bits). The text must be
 * one that as_equation_parse accepts. */
as_status as__exact_expand(const char *text, const as_param *params,
                           int nparams, arb_ptr *coef, int *deg, int *exact);

/* The module's side of as_exact_render, as__exact_pixels and the ball
 * fall-back (internal.h declares them for the library, which reaches
 * these through as__exact_api; the contracts are the same). */
as_status as__x_render(const as_scene *scene, int width, int height,
                       const as_exact_desc *desc, double *w, double *err,
                       float *normal, uint8_t *status, as_exact_stats *stats);
as_status as__x_pixels(const as_scene *scene, int width, int height, int n,
                       const int *pq, double *w, uint8_t *status);
as_status as__x_ball_create(const as_equation *eq, as__ball_ray **out);
void as__x_ball_destroy(as__ball_ray *B);
int as__x_ball_first(as__ball_ray *B, const as_equation *eq,
                     const double n[3], const double dir[3], double a,
                     double b, double tol, double *w);

/* The module's API table (exact_api.c): what as__exact_open returns, and
 * what a program linked with the module's objects uses without opening
 * the module. */
extern const as__exact_api as__exact_builtin;

/* Isolation of the first root in [0, 1] of q(t) = sum q[k] t^k, a
 * polynomial of degree d with ball coefficients (exact_roots.c; the method
 * at the top of exact.c). Work space of one thread. */
typedef struct as__isolator {
    int d;
    arb_ptr q;            /* the caller's monomial coefficients, d+1    */
    arb_ptr B, lvl, tmp;  /* Bernstein coefficients, their halves      */
    arb_ptr bern;         /* C(i,k)/C(d,k), row i, k <= i               */
    arb_t x, y;           /* scratch (also the caller's)                */
    int nodes;
} as__isolator;

typedef struct as__iso_result {
    int status;           /* as_exact_result                            */
    double t0, t1;        /* the root lies in [t0, t1] (hit), the
                             candidate interval (ambiguous)            */
} as__iso_result;

/* bern_prec: the bits of the conversion to Bernstein form (its rationals
 * are rounded to that). */
void as__iso_init(as__isolator *I, int d, slong bern_prec);
void as__iso_clear(as__isolator *I);
/* The first root of I->q in [0, 1], isolated to width tol_t, at prec
 * bits; r->status AS_EXACT_MISS if there is certainly none. */
void as__iso_solve(as__isolator *I, double tol_t, slong prec,
                   as__iso_result *r);

#endif
