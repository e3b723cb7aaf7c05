/*
 * Object-space bounds: the clip region subdivided as an octree, keeping
 * only the cells that can hold part of the surface, and the screen tiles'
 * depth ranges and slabs fitted to those cells.
 *
 * A cell's test: expand f in the cell's local coordinates
 * x = lo + (hi - lo) s, s in [0,1]^3 (a Taylor shift and a scaling per
 * axis, in double, over the small cell where the expansion is well
 * conditioned), convert the monomials to the tensor Bernstein basis of
 * degree d per axis, and drop the cell if all the coefficients have one
 * sign beyond their rounding bound: f is a convex combination of them, so
 * it has no zero there. docs/DESIGN.md ("Object-space bounds") gives the
 * measurements.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

size_t as__cell_work_size(int d)
{
    size_t n = (size_t)d + 1;
    return 2 * n * n + n * n * n;
}

/*
 * An axis of a cube c[(i n + j) n + k] (n = d + 1): its stride sa, and
 * the strides s1 and s2 of the other two axes' indices (e1, e2), which
 * pick a line. Every line gets the same sequence of operations as it
 * would on its own (so the results are the same to the bit), but the
 * innermost loops run across lines, which are independent, instead of
 * along a line's own recurrence, where each step waits for the last
 * (DESIGN.md, "Object-space bounds": the whole form 1.1-1.3x faster).
 */
typedef struct cube_axis {
    ptrdiff_t sa, s1, s2;
} cube_axis;

/* p(x) -> p(x0 + h s) along axis a for the lines (e1, e2), e1 + e2 <= d,
 * that hold monomials up to d - e1 - e2 (a Taylor shift by repeated
 * synthetic division, then the scaling by h^m). */
static void shift_axis(double *c, int d, cube_axis a, double x0, double h)
{
    for (int s = 0; s < d; s++)
        for (int t = d - 1; t >= s; t--) {
            /* lines whose length reaches t + 2 */
            double *lo = c + t * a.sa, *up = lo + a.sa;
            for (int e1 = 0; e1 <= d - t - 1; e1++)
                for (int e2 = 0; e1 + e2 <= d - t - 1; e2++) {
                    ptrdiff_t o = e1 * a.s1 + e2 * a.s2;
                    lo[o] += x0 * up[o];
                }
        }
    double hm = 1;
    for (int m = 0; m <= d; m++, hm *= h)
        for (int e1 = 0; e1 <= d - m; e1++)
            for (int e2 = 0; e1 + e2 <= d - m; e2++)
                c[m * a.sa + e1 * a.s1 + e2 * a.s2] *= hm;
}

/* w[i (d+1) + k] = C(i,k)/C(d,k) for k <= i <= d, built up by the ratio
 * of successive terms: the weights of the monomial -> Bernstein change. */
static void bernstein_weights(int d, double *w)
{
    for (int i = 0; i <= d; i++) {
        double r = 1;
        for (int k = 0; k <= i; k++) {
            w[i * (d + 1) + k] = r;
            if (k < i)
                r *= (double)(i - k) / (d - k);
        }
    }
}

/* o[k] += a c[k] for k < len, four k at a time (AVX2 in the clones of
 * the bernstein_* below where the CPU has it; the same bits). */
static inline void add_scaled(double *restrict o, double a,
                              const double *restrict c, int len)
{
    as__v4d va = AS_V4_SPLAT(a);
    AS_FOR4(k, len, AS_V4(o + k) += va * AS_V4(c + k), o[k] += a * c[k]);
}

/* Monomial -> Bernstein coefficients of degree d along each axis of the
 * cube, from c into o: o_t = sum_{u <= min(t, top)} C(t,u)/C(d,u) c_u
 * along a line, summed in order of u, with the weights w of
 * bernstein_weights (wt: the same transposed), where top is the line's
 * highest monomial. Along x the lines (j, k) hold monomials up to
 * d - j - k (the other entries of o are left 0); once x is converted,
 * along y the lines (i, k) up to d - k; along z all. */
AS_AVX2_CLONES static void bernstein_x(int d, const double *w,
                                       const double *restrict c,
                                       double *restrict o)
{
    int n = d + 1;
    size_t n2 = (size_t)n * n;
    memset(o, 0, n2 * n * sizeof *o);
    for (int t = 0; t <= d; t++)
        for (int u = 0; u <= t; u++)
            for (int j = 0; j <= d - u; j++)
                add_scaled(o + t * n2 + j * n, w[t * n + u],
                           c + u * n2 + j * n, d - u - j + 1);
}

AS_AVX2_CLONES static void bernstein_y(int d, const double *w,
                                       const double *restrict c,
                                       double *restrict o)
{
    int n = d + 1;
    size_t n2 = (size_t)n * n;
    memset(o, 0, n2 * n * sizeof *o);
    for (int i = 0; i <= d; i++)
        for (int t = 0; t <= d; t++)
            for (int u = 0; u <= t; u++)
                add_scaled(o + i * n2 + t * n, w[t * n + u], c + i * n2 + u * n,
                           d - u + 1);
}

AS_AVX2_CLONES static void bernstein_z(int d, const double *wt,
                                       const double *restrict c,
                                       double *restrict o)
{
    int n = d + 1;
    size_t lines = (size_t)n * n;
    memset(o, 0, lines * n * sizeof *o);
    for (size_t r = 0; r < lines; r++) {
        const double *cl = c + r * n;
        double *ol = o + r * n;
        for (int u = 0; u <= d; u++)
            add_scaled(ol + u, cl[u], wt + u * n + u, d - u + 1);
    }
}

double as__cell_bernstein(const as_poly *p, const double lo[3],
                          const double hi[3], double *work, double *out)
{
    int d = p->deg, n = d + 1;
    ptrdiff_t n2 = (ptrdiff_t)n * n;
    const cube_axis x = {n2, n, 1}, y = {n, n2, 1}, z = {1, n2, n};
    double *w = work, *wt = work + n2, *c = work + 2 * n2;
    bernstein_weights(d, w);
    for (int t = 0; t <= d; t++)
        for (int u = 0; u <= d; u++)
            wt[u * n + t] = u <= t ? w[t * n + u] : 0;
    /* The sum of the magnitudes of the shifted monomials: shifting the
     * magnitudes by |lo| (all terms >= 0) and summing is their value at
     * s = 1, one evaluation instead of a second shift. */
    double m = as__poly_eval_abs(p, fabs(lo[0]) + (hi[0] - lo[0]),
                                 fabs(lo[1]) + (hi[1] - lo[1]),
                                 fabs(lo[2]) + (hi[2] - lo[2]));
    /* The monomials of f in the cell's coordinates: a shift per axis (the
     * exponents are triangular, i + j + k <= d, throughout). */
    memcpy(c, p->c, (size_t)(n2 * n) * sizeof *c);
    shift_axis(c, d, x, lo[0], hi[0] - lo[0]);
    shift_axis(c, d, y, lo[1], hi[1] - lo[1]);
    shift_axis(c, d, z, lo[2], hi[2] - lo[2]);
    bernstein_x(d, w, c, out);
    bernstein_y(d, w, out, c);
    bernstein_z(d, wt, c, out);
    /* Each Bernstein coefficient is a combination of the shifted
     * monomials with weights in [0, 1]: its rounding, and that of the
     * shift, stay below a few (3d + 3) ulps of the sum of their
     * magnitudes. The factor 4 covers the expansion's own rounding. */
    return 4.0 * (3 * d + 3) * DBL_EPSILON * m;
}

int as__cell_empty(int d, const double *b, double margin)
{
    size_t n3 = (size_t)(d + 1) * (d + 1) * (d + 1);
    int pos = 1, neg = 1;
    for (size_t i = 0; i < n3 && (pos || neg); i++) {
        pos &= b[i] > margin;
        neg &= b[i] < -margin;
    }
    return pos || neg;
}

/* ---- the octree ---- */

/* The root box: the clip region's bounding box. */
static void root_box(const as_clip *clip, double lo[3], double hi[3])
{
    for (int i = 0; i < 3; i++) {
        if (clip->kind == AS_CLIP_BOX) {
            lo[i] = clip->lo[i];
            hi[i] = clip->hi[i];
        } else {
            lo[i] = clip->center[i] - clip->radius;
            hi[i] = clip->center[i] + clip->radius;
        }
    }
}

/* Nonzero if the box meets the clip region. */
static int box_in_clip(const as_clip *clip, const double lo[3],
                       const double hi[3])
{
    if (clip->kind != AS_CLIP_SPHERE)
        return 1;
    double s = 0;
    for (int i = 0; i < 3; i++) {
        double c = fmin(fmax(clip->center[i], lo[i]), hi[i]);
        s += (c - clip->center[i]) * (c - clip->center[i]);
    }
    return s <= clip->radius * clip->radius;
}

/* Multiply-adds the Bernstein forms of one octree may take (the fuzz
 * build sets a smaller budget so that every input stays well inside its
 * time limit; the budget's path is fuzzed all the same). */
#ifndef AS_OCTREE_WORK_BUDGET
#define AS_OCTREE_WORK_BUDGET 1e8
#endif

/* Multiply-adds of a Bernstein form from f (as__cell_bernstein: the
 * monomials are triangular, so only the last axis is full) and of a
 * parent's eight children by subdivision (seven halvings of (d+1)^2
 * lines of d (d+1) / 2 averages). */
static double form_work(int d)
{
    return 1.25 * pow(d + 1.0, 4);
}

static double split_work(int d)
{
    return 3.5 * d * pow(d + 1.0, 3);
}

/* Bernstein forms from f in all, by degree: one costs about (d+1)^4
 * multiply-adds, so the budget keeps the octree to AS_OCTREE_WORK_BUDGET. */
static int cell_budget(int d)
{
    double per = pow(d + 1.0, 4);
    return (int)fmin(32768, fmax(512, AS_OCTREE_WORK_BUDGET / per));
}

/* Child ch (a bit per axis: the upper half) of the box blo..bhi. */
static void child_box(const double *blo, const double *bhi, int ch,
                      double lo[3], double hi[3])
{
    for (int i = 0; i < 3; i++) {
        double mid = 0.5 * (blo[i] + bhi[i]);
        lo[i] = (ch >> i & 1) ? mid : blo[i];
        hi[i] = (ch >> i & 1) ? bhi[i] : mid;
    }
}

/* Chunks of cells a claim takes: some per worker, so that the claims'
 * cost stays small and the last ones still balance. */
static size_t cell_chunk(size_t ncells, const as__pool *pool)
{
    return AS_MAX(1, ncells / (8 * (size_t)as__pool_threads(pool)));
}

/* The next level's boxes into next, in cell order: the kept children
 * (keep[c], a bit per child) of cells before cut, the cells from cut on
 * whole (past the budget); offset[c] (unless NULL) gets the index of cell
 * c's first child there. Returns the count. */
static int next_level(const double *cur, const uint8_t *keep, size_t ncur,
                      size_t cut, int *offset, double *next)
{
    int nnext = 0;
    for (size_t c = 0; c < ncur; c++) {
        const double *blo = cur + 6 * c, *bhi = blo + 3;
        if (c >= cut) {
            memcpy(next + 6 * nnext++, blo, 6 * sizeof *blo);
            continue;
        }
        if (offset)
            offset[c] = nnext;
        for (int ch = 0; ch < 8; ch++)
            if (keep[c] >> ch & 1) {
                child_box(blo, bhi, ch, next + 6 * nnext, next + 6 * nnext + 3);
                nnext++;
            }
    }
    return nnext;
}

/* ---- the octree from forms of each cell (degree 7 and up) ---- */

/* f (as written, in double) at the 27 points of the parent box's 3x3x3
 * grid of corners and midpoints, v[gx + 3 gy + 9 gz], and at its eight
 * children's centres, v[27 + child]: every child's corners and centre in
 * one batch of 35 instead of eight of 9. */
#define GRID_SAMPLES 35
static void parent_samples(const as_equation *eq, const double lo[3],
                           const double hi[3], double *work, double *v)
{
    double x[GRID_SAMPLES], y[GRID_SAMPLES], z[GRID_SAMPLES];
    double *o[3] = {x, y, z};
    for (int i = 0; i < 3; i++) {
        /* the same points as the children's own corners and centres */
        double mid = 0.5 * (lo[i] + hi[i]);
        double at[3] = {lo[i], mid, hi[i]};
        for (int g = 0; g < 27; g++)
            o[i][g] = at[i == 0 ? g % 3 : i == 1 ? g / 3 % 3 : g / 9];
        for (int ch = 0; ch < 8; ch++)
            o[i][27 + ch] = (ch >> i & 1) ? 0.5 * (mid + hi[i])
                                          : 0.5 * (lo[i] + mid);
    }
    as__equation_eval_points(eq, GRID_SAMPLES, x, y, z, work, v);
}

/* Nonzero if f takes both signs at child ch's corners and centre (from
 * parent_samples): then it surely crosses zero there and the cell is
 * kept without forming its Bernstein coefficients. A wrong sign from
 * rounding only keeps a cell, which is always safe. */
static int child_crosses(const double *v, int ch)
{
    int pos = v[27 + ch] > 0, neg = v[27 + ch] < 0;
    for (int c = 0; c < 8; c++) {
        int g = 0, scale = 1;
        for (int i = 0; i < 3; i++, scale *= 3)
            g += ((ch >> i & 1) + (c >> i & 1)) * scale;
        pos |= v[g] > 0;
        neg |= v[g] < 0;
    }
    return pos && neg;
}

/* One level of the octree on the pool: the cells cur[0..ncur), their
 * children's tests per cell (kept results in cell order, so the octree is
 * the same for any thread count). */
typedef struct level_job {
    const as_equation *eq;
    const as_clip *clip;
    const double *cur;
    uint8_t *test, *keep; /* per cell: children to test, children kept */
    double *work;         /* per worker: nwork + (d+1)^3 doubles        */
    size_t nwork;
} level_job;

/* First pass: per cell, the children that meet the clip region (keep)
 * and, of those, the ones whose sign samples do not show a crossing
 * (test): they need their Bernstein coefficients. */
static void level_samples(void *arg, int w, size_t begin, size_t end)
{
    level_job *j = arg;
    double *work = j->work + (size_t)w * (j->nwork + as__cube(j->eq->poly.deg));
    for (size_t c = begin; c < end; c++) {
        const double *blo = j->cur + 6 * c, *bhi = blo + 3;
        double v[GRID_SAMPLES];
        unsigned keep = 0, test = 0;
        parent_samples(j->eq, blo, bhi, work, v);
        for (int ch = 0; ch < 8; ch++) {
            double lo[3], hi[3];
            child_box(blo, bhi, ch, lo, hi);
            if (!box_in_clip(j->clip, lo, hi))
                continue;
            keep |= 1u << ch;
            if (!child_crosses(v, ch))
                test |= 1u << ch;
        }
        j->keep[c] = (uint8_t)keep;
        j->test[c] = (uint8_t)test;
    }
}

/* Second pass: the tested children shown empty leave keep. */
static void level_bernstein(void *arg, int w, size_t begin, size_t end)
{
    level_job *j = arg;
    int d = j->eq->poly.deg;
    double *work = j->work + (size_t)w * (j->nwork + as__cube(d));
    double *bern = work + j->nwork;
    for (size_t c = begin; c < end; c++) {
        const double *blo = j->cur + 6 * c, *bhi = blo + 3;
        for (int ch = 0; ch < 8; ch++) {
            double lo[3], hi[3];
            if (!(j->test[c] >> ch & 1))
                continue;
            child_box(blo, bhi, ch, lo, hi);
            double margin = as__cell_bernstein(&j->eq->poly, lo, hi, work,
                                               bern);
            if (as__cell_empty(d, bern, margin))
                j->keep[c] &= (uint8_t)~(1u << ch);
        }
    }
}

/* Cells below which a level's sign samples stay on the caller's thread. */
#define OCTREE_PARALLEL_CELLS 64

/* One level: every cell of j->cur split in eight, its children that meet
 * the clip region and cannot be shown empty into next, in order. Once the
 * budget of Bernstein forms is spent, the rest of the level's cells stay
 * whole (the budget is counted in cell order, as one thread would). */
static int octree_level(level_job *j, size_t ncur, int budget,
                        int *evaluated, as__pool *pool, double *next)
{
    /* 35 values of f a cell: the first levels' few cells stay on this
     * thread */
    as__pool *sp = ncur >= OCTREE_PARALLEL_CELLS ? pool : NULL;
    as__pool_run(sp, &(as__pool_loop){.n = ncur,
                                      .chunk = cell_chunk(ncur, sp),
                                      .body = level_samples, .arg = j});
    size_t cut = 0; /* the cells before cut take their Bernstein tests */
    for (; cut < ncur && *evaluated < budget; cut++)
        for (unsigned t = j->test[cut]; t; t &= t - 1)
            ++*evaluated;
    as__pool *bp = cut > 1 ? pool : NULL;
    as__pool_run(bp, &(as__pool_loop){.n = cut,
                                      .chunk = cell_chunk(cut, bp),
                                      .body = level_bernstein, .arg = j});
    return next_level(j->cur, j->keep, ncur, cut, NULL, next);
}

/* The octree by forms of each cell from f: cur holds the root box, next
 * room for as many; returns the level reached (cells: *cur, *ncur). */
static as_status build_sampled(const as_equation *eq, const as_clip *clip,
                               int max_level, as__pool *pool, double **cur,
                               double **next, int *ncur, as_octree *o)
{
    int d = eq->poly.deg, budget = cell_budget(d);
    int workers = as__pool_threads(pool);
    size_t cap = AS_OCTREE_MAX_CELLS;
    size_t nwork = AS_MAX(as__cell_work_size(d),
                          as__program_work_size(&eq->prog));
    double *work = malloc((size_t)workers * (nwork + as__cube(d)) *
                          sizeof *work);
    uint8_t *flags = malloc(cap / 8 * 2);
    if (!work || !flags) {
        free(work);
        free(flags);
        return as__fail(AS_ERR_NOMEM, "out of memory for the octree");
    }
    level_job j = {eq, clip, *cur, flags, flags + cap / 8, work, nwork};
    /* Level by level: split every kept cell in eight, keep the children
     * that meet the clip region and cannot be shown empty. */
    while (o->level < max_level && *ncur > 0 && 8 * (size_t)*ncur <= cap &&
           o->evaluated < budget) {
        j.cur = *cur;
        *ncur = octree_level(&j, (size_t)*ncur, budget, &o->evaluated, pool,
                             *next);
        double *t = *cur;
        *cur = *next;
        *next = t;
        o->level++;
    }
    free(work);
    free(flags);
    return AS_OK;
}

/* ---- the octree by subdivision of the parents' forms (up to degree 6) ---- */

/* The halves at s = 1/2 of nl lines of d + 1 consecutive coefficients,
 * by de Casteljau in registers: lo and hi (either may be src) get the
 * halves over [0, 1/2] and [1/2, 1]. */
static void halve_lines(int d, size_t nl, const double *src, double *lo,
                        double *hi)
{
    int n = d + 1;
    for (size_t o = 0; o < nl; o++) {
        double t[AS_MAX_DEGREE + 1];
        double *l = lo + o * n, *h = hi + o * n;
        memcpy(t, src + o * n, (size_t)n * sizeof *t);
        l[0] = t[0];
        h[d] = t[d];
        for (int r = 1; r <= d; r++) {
            for (int i = 0; i <= d - r; i++)
                t[i] = 0.5 * (t[i] + t[i + 1]);
            l[r] = t[0];
            h[d - r] = t[d - r];
        }
    }
}

/* a[e] = (a[e] + b[e]) / 2 for e < m, two at a time (which the compiler
 * turns into vector operations at -O2). */
static void average_rows(double *restrict a, const double *restrict b,
                         size_t m)
{
    size_t e = 0;
    for (; e + 2 <= m; e += 2) {
        double x0 = 0.5 * (a[e] + b[e]), x1 = 0.5 * (a[e + 1] + b[e + 1]);
        a[e] = x0;
        a[e + 1] = x1;
    }
    for (; e < m; e++)
        a[e] = 0.5 * (a[e] + b[e]);
}

/* The same for a tensor of outer x (d + 1) x inner doubles along its
 * middle axis (inner consecutive doubles per coefficient, so the averages
 * run over whole rows or planes); lo may be src, hi may not; tmp holds
 * (d + 1) inner. */
static void halve_rows(int d, size_t outer, size_t inner, const double *src,
                       double *lo, double *hi, double *tmp)
{
    size_t blk = (size_t)(d + 1) * inner, row = inner * sizeof *tmp;
    for (size_t o = 0; o < outer; o++) {
        double *l = lo + o * blk, *h = hi + o * blk;
        memcpy(tmp, src + o * blk, blk * sizeof *tmp);
        memcpy(l, tmp, row);
        memcpy(h + d * inner, tmp + d * inner, row);
        for (int r = 1; r <= d; r++) {
            for (int i = 0; i <= d - r; i++)
                average_rows(tmp + i * inner, tmp + (i + 1) * inner, inner);
            memcpy(l + r * inner, tmp, row);
            memcpy(h + (d - r) * inner, tmp + (d - r) * inner, row);
        }
    }
}

/* The eight children's forms kids[ch * (d+1)^3] of a cell's form b (child
 * ch as in child_box: bit i the upper half along axis i): z, then y, then
 * x halved. Each coefficient is reached by 3d averages of the parent's,
 * each rounded once, so it is within 3 d u max |b| of the exact
 * subdivision of b (u = DBL_EPSILON / 2; the caller allows twice that).
 * tmp holds (d+1)^3. */
static void split_form(int d, const double *b, double *kids, double *tmp)
{
    size_t n = (size_t)d + 1, n3 = n * n * n;
    halve_lines(d, n * n, b, kids, kids + 4 * n3);
    for (int c = 0; c < 8; c += 4)
        halve_rows(d, n, n, kids + c * n3, kids + c * n3,
                   kids + (c + 2) * n3, tmp);
    for (int c = 0; c < 8; c += 2)
        halve_rows(d, 1, n * n, kids + c * n3, kids + c * n3,
                   kids + (c + 1) * n3, tmp);
}

/* The smallest and largest coefficient of a form, and their sum (NaN if
 * any is), two at a time. */
static void form_range(size_t n3, const double *b, double r[3])
{
    double lo0 = INFINITY, lo1 = INFINITY, hi0 = -INFINITY, hi1 = -INFINITY,
           s0 = 0, s1 = 0;
    size_t e = 0;
    for (; e + 2 <= n3; e += 2) {
        double x0 = b[e], x1 = b[e + 1];
        lo0 = x0 < lo0 ? x0 : lo0;
        lo1 = x1 < lo1 ? x1 : lo1;
        hi0 = x0 > hi0 ? x0 : hi0;
        hi1 = x1 > hi1 ? x1 : hi1;
        s0 += x0;
        s1 += x1;
    }
    for (; e < n3; e++) {
        lo0 = b[e] < lo0 ? b[e] : lo0;
        hi0 = b[e] > hi0 ? b[e] : hi0;
        s0 += b[e];
    }
    r[0] = lo0 < lo1 ? lo0 : lo1;
    r[1] = hi0 > hi1 ? hi0 : hi1;
    r[2] = s0 + s1;
}

/* What a form within margin of the exact one says: FORM_EMPTY, one sign
 * beyond the margin (no zero in the cell); FORM_MIXED, coefficients of
 * both signs beyond it (the exact form has both: no Bernstein form of
 * the cell can drop it); FORM_UNSURE, neither, or a NaN. */
enum { FORM_EMPTY, FORM_MIXED, FORM_UNSURE };
static int form_signs(int d, const double *b, double margin)
{
    size_t n = (size_t)d + 1, n3 = n * n * n;
    int pos = 0, neg = 0;
    /* the corners first (f's values there): most kept cells show both
     * signs at once */
    for (int c = 0; c < 8; c++) {
        double v = b[(c & 1 ? d * n * n : 0) + (c & 2 ? d * n : 0) +
                     (c & 4 ? d : 0)];
        pos |= v > margin;
        neg |= v < -margin;
    }
    if (pos && neg)
        return FORM_MIXED;
    double r[3];
    form_range(n3, b, r);
    if (isnan(r[2]))
        return FORM_UNSURE;
    if (r[0] > margin || r[1] < -margin)
        return FORM_EMPTY;
    return r[1] > margin && r[0] < -margin ? FORM_MIXED : FORM_UNSURE;
}

/* The rounding bound of a child's form split from a parent's of bound m
 * and largest magnitude mag (split_form; the last term covers averages
 * that underflow). */
static double child_margin(int d, double m, double mag)
{
    return m + 3.0 * d * DBL_EPSILON * mag + (3.0 * d + 1) * DBL_MIN;
}

/* One level on the pool: the cells cur[0..ncur), each with its Bernstein
 * form and its rounding bound; each cell's children tested from their
 * forms by subdivision, in cell order, so the octree is the same for any
 * thread count. A child whose split form is neither of one sign nor
 * surely of both (within its bound of zero) gets its own form from f,
 * well conditioned over the small cell (as__cell_bernstein). */
typedef struct split_job {
    const as_equation *eq;
    const as_clip *clip;
    const double *cur, *form, *margin; /* per cell: box, form, bound      */
    uint8_t *keep, *fresh; /* per cell: children kept, kept from f       */
    double *work;          /* per worker: wsize doubles                  */
    size_t wsize;
    /* the second pass: kept children's forms and bounds from offset[c] */
    const int *offset;
    double *next_form, *next_margin;
} split_job;

/* A worker's space: the cell work space, 8 children's forms, a form of
 * a child from f and the halving's rows. */
static size_t split_work_size(int d)
{
    return as__cell_work_size(d) + 10 * as__cube(d);
}

/* Cell c's children that meet the clip region and may hold f = 0 into
 * keep, those decided by a form from f into fresh; with store, the kept
 * children's forms and bounds go to the next level's arrays. */
static void split_cell(const split_job *j, double *work, size_t c, int store)
{
    int d = j->eq->poly.deg;
    size_t n3 = as__cube(d);
    double *kids = work + as__cell_work_size(d), *own = kids + 8 * n3,
           *tmp = own + n3;
    const double *b = j->form + c * n3, *blo = j->cur + 6 * c, *bhi = blo + 3;
    double r[3];
    form_range(n3, b, r);
    double m = child_margin(d, j->margin[c], fmax(-r[0], r[1]));
    split_form(d, b, kids, tmp);
    unsigned keep = 0, fresh = 0;
    int out = store ? j->offset[c] : 0;
    for (int ch = 0; ch < 8; ch++) {
        double lo[3], hi[3], mc = m;
        const double *kb = kids + ch * n3;
        child_box(blo, bhi, ch, lo, hi);
        if (!box_in_clip(j->clip, lo, hi) ||
            (store && !(j->keep[c] >> ch & 1)))
            continue;
        int s = store ? (j->fresh[c] >> ch & 1 ? FORM_UNSURE : FORM_MIXED)
                      : form_signs(d, kb, m);
        if (s == FORM_UNSURE) {
            mc = as__cell_bernstein(&j->eq->poly, lo, hi, work, own);
            kb = own;
            fresh |= 1u << ch;
            s = as__cell_empty(d, own, mc) ? FORM_EMPTY : FORM_MIXED;
        }
        if (s == FORM_EMPTY)
            continue;
        keep |= 1u << ch;
        if (store) {
            memcpy(j->next_form + (size_t)out * n3, kb, n3 * sizeof *kb);
            j->next_margin[out++] = mc;
        }
    }
    if (!store) {
        j->keep[c] = (uint8_t)keep;
        j->fresh[c] = (uint8_t)fresh;
    }
}

static void split_test(void *arg, int w, size_t begin, size_t end)
{
    split_job *j = arg;
    double *work = j->work + (size_t)w * j->wsize;
    for (size_t c = begin; c < end; c++)
        split_cell(j, work, c, 0);
}

static void split_store(void *arg, int w, size_t begin, size_t end)
{
    split_job *j = arg;
    double *work = j->work + (size_t)w * j->wsize;
    for (size_t c = begin; c < end; c++)
        if (j->keep[c])
            split_cell(j, work, c, 1);
}

/* Multiply-adds below which a pass over a level's cells stays on the
 * caller's thread: waking the pool costs more. */
#define OCTREE_PARALLEL_WORK 1e5

/* One pass over cells 0..n-1 of a level, on the pool where it pays. */
static void split_pass(split_job *j, size_t n, as__pool *pool,
                       void (*body)(void *, int, size_t, size_t))
{
    if (n * split_work(j->eq->poly.deg) < OCTREE_PARALLEL_WORK)
        pool = NULL;
    as__pool_run(pool, &(as__pool_loop){.n = n, .chunk = cell_chunk(n, pool),
                                        .body = body, .arg = j});
}

/* The forms and bounds of a level's cells and the next's, the per-cell
 * offsets of the kept children, the workers' space. */
typedef struct split_mem {
    double *form[2], *margin[2], *work;
    int *offset;
} split_mem;

static void split_mem_free(split_mem *m)
{
    for (int i = 0; i < 2; i++) {
        free(m->form[i]);
        free(m->margin[i]);
    }
    free(m->work);
    free(m->offset);
}

/* Room for the forms of n cells in slot i. */
static int grow_forms(split_mem *m, int i, size_t n, int d)
{
    double *f = realloc(m->form[i], AS_MAX(n, 1) * as__cube(d) * sizeof *f);
    if (f)
        m->form[i] = f;
    double *g = realloc(m->margin[i], AS_MAX(n, 1) * sizeof *g);
    if (g)
        m->margin[i] = g;
    return f && g;
}

/* One level: the first `cut` cells of j->cur split in eight (the rest, past
 * the budget, stay whole), their children that meet the clip region and
 * cannot be shown empty into next, in order, and where another level
 * follows the forms of the first `more` of them (m->form[1]). *work
 * counts the multiply-adds, *evaluated the forms made. Returns the cell
 * count, or -1 out of memory. */
static int split_level(split_job *j, split_mem *m, size_t ncur, size_t cut,
                       size_t more, int *evaluated, double *work,
                       as__pool *pool, double *next)
{
    int d = j->eq->poly.deg;
    split_pass(j, cut, pool, split_test);
    int nnext = next_level(j->cur, j->keep, ncur, cut, m->offset, next);
    for (size_t c = 0; c < cut; c++) {
        const double *blo = j->cur + 6 * c, *bhi = blo + 3;
        int nf = 0;
        for (int ch = 0; ch < 8; ch++) {
            double lo[3], hi[3];
            child_box(blo, bhi, ch, lo, hi);
            *evaluated += box_in_clip(j->clip, lo, hi);
            nf += j->fresh[c] >> ch & 1;
        }
        *evaluated += nf;
        *work += split_work(d) + nf * form_work(d);
    }
    if (more == 0)
        return nnext;
    /* the kept children's forms, for the cells the next level splits */
    size_t upto = 0;
    while (upto < cut && m->offset[upto] < (int)more)
        upto++;
    if (!grow_forms(m, 1, more + 8, d))
        return -1;
    j->next_form = m->form[1];
    j->next_margin = m->margin[1];
    j->offset = m->offset;
    split_pass(j, upto, pool, split_store);
    *work += (double)upto * split_work(d);
    return nnext;
}

/* Cells of a level of n that the budget left lets split. */
static size_t level_cut(size_t n, double left, int d)
{
    if (left <= 0)
        return 0;
    return (size_t)fmin((double)n, ceil(left / split_work(d)));
}

/* The octree by subdivision: the root's form from f, every other cell's
 * from its parent's (or, where that is in doubt, from f); the budget in
 * multiply-adds, cell_budget forms' worth. Arguments as build_sampled. */
static as_status build_split(const as_equation *eq, const as_clip *clip,
                             int max_level, as__pool *pool, double **cur,
                             double **next, int *ncur, as_octree *o)
{
    int d = eq->poly.deg;
    double budget = cell_budget(d) * form_work(d), work = form_work(d);
    size_t cap = AS_OCTREE_MAX_CELLS;
    split_mem m;
    memset(&m, 0, sizeof m);
    m.work = malloc((size_t)as__pool_threads(pool) * split_work_size(d) *
                    sizeof *m.work);
    m.offset = malloc(cap / 8 * sizeof *m.offset);
    uint8_t *flags = malloc(cap / 8 * 2);
    if (!m.work || !m.offset || !flags || !grow_forms(&m, 0, 1, d)) {
        split_mem_free(&m);
        free(flags);
        return as__fail(AS_ERR_NOMEM, "out of memory for the octree");
    }
    split_job j = {.eq = eq, .clip = clip, .keep = flags,
                   .fresh = flags + cap / 8, .work = m.work,
                   .wsize = split_work_size(d)};
    m.margin[0][0] = as__cell_bernstein(&eq->poly, *cur, *cur + 3, m.work,
                                        m.form[0]);
    o->evaluated = 1;
    as_status st = AS_OK;
    while (o->level < max_level && *ncur > 0 && 8 * (size_t)*ncur <= cap &&
           work < budget) {
        size_t cut = level_cut((size_t)*ncur, budget - work, d);
        /* forms for the next level's splits, if the budget leaves any */
        double after = budget - work - (double)cut * split_work(d);
        size_t more = o->level + 1 < max_level && cut == (size_t)*ncur
                          ? level_cut(8 * cut, after, d) : 0;
        j.cur = *cur;
        j.form = m.form[0];
        j.margin = m.margin[0];
        int n = split_level(&j, &m, (size_t)*ncur, cut, more,
                            &o->evaluated, &work, pool, *next);
        if (n < 0) {
            st = as__fail(AS_ERR_NOMEM, "out of memory for the octree");
            break;
        }
        double *t = *cur;
        *cur = *next;
        *next = t;
        t = m.form[0];
        m.form[0] = m.form[1];
        m.form[1] = t;
        t = m.margin[0];
        m.margin[0] = m.margin[1];
        m.margin[1] = t;
        *ncur = n;
        o->level++;
        if (more == 0)
            break;
    }
    split_mem_free(&m);
    free(flags);
    return st;
}

/* Up to AS_OCTREE_SPLIT_MAX_DEGREE by subdivision, above it from samples
 * and forms from f (internal.h says why). */
as_status as__octree_build(const as_equation *eq, const as_clip *clip_in,
                           int max_level, as__pool *pool, as_octree *o)
{
    memset(o, 0, sizeof *o);
    as_clip clip;
    as_clip_resolve(clip_in, &clip);
    int d = eq->poly.deg;
    if (clip.kind == AS_CLIP_NONE || d < 1)
        return AS_OK; /* o->valid = 0: nothing to fit to */
    size_t cap = AS_OCTREE_MAX_CELLS;
    double *cur = malloc(cap * 6 * sizeof *cur);
    double *next = malloc(cap * 6 * sizeof *next);
    if (!cur || !next) {
        free(cur);
        free(next);
        return as__fail(AS_ERR_NOMEM, "out of memory for the octree");
    }
    int ncur = 1;
    root_box(&clip, cur, cur + 3);
    as_status st = (d <= AS_OCTREE_SPLIT_MAX_DEGREE ? build_split : build_sampled)(
        eq, &clip, max_level, pool, &cur, &next, &ncur, o);
    free(next);
    if (st != AS_OK) {
        free(cur);
        memset(o, 0, sizeof *o);
        return st;
    }
    o->cells = cur;
    o->ncells = ncur;
    o->valid = 1;
    return AS_OK;
}

void as__octree_free(as_octree *o)
{
    free(o->cells);
    memset(o, 0, sizeof *o);
}

/* ---- fitting tiles and slabs to the cells ---- */

/* Image position (px, py) and depth s of a world point; 0 if it lies
 * behind the eye's plane (perspective). */
static int project(const as_frustum *fr, const double x[3], double *px,
                   double *py, double *s)
{
    double e[3] = {x[0] - fr->eye[0], x[1] - fr->eye[1], x[2] - fr->eye[2]};
    *s = as__dot(e, fr->forward);
    double cx = as__dot(e, fr->right), cy = as__dot(e, fr->up);
    if (!fr->orthographic) {
        if (*s <= 1e-12 * (fabs(cx) + fabs(cy) + 1e-300))
            return 0;
        cx /= *s;
        cy /= *s;
    }
    /* camera_ray: x = 2 (px + 1/2) / W - 1 in units of the extents */
    *px = (cx / fr->extent_x + 1) * 0.5 * fr->width - 0.5;
    *py = (cy / fr->extent_y + 1) * 0.5 * fr->height - 0.5;
    return 1;
}

/* A cell's image rectangle and its range of the frustum's w (depth is
 * affine in w, and a box's depth extremes are at its corners). */
void as__cell_footprint(const as_frustum *fr, const double *cell,
                        double rect[4], double *wlo, double *whi)
{
    double span = fr->depth_far - fr->depth_near;
    rect[0] = rect[2] = INFINITY;
    rect[1] = rect[3] = -INFINITY;
    *wlo = INFINITY;
    *whi = -INFINITY;
    int behind = 0;
    for (int c = 0; c < 8; c++) {
        double x[3], px, py, s;
        for (int i = 0; i < 3; i++)
            x[i] = cell[(c >> i & 1) ? 3 + i : i];
        if (!project(fr, x, &px, &py, &s)) {
            behind = 1;
            s = fmin(s, 0);
        } else {
            rect[0] = fmin(rect[0], px);
            rect[1] = fmax(rect[1], px);
            rect[2] = fmin(rect[2], py);
            rect[3] = fmax(rect[3], py);
        }
        *wlo = fmin(*wlo, (s - fr->depth_near) / span);
        *whi = fmax(*whi, (s - fr->depth_near) / span);
    }
    if (behind) { /* straddles the eye's plane: it may cover any pixel */
        rect[0] = rect[2] = -INFINITY;
        rect[1] = rect[3] = INFINITY;
    }
}

static int overlaps(const as_tile *t, const double r[4])
{
    return r[0] <= t->pb && r[1] >= t->pa && r[2] <= t->qb && r[3] >= t->qa;
}

/* The tiles a rectangle may meet: index ranges i0..i1, j0..j1. */
static int tile_span(const double r[4], int tw, int th, int tx, int ty,
                     int idx[4])
{
    double lo[2] = {r[0] + 0.5, r[2] + 0.5}, hi[2] = {r[1] + 0.5, r[3] + 0.5};
    int size[2] = {tw, th}, cnt[2] = {tx, ty};
    for (int a = 0; a < 2; a++) {
        double l = floor(lo[a] / size[a]), h = floor(hi[a] / size[a]);
        if (h < 0 || l >= cnt[a])
            return 0;
        idx[2 * a] = (int)fmax(l, 0);
        idx[2 * a + 1] = (int)fmin(h, cnt[a] - 1);
    }
    return 1;
}

/* Apply fn to every (tile, cell footprint) pair that may overlap. */
typedef void (*pair_fn)(as_tile *t, double wlo, double whi, void *user,
                        size_t ti);

static void for_pairs(const as_frustum *fr, const as_octree *o,
                      const double *foot, int tx, int ty, as_tile *tiles,
                      pair_fn fn, void *user)
{
    int tw = (fr->width + tx - 1) / tx, th = (fr->height + ty - 1) / ty;
    for (int c = 0; c < o->ncells; c++) {
        const double *r = foot + 6 * (size_t)c;
        double wlo = r[4], whi = r[5];
        int idx[4];
        if (!tile_span(r, tw, th, tx, ty, idx))
            continue;
        for (int j = idx[2]; j <= idx[3]; j++)
            for (int i = idx[0]; i <= idx[1]; i++) {
                size_t ti = (size_t)j * tx + i;
                if (tiles[ti].active && overlaps(&tiles[ti], r))
                    fn(&tiles[ti], wlo, whi, user, ti);
            }
    }
}

typedef struct range_acc {
    double *lo, *hi;
} range_acc;

static void add_range(as_tile *t, double wlo, double whi, void *user,
                      size_t ti)
{
    range_acc *a = user;
    double l = fmax(wlo, t->w0), h = fmin(whi, t->w1);
    if (h < l)
        return;
    a->lo[ti] = fmin(a->lo[ti], l);
    a->hi[ti] = fmax(a->hi[ti], h);
}

static void add_bins(as_tile *t, double wlo, double whi, void *user,
                     size_t ti)
{
    uint64_t *occ = user;
    double span = t->w1 - t->w0;
    double l = (wlo - t->w0) / span * AS_OCC_BINS,
           h = (whi - t->w0) / span * AS_OCC_BINS;
    if (h < 0 || l >= AS_OCC_BINS)
        return;
    int b0 = (int)fmax(0, floor(l)), b1 = (int)fmin(AS_OCC_BINS - 1, floor(h));
    for (int b = b0; b <= b1; b++)
        occ[ti] |= (uint64_t)1 << b;
}

as_status as__octree_fit_tiles(const as_frustum *fr, const as_octree *o,
                               int tx, int ty, as_tile *tiles, uint64_t *occ,
                               double *foot)
{
    size_t nt = (size_t)tx * ty;
    for (size_t i = 0; i < nt; i++)
        occ[i] = ~(uint64_t)0;
    if (!o->valid)
        return AS_OK;
    double *lo = malloc(2 * nt * sizeof *lo);
    if (!lo)
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu tiles", nt);
    range_acc acc = {lo, lo + nt};
    /* each cell's footprint once: both passes below and the renderer's
     * pixel blocks use it */
    for (int c = 0; c < o->ncells; c++) {
        double *f = foot + 6 * (size_t)c;
        as__cell_footprint(fr, o->cells + 6 * c, f, f + 4, f + 5);
    }
    for (size_t i = 0; i < nt; i++) {
        acc.lo[i] = INFINITY;
        acc.hi[i] = -INFINITY;
    }
    for_pairs(fr, o, foot, tx, ty, tiles, add_range, &acc);
    for (size_t i = 0; i < nt; i++) {
        as_tile *t = &tiles[i];
        occ[i] = 0;
        if (!t->active)
            continue;
        if (!(acc.hi[i] >= acc.lo[i])) {
            t->active = 0; /* no cell in view of this tile */
            continue;
        }
        t->w0 = acc.lo[i];
        t->w1 = fmax(acc.hi[i], acc.lo[i] + 1e-9);
    }
    free(lo);
    for_pairs(fr, o, foot, tx, ty, tiles, add_bins, occ);
    return AS_OK;
}

int as__slabs_fit(const as_tile *t, uint64_t occ, int S, double *wa,
                  double *wb)
{
    int m = 0;
    for (int b = 0; b < AS_OCC_BINS; b++)
        m += (int)(occ >> b & 1);
    double step = (t->w1 - t->w0) / AS_OCC_BINS;
    int k = 0, rank = 0, cur = -1;
    for (int b = 0; b < AS_OCC_BINS && m > 0; b++) {
        if (!(occ >> b & 1))
            continue;
        /* occupied bin number `rank` of m goes to slab rank * S / m */
        int slab = (int)((long)rank * S / m);
        if (slab != cur) { /* the first bin of a new slab */
            cur = slab;
            wa[k++] = t->w0 + b * step;
        }
        wb[k - 1] = b == AS_OCC_BINS - 1 ? t->w1 : t->w0 + (b + 1) * step;
        rank++;
    }
    return k;
}
