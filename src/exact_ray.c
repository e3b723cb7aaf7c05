/*
 * The ball fall-back of the re-trace (retrace.c): one ray whose double
 * answer cannot be vouched for is traced again in ball arithmetic. The
 * equation's program is run on polynomials in the ray parameter with ball
 * coefficients (x = x0 + t dx, ...; products truncated at degree d, which
 * leaves the coefficients up to d exact), which gives the ray polynomial
 * q(t) on the ray's interval, t in [0, 1]; its first root is isolated as
 * by the certified renderer (exact_roots.c). An ambiguous answer is tried
 * again at twice the precision, up to BALL_MAX_PREC bits.
 */
#include "exact.h"

#include <arb_poly.h>
#include <stdlib.h>

/* Working bits of the first try, and the most (doubling in between). */
#define BALL_PREC 128
#define BALL_MAX_PREC 1024

struct as__ball_ray {
    int d, len, depth; /* len = d + 1 coefficients; depth = stack + slots */
    arb_ptr vals;      /* depth polynomials of len coefficients          */
    slong *lens;       /* their lengths                                  */
    arb_ptr tmp;       /* one product                                    */
    arb_t u;
    as__isolator iso;
};

as_status as__x_ball_create(const as_equation *eq, as__ball_ray **out)
{
    as__ball_ray *B = calloc(1, sizeof *B);
    int depth = eq->prog.max_stack + eq->prog.nslots;
    if (!B || !(B->lens = calloc((size_t)depth, sizeof *B->lens))) {
        free(B);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    B->d = eq->poly.deg;
    B->len = B->d + 1;
    B->depth = depth;
    B->vals = _arb_vec_init((slong)depth * B->len);
    B->tmp = _arb_vec_init(B->len);
    arb_init(B->u);
    as__iso_init(&B->iso, B->d, BALL_MAX_PREC + 64);
    *out = B;
    return AS_OK;
}

void as__x_ball_destroy(as__ball_ray *B)
{
    if (!B)
        return;
    _arb_vec_clear(B->vals, (slong)B->depth * B->len);
    _arb_vec_clear(B->tmp, B->len);
    arb_clear(B->u);
    as__iso_clear(&B->iso);
    free(B->lens);
    free(B);
    flint_cleanup(); /* this thread's caches */
}

/* Entry i of the stack (slots follow the stack). */
static arb_ptr entry(as__ball_ray *B, int i)
{
    return B->vals + (slong)i * B->len;
}

/* top = top * other (lengths la, lb), truncated at B->len. */
static void mul_into(as__ball_ray *B, arb_ptr top, slong *la, arb_srcptr o,
                     slong lb, slong prec)
{
    slong n = AS_MIN(B->len, *la + lb - 1);
    if (*la >= lb)
        _arb_poly_mullow(B->tmp, top, *la, o, lb, n, prec);
    else
        _arb_poly_mullow(B->tmp, o, lb, top, *la, n, prec);
    _arb_vec_set(top, B->tmp, n);
    *la = n;
}

/* The program on the polynomials X[a](t) = p0[a] + t p1[a]; the result,
 * zero-padded to B->len, in iso.q. */
static void run_program(as__ball_ray *B, const as_program *p,
                        const double p0[3], const double p1[3], slong prec)
{
    int base = p->max_stack, sp = 0;
    for (int o = 0; o < p->nops; o++) {
        int arg = p->ops[o].arg;
        arb_ptr nxt = entry(B, sp), top = sp > 0 ? entry(B, sp - 1) : NULL;
        slong *ln = &B->lens[sp], *lt = sp > 0 ? &B->lens[sp - 1] : NULL;
        switch (p->ops[o].op) {
        case AS_OP_CONST:
            arb_set_d(nxt, p->consts[arg]);
            *ln = 1;
            sp++;
            break;
        case AS_OP_VAR:
            arb_set_d(nxt, p0[arg]);
            arb_set_d(nxt + 1, p1[arg]);
            *ln = B->len > 1 ? 2 : 1;
            sp++;
            break;
        case AS_OP_LOAD:
            _arb_vec_set(nxt, entry(B, base + arg), B->lens[base + arg]);
            *ln = B->lens[base + arg];
            sp++;
            break;
        case AS_OP_STORE:
            _arb_vec_set(entry(B, base + arg), top, *lt);
            B->lens[base + arg] = *lt;
            sp--;
            break;
        case AS_OP_ADD:
        case AS_OP_SUB: {
            arb_ptr under = entry(B, sp - 2);
            slong *lu = &B->lens[sp - 2], n = AS_MAX(*lu, *lt);
            _arb_vec_zero(under + *lu, n - *lu);
            if (p->ops[o].op == AS_OP_ADD)
                _arb_poly_add(under, under, n, top, *lt, prec);
            else
                _arb_poly_sub(under, under, n, top, *lt, prec);
            *lu = n;
            sp--;
            break;
        }
        case AS_OP_MUL:
            mul_into(B, entry(B, sp - 2), &B->lens[sp - 2], top, *lt, prec);
            sp--;
            break;
        case AS_OP_NEG:
            _arb_vec_neg(top, top, *lt);
            break;
        case AS_OP_POW: {
            slong n = AS_MIN(B->len, (slong)arg * (*lt - 1) + 1);
            _arb_poly_pow_ui_trunc_binexp(B->tmp, top, *lt, (ulong)arg, n,
                                          prec);
            _arb_vec_set(top, B->tmp, n);
            *lt = n;
            break;
        }
        }
    }
    _arb_vec_zero(B->iso.q, B->len);
    _arb_vec_set(B->iso.q, entry(B, 0), B->lens[0]);
}

int as__x_ball_first(as__ball_ray *B, const as_equation *eq,
                     const double n[3], const double dir[3], double a,
                     double b, double tol, double *w)
{
    /* X(t) = (n + a dir) + t (b - a) dir, each coordinate rounded once:
     * the ray is the double path's to within its rounding. */
    double p0[3], p1[3];
    for (int i = 0; i < 3; i++) {
        p0[i] = n[i] + a * dir[i];
        p1[i] = (b - a) * dir[i];
    }
    as__iso_result r = {AS_EXACT_AMBIGUOUS, 0, 0};
    for (slong prec = BALL_PREC; prec <= BALL_MAX_PREC &&
                                 r.status == AS_EXACT_AMBIGUOUS;
         prec *= 2) {
        run_program(B, &eq->prog, p0, p1, prec);
        as__iso_solve(&B->iso, tol / (b - a), prec, &r);
    }
    if (r.status == AS_EXACT_HIT)
        *w = a + 0.5 * (r.t0 + r.t1) * (b - a);
    return r.status;
}
