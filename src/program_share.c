/*
 * Repeated subexpressions of a compiled program computed once.
 *
 * Why: surf's and SURFER's files write rotated coordinates out in every
 * power (surf's chmutov_pn_16 scene: 997 operations, 233 once shared),
 * and the program is evaluated at every
 * interpolation point of the view frustum form, at the octree's samples
 * and along every re-traced ray. docs/DESIGN.md ("Evaluating f").
 *
 * How: the postfix program is run symbolically, every value becoming a
 * node of a DAG in which equal operations on equal operands are one node
 * (bindings' STORE/LOAD become plain edges); the DAG is then written out
 * again in postfix order, a node used more than once (other than a
 * variable or a constant, as cheap to push again as to load) stored in a
 * slot the first time and loaded after, its slot freed after its last
 * use. The
 * same operations run on the same operands in the same order, so every
 * value is bit for bit what the program computed before (ADD and MUL are
 * matched in either operand order: IEEE addition and multiplication are
 * commutative).
 */
#include "internal.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct node {
    int op, arg, a, b; /* a, b: operand nodes or -1 */
    int refs;          /* edges into the node from the root's DAG */
    int slot;          /* while written out: its slot, or -1 */
    int left;          /* uses still to come */
} node;

typedef struct sharer {
    const as_program *p;
    node *nodes;
    int n;
    int *table; /* open addressing, node index or -1 */
    size_t mask;
} sharer;

static uint64_t mix(uint64_t h, uint64_t v)
{
    h ^= v + 0x9e3779b97f4a7c15u + (h << 6) + (h >> 2);
    return h;
}

static uint64_t node_hash(const sharer *S, const node *x)
{
    uint64_t h = mix((uint64_t)x->op, (uint64_t)(unsigned)x->a);
    h = mix(h, (uint64_t)(unsigned)x->b);
    if (x->op == AS_OP_CONST) {
        uint64_t bits;
        memcpy(&bits, &S->p->consts[x->arg], sizeof bits);
        return mix(h, bits);
    }
    return mix(h, (uint64_t)(unsigned)x->arg);
}

static int node_equal(const sharer *S, const node *x, const node *y)
{
    if (x->op != y->op || x->a != y->a || x->b != y->b)
        return 0;
    if (x->op == AS_OP_CONST)
        return memcmp(&S->p->consts[x->arg], &S->p->consts[y->arg],
                      sizeof(double)) == 0;
    return x->arg == y->arg;
}

/* The node for (op, arg, a, b): an equal one if there is one, else a new
 * one. At most one node per operation of the program, so no growth. */
static int intern(sharer *S, int op, int arg, int a, int b)
{
    if ((op == AS_OP_ADD || op == AS_OP_MUL) && a > b) {
        int t = a;
        a = b;
        b = t;
    }
    if (op == AS_OP_NEG)
        arg = 0;
    node x = {op, arg, a, b, 0, -1, 0};
    size_t i = node_hash(S, &x) & S->mask;
    for (; S->table[i] >= 0; i = (i + 1) & S->mask)
        if (node_equal(S, &S->nodes[S->table[i]], &x))
            return S->table[i];
    S->nodes[S->n] = x;
    S->table[i] = S->n;
    return S->n++;
}

/* Runs the program on nodes; returns the root, or -1 if it is malformed
 * (as__program_finish reports that). stack holds nops ints, slots
 * nslots. */
static int build(sharer *S, int *stack, int *slots)
{
    const as_program *p = S->p;
    int sp = 0;
    for (int i = 0; i < p->nslots; i++)
        slots[i] = -1;
    for (int o = 0; o < p->nops; o++) {
        int op = p->ops[o].op, arg = p->ops[o].arg;
        switch (op) {
        case AS_OP_CONST: case AS_OP_VAR:
            stack[sp++] = intern(S, op, arg, -1, -1);
            break;
        case AS_OP_LOAD:
            if (arg < 0 || arg >= p->nslots || slots[arg] < 0)
                return -1;
            stack[sp++] = slots[arg];
            break;
        case AS_OP_STORE:
            if (sp < 1 || arg < 0 || arg >= p->nslots)
                return -1;
            slots[arg] = stack[--sp];
            break;
        case AS_OP_NEG: case AS_OP_POW:
            if (sp < 1)
                return -1;
            stack[sp - 1] = intern(S, op, arg, stack[sp - 1], -1);
            break;
        default: /* ADD, SUB, MUL */
            if (sp < 2)
                return -1;
            sp--;
            stack[sp - 1] = intern(S, op, 0, stack[sp - 1], stack[sp]);
            break;
        }
    }
    return sp == 1 ? stack[0] : -1;
}

/* refs of every node reachable from root (each edge counted once). */
static void count_refs(sharer *S, int root, int *todo)
{
    int n = 0;
    S->nodes[root].refs = 1;
    todo[n++] = root;
    while (n > 0) {
        node *x = &S->nodes[todo[--n]];
        int kids[2] = {x->a, x->b};
        for (int k = 0; k < 2; k++)
            if (kids[k] >= 0 && S->nodes[kids[k]].refs++ == 0)
                todo[n++] = kids[k];
    }
}

typedef struct writer {
    as_op *ops;
    int nops;
    int *free_slots, nfree, nslots;
} writer;

static void put(writer *W, int op, int arg)
{
    W->ops[W->nops].op = op;
    W->ops[W->nops].arg = arg;
    W->nops++;
}

/* A later use of a stored node: load it, and free its slot after the
 * last. */
static void reuse(writer *W, node *x)
{
    put(W, AS_OP_LOAD, x->slot);
    if (--x->left == 0)
        W->free_slots[W->nfree++] = x->slot;
}

/* Writes the DAG below root in postfix order, iteratively (a long sum is
 * a deep chain). todo holds 2 ints per node. */
static void write_out(sharer *S, int root, writer *W, int *todo)
{
    int n = 0;
    todo[n++] = root;
    todo[n++] = 0; /* 0: operands not written yet, 1: they are */
    while (n > 0) {
        int stage = todo[--n], id = todo[--n];
        node *x = &S->nodes[id];
        if (stage == 0 && x->slot >= 0) {
            reuse(W, x);
            continue;
        }
        if (stage == 0) {
            todo[n++] = id;
            todo[n++] = 1;
            int kids[2] = {x->b, x->a}; /* a first: pushed last */
            for (int k = 0; k < 2; k++)
                if (kids[k] >= 0) {
                    todo[n++] = kids[k];
                    todo[n++] = 0;
                }
            continue;
        }
        put(W, x->op, x->arg);
        if (x->refs > 1 && x->a >= 0) { /* a leaf costs what a load does */
            x->slot = W->nfree > 0 ? W->free_slots[--W->nfree]
                                   : W->nslots++;
            x->left = x->refs - 1;
            put(W, AS_OP_STORE, x->slot);
            put(W, AS_OP_LOAD, x->slot);
        }
    }
}

as_status as__program_share(as_program *p)
{
    if (p->nops == 0)
        return AS_OK;
    size_t cap = 2;
    while (cap < 2 * (size_t)p->nops)
        cap *= 2;
    sharer S = {.p = p, .mask = cap - 1};
    size_t n = (size_t)p->nops;
    S.nodes = malloc(n * sizeof *S.nodes);
    S.table = malloc(cap * sizeof *S.table);
    /* the walk's stack: 2 ints an entry, at most 2 entries a node + 1 */
    int *todo = malloc((4 * n + 4) * sizeof *todo);
    int *stack = malloc(n * sizeof *stack);
    int *slots = malloc(((size_t)p->nslots + 1) * sizeof *slots);
    int *free_slots = malloc(n * sizeof *free_slots);
    /* each node is written once and loaded once per extra use, each
     * stored node adds a STORE and a LOAD: at most 3 ops per edge */
    as_op *ops = malloc(3 * n * sizeof *ops);
    as_status st = AS_OK;
    if (!S.nodes || !S.table || !todo || !stack || !slots || !free_slots ||
        !ops) {
        st = as__fail(AS_ERR_NOMEM, "out of memory compiling the equation");
        goto done;
    }
    memset(S.table, 0xff, cap * sizeof *S.table);
    int root = build(&S, stack, slots);
    if (root < 0)
        goto done; /* malformed: left to as__program_finish to report */
    count_refs(&S, root, todo);
    writer W = {.ops = ops, .free_slots = free_slots};
    write_out(&S, root, &W, todo);
    if (W.nops < p->nops) { /* keep the shorter program only */
        free(p->ops);
        p->ops = ops;
        p->ops_cap = 3 * n * sizeof *ops;
        p->nops = W.nops;
        p->nslots = W.nslots;
        ops = NULL;
    }
done:
    free(S.nodes);
    free(S.table);
    free(todo);
    free(stack);
    free(slots);
    free(free_slots);
    free(ops);
    return st;
}
