/*
 * GLSL kernels generated for one degree: the Bernstein and contraction
 * loops written out in full, with constant array indices.
 *
 * Why: Mesa's GLSL compiler leaves loops of more than a few dozen
 * iterations rolled, and a rolled loop over a local array turns every
 * access into a data-dependent one that llvmpipe serves from memory. For
 * degree 16 the unrolled de Casteljau split alone halved the ray casting
 * pass (docs/DESIGN.md has the measurements). Real GPUs profit as well:
 * constant indices keep the arrays in registers.
 */
#include "gl_internal.h"

#include <stdlib.h>
#include <string.h>

/* Degrees above this get rolled kernels by default: at degree 32 they
 * compile about 5x faster (13 against 70 s of CPU, cold) and draw 1.6x
 * slower; at 16 unrolled frames are 13% faster (docs/DESIGN.md). */
#define AS_KERNELS_ROLLED_ABOVE 24

typedef struct strbuf {
    char *s;
    size_t len, cap;
    int failed;
} strbuf;

static void put(strbuf *b, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

static void put(strbuf *b, const char *fmt, ...)
{
    if (b->failed)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap);
        va_end(ap);
        if (n < 0) {
            b->failed = 1;
            return;
        }
        if ((size_t)n < b->cap - b->len) {
            b->len += (size_t)n;
            return;
        }
        size_t nc = 2 * b->cap + (size_t)n + 1;
        char *ns = realloc(b->s, nc);
        if (!ns) {
            b->failed = 1;
            return;
        }
        b->s = ns;
        b->cap = nc;
    }
}

/* The basis B_i(t) and its derivative: raise the degree one step at a
 * time; before the last step the values are those of degree d-1. */
static void gen_basis(strbuf *b, int d)
{
    put(b, "void bern_basis(REAL t, out REAL b[N], out REAL db[N])\n{\n"
           "    REAL s = 1.0 - t;\n    b[0] = 1.0;\n");
    for (int k = 1; k <= d; k++) {
        if (k == d) {
            for (int i = 0; i <= d; i++) {
                put(b, "    db[%d] = REAL(%d) * (", i, d);
                put(b, i > 0 ? "b[%d]" : "REAL(0.0)", i - 1);
                put(b, i < d ? " - b[%d]);\n" : ");\n", i);
            }
        }
        put(b, "    b[%d] = t * b[%d];\n", k, k - 1);
        for (int i = k - 1; i >= 1; i--)
            put(b, "    b[%d] = s * b[%d] + t * b[%d];\n", i, i, i - 1);
        put(b, "    b[0] = s * b[0];\n");
    }
    put(b, "}\n\n");
}

/* In-place de Casteljau levels 1..levels of c[0..d]. */
static void gen_levels(strbuf *b, int d, int levels, const char *c,
                       const char *out_left, const char *out_right)
{
    for (int k = 1; k <= levels; k++) {
        for (int i = 0; i <= d - k; i++)
            put(b, "    %s[%d] = s * %s[%d] + t * %s[%d];\n", c, i, c, i, c,
                i + 1);
        if (out_left)
            put(b, "    %s[%d] = %s[0];\n", out_left, k, c);
        if (out_right)
            put(b, "    %s[%d] = %s[%d];\n", out_right, d - k, c, d - k);
    }
}

static void gen_eval(strbuf *b, int d)
{
    put(b, "REAL bern_eval(REAL c[N], REAL t)\n{\n    REAL s = 1.0 - t;\n");
    gen_levels(b, d, d, "c", NULL, NULL);
    put(b, "    return c[0];\n}\n\n");

    /* derivative polynomial: differences, then d-1 levels */
    put(b, "REAL bern_eval_deriv(REAL c[N], REAL t)\n{\n    REAL s = 1.0 - t;\n");
    for (int i = 0; i < d; i++)
        put(b, "    c[%d] = c[%d] - c[%d];\n", i, i + 1, i);
    gen_levels(b, d - 1, d - 1, "c", NULL, NULL);
    put(b, "    return REAL(%d) * c[0];\n}\n\n", d);

    /* value and derivative from one triangle */
    put(b, "void bern_eval2(REAL c[N], REAL t, out REAL p, out REAL dp)\n"
           "{\n    REAL s = 1.0 - t;\n");
    gen_levels(b, d, d - 1, "c", NULL, NULL);
    put(b, "    p = s * c[0] + t * c[1];\n    dp = REAL(%d) * (c[1] - c[0]);\n"
           "}\n\n", d);
}

static void gen_split(strbuf *b, int d)
{
    put(b, "void bern_split(REAL c[N], REAL t, out REAL l[N], out REAL r[N])\n"
           "{\n    REAL s = 1.0 - t;\n    l[0] = c[0];\n    r[%d] = c[%d];\n",
        d, d);
    gen_levels(b, d, d, "c", "l", "r");
    put(b, "}\n\n");

    put(b, "void bern_left(inout REAL c[N], REAL t)\n"
           "{\n    REAL s = 1.0 - t;\n    REAL w[N] = c;\n");
    gen_levels(b, d, d, "w", "c", NULL);
    put(b, "}\n\n");

    put(b, "void bern_right(inout REAL c[N], REAL t)\n"
           "{\n    REAL s = 1.0 - t;\n");
    gen_levels(b, d, d, "c", NULL, NULL);
    put(b, "}\n\n");
}

/* Sign scans: compare and select only, one division at the end. */
static void gen_scans(strbuf *b, int d)
{
    put(b, "bool first_zero_uniform(REAL c[N], out REAL x)\n{\n"
           "    bool found = c[0] == 0.0, here;\n"
           "    REAL ci = 0.0, cn = -1.0, idx = 0.0;\n");
    for (int i = 0; i < d; i++)
        put(b, "    here = !found && (c[%d] == 0.0 || (c[%d] < 0.0) != "
               "(c[%d] < 0.0));\n"
               "    if (here) { ci = c[%d]; cn = c[%d]; idx = REAL(%d); }\n"
               "    found = found || here;\n",
            i + 1, i, i + 1, i, i + 1, i);
    put(b, "    // c[i+1] == 0 gives ci / ci = 1: the zero is at (i+1)/DEG\n"
           "    x = (idx + ci / (ci - cn)) / REAL(%d);\n    return found;\n}\n\n",
        d);

    put(b, "bool has_sign_change(REAL c[N])\n{\n    return c[%d] == 0.0", d);
    for (int i = 0; i < d; i++)
        put(b, "\n        || c[%d] == 0.0 || (c[%d] < 0.0) != (c[%d] < 0.0)", i,
            i, i + 1);
    put(b, ";\n}\n\n");

    put(b, "bool isolated(REAL c[N])\n{\n    int changes = 0");
    for (int i = 0; i < d; i++)
        put(b, "\n        + ((c[%d] < 0.0) != (c[%d] < 0.0) ? 1 : 0)", i, i + 1);
    put(b, ";\n    return changes == 1 && c[0] != 0.0 && c[%d] != 0.0;\n}\n\n",
        d);
}

/* ---- rolled variants: a loop over the levels (or rows) around one level
 * written out, so the code grows as d instead of d^2 while every array
 * index stays constant. Entries past the live part of a level are either
 * harmless (computed from live entries and never read) or kept by a
 * select. ---- */

/* One de Casteljau level over all of c[0..n-1] (entries past the level's
 * live part are computed from live ones and never read). */
static void gen_level_all(strbuf *b, int n, const char *c)
{
    for (int i = 0; i + 1 < n; i++)
        put(b, "        %s[%d] = s * %s[%d] + t * %s[%d];\n", c, i, c, i, c,
            i + 1);
}

static void gen_basis_rolled(strbuf *b, int d)
{
    /* b[i] = 0 past the current degree, so every step updates all d */
    put(b, "void bern_basis(REAL t, out REAL b[N], out REAL db[N])\n{\n"
           "    REAL s = 1.0 - t;\n");
    for (int i = 0; i <= d; i++)
        put(b, "    b[%d] = REAL(%d.0);\n", i, i == 0);
    put(b, "    for (int k = 1; k < %d; k++) {\n", d + 1);
    put(b, "        if (k == %d) {\n", d);
    for (int i = 0; i <= d; i++) {
        put(b, "            db[%d] = REAL(%d) * (", i, d);
        put(b, i > 0 ? "b[%d]" : "REAL(0.0)", i - 1);
        put(b, i < d ? " - b[%d]);\n" : ");\n", i);
    }
    put(b, "        }\n");
    for (int i = d; i >= 1; i--)
        put(b, "        b[%d] = s * b[%d] + t * b[%d];\n", i, i, i - 1);
    put(b, "        b[0] = s * b[0];\n    }\n}\n\n");
}

static void gen_eval_rolled(strbuf *b, int d)
{
    put(b, "REAL bern_eval(REAL c[N], REAL t)\n{\n    REAL s = 1.0 - t;\n"
           "    for (int k = 0; k < %d; k++) {\n", d);
    gen_level_all(b, d + 1, "c");
    put(b, "    }\n    return c[0];\n}\n\n");

    put(b, "REAL bern_eval_deriv(REAL c[N], REAL t)\n{\n    REAL s = 1.0 - t;\n");
    for (int i = 0; i < d; i++)
        put(b, "    c[%d] = c[%d] - c[%d];\n", i, i + 1, i);
    put(b, "    for (int k = 0; k < %d; k++) {\n", d - 1);
    gen_level_all(b, d, "c");
    put(b, "    }\n    return REAL(%d) * c[0];\n}\n\n", d);

    put(b, "void bern_eval2(REAL c[N], REAL t, out REAL p, out REAL dp)\n"
           "{\n    REAL s = 1.0 - t;\n    for (int k = 0; k < %d; k++) {\n",
        d - 1);
    gen_level_all(b, d + 1, "c");
    put(b, "    }\n    p = s * c[0] + t * c[1];\n"
           "    dp = REAL(%d) * (c[1] - c[0]);\n}\n\n", d);
}

/* In place, level k of d: the left polygon builds up from the top
 * (c[i] for i >= k), the right one from the bottom (c[i], i <= d - k). */
static void gen_side_rolled(strbuf *b, int d, int left, const char *c)
{
    put(b, "    for (int k = 1; k <= %d; k++) {\n", d);
    if (left)
        for (int i = d; i >= 1; i--)
            put(b, "        %s[%d] = %d >= k ? s * %s[%d] + t * %s[%d] : "
                   "%s[%d];\n", c, i, i, c, i - 1, c, i, c, i);
    else
        for (int i = 0; i < d; i++)
            put(b, "        %s[%d] = k <= %d ? s * %s[%d] + t * %s[%d] : "
                   "%s[%d];\n", c, i, d - i, c, i, c, i + 1, c, i);
    put(b, "    }\n");
}

static void gen_split_rolled(strbuf *b, int d)
{
    put(b, "void bern_split(REAL c[N], REAL t, out REAL l[N], out REAL r[N])\n"
           "{\n    REAL s = 1.0 - t;\n    l = c;\n    r = c;\n");
    gen_side_rolled(b, d, 1, "l");
    gen_side_rolled(b, d, 0, "r");
    put(b, "}\n\n");

    put(b, "void bern_left(inout REAL c[N], REAL t)\n{\n    REAL s = 1.0 - t;\n");
    gen_side_rolled(b, d, 1, "c");
    put(b, "}\n\n");

    put(b, "void bern_right(inout REAL c[N], REAL t)\n{\n    REAL s = 1.0 - t;\n");
    gen_side_rolled(b, d, 0, "c");
    put(b, "}\n\n");
}

/* Row j of a contraction into out[k] (and out2[k] with the second
 * basis), from table T (a fetch macro of glsl/common.glsl): written out
 * for row j, or (j < 0) as the body of a loop over j. */
static void gen_contract_row(strbuf *b, int n, int j, const char *table,
                             const char *out, const char *basis,
                             const char *out2, const char *basis2)
{
    static const char comp[4] = {'x', 'y', 'z', 'w'};
    int nq = (n + 3) / 4;
    char jv[16], ind[16];
    snprintf(jv, sizeof jv, j < 0 ? "j" : "%d", j);
    snprintf(ind, sizeof ind, "%s", j < 0 ? "        " : "    ");
    for (int q = 0; q < nq; q++) {
        if (j < 0)
            put(b, "%sh = %s(base + j * %d + %d);\n", ind, table, nq, q);
        else
            put(b, "%sh = %s(base + %d);\n", ind, table, j * nq + q);
        for (int e = 0; e < 4 && 4 * q + e < n; e++) {
            put(b, "%s%s[%d] += %s[%s] * h.%c;\n", ind, out, 4 * q + e, basis,
                jv, comp[e]);
            if (out2)
                put(b, "%s%s[%d] += %s[%s] * h.%c;\n", ind, out2, 4 * q + e,
                    basis2, jv, comp[e]);
        }
    }
}

/* name(base, bv, out): out_k = sum_j B_j(v) T[j][k] from the column table
 * that the fetch macro `table` reads; rolled: a loop over j. */
static void gen_contract_one(strbuf *b, int n, int rolled, const char *name,
                             const char *table)
{
    put(b, "void %s(int base, REAL bv[N], out REAL o[N])\n{\n    VEC4 h;\n",
        name);
    for (int k = 0; k < n; k++)
        put(b, "    o[%d] = 0.0;\n", k);
    if (rolled)
        put(b, "    for (int j = 0; j < %d; j++) {\n", n);
    for (int j = 0; j < (rolled ? 1 : n); j++)
        gen_contract_row(b, n, rolled ? -1 : j, table, "o", "bv", NULL, NULL);
    put(b, rolled ? "    }\n}\n\n" : "}\n\n");
}

/* c_k = sum_j B_j(v) H[j][k] (and cv with B_j'(v)) from the column
 * tables, one vector load per group of four k; rolled: a loop over j. */
static void gen_contract(strbuf *b, int d, int rolled)
{
    int n = d + 1;
    put(b, "void contract(int base, REAL bv[N], REAL dbv[N], out REAL c[N], "
           "out REAL cv[N])\n{\n    VEC4 h;\n");
    for (int k = 0; k < n; k++)
        put(b, "    c[%d] = 0.0;\n    cv[%d] = 0.0;\n", k, k);
    if (rolled)
        put(b, "    for (int j = 0; j < %d; j++) {\n", n);
    for (int j = 0; j < (rolled ? 1 : n); j++)
        gen_contract_row(b, n, rolled ? -1 : j, "H_FETCH", "c", "bv", "cv", "dbv");
    put(b, rolled ? "    }\n}\n\n" : "}\n\n");

    gen_contract_one(b, n, rolled, "contract_u_poly", "HU_FETCH");
    gen_contract_one(b, n, rolled, "contract_abs_poly", "HA_FETCH");
}

/* Index of the first sign change (or zero) of the polygon c[0..d], -1 if
 * none: the start of the knot-insertion window. */
static void gen_first_change(strbuf *b, int d)
{
    put(b, "int first_change(REAL c[N])\n{\n    int i = c[0] == 0.0 ? 0 : -1;\n");
    for (int j = d - 1; j >= 0; j--)
        put(b, "    if (c[%d] == 0.0 || (c[%d] < 0.0) != (c[%d] < 0.0)) i = %d;\n",
            j + 1, j, j + 1, j);
    put(b, "    return c[0] == 0.0 ? 0 : i;\n}\n\n");
}

/*
 * The knot-insertion window (glsl/roots.glsl has the method): W = 2d+2
 * B-spline coefficients c[j] = P(u[j], ..., u[j+d-1]) (blossom values of
 * the one polynomial P) over W+d-1 knots u, with the polygon's first sign
 * change held at slot A = d-1. Inserting x changes only the slots 1..2d-1
 * (locality), so every loop below is written out with constant indices.
 */
static void gen_knot(strbuf *b, int d)
{
    int w = 2 * d + 2, nk = w + d - 1, a = d - 1;
    put(b, "#if ROOT_METHOD == AS_ROOT_KNOT\n");
    gen_first_change(b, d);

    /* Bernstein coefficients on [a, b] are P(a^(d-k) b^k): pad with a on
     * the left and b on the right, first sign change r slots right. */
    put(b, "void knot_window(REAL cb[N], REAL a, REAL b, int r, out REAL c[%d], "
           "out REAL u[%d])\n{\n", w, nk);
    for (int s = 0; s < w; s++)
        put(b, "    c[%d] = cb[clamp(%d - r, 0, %d)];\n", s, s, d);
    for (int s = 0; s < nk; s++)
        put(b, "    u[%d] = %d < %d + r ? a : b;\n", s, s, d);
    put(b, "}\n\n");

    /* First sign change among the first nv slots, -1 if none. */
    put(b, "int knot_first_change(REAL c[%d], int nv)\n{\n    int i = -1;\n", w);
    for (int j = w - 2; j >= 0; j--)
        put(b, "    if (%d < nv && (c[%d] == 0.0 || (c[%d] < 0.0) != (c[%d] < 0.0)))"
               " i = %d;\n", j + 1, j + 1, j, j + 1, j);
    put(b, "    return i;\n}\n\n");

    /* Drop the leftmost slot, pad on the right with P(b, ..., b). */
    put(b, "void knot_shift(inout REAL c[%d], inout REAL u[%d], REAL cend, "
           "REAL b)\n{\n", w, nk);
    for (int j = 0; j + 1 < w; j++)
        put(b, "    c[%d] = c[%d];\n", j, j + 1);
    put(b, "    c[%d] = cend;\n", w - 1);
    for (int k = 0; k + 1 < nk; k++)
        put(b, "    u[%d] = u[%d];\n", k, k + 1);
    put(b, "    u[%d] = b;\n}\n\n", nk - 1);

    /* Greville abscissae of slots A and A+1, each from its own d knots. */
    put(b, "void knot_greville(REAL u[%d], out REAL g0, out REAL g1)\n{\n"
           "    REAL s = u[%d]", nk, a);
    for (int k = a + 1; k < a + d; k++)
        put(b, " + u[%d]", k);
    put(b, ";\n    g0 = s / REAL(%d);\n    g1 = (s - u[%d] + u[%d]) / REAL(%d);\n}\n\n",
        d, a, a + d, d);

    /* Boehm's algorithm for x in [u[A], u[2d-1]]: slot j becomes
     * (1-l) c[j-1] + l c[j], l = (x - u[j-1]) / (u[j+d-1] - u[j-1]) clamped
     * to [0, 1]; slots from 2d on can only move right by one. Knots up to
     * u[A] are <= x and stay. Descending, so the right side is still old. */
    put(b, "void knot_insert(inout REAL c[%d], inout REAL u[%d], REAL x)\n{\n"
           "    REAL den, l;\n", w, nk);
    for (int j = w - 1; j >= 2 * d; j--)
        put(b, "    c[%d] = c[%d];\n", j, j - 1);
    for (int j = 2 * d - 1; j >= 1; j--)
        put(b, "    den = u[%d] - u[%d];\n"
               "    l = den > 0.0 ? clamp((x - u[%d]) / den, REAL(0.0), REAL(1.0))"
               " : (x >= u[%d] ? REAL(1.0) : REAL(0.0));\n"
               "    c[%d] = mix(c[%d], c[%d], l);\n",
            j + d - 1, j - 1, j - 1, j - 1, j, j - 1, j);
    for (int k = nk - 1; k > a; k--)
        put(b, "    u[%d] = u[%d] <= x ? u[%d] : max(u[%d], x);\n", k, k, k,
            k - 1);
    put(b, "}\n#endif\n\n");
}

int as__kernels_rolled(int d)
{
    return d > AS_KERNELS_ROLLED_ABOVE;
}

char *as__glsl_kernels(int d, int rolled)
{
    strbuf b = {0};
    put(&b, "// Generated for degree %d by src/gl_kernels.c (%s).\n\n", d,
        rolled ? "rolled" : "unrolled");
    if (rolled) {
        gen_basis_rolled(&b, d);
        gen_eval_rolled(&b, d);
        gen_split_rolled(&b, d);
        gen_scans(&b, d);
        gen_contract(&b, d, 1);
    } else {
        gen_basis(&b, d);
        gen_eval(&b, d);
        gen_split(&b, d);
        gen_scans(&b, d);
        gen_contract(&b, d, 0);
    }
    gen_knot(&b, d); /* O(d) lines a function: unrolled in both styles */
    if (b.failed) {
        free(b.s);
        as__fail(AS_ERR_NOMEM, "out of memory generating shader kernels");
        return NULL;
    }
    return b.s;
}
