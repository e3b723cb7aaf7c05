/* Compiled evaluation programs: the equation as written, in postfix form,
 * evaluated over batches of points so each operation is a short loop the
 * compiler can vectorize. */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

static as_status nomem(void)
{
    return as__fail(AS_ERR_NOMEM, "out of memory compiling the equation");
}

as_status as__program_emit(as_program *p, int op, int arg)
{
    if (!as__grow((void **)&p->ops, &p->ops_cap,
                  (size_t)(p->nops + 1) * sizeof *p->ops))
        return nomem();
    p->ops[p->nops].op = op;
    p->ops[p->nops].arg = arg;
    p->nops++;
    return AS_OK;
}

as_status as__program_const(as_program *p, double v)
{
    if (!as__grow((void **)&p->consts, &p->consts_cap,
                  (size_t)(p->nconsts + 1) * sizeof *p->consts))
        return nomem();
    p->consts[p->nconsts] = v;
    return as__program_emit(p, AS_OP_CONST, p->nconsts++);
}

void as__program_truncate(as_program *p, int nops)
{
    p->nops = nops;
}

as_status as__program_finish(as_program *p)
{
    as_status st = as__program_share(p);
    if (st != AS_OK)
        return st;
    int depth = 0, maxd = 0;
    for (int i = 0; i < p->nops; i++) {
        switch (p->ops[i].op) {
        case AS_OP_CONST: case AS_OP_VAR: case AS_OP_LOAD: depth++; break;
        case AS_OP_ADD: case AS_OP_SUB: case AS_OP_MUL: case AS_OP_STORE:
            depth--;
            break;
        default: break;
        }
        if (depth < 0)
            return as__fail(AS_ERR_NUMERIC, "internal: program underflow");
        maxd = AS_MAX(maxd, depth);
    }
    if (depth != 1)
        return as__fail(AS_ERR_NUMERIC, "internal: program leaves %d values",
                        depth);
    p->max_stack = maxd;
    return AS_OK;
}

void as__program_free(as_program *p)
{
    free(p->ops);
    free(p->consts);
    memset(p, 0, sizeof *p);
}

size_t as__program_work_size(const as_program *p)
{
    return (size_t)(p->max_stack + p->nslots) * AS_PROGRAM_BATCH;
}

/* The batch loops run four points at a time in one vector (AVX2 where
 * the CPU has it: as__program_eval's clones), then one at a time
 * (AS_FOR4); each lane does what the scalar loop does, so the values are
 * the same bits. */

/* v[i]^e by squaring: the same multiplications in every lane. */
static inline void powi(double *v, int n, int e)
{
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        as__v4d b = AS_V4(v + i), r = AS_V4_SPLAT(1.0);
        for (int k = e; k; k >>= 1) {
            if (k & 1)
                r *= b;
            b *= b;
        }
        AS_V4(v + i) = r;
    }
    for (; i < n; i++) {
        double b = v[i], r = 1;
        for (int k = e; k; k >>= 1) {
            if (k & 1)
                r *= b;
            b *= b;
        }
        v[i] = r;
    }
}

/* top[i] op= v[i] for the binary operation op (ADD, SUB or MUL). */
static inline void apply_binary(int op, double *top, const double *v, int n)
{
    switch (op) {
    case AS_OP_ADD:
        AS_FOR4(i, n, AS_V4(top + i) += AS_V4(v + i), top[i] += v[i]);
        break;
    case AS_OP_SUB:
        AS_FOR4(i, n, AS_V4(top + i) -= AS_V4(v + i), top[i] -= v[i]);
        break;
    default:
        AS_FOR4(i, n, AS_V4(top + i) *= AS_V4(v + i), top[i] *= v[i]);
        break;
    }
}

static inline void apply_binary_const(int op, double *top, double c, int n)
{
    as__v4d vc = AS_V4_SPLAT(c);
    switch (op) {
    case AS_OP_ADD:
        AS_FOR4(i, n, AS_V4(top + i) += vc, top[i] += c);
        break;
    case AS_OP_SUB:
        AS_FOR4(i, n, AS_V4(top + i) -= vc, top[i] -= c);
        break;
    default:
        AS_FOR4(i, n, AS_V4(top + i) *= vc, top[i] *= c);
        break;
    }
}

static int is_binary(int op)
{
    return op == AS_OP_ADD || op == AS_OP_SUB || op == AS_OP_MUL;
}

/* as__program_eval's body, in clones (static: a clone's callers must see
 * its attribute, and only this file's do). */
AS_AVX2_CLONES static void program_eval(const as_program *p, int n,
                                        const double *x, const double *y,
                                        const double *z, double *work,
                                        double *out)
{
    const int B = AS_PROGRAM_BATCH;
    double *slots = work + (size_t)p->max_stack * B;
    const double *xyz[3] = {x, y, z};
    int sp = 0; /* number of values on the stack */
    for (int o = 0; o < p->nops; o++) {
        int arg = p->ops[o].arg;
        /* The top value and the slot above it. With an empty stack there
         * is no top: point it at the base, not one row before the buffer
         * (which would be undefined even unused). */
        double *nxt = work + (size_t)sp * B;
        double *top = sp > 0 ? nxt - B : work;
        /* A push followed by a binary operation applies the operand to
         * the top at once (the same arithmetic, without the copy). */
        int fuse = o + 1 < p->nops && is_binary(p->ops[o + 1].op);
        switch (p->ops[o].op) {
        case AS_OP_CONST:
            if (fuse) {
                apply_binary_const(p->ops[++o].op, top, p->consts[arg], n);
                break;
            }
            for (int i = 0; i < n; i++)
                nxt[i] = p->consts[arg];
            sp++;
            break;
        case AS_OP_VAR:
        case AS_OP_LOAD: {
            const double *v = p->ops[o].op == AS_OP_VAR
                                  ? xyz[arg] : slots + (size_t)arg * B;
            if (fuse) {
                apply_binary(p->ops[++o].op, top, v, n);
                break;
            }
            memcpy(nxt, v, (size_t)n * sizeof *nxt);
            sp++;
            break;
        }
        case AS_OP_STORE:
            memcpy(slots + (size_t)arg * B, top, (size_t)n * sizeof *top);
            sp--;
            break;
        case AS_OP_ADD:
        case AS_OP_SUB:
        case AS_OP_MUL:
            apply_binary(p->ops[o].op, top - B, top, n);
            sp--;
            break;
        case AS_OP_NEG:
            AS_FOR4(i, n, AS_V4(top + i) = -AS_V4(top + i), top[i] = -top[i]);
            break;
        case AS_OP_POW:
            powi(top, n, arg);
            break;
        }
    }
    memcpy(out, work, (size_t)n * sizeof *out);
}

void as__program_eval(const as_program *p, int n, const double *x,
                      const double *y, const double *z, double *work,
                      double *out)
{
    program_eval(p, n, x, y, z, work, out);
}

/* ---- values with a running rounding bound (as__program_eval_err) ---- */

#define U_DBL 0x1p-53 /* unit roundoff */
/* An absolute term per operation for underflow (in the values or in the
 * bound's own products): far below any bound that decides a sign. */
#define UNDERFLOW_TERM 0x1p-1060

/* Inlined into program_eval_err's clones, so that each is compiled for
 * the clone's target. */
#define AS_INLINE __attribute__((always_inline))

typedef long long as__v4l __attribute__((vector_size(4 * sizeof(long long))));

/* |a| in each lane: the sign bits cleared (a macro: a function returning
 * a vector would change the ABI where AVX is off). */
#define ABS_BITS 0x7fffffffffffffffLL
#define v4_abs(a)                                                             \
    ((as__v4d)((as__v4l)(a) & (as__v4l){ABS_BITS, ABS_BITS, ABS_BITS,          \
                                        ABS_BITS}))

static inline double s_abs(double a)
{
    return a < 0 ? -a : a;
}

/* One operation on a value a (bound ea) and an operand b (eb), four
 * lanes or one: a sum's bound is the operands' plus the rounding of the
 * result, u |r| (for round to nearest, r = (a op b) / (1 + d), |d| <= u);
 * a product's is |a| eb + |b| ea + ea eb plus u |r|. The same lane
 * arithmetic for the values as program_eval's. */
#define ERR_OP(NAME, T, LOAD, ABS, SPLAT, EXPR, BOUND)                        \
    static inline AS_INLINE void NAME(double *a, double *ea, const double *b_,          \
                            const double *eb_)                                \
    {                                                                         \
        T x = LOAD(a), y = LOAD(b_), ex = LOAD(ea), ey = LOAD(eb_);           \
        T r = EXPR;                                                           \
        LOAD(ea) = BOUND + SPLAT(U_DBL) * ABS(r) + SPLAT(UNDERFLOW_TERM);     \
        LOAD(a) = r;                                                          \
    }
#define V_AT(p) AS_V4(p)
#define S_AT(p) (*(p))
#define S_SPLAT(x) (x)
#define SUM_BOUND (ex + ey)
#define V_MUL_BOUND (v4_abs(x) * ey + v4_abs(y) * ex + ex * ey)
#define S_MUL_BOUND (s_abs(x) * ey + s_abs(y) * ex + ex * ey)
ERR_OP(v_add, as__v4d, V_AT, v4_abs, AS_V4_SPLAT, x + y, SUM_BOUND)
ERR_OP(v_sub, as__v4d, V_AT, v4_abs, AS_V4_SPLAT, x - y, SUM_BOUND)
ERR_OP(v_mul, as__v4d, V_AT, v4_abs, AS_V4_SPLAT, x * y, V_MUL_BOUND)
ERR_OP(s_add, double, S_AT, s_abs, S_SPLAT, x + y, SUM_BOUND)
ERR_OP(s_sub, double, S_AT, s_abs, S_SPLAT, x - y, SUM_BOUND)
ERR_OP(s_mul, double, S_AT, s_abs, S_SPLAT, x * y, S_MUL_BOUND)

/* top op= v for a binary op, the bounds carried in et (and ev). */
static inline AS_INLINE void err_binary(int op, double *top, double *et,
                              const double *v, const double *ev, int n)
{
    switch (op) {
    case AS_OP_ADD:
        AS_FOR4(i, n, v_add(top + i, et + i, v + i, ev + i),
                s_add(top + i, et + i, v + i, ev + i));
        break;
    case AS_OP_SUB:
        AS_FOR4(i, n, v_sub(top + i, et + i, v + i, ev + i),
                s_sub(top + i, et + i, v + i, ev + i));
        break;
    default:
        AS_FOR4(i, n, v_mul(top + i, et + i, v + i, ev + i),
                s_mul(top + i, et + i, v + i, ev + i));
        break;
    }
}

/* top = top^e by powi's squarings, the bound carried through each
 * product (the first, 1 * b, is exact; powi squares b once more at the
 * end, which changes no value). */
static inline AS_INLINE void err_pow(double *top, double *et, int n, int e)
{
    for (int i = 0; i < n; i++) {
        double b = top[i], eb = et[i], r = 1, er = 0;
        int first = 1;
        for (int k = e; k; k >>= 1) {
            if (k & 1) {
                if (first)
                    r = b, er = eb, first = 0;
                else
                    s_mul(&r, &er, &b, &eb);
            }
            if (k > 1) {
                double b2 = b, eb2 = eb;
                s_mul(&b, &eb, &b2, &eb2);
            }
        }
        top[i] = r;
        et[i] = er;
    }
}

static inline AS_INLINE void row_copy(double *to, const double *from, int n)
{
    AS_FOR4(i, n, AS_V4(to + i) = AS_V4(from + i), to[i] = from[i]);
}

/* as__program_eval_err's body (clones as program_eval's): the values
 * are program_eval's operations in its order (the same bits), the
 * bounds run alongside in a second stack. A push followed by a binary
 * operation applies its operand at once; a constant's bound is u |c|
 * (rounded once), a coordinate's 0 (the point is taken as given). */
AS_AVX2_CLONES static void program_eval_err(const as_program *p, int n,
                                            const double *x,
                                            const double *y,
                                            const double *z, double *work,
                                            double *out, double *err)
{
    const int B = AS_PROGRAM_BATCH;
    size_t rows = (size_t)(p->max_stack + p->nslots) * B;
    double *V = work, *E = work + rows, *zero = E + rows, *cv = zero + B;
    double *ce = cv + B;
    double *vs = V + (size_t)p->max_stack * B, *es = E + (vs - V);
    const double *xyz[3] = {x, y, z};
    AS_FOR4(i, n, AS_V4(zero + i) = AS_V4_SPLAT(0.0), zero[i] = 0);
    int sp = 0;
    for (int o = 0; o < p->nops; o++) {
        int arg = p->ops[o].arg, op = p->ops[o].op;
        double *nv = V + (size_t)sp * B, *ne = E + (size_t)sp * B;
        double *tv = nv - B, *te = ne - B;
        const double *ov = NULL, *oe = NULL; /* a pushed operand */
        switch (op) {
        case AS_OP_CONST: {
            double c = p->consts[arg], ec = U_DBL * s_abs(c);
            AS_FOR4(i, n, AS_V4(cv + i) = AS_V4_SPLAT(c), cv[i] = c);
            AS_FOR4(i, n, AS_V4(ce + i) = AS_V4_SPLAT(ec), ce[i] = ec);
            ov = cv, oe = ce;
            break;
        }
        case AS_OP_VAR:
            ov = xyz[arg], oe = zero;
            break;
        case AS_OP_LOAD:
            ov = vs + (size_t)arg * B, oe = es + (size_t)arg * B;
            break;
        case AS_OP_STORE:
            row_copy(vs + (size_t)arg * B, tv, n);
            row_copy(es + (size_t)arg * B, te, n);
            sp--;
            break;
        case AS_OP_ADD:
        case AS_OP_SUB:
        case AS_OP_MUL:
            err_binary(op, tv - B, te - B, tv, te, n);
            sp--;
            break;
        case AS_OP_NEG: /* exact */
            AS_FOR4(i, n, AS_V4(tv + i) = -AS_V4(tv + i), tv[i] = -tv[i]);
            break;
        case AS_OP_POW:
            err_pow(tv, te, n, arg);
            break;
        }
        if (!ov)
            continue;
        if (o + 1 < p->nops && is_binary(p->ops[o + 1].op)) {
            err_binary(p->ops[++o].op, tv, te, ov, oe, n);
            continue;
        }
        row_copy(nv, ov, n);
        row_copy(ne, oe, n);
        sp++;
    }
    /* the bound's own arithmetic: sums and products of non-negative
     * numbers, at most 3 roundings an operation deep, each losing at
     * most a factor 1 - u */
    double grow = 1 + 8.0 * p->nops * U_DBL;
    int ok = p->nops * U_DBL < 0.01;
    for (int i = 0; i < n; i++) {
        out[i] = V[i];
        err[i] = ok ? E[i] * grow : INFINITY;
    }
}

size_t as__program_err_work_size(const as_program *p)
{
    return 2 * as__program_work_size(p) + 3 * AS_PROGRAM_BATCH;
}

void as__program_eval_err(const as_program *p, int n, const double *x,
                          const double *y, const double *z, double *work,
                          double *out, double *err)
{
    program_eval_err(p, n, x, y, z, work, out, err);
}
