/* The gradient of f at one point by forward differentiation of the
 * compiled program: each value carries its three partial derivatives, so
 * one pass costs a few times the program's operations, where the expanded
 * gradient costs three dense polynomials of degree d-1. */
#include "internal.h"

#include <string.h>

/* A value and its partials (x, y, z): four doubles. */
enum { DUAL = 4 };

static void dual_mul(double *a, const double *b)
{
    for (int i = 1; i < DUAL; i++)
        a[i] = a[0] * b[i] + b[0] * a[i];
    a[0] *= b[0];
}

/* a = a^e, e >= 2: d(a^e) = e a^(e-1) da. */
static void dual_pow(double *a, int e)
{
    double r = 1, b = a[0];
    for (int k = e - 1; k; k >>= 1) { /* r = a^(e-1) */
        if (k & 1)
            r *= b;
        b *= b;
    }
    for (int i = 1; i < DUAL; i++)
        a[i] *= e * r;
    a[0] *= r;
}

size_t as__program_gradient_cost(const as_program *p)
{
    return (size_t)p->nops * 8;
}

void as__program_gradient(const as_program *p, const double x[3],
                          double *work, double out[4])
{
    double *slots = work + (size_t)p->max_stack * DUAL;
    int sp = 0; /* number of values on the stack */
    for (int o = 0; o < p->nops; o++) {
        int arg = p->ops[o].arg;
        double *nxt = work + (size_t)sp * DUAL;
        double *top = sp > 0 ? nxt - DUAL : work;
        switch (p->ops[o].op) {
        case AS_OP_CONST:
            nxt[0] = p->consts[arg];
            nxt[1] = nxt[2] = nxt[3] = 0;
            sp++;
            break;
        case AS_OP_VAR:
            nxt[0] = x[arg];
            for (int i = 1; i < DUAL; i++)
                nxt[i] = i - 1 == arg;
            sp++;
            break;
        case AS_OP_LOAD:
            memcpy(nxt, slots + (size_t)arg * DUAL, DUAL * sizeof *nxt);
            sp++;
            break;
        case AS_OP_STORE:
            memcpy(slots + (size_t)arg * DUAL, top, DUAL * sizeof *top);
            sp--;
            break;
        case AS_OP_ADD:
        case AS_OP_SUB: { /* a - b as a + (-b): exact */
            double sign = p->ops[o].op == AS_OP_ADD ? 1 : -1;
            for (int i = 0; i < DUAL; i++)
                top[i - DUAL] += sign * top[i];
            sp--;
            break;
        }
        case AS_OP_MUL:
            dual_mul(top - DUAL, top);
            sp--;
            break;
        case AS_OP_NEG:
            for (int i = 0; i < DUAL; i++)
                top[i] = -top[i];
            break;
        case AS_OP_POW:
            dual_pow(top, arg);
            break;
        }
    }
    memcpy(out, work, DUAL * sizeof *out);
}
