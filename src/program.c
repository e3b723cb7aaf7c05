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
