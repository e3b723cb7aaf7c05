/* The compiled program's shared subexpressions (src/program_share.c):
 * the shared program computes bit for bit what the program as written
 * computes, and is shorter where subexpressions repeat. */
#include "internal.h"
#include "util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A copy of p's operations and constants (no slots grown beyond p's). */
static void program_copy(const as_program *p, as_program *q)
{
    memset(q, 0, sizeof *q);
    for (int i = 0; i < p->nconsts; i++)
        TU_OK(as__program_const(q, p->consts[i]));
    q->nops = 0; /* keep the constants, not their CONST ops */
    for (int o = 0; o < p->nops; o++)
        TU_OK(as__program_emit(q, p->ops[o].op, p->ops[o].arg));
    q->nslots = p->nslots;
}

/* p's values at n points, with its own stack check (no sharing). */
static void eval_plain(as_program *p, int n, const double *x,
                       const double *y, const double *z, double *out)
{
    int depth = 0, maxd = 0;
    for (int o = 0; o < p->nops; o++) {
        int op = p->ops[o].op;
        depth += op == AS_OP_CONST || op == AS_OP_VAR || op == AS_OP_LOAD ? 1
                 : op == AS_OP_NEG || op == AS_OP_POW                   ? 0
                                                                         : -1;
        maxd = depth > maxd ? depth : maxd;
    }
    p->max_stack = maxd;
    double *work = malloc(as__program_work_size(p) * sizeof *work);
    assert_non_null(work);
    as__program_eval(p, n, x, y, z, work, out);
    free(work);
}

/* Random postfix code for a value of depth up to `depth`; with
 * probability 0.33 a subexpression already written is written again. */
typedef struct gen {
    as_program *p;
    int starts[256], ends[256], n;
} gen;

static void emit_random(gen *G, int depth)
{
    int start = G->p->nops;
    double r = tu_uniform(0, 1);
    if (G->n > 0 && r < 0.33) {
        int k = (int)tu_uniform(0, G->n);
        for (int o = G->starts[k]; o < G->ends[k]; o++)
            TU_OK(as__program_emit(G->p, G->p->ops[o].op, G->p->ops[o].arg));
    } else if (depth == 0 || r < 0.38) {
        if (tu_uniform(0, 1) < 0.6)
            TU_OK(as__program_emit(G->p, AS_OP_VAR, (int)tu_uniform(0, 3)));
        else
            TU_OK(as__program_const(G->p, tu_uniform(-2, 2)));
    } else if (r < 0.44) {
        emit_random(G, depth - 1);
        TU_OK(as__program_emit(G->p, AS_OP_NEG, 0));
    } else if (r < 0.5) {
        emit_random(G, depth - 1);
        TU_OK(as__program_emit(G->p, AS_OP_POW, 2 + (int)tu_uniform(0, 3)));
    } else {
        emit_random(G, depth - 1);
        emit_random(G, depth - 1);
        static const int ops[3] = {AS_OP_ADD, AS_OP_SUB, AS_OP_MUL};
        TU_OK(as__program_emit(G->p, ops[(int)tu_uniform(0, 3)], 0));
    }
    if (G->n < 256) {
        G->starts[G->n] = start;
        G->ends[G->n++] = G->p->nops;
    }
}

static void points(int n, double *x, double *y, double *z)
{
    for (int i = 0; i < n; i++) {
        x[i] = tu_uniform(-1.5, 1.5);
        y[i] = tu_uniform(-1.5, 1.5);
        z[i] = tu_uniform(-1.5, 1.5);
    }
}

/* Shares q (a copy of p) and checks it against p, bit for bit. */
static int check_shared(as_program *p)
{
    enum { N = 64 };
    double x[N], y[N], z[N], a[N], b[N];
    as_program q;
    program_copy(p, &q);
    TU_OK(as__program_finish(&q));
    assert_true(q.nops <= p->nops);
    points(N, x, y, z);
    eval_plain(p, N, x, y, z, a);
    double *work = malloc(as__program_work_size(&q) * sizeof *work);
    assert_non_null(work);
    as__program_eval(&q, N, x, y, z, work, b);
    free(work);
    assert_memory_equal(a, b, sizeof a);
    int n = q.nops;
    as__program_free(&q);
    return n;
}

static void test_random_programs_keep_their_values(void **state)
{
    (void)state;
    tu_seed(11);
    int shorter = 0;
    for (int t = 0; t < 200; t++) {
        as_program p = {0};
        gen G = {.p = &p};
        emit_random(&G, 6);
        emit_random(&G, 6);
        TU_OK(as__program_emit(&p, AS_OP_MUL, 0));
        shorter += check_shared(&p) < p.nops;
        as__program_free(&p);
    }
    print_message("%d of 200 programs shorter\n", shorter);
    assert_true(shorter > 50); /* repeats are common in these programs */
}

/* Bindings (STORE/LOAD) become edges; a binding never loaded is gone. */
static void test_bindings_and_repeats(void **state)
{
    (void)state;
    as_program p = {0};
    /* a = 0.3x - 0.2y; unused = z; (0.3x - 0.2y)^3 * a + a */
    TU_OK(as__program_const(&p, 0.3));
    TU_OK(as__program_emit(&p, AS_OP_VAR, 0));
    TU_OK(as__program_emit(&p, AS_OP_MUL, 0));
    TU_OK(as__program_const(&p, 0.2));
    TU_OK(as__program_emit(&p, AS_OP_VAR, 1));
    TU_OK(as__program_emit(&p, AS_OP_MUL, 0));
    TU_OK(as__program_emit(&p, AS_OP_SUB, 0));
    TU_OK(as__program_emit(&p, AS_OP_STORE, 0));
    TU_OK(as__program_emit(&p, AS_OP_VAR, 2));
    TU_OK(as__program_emit(&p, AS_OP_STORE, 1));
    for (int o = 0; o < 7; o++) /* 0.3x - 0.2y written out again */
        TU_OK(as__program_emit(&p, p.ops[o].op, p.ops[o].arg));
    TU_OK(as__program_emit(&p, AS_OP_POW, 3));
    TU_OK(as__program_emit(&p, AS_OP_LOAD, 0));
    TU_OK(as__program_emit(&p, AS_OP_MUL, 0));
    TU_OK(as__program_emit(&p, AS_OP_LOAD, 0));
    TU_OK(as__program_emit(&p, AS_OP_ADD, 0));
    p.nslots = 2;
    /* 7 ops for the difference, stored and loaded (2), 2 loads, POW,
     * MUL, ADD */
    assert_int_equal(check_shared(&p), 14);
    as__program_free(&p);
}

/* A sum of 100,000 terms is a chain 100,000 deep: written out without
 * recursion, with the same value. */
static void test_deep_chain(void **state)
{
    (void)state;
    as_program p = {0};
    TU_OK(as__program_emit(&p, AS_OP_VAR, 0));
    for (int i = 0; i < 100000; i++) {
        TU_OK(as__program_const(&p, 1.0 + i % 7));
        TU_OK(as__program_emit(&p, AS_OP_VAR, i % 3));
        TU_OK(as__program_emit(&p, AS_OP_MUL, 0));
        TU_OK(as__program_emit(&p, AS_OP_ADD, 0));
    }
    /* 21 distinct products, each computed once */
    assert_true(check_shared(&p) < p.nops * 3 / 4);
    as__program_free(&p);
}

/* surf's rotated Chmutov scene: its powers of the same rotated
 * coordinates are computed once, and f keeps its values (the parsed
 * equation against its expanded polynomial). */
static void test_rotated_scene_shrinks(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_load_file(&s, "bench/scenes/chmutov_pn_16.surf"));
    TU_OK(as_scene_compile(&s));
    as_program *p = &s.eq->prog;
    assert_true(p->nops < 300); /* 997 as written */
    double *work = malloc(as__program_work_size(p) * sizeof *work);
    assert_non_null(work);
    tu_seed(3);
    for (int k = 0; k < 20; k++) {
        double x, y, z, v;
        points(1, &x, &y, &z);
        as__program_eval(p, 1, &x, &y, &z, work, &v);
        TU_CLOSE(v, as__poly_eval(&s.eq->poly, x, y, z), 1e-11,
                 as__poly_eval_abs(&s.eq->poly, fabs(x), fabs(y), fabs(z)));
    }
    free(work);
    as_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_programs_keep_their_values),
        cmocka_unit_test(test_bindings_and_repeats),
        cmocka_unit_test(test_deep_chain),
        cmocka_unit_test(test_rotated_scene_shrinks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
