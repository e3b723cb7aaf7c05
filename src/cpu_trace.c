/*
 * The GL renderer's method on the CPU's cores, in double (the CPU ray
 * caster, as_cpu_renderer_*): the same frame plan (tiles, depth slabs,
 * each slab's view frustum form and column tables, the octree's pixel
 * blocks), then per pixel what glsl/raycast.frag.glsl does — the ray
 * polynomial from the column table, the first root by the root finder,
 * the uncertain test of glsl/trace.glsl with the slab's error bound, the
 * normal from the form's partial derivatives — and the pixels in doubt
 * traced again from f (retrace.c). Silhouette pixels get 2x2 samples as
 * in glsl/aa.comp.glsl, but with their rays formed exactly and checked
 * as a pixel's are (trace_sample). A pixel costs only its own work here:
 * no GL context to start, and no neighbours to wait for but the three
 * others of its vector where, up to degree 8, four rays go in lanes
 * (roots4: four rows; samples4: a pixel's four samples) and four hits
 * are shaded at once (shade_hits), with the same bits as one at a time
 * (docs/DESIGN.md, "The CPU ray caster" and "Four rays at once").
 */
#include "internal.h"

#include <assert.h>
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Side of the pixel blocks taken from the octree (as the GL ray pass's). */
#define BLOCK 4
/* Rows of pixels a worker claims at a time. */
#define ROW_CHUNK 4
/* The uncertain test's constants: glsl/trace.glsl's of the same names. */
#define UNC_DW 1.0e-5
#define UNC_GAP 5.0e-5
#define UNC_SPREAD 2.0e-5
#define UNC_TYPICAL 0.125
#define UNC_SPREAD_SHARE 0.5
#define UNC_DEPTH 16
#define UNC_STEPS 96
/* Edges for antialiasing: glsl/edges.comp.glsl's JUMP and CONTRAST. */
#define AA_JUMP 0.004
#define AA_CONTRAST (4.0 / 255.0)
/* Silhouette pixels a worker claims at a time (aa_body). */
#define AA_CHUNK 64

#define NMAX (AS_MAX_DEGREE + 1)
/* NMAX rounded up to a multiple of 4: a column table's padded row. */
#define NPAD ((NMAX + 3) / 4 * 4)

struct as_cpu_renderer {
    as_plan plan;
    as__pool *pool;
    int pool_threads;   /* the count the pool was made for (0: none yet) */
    int one_ray;        /* pass 2 one ray at a time (as__cpu_one_ray)     */
    unsigned char *blocks, *unc;
    double *block_w;    /* per pixel block the w range of its cells      */
    uint32_t *list;     /* uncertain pixels, then their patches          */
    uint32_t *edges;    /* silhouette pixels (x | y << 16)               */
    float *samples;     /* 4 RGBA samples per silhouette pixel           */
    double *aa_tables;  /* per worker the samples' tables (aa_body)      */
    uint32_t *doubt;    /* the samples in doubt (aa_doubts)              */
    float *depth;       /* the frame's depth where the caller wants none */
    struct col_ray *cols; /* the rays' parts per pixel column (col_rays) */
    size_t cols_cap;
    size_t blocks_cap, block_w_cap, unc_cap, list_cap, edges_cap,
        samples_cap, depth_cap, aa_tables_cap, doubt_cap;
};

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

as_status as_cpu_renderer_create(as_cpu_renderer **out)
{
    *out = calloc(1, sizeof **out);
    if (!*out)
        return as__fail(AS_ERR_NOMEM, "out of memory for a CPU renderer");
    as__plan_init(&(*out)->plan);
    return AS_OK;
}

void as__cpu_one_ray(as_cpu_renderer *r, int on)
{
    r->one_ray = on;
}

void as_cpu_renderer_destroy(as_cpu_renderer *r)
{
    if (!r)
        return;
    as__plan_free(&r->plan);
    as__pool_destroy(r->pool);
    free(r->blocks);
    free(r->block_w);
    free(r->unc);
    free(r->list);
    free(r->edges);
    free(r->samples);
    free(r->aa_tables);
    free(r->doubt);
    free(r->depth);
    free(r->cols);
    free(r);
}

/* The smaller and larger of two finite numbers: comparisons (as__fmin
 * and as__fmax keep fmin's and fmax's NaN rules where a NaN may come). */
static inline double dmin(double a, double b)
{
    return b < a ? b : a;
}

static inline double dmax(double a, double b)
{
    return b > a ? b : a;
}

/* ---- Bernstein helpers on n = d + 1 coefficients ---- */

static int sign_change(int n, const double *c)
{
    int pos = 0, neg = 0;
    for (int k = 0; k < n; k++) {
        pos |= c[k] > 0;
        neg |= c[k] < 0;
    }
    return pos && neg;
}

static double min_abs(int n, const double *c)
{
    double m = fabs(c[0]);
    for (int k = 1; k < n; k++) {
        double a = fabs(c[k]);
        m = dmin(m, a);
    }
    return m;
}

/* Binomial coefficients C(d, k), d <= AS_MAX_DEGREE (exact in double),
 * filled once (binom_init) before any frame's rays read them. */
static double binom[NMAX][NMAX];
static pthread_once_t binom_once = PTHREAD_ONCE_INIT;

static void binom_fill(void)
{
    for (int d = 0; d < NMAX; d++) {
        binom[d][0] = binom[d][d] = 1;
        for (int k = 1; k < d; k++)
            binom[d][k] = binom[d - 1][k - 1] + binom[d - 1][k];
    }
}

static void binom_init(void)
{
    pthread_once(&binom_once, binom_fill);
}

/* B_k^d(t) = C(d, k) t^k (1-t)^(d-k), k = 0..d, from the powers: O(d)
 * (as_bern_basis's recurrence is O(d^2)). */
static void basis(int d, double t, double *b)
{
    double s = 1 - t, sp[NMAX];
    sp[0] = 1;
    for (int k = 1; k <= d; k++)
        sp[k] = sp[k - 1] * s;
    double tp = 1;
    for (int k = 0; k <= d; k++, tp *= t)
        b[k] = binom[d][k] * tp * sp[d - k];
}

/* The basis and its derivative: B_k^d'(t) = d (B_{k-1}^{d-1} - B_k^{d-1}),
 * the basis of degree d - 1 from the same powers as basis() makes them
 * (the same bits as a second call, which cost as much again). */
static void basis_d(int d, double t, double *b, double *db)
{
    double s = 1 - t, sp[NMAX], bl[NMAX];
    if (d < 1) { /* a constant */
        b[0] = 1, db[0] = 0;
        return;
    }
    sp[0] = 1;
    for (int k = 1; k <= d; k++)
        sp[k] = sp[k - 1] * s;
    double tp = 1;
    for (int k = 0; k < d; k++, tp *= t) {
        b[k] = binom[d][k] * tp * sp[d - k];
        bl[k] = binom[d - 1][k] * tp * sp[d - 1 - k];
    }
    b[d] = binom[d][d] * tp * sp[0];
    db[0] = d * (0 - bl[0]);
    for (int i = 1; i < d; i++)
        db[i] = d * (bl[i - 1] - bl[i]);
    db[d] = d * (bl[d - 1] - 0);
}

/* sum_k cb_k x^k (1-x)^(d-k), cb_k = c_k C(d, k): Horner's scheme in
 * x / (1-x) below 1/2, in (1-x) / x above (both ratios at most 1), O(d). */
static double horner(int d, const double *cb, double x)
{
    if (d <= 0)
        return cb[0];
    double s = 1 - x, v, p = 1;
    if (x <= 0.5) {
        double q = x / s;
        v = cb[d];
        for (int k = d - 1; k >= 0; k--) {
            v = v * q + cb[k];
            p *= s;
        }
    } else {
        double q = s / x;
        v = cb[0];
        for (int k = 1; k <= d; k++) {
            v = v * q + cb[k];
            p *= x;
        }
    }
    return v * p;
}

/* horner(d, cb, x) into *f and horner(d - 1, db, x) into *fp (d >= 1)
 * in one pass: the same operations in the same order as two calls (the
 * same bits), sharing x / (1-x) and the powers, with the two chains of
 * multiply-adds in flight together (a Newton step's value and slope:
 * two calls were 10% of the Barth sextic's frame). */
static void horner_pair(int d, const double *cb, const double *db, double x,
                        double *f, double *fp)
{
    double s = 1 - x, v, w, p = 1, pw;
    if (x <= 0.5) {
        double q = x / s;
        v = cb[d];
        w = db[d - 1];
        for (int k = d - 1; k >= 1; k--) {
            v = v * q + cb[k];
            w = w * q + db[k - 1];
            p *= s;
        }
        pw = p;
        v = v * q + cb[0];
        p *= s;
    } else {
        double q = s / x;
        v = cb[0];
        w = db[0];
        for (int k = 1; k <= d - 1; k++) {
            v = v * q + cb[k];
            w = w * q + db[k];
            p *= x;
        }
        pw = p;
        v = v * q + cb[d];
        p *= x;
    }
    *f = v * p;
    *fp = w * pw;
}

/* sum_k c_k B_k^d(t), O(d). */
static double eval(int d, const double *c, double t)
{
    if (d <= 0)
        return c[0];
    double cb[NMAX];
    for (int k = 0; k <= d; k++)
        cb[k] = c[k] * binom[d][k];
    return horner(d, cb, t);
}

/* The derivative's coefficients (degree d - 1). */
static void deriv(int d, const double *c, double *dc)
{
    for (int k = 0; k < d; k++)
        dc[k] = d * (c[k + 1] - c[k]);
}

/* De Casteljau: c becomes its piece on [0, t] (keep_left) or on [t, 1];
 * the left piece's points are the first of each level, the right piece's
 * the last. as_bern_subdivide's arithmetic without its copies, for the
 * many small restrictions of a frame. Each kernel below is written twice:
 * as a loop over any degree, and (casteljau_*) inlined at each constant
 * degree up to CASTELJAU_UNROLLED, where its loops unroll completely and
 * the coefficients stay in registers, so that each level waits on the
 * last one's arithmetic, not on its stores. The same operations in the
 * same order either way: the same bits (docs/DESIGN.md, "The CPU ray
 * caster": Chmutov 16's frame in 0.76 of the instructions). */
#define CASTELJAU_UNROLLED 16
#define CASTELJAU_DEGREES(X)                                                  \
    X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11) X(12) X(13)      \
    X(14) X(15) X(16)

/* x on [0, t], in place; the unrolled kernel and the loop. */
#define CASTELJAU_LEFT(d, x, t, UNROLL)                                       \
    do {                                                                      \
        double t_ = (t), s_ = 1 - t_;                                         \
        _Pragma(UNROLL) for (int r = 1; r <= (d); r++)                        \
            _Pragma(UNROLL) for (int i = (d); i >= r; i--)                    \
                (x)[i] = s_ * (x)[i - 1] + t_ * (x)[i];                       \
    } while (0)

/* x on [t, 1], in place. */
#define CASTELJAU_RIGHT(d, x, t, UNROLL)                                      \
    do {                                                                      \
        double t_ = (t), s_ = 1 - t_;                                         \
        _Pragma(UNROLL) for (int r = 1; r <= (d); r++)                        \
            _Pragma(UNROLL) for (int i = 0; i <= (d) - r; i++)                \
                (x)[i] = s_ * (x)[i] + t_ * (x)[i + 1];                       \
    } while (0)

/* Both pieces at t: l gets [0, t], x becomes [t, 1]. */
#define CASTELJAU_SPLIT(d, x, t, l, UNROLL)                                   \
    do {                                                                      \
        double t_ = (t), s_ = 1 - t_;                                         \
        _Pragma(UNROLL) for (int r = 0; r <= (d); r++) {                      \
            (l)[r] = (x)[0];                                                  \
            _Pragma(UNROLL) for (int i = 0; i < (d) - r; i++)                 \
                (x)[i] = s_ * (x)[i] + t_ * (x)[i + 1];                       \
        }                                                                     \
    } while (0)

#define FULL "GCC unroll 33"
#define LOOP "GCC unroll 4"

/* d + 1 coefficients from `from` into `to` (unrolled with the kernels). */
static inline __attribute__((always_inline)) void
coef_copy(int d, const double *from, double *to)
{
    _Pragma(FULL) for (int i = 0; i <= d; i++) to[i] = from[i];
}

static inline __attribute__((always_inline)) void
casteljau_left(int d, double *c, double t)
{
    double x[NMAX];
    coef_copy(d, c, x);
    CASTELJAU_LEFT(d, x, t, FULL);
    coef_copy(d, x, c);
}

static inline __attribute__((always_inline)) void
casteljau_split(int d, double *c, double t, double *l)
{
    double x[NMAX];
    coef_copy(d, c, x);
    CASTELJAU_SPLIT(d, x, t, l, FULL);
    coef_copy(d, x, c);
}

static inline __attribute__((always_inline)) void
casteljau_restrict(int d, const double *c, double ta, double tb,
                   double *out)
{
    double x[NMAX];
    coef_copy(d, c, x);
    if (tb < 1)
        CASTELJAU_LEFT(d, x, tb, FULL);
    if (ta > 0)
        CASTELJAU_RIGHT(d, x, ta / tb, FULL);
    coef_copy(d, x, out);
}

static void keep_left(int d, double *c, double t)
{
    switch (d) {
#define CASE(D)                                                               \
    case D:                                                                   \
        casteljau_left(D, c, t);                                              \
        return;
        CASTELJAU_DEGREES(CASE)
#undef CASE
    default:
        CASTELJAU_LEFT(d, c, t, LOOP);
    }
}

static void split(int d, double *c, double t, double *l)
{
    switch (d) {
#define CASE(D)                                                               \
    case D:                                                                   \
        casteljau_split(D, c, t, l);                                          \
        return;
        CASTELJAU_DEGREES(CASE)
#undef CASE
    default:
        CASTELJAU_SPLIT(d, c, t, l, LOOP);
    }
}

/* c restricted to [ta, tb] (ta < tb) into out. */
static void restrict_to(int d, const double *c, double ta, double tb,
                        double *out)
{
    switch (d) {
#define CASE(D)                                                               \
    case D:                                                                   \
        casteljau_restrict(D, c, ta, tb, out);                                \
        return;
        CASTELJAU_DEGREES(CASE)
#undef CASE
    default:
        memcpy(out, c, (size_t)(d + 1) * sizeof *c);
        if (tb < 1)
            CASTELJAU_LEFT(d, out, tb, LOOP);
        if (ta > 0)
            CASTELJAU_RIGHT(d, out, ta / tb, LOOP);
    }
}

/* ---- the uncertain test (glsl/trace.glsl, with the bound e the same
 * for every coefficient: the slab's rounding and interpolation error) ---- */

/* How close c comes to zero on [0, hi] where it has no root, in units of
 * e, by halving until each piece's polygon has one sign (trace.glsl's
 * exclusion_near); 0 where a piece of width 2^-UNC_DEPTH still changes
 * sign or the steps run out. */
static double exclusion_near(int d, const double *c, double e, double hi)
{
    double near = HUGE_VAL;
    int level = 0;
    unsigned idx = 0;
    for (int it = 0; it < UNC_STEPS; it++) {
        double w = hi / (double)(1u << level), p[NMAX];
        restrict_to(d, c, idx * w, (idx + 1) * w, p);
        if (sign_change(d + 1, p)) {
            if (level == UNC_DEPTH)
                return 0;
            level++;
            idx *= 2;
            continue;
        }
        near = as__fmin(near, min_abs(d + 1, p) / e);
        while (idx & 1u) {
            idx >>= 1;
            level--;
        }
        if (level == 0)
            return near;
        idx++;
    }
    return 0;
}

/* How far the root s of c may move when its coefficients move by err
 * (trace.glsl's root_spread); *quad: the quadratic term matters. */
static double root_spread(int d, const double *c, double s, double err,
                          int *quad)
{
    double h = 1.0 / 64, dc[NMAX];
    deriv(d, c, dc);
    double d1 = fabs(eval(d - 1, dc, s));
    double d2 = fabs(eval(d - 1, dc, as__fmin(s + h, 1)) -
                     eval(d - 1, dc, as__fmax(s - h, 0))) / (2 * h);
    *quad = d2 * err >= 0.1 * d1 * d1;
    if (d2 * err < 1e-3 * d1 * d1)
        return err / d1;
    return 2 * err / (d1 + sqrt(d1 * d1 + 2 * d2 * err));
}

/* trace.glsl's part_in_doubt: the part of [ta, tb] before the root (or
 * all of it for a miss) comes within e of zero and is not proved free of
 * roots by the exclusion test. */
static int part_in_doubt(int d, const double *c, double ta, double tb,
                         double t, double wspan, double e)
{
    double hi = t >= 0 ? t - UNC_GAP / wspan : tb, p[NMAX];
    if (hi <= ta)
        return 0;
    restrict_to(d, c, ta, hi, p);
    if (!(min_abs(d + 1, p) < e))
        return 0;
    return exclusion_near(d, p, e, 1.0) < 2;
}

/* ---- one ray ---- */

/* What every ray of a frame reads. */
typedef struct frame_in {
    const as_plan *pl;
    const as_frustum *fr;
    as_clip clip;
    as_style style;
    as_root_opts ro;
    int d, n, rl;
    size_t per_cols;   /* reals of one slot's column table (H)          */
    const double *h, *hu;
    uint8_t *rgba;
    float *depth;
    unsigned char *unc;     /* per pixel: 0, or 1 + the first slab in doubt */
    const unsigned char *blocks;
    const double *block_w; /* per block: every hit's w lies in it       */
    int bx;
    int lanes; /* pass 2 may take four rays at once (roots4) */
    double round_err;
    double light[AS_MAX_LIGHTS][3]; /* the style's lights in world space */
    const struct col_ray *cols;     /* col_rays                          */
} frame_in;

/* What as_frustum_ray's bilinear interpolation of the corners takes from
 * u alone, per pixel column p at u = (p + o) / (width - 1), o one of
 * COL_OFFSETS (the pixel's and its samples' columns): (1 - u) c0 + u c1
 * and (1 - u) c2 + u c3 for the near (n) and far (f) corners, so that a
 * ray at v costs (1 - v) a + v b: the same operations in the same order
 * as as_frustum_ray, so the same bits (it was 6% of the Barth sextic's
 * frame). */
typedef struct col_ray {
    double n[2][3], f[2][3];
} col_ray;

static const double COL_OFFSETS[3] = {0, -0.25, 0.25};

static void col_rays(const as_frustum *fr, col_ray *out)
{
    for (int p = 0; p < fr->width; p++)
        for (int k = 0; k < 3; k++) {
            double u = (p + COL_OFFSETS[k]) / AS_MAX(fr->width - 1, 1);
            col_ray *c = out + 3 * (size_t)p + k;
            for (int i = 0; i < 3; i++) {
                c->n[0][i] = (1 - u) * fr->near[0][i] + u * fr->near[1][i];
                c->n[1][i] = (1 - u) * fr->near[2][i] + u * fr->near[3][i];
                c->f[0][i] = (1 - u) * fr->far[0][i] + u * fr->far[1][i];
                c->f[1][i] = (1 - u) * fr->far[2][i] + u * fr->far[3][i];
            }
        }
}

/* as_frustum_ray at (p + COL_OFFSETS[k], py). */
static void col_ray_at(const frame_in *F, int p, int k, double py,
                       double n[3], double f[3])
{
    const col_ray *c = F->cols + 3 * (size_t)p + k;
    double v = py / AS_MAX(F->fr->height - 1, 1);
    for (int i = 0; i < 3; i++) {
        n[i] = (1 - v) * c->n[0][i] + v * c->n[1][i];
        f[i] = (1 - v) * c->f[0][i] + v * c->f[1][i];
    }
}

/* ---- the root search ---- */

/* The tolerance of a root in the slab's t: far below the float depth
 * and the uncertain test's gaps of 1e-5 in w. */
#define ROOT_TOL 1e-10
/* Steps of lean_root before the reference root finder takes over. */
#define LEAN_STEPS 24
/* Half the window in which a neighbour's root is sought (in the ray's
 * piece of the slab, [0, 1]). */
#define NEAR_WINDOW 0.01
/* Newton steps at most on a piece with one root. */
#define NEWTON_STEPS 64
/* Pieces a root search keeps for later at most. */
#define LEAN_STACK 32

/* Converged when the error still to go after x, estimated from the last
 * two steps as for a geometrically converging sequence, is below tol,
 * once the steps are small (roots.c's test counts the last step too,
 * which costs a step more where the iterates converge quadratically). */
static int converged(double x, double prev, double step, double tol)
{
    double d = fabs(x - prev);
    if (!(prev >= 0) || !(d <= 1e-4))
        return 0;
    double ratio = step != 0 ? as__fmin(d / fabs(step), 0.99) : 0;
    return d * ratio / (1 - ratio) <= tol;
}

/* The first zero of the control polygon of c (points at k/d): in (0, 1),
 * or at a zero coefficient; 0 if the polygon has none. */
static int polygon_zero(int d, const double *c, double *x)
{
    if (c[0] == 0) {
        *x = 0;
        return 1;
    }
    for (int i = 0; i < d; i++) {
        if (c[i + 1] == 0) {
            *x = (double)(i + 1) / d;
            return 1;
        }
        if ((c[i] > 0) != (c[i + 1] > 0)) {
            *x = (i + c[i] / (c[i] - c[i + 1])) / d;
            return 1;
        }
    }
    return 0;
}

/* Whether the polygon of c changes sign or touches zero (roots.c's
 * has_sign_change). */
static int polygon_changes(int d, const double *c)
{
    for (int i = 0; i < d; i++)
        if (c[i] == 0 || (c[i] > 0) != (c[i + 1] > 0))
            return 1;
    return c[d] == 0;
}

/* Whether the polygon of c has exactly one sign change and no zero:
 * then c has exactly one root in (0, 1) (it has at most as many as its
 * polygon has sign changes, and its end values c_0 and c_d differ in
 * sign). */
static int one_root(int d, const double *c)
{
    int changes = 0;
    for (int k = 0; k < d; k++) {
        if (c[k] == 0)
            return 0;
        changes += (c[k] > 0) != (c[k + 1] > 0);
    }
    return changes == 1 && c[d] != 0;
}

/* The one root of c in (0, 1) (one_root), by Newton's iteration from x
 * kept inside the bracket of a sign change (a step that leaves it
 * bisects instead), to a step below tol. A step costs two O(d)
 * evaluations (horner), where a subdivision costs O(d^2). */
static double newton_root(int d, const double *c, double x, double tol)
{
    double cb[NMAX], db[NMAX], lo = 0, hi = 1;
    for (int k = 0; k <= d; k++)
        cb[k] = c[k] * binom[d][k];
    for (int k = 0; k < d; k++)
        db[k] = d * (c[k + 1] - c[k]) * binom[d - 1][k];
    for (int it = 0; it < NEWTON_STEPS; it++) {
        double f, fp;
        horner_pair(d, cb, db, x, &f, &fp);
        if (f == 0)
            return x;
        if ((f > 0) == (c[0] > 0))
            lo = x;
        else
            hi = x;
        double xn = x - f / fp;
        if (!(xn > lo && xn < hi))
            xn = 0.5 * (lo + hi);
        if (fabs(xn - x) <= tol || hi - lo <= tol)
            return xn;
        x = xn;
    }
    return x;
}

/* What a search proved on its way: |c| >= floor on [0, upto], up to the
 * rounding of its subdivisions (the pieces it found of one sign cover
 * that part, and a polygon of one sign bounds its polynomial). */
typedef struct lean_cover {
    double floor, upto;
} lean_cover;

/* The first root of c on [0, 1] by Bezier subdivision at the control
 * polygon's first zero, the right pieces kept for later (no sign change
 * is passed over): roots.c's root_bezier without its multiple-root
 * acceleration, on arrays of d + 1. 1 and the root, 0 for none, -1 where
 * it has not converged in LEAN_STEPS steps (a multiple or clustered root:
 * the caller asks as_root_first, which has that acceleration). */
static int lean_root(int d, const double *c, double *root, lean_cover *cv)
{
    double cc[NMAX], l[NMAX], stack[LEAN_STACK][2];
    double a = 0, b = 1, prev = NAN, step = NAN;
    int sp = 0;
    memcpy(cc, c, (size_t)(d + 1) * sizeof *cc);
    cv->floor = HUGE_VAL;
    cv->upto = 0;
    for (int it = 0; it < LEAN_STEPS; it++) {
        double xl;
        if (!polygon_zero(d, cc, &xl)) {
            cv->floor = dmin(cv->floor, min_abs(d + 1, cc));
            cv->upto = b;
            if (sp == 0)
                return 0;
            sp--;
            a = stack[sp][0];
            b = stack[sp][1];
            restrict_to(d, c, a, b, cc);
            prev = NAN;
            continue;
        }
        double x = a + xl * (b - a);
        if (xl <= 0 || xl >= 1 || converged(x, prev, step, ROOT_TOL) ||
            b - a <= ROOT_TOL) {
            *root = x;
            return 1;
        }
        step = x - prev;
        prev = x;
        split(d, cc, xl, l);
        if (polygon_changes(d, l)) {
            if (sp == LEAN_STACK)
                return -1;
            stack[sp][0] = x;
            stack[sp][1] = b;
            sp++;
            b = x;
            memcpy(cc, l, (size_t)(d + 1) * sizeof *cc);
        } else {
            cv->floor = dmin(cv->floor, min_abs(d + 1, l));
            cv->upto = a = x;
        }
    }
    return -1;
}

/* lean_root on the piece p of some c that covers [a, b] of c's [0, 1]:
 * its root and what it proved mapped back to c's t, and the cover joined
 * to *cv (which holds [0, a]). */
static int lean_root_on(int d, const double *p, double a, double b,
                        double *root, lean_cover *cv)
{
    lean_cover pc;
    int r = lean_root(d, p, root, &pc);
    if (r > 0)
        *root = a + *root * (b - a);
    if (r >= 0 && pc.upto > 0) {
        cv->floor = dmin(cv->floor, pc.floor);
        cv->upto = a + pc.upto * (b - a);
    }
    return r;
}

/* The first root of c on [0, 1] next to x0, the root of the ray beside
 * it (the pixel to the left or above, in the same slab): where [0, x0 -
 * w] has a polygon of one sign and [x0 - w, x0 + w] exactly one root
 * (one_root), Newton's iteration finds it from x0 in a few O(d) steps;
 * where either fails, lean_root searches only the part not yet ruled
 * out: [0, x0 - w] first if its polygon changes sign, then [x0 - w, 1].
 * 1 and the root, 0 for none, -1 where lean_root gave up. Two
 * subdivisions and a few O(d) steps, where the search from scratch takes
 * about five subdivisions. */
static int near_root(int d, const double *c, double x0, double *root,
                     lean_cover *cv)
{
    double q = dmax(x0 - NEAR_WINDOW, 0), r = dmin(x0 + NEAR_WINDOW, 1);
    double l[NMAX], m[NMAX], rest[NMAX];
    memcpy(rest, c, (size_t)(d + 1) * sizeof *c);
    if (q > 0) {
        split(d, rest, q, l);
        if (polygon_changes(d, l)) {
            int found = lean_root_on(d, l, 0, q, root, cv);
            if (found != 0)
                return found;
            cv->upto = q; /* no root on [0, q]: its cover reached q */
        } else {
            cv->floor = min_abs(d + 1, l);
            cv->upto = q;
        }
    }
    memcpy(m, rest, (size_t)(d + 1) * sizeof *m);
    if (r < 1)
        keep_left(d, m, (r - q) / (1 - q));
    if (!one_root(d, m))
        return lean_root_on(d, rest, q, 1, root, cv);
    *root = q + newton_root(d, m, (x0 - q) / (r - q), ROOT_TOL / (r - q)) *
                    (r - q);
    return 1;
}

/* The first root of cr on [0, 1] into *t: lean_root, checked by its
 * residual as as_root_first checks its own, else as_root_first. */
static as_root_result find_root(const frame_in *F, const double *cr,
                                double x0, double *t, lean_cover *cv)
{
    int d = F->d;
    cv->floor = HUGE_VAL;
    cv->upto = 0;
    if (F->ro.method == AS_ROOT_BEZIER) {
        int r = x0 > 0 && x0 < 1 ? near_root(d, cr, x0, t, cv)
                                 : lean_root(d, cr, t, cv);
        if (r == 0)
            return AS_ROOT_NONE;
        double scale = 0;
        for (int k = 0; k <= d; k++)
            scale = dmax(scale, fabs(cr[k]));
        if (r > 0 && fabs(eval(d, cr, *t)) <=
                         scale * (8.0 * d * (ROOT_TOL + 1e-15) +
                                  64.0 * d * 2.220446049250313e-16))
            return AS_ROOT_FOUND;
    }
    cv->floor = cv->upto = 0; /* nothing proved */
    return as_root_first(d, cr, &F->ro, t, NULL);
}

/* One slab's search (slab_root) as ray_uncertain needs it: c restricted
 * to the ray's part [ta, tb] of the slab (cr, with its largest |c_k|)
 * and, on a hit, cr left of the root (cl); near and lost as in
 * trace.glsl's tile_root_near; what the root search proved (cover). */
typedef struct search {
    double cr[NMAX], cl[NMAX], crmax, near;
    int lost, changes; /* changes: c's polygon changes sign (certain_miss) */
    lean_cover cover;
} search;

/* Whether c's polygon changes sign, into S->changes, and where it does
 * not its smallest |c_k| into S->near: a certain miss in the slab where
 * that is not below the bound e. Asked once a ray and slab, for
 * slab_root and ray_uncertain too. */
static int certain_miss(int n, const double *c, double e, search *S)
{
    S->changes = sign_change(n, c);
    if (S->changes)
        return 0;
    S->near = min_abs(n, c);
    return !(S->near < e);
}

/* The rounding of the pieces lean_root subdivides, relative to their
 * polynomial's largest coefficient: LEAN_STEPS subdivisions, near_root's
 * split and two restrictions, d + 1 roundings of convex combinations
 * each, doubled. */
#define LEAN_ROUND(d) (4.0 * (LEAN_STEPS + 5) * ((d) + 1) * DBL_EPSILON)

/* trace.glsl's ray_uncertain: whether the answer t (slab t, -1 for a
 * miss) of c on [ta, tb] may be wrong within the bound e. Its last test,
 * that no root hides before the answer, is passed at once where the root
 * search's own pieces proved |c| above twice the typical rounding there. */
static int ray_uncertain(int d, const double *c, const search *S, double ta,
                         double tb, double t, double wspan, double e)
{
    if (S->lost)
        return 1;
    if (S->near < e && part_in_doubt(d, c, ta, tb, t, wspan, e))
        return 1;
    if (!S->changes)
        return 0;
    double hi = 1, wper = (tb - ta) * wspan;
    if (t >= 0) {
        double s = (t - ta) / (tb - ta);
        int quad;
        double sp = root_spread(d, S->cr, s, UNC_SPREAD_SHARE * e, &quad);
        if (quad && sp * wper > UNC_SPREAD)
            return 1;
        double g = UNC_GAP / wper;
        if (eval(d, S->cr, as__fmax(s - g, 0)) *
                eval(d, S->cr, as__fmin(s + g, 1)) >
            0)
            return 1;
        if (!sign_change(d, S->cl))
            return 0;
        hi = s - as__fmin(as__fmax(4 * sp, UNC_DW / wper), UNC_GAP / wper);
        if (hi <= 0)
            return 0;
    }
    /* no root hides in [0, hi]: the search's cover proves its part of it
     * where its floor clears twice the typical rounding, and the
     * exclusion test takes the rest (most searches start at a
     * neighbour's root and cover all but a sliver before it) */
    double typ = UNC_TYPICAL * e, lo = 0, p[NMAX];
    if (S->cover.floor - LEAN_ROUND(d) * S->crmax > 2 * typ)
        lo = as__fmin(S->cover.upto, hi);
    if (lo >= hi)
        return 0;
    restrict_to(d, S->cr, lo, hi, p);
    return exclusion_near(d, p, typ, 1.0) < 2;
}

/* A ray through slab `slot` at pixel column col of its tile, at v:
 * c (in the slab's t) and the v basis; with ray_derivs cv = dc/dv and
 * cu = dc/du too. */
typedef struct ray {
    double c[NPAD], cv[NPAD], cu[NPAD]; /* room for a padded row */
    const double *bv; /* the v basis it was formed with */
} ray;

static const double *column(const frame_in *F, const double *table,
                            int slot, int col)
{
    return table + slot * F->per_cols + (size_t)col * F->n * F->rl;
}

/* out_k = sum_j bv_j T[j][k], k < rl (a row's padded length, a multiple
 * of 4; the padding is zero), for j < n: a column table contracted with
 * a v basis. Four k at a time in one vector (eight in two, for two
 * chains of additions in flight; AVX2 where the CPU has it), the sum of
 * each k in the order of j: the same bits as one k at a time (with the
 * plan's columns_double in AVX2 too, Chmutov 16's whole process at 512^2
 * took 0.93 of the time of the straight-line SSE2 code). */
AS_AVX2_CLONES static void contract(int n, int rl, const double *restrict bv,
                                    const double *restrict T,
                                    double *restrict out)
{
    int k = 0;
    for (; k + 8 <= rl; k += 8) {
        as__v4d b = AS_V4_SPLAT(bv[0]);
        as__v4d a0 = b * AS_V4(T + k), a1 = b * AS_V4(T + k + 4);
        for (int j = 1; j < n; j++) {
            const double *row = T + (size_t)j * rl + k;
            b = AS_V4_SPLAT(bv[j]);
            a0 += b * AS_V4(row);
            a1 += b * AS_V4(row + 4);
        }
        AS_V4(out + k) = a0;
        AS_V4(out + k + 4) = a1;
    }
    if (k < rl) {
        as__v4d a0 = AS_V4_SPLAT(bv[0]) * AS_V4(T + k);
        for (int j = 1; j < n; j++)
            a0 += AS_V4_SPLAT(bv[j]) * AS_V4(T + (size_t)j * rl + k);
        AS_V4(out + k) = a0;
    }
}

/* c_k = sum_j B_j(v) H[col][j][k], bv the v basis B_j(v): what every
 * ray needs. */
static void ray_poly(const frame_in *F, int slot, int col, const double *bv,
                     ray *r)
{
    r->bv = bv;
    contract(F->n, F->rl, bv, column(F, F->h, slot, col), r->c);
}

/* cu of ray_poly's ray (its normal needs it). */
static void ray_du(const frame_in *F, int slot, int col, ray *r)
{
    contract(F->n, F->rl, r->bv, column(F, F->hu, slot, col), r->cu);
}

/* cv of ray_poly's ray, for a hit's normal; dbv the derivative of the v
 * basis. */
static void ray_dv(const frame_in *F, int slot, int col, const double *dbv,
                   ray *r)
{
    contract(F->n, F->rl, dbv, column(F, F->h, slot, col), r->cv);
}

/* A hit waiting for its colour (shade_hits): its slab, pixel position
 * (px, py), slab t, ray (n -> f) and ray polynomial with its partial
 * derivatives (r: c, cu, cv); out, its colour, and ok: 0 where its
 * normal is not finite. */
typedef struct shade_lane {
    const float *sl;
    double px, py, t, n[3], f[3];
    ray r;
    float rgb[3];
    int ok;
} shade_lane;

static void v4_cross(const as__v4d a[3], const as__v4d b[3], as__v4d out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Hit k's dg = (dg/du, dg/dv, dg/dt) at its t into lane k of dg. */
static void lane_gradient(const frame_in *F, const shade_lane *h, int k,
                          as__v4d dg[3])
{
    double bt[NMAX], dbt[NMAX], g[3] = {0, 0, 0};
    basis_d(F->d, h->t, bt, dbt);
    for (int i = 0; i < F->n; i++) {
        g[0] += h->r.cu[i] * bt[i];
        g[1] += h->r.cv[i] * bt[i];
        g[2] += h->r.c[i] * dbt[i];
    }
    for (int i = 0; i < 3; i++)
        dg[i][k] = g[i];
}

/* The slab map's Jacobian J (rows d/du, d/dv, d/dt of the world point)
 * at the hits' uv = (u, v), w and slab scales sc = (su, sv, span)
 * (trace.glsl's tile_jacobian), lane by lane. */
static inline void lanes_jacobian(const as_frustum *fr, const as__v4d uv[2],
                                  const as__v4d *w, const as__v4d sc[3],
                                  const as__v4d n[3], const as__v4d f[3],
                                  as__v4d J[3][3])
{
    as__v4d u = uv[0], v = uv[1];
    for (int i = 0; i < 3; i++) {
        as__v4d dn_du = (1.0 - v) * (fr->near[1][i] - fr->near[0][i]) +
                        v * (fr->near[3][i] - fr->near[2][i]);
        as__v4d df_du = (1.0 - v) * (fr->far[1][i] - fr->far[0][i]) +
                        v * (fr->far[3][i] - fr->far[2][i]);
        as__v4d dn_dv = (1.0 - u) * (fr->near[2][i] - fr->near[0][i]) +
                        u * (fr->near[3][i] - fr->near[1][i]);
        as__v4d df_dv = (1.0 - u) * (fr->far[2][i] - fr->far[0][i]) +
                        u * (fr->far[3][i] - fr->far[1][i]);
        J[0][i] = sc[0] * (dn_du + *w * (df_du - dn_du));
        J[1][i] = sc[1] * (dn_dv + *w * (df_dv - dn_dv));
        J[2][i] = sc[2] * (f[i] - n[i]);
    }
}

/* The colours of hits h[0..m-1] (m <= 4), four in the lanes of one
 * vector (lanes past m repeat hit 0): the unit normal grad f = J^-T dg
 * (trace.glsl's surface_normal; a zero gradient faces the viewer), then
 * the lights (as__shade_lit4). Each lane does the scalar code's
 * operations in its order, so the same bits; the divisions and square
 * roots of four hits overlap (shading was a quarter of the Barth
 * sextic's frame, one hit at a time). */
AS_AVX2_CLONES static void shade_hits(const frame_in *F, int m,
                                      shade_lane *h)
{
    const as_frustum *fr = F->fr;
    double mx = AS_MAX(fr->width - 1, 1), my = AS_MAX(fr->height - 1, 1);
    as__v4d uv[2], t, w, sc[3], dg[3], n[3], f[3], len;
    for (int k = 0; k < 4; k++) {
        const shade_lane *l = h + (k < m ? k : 0);
        const float *sl = l->sl;
        lane_gradient(F, l, k, dg);
        uv[0][k] = l->px, uv[1][k] = l->py, t[k] = l->t;
        sc[0][k] = sl[1] - sl[0]; /* in float, as the slab's floats are */
        sc[1][k] = sl[3] - sl[2];
        sc[2][k] = sl[5] - sl[4];
        w[k] = sl[4];
        for (int i = 0; i < 3; i++)
            n[i][k] = l->n[i], f[i][k] = l->f[i];
    }
    uv[0] /= mx, uv[1] /= my;
    w += t * sc[2];
    sc[0] /= mx, sc[1] /= my;
    as__v4d J[3][3], bc[3], ca[3], ab[3], nrm[3], view[3];
    lanes_jacobian(fr, uv, &w, sc, n, f, J);
    /* J^T g = dg: g = (dg0 (b x c) + dg1 (c x a) + dg2 (a x b)) / det */
    v4_cross(J[1], J[2], bc);
    v4_cross(J[2], J[0], ca);
    v4_cross(J[0], J[1], ab);
    as__v4d det = AS_V4_DOT(J[0], bc);
    for (int i = 0; i < 3; i++)
        nrm[i] = (dg[0] * bc[i] + dg[1] * ca[i] + dg[2] * ab[i]) / det;
    as__v4_unit3(nrm, &len);
    as__v4l unit = len > 0.0;
    as__v4l finite = unit | ~unit; /* all lanes */
    for (int i = 0; i < 3; i++) {
        nrm[i] = AS_V4_SEL(unit, nrm[i], AS_V4_SPLAT(-fr->forward[i]));
        finite &= (nrm[i] - nrm[i]) == 0.0;
        view[i] = n[i] - f[i];
    }
    as__v4_unit3(view, &len);
    float rgb[4][3];
    as__shade_lit4(&F->style, (const double(*)[3])F->light, nrm, view, rgb);
    for (int k = 0; k < m; k++) {
        memcpy(h[k].rgb, rgb[k], sizeof rgb[k]);
        h[k].ok = finite[k] != 0;
    }
}

/* lrintf(255 fminf(1, fmaxf(0, c))) per channel without the three
 * library calls: the clamp sends NaN to 0 as fmaxf does, and adding 2^23
 * rounds a float in [0, 255] to an integer, ties to even, as lrintf does
 * in the default rounding mode (the same bytes; 5% of the Barth sextic's
 * frame were those calls). */
static void put_rgba(uint8_t *px, const float rgba[4])
{
    for (int i = 0; i < 4; i++) {
        float v = rgba[i] > 0 ? rgba[i] : 0;
        v = 255 * (v < 1 ? v : 1);
        px[i] = (uint8_t)((v + 8388608.0f) - 8388608.0f);
    }
}

/* The first root of c on [ta, tb] (slab t), or -1, and the search's
 * record S for ray_uncertain (certain_miss made its start); hint: the
 * root of the ray beside it in the same slab (slab t), or -1. */
static double slab_root(const frame_in *F, const double *c, double ta,
                        double tb, double hint, search *S)
{
    int d = F->d;
    double t;
    S->lost = 0;
    if (!S->changes)
        return -1; /* S->near is certain_miss's */
    restrict_to(d, c, ta, tb, S->cr);
    S->crmax = 0;
    for (int k = 0; k <= d; k++)
        S->crmax = dmax(S->crmax, fabs(S->cr[k]));
    as_root_result res =
        find_root(F, S->cr, hint < 0 ? -1 : (hint - ta) / (tb - ta), &t,
                  &S->cover);
    S->lost = res == AS_ROOT_UNCERTAIN;
    if (res == AS_ROOT_NONE || !(t >= 0 && t <= 1)) {
        S->near = min_abs(d + 1, S->cr);
        return -1;
    }
    memcpy(S->cl, S->cr, (size_t)(d + 1) * sizeof *S->cl);
    keep_left(d, S->cl, t);
    S->near = min_abs(d, S->cl);
    return ta + t * (tb - ta);
}

/* The part [ta, tb] of slab sl (in its t) that the clip interval [a, b]
 * covers; 0 if none. */
static int slab_interval(const float *sl, double a, double b, double *ta,
                         double *tb)
{
    double span = sl[5] - sl[4];
    *ta = dmax(0, (a - sl[4]) / span);
    *tb = dmin(1, (b - sl[4]) / span);
    return *tb > *ta;
}

/* The part [a, b] of the ray n->f of a position in pixel (p, q) that
 * can hold a hit: its clip interval within its pixel block's w range
 * (the octree's cells that the block sees); 0 if empty. */
static int ray_interval(const frame_in *F, int p, int q, const double n[3],
                        const double f[3], double *a, double *b)
{
    if (!as__clip_span(&F->clip, n, f, a, b)) /* F->clip is resolved */
        return 0;
    const double *wr = F->block_w + 2 * ((size_t)(q / BLOCK) * F->bx +
                                         p / BLOCK);
    *a = dmax(*a, wr[0]);
    *b = dmin(*b, wr[1]);
    return *b > *a;
}

/* What a row's pixels share: the hit of the last pixel traced (its slot,
 * -1 for none, and t in that slab), where the next pixel's search
 * starts; and per slab of the tile the v basis of the row and, once a
 * hit needs it, its derivative (v is the same along a row of a tile). */
typedef struct hint {
    int slot;
    double t;
    int vslot[AS_PLAN_MAX_SLABS], dv_ok[AS_PLAN_MAX_SLABS];
    double bv[AS_PLAN_MAX_SLABS][NMAX], dbv[AS_PLAN_MAX_SLABS][NMAX];
} hint;

static void hint_reset(hint *h)
{
    h->slot = -1;
    for (int k = 0; k < AS_PLAN_MAX_SLABS; k++)
        h->vslot[k] = -1;
}

/* The v basis of slab k (slot `slot`) for row q, from h or made there. */
static const double *row_basis(const frame_in *F, hint *h, int k, int slot,
                               const float *sl, int q)
{
    if (h->vslot[k] != slot) {
        basis(F->d, (q - sl[2]) / (sl[3] - sl[2]), h->bv[k]);
        h->vslot[k] = slot;
        h->dv_ok[k] = 0;
    }
    return h->bv[k];
}

static const double *row_dbasis(const frame_in *F, hint *h, int k,
                                const float *sl, int q)
{
    if (!h->dv_ok[k]) {
        double b[NMAX];
        basis_d(F->d, (q - sl[2]) / (sl[3] - sl[2]), b, h->dbv[k]);
        h->dv_ok[k] = 1;
    }
    return h->dbv[k];
}

/* Where a search in slab `slot` starts: the hit of the pixel to the left
 * where it lies in this slab, else -1 (slab t). The hit above, where the
 * one to the left was none, made the Barth sextic's frame 3% more
 * instructions and drew the same picture: a miss started from it tries
 * near_root's window before it searches the whole piece anyway. Without
 * it a pixel waits on no other row, so four rows go in step (roots4). */
static double start_hint(const hint *h, int slot)
{
    return h->slot == slot ? h->t : -1;
}

/* Pixels of a row the ray pass takes at a time (trace_span): its three
 * passes over them leave each pass's pixels independent of one another,
 * so that the core overlaps their work; only the root search of a pixel
 * waits for the one before it (its hint). */
#define SPAN 64

/* A span's pixel between the passes: its ray (n, f) and the part [a, b]
 * of it that can hold a hit (ok), its tile's first slot; then the slab
 * index of its hit (-1: none) and the hit's slab t. */
typedef struct span_px {
    double n[3], f[3], a, b, t;
    int first, ok, k;
} span_px;

/* Pass 1: the rays of pixels p0..p1-1 of row q and their intervals
 * (independent per pixel: the square root and divisions of one overlap
 * the next's). */
static void span_rays(const frame_in *F, int q, int p0, int p1, span_px *s)
{
    const as_plan *pl = F->pl;
    const unsigned char *blk = F->blocks + (size_t)(q / BLOCK) * F->bx;
    for (int p = p0; p < p1; p++, s++) {
        s->k = -1;
        s->ok = 0;
        if (!blk[p / BLOCK])
            continue;
        s->first = pl->tile_slot[(size_t)(q / pl->th) * pl->tx + p / pl->tw];
        col_ray_at(F, p, 0, q, s->n, s->f);
        s->ok = s->first >= 0 &&
                ray_interval(F, p, q, s->n, s->f, &s->a, &s->b);
    }
}

/* Pass 2 for pixel (p, q): the first hit over its slabs (s->k, s->t and
 * its depth) and its doubt; h: the hit of the pixel left of it, replaced
 * by this one's. */
static void root_pixel(const frame_in *F, int p, int q, span_px *s, hint *h)
{
    const as_plan *pl = F->pl;
    size_t idx = (size_t)q * F->fr->width + p;
    int unc = 0, hit = -1;
    double thit = 0;
    F->depth[idx] = AS_DEPTH_MISS;
    for (int k = 0; s->ok && k < pl->slabs; k++) {
        int slot = s->first + k;
        const float *sl = pl->slots + AS_PLAN_SLOT_FLOATS * slot;
        double ta, tb, e = F->round_err + sl[8];
        search S;
        if (!slab_interval(sl, s->a, s->b, &ta, &tb))
            continue;
        ray r;
        ray_poly(F, slot, p - (int)sl[6], row_basis(F, h, k, slot, sl, q),
                 &r);
        if (certain_miss(F->n, r.c, e, &S))
            continue; /* a certain miss in this slab */
        double t = slab_root(F, r.c, ta, tb, start_hint(h, slot),
                             &S);
        if (!unc && ray_uncertain(F->d, r.c, &S, ta, tb, t, sl[5] - sl[4], e))
            unc = 1 + k;
        if (t < 0)
            continue;
        hit = slot;
        thit = t;
        s->k = k;
        s->t = t;
        F->depth[idx] = (float)(sl[4] + t * (sl[5] - sl[4]));
        break;
    }
    F->unc[idx] = (unsigned char)unc;
    h->slot = hit;
    h->t = thit;
}

/* Hits of the ray pass shaded (shade_hits) and their pixels written: a
 * pixel whose normal or depth is not finite is flagged. */
static void put_hits(const frame_in *F, int m, shade_lane *L,
                     const size_t *at)
{
    shade_hits(F, m, L);
    for (int k = 0; k < m; k++) {
        float rgb[4] = {L[k].rgb[0], L[k].rgb[1], L[k].rgb[2], 1};
        if (!L[k].ok || !isfinite(F->depth[at[k]])) {
            rgb[0] = rgb[2] = rgb[3] = 1, rgb[1] = 0; /* flagged */
            F->depth[at[k]] = AS_DEPTH_NONFINITE;
        }
        put_rgba(F->rgba + 4 * at[k], rgb);
    }
}

/* Pass 3: the colours of pixels p0..p1-1 of row q, the hits four at a
 * time (their rays formed again, the same bits as pass 2's). */
static void shade_span(const frame_in *F, int q, int p0, int p1,
                       const span_px *s, hint *h)
{
    float bg[4] = {F->style.background[0], F->style.background[1],
                   F->style.background[2], F->style.background[3]};
    shade_lane L[4];
    size_t at[4];
    int m = 0;
    for (int p = p0; p < p1; p++, s++) {
        size_t idx = (size_t)q * F->fr->width + p;
        if (s->k < 0) {
            put_rgba(F->rgba + 4 * idx, bg);
            continue;
        }
        int slot = s->first + s->k;
        const float *sl = F->pl->slots + AS_PLAN_SLOT_FLOATS * slot;
        int col = p - (int)sl[6];
        shade_lane *l = L + m;
        ray_poly(F, slot, col, row_basis(F, h, s->k, slot, sl, q), &l->r);
        ray_du(F, slot, col, &l->r);
        ray_dv(F, slot, col, row_dbasis(F, h, s->k, sl, q), &l->r);
        l->sl = sl;
        l->px = p, l->py = q, l->t = s->t;
        memcpy(l->n, s->n, sizeof l->n);
        memcpy(l->f, s->f, sizeof l->f);
        at[m++] = idx;
        if (m == 4) {
            put_hits(F, m, L, at);
            m = 0;
        }
    }
    if (m)
        put_hits(F, m, L, at);
}

/* ---- pass 2 on four rays at once: a column of a group's four rows ----
 *
 * The rays of pixels (p, q0 + r), r = 0..3, in the lanes of one vector,
 * on the common paths of root_pixel: a certain miss in a slab, a polygon
 * of one sign after the restriction, and a hit found from the hint to its
 * left (near_root's window, Newton's steps in step with each other) with
 * the uncertain test's usual answers. Each lane does the scalar code's
 * operations in its order: the same bits. A lane that leaves those paths
 * (a search without a hint that must subdivide, a fall-back to
 * as_root_first, a test that needs the exclusion or part_in_doubt, a hint
 * that would come from the lane above) is left to root_pixel, in row
 * order after the others (docs/DESIGN.md, "The CPU ray caster"). The
 * helpers take and give vectors by value: always inlined, so no call's
 * ABI is involved (-Wpsabi). */

#pragma GCC diagnostic ignored "-Wpsabi"

typedef as__v4d v4;
typedef as__v4l m4;
#define V4_INLINE static inline __attribute__((always_inline))
/* roots4's loops over the coefficients, unrolled completely at the
 * degrees it is compiled for one at a time (up to LANES_DEGREE). */
#define LANES_DEGREE 8
#ifdef AS_LANES_DEGREES /* a build's own list (the fuzzers': fewer) */
#define LANES_DEGREES AS_LANES_DEGREES
#else
#define LANES_DEGREES(X) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8)
#endif
#define LANES_UNROLL "GCC unroll 9"
#define SEL AS_V4_SEL
#define SPLAT AS_V4_SPLAT

V4_INLINE int m4_any(m4 m)
{
    return (m[0] | m[1] | m[2] | m[3]) != 0;
}

V4_INLINE int m4_all(m4 m)
{
    return (m[0] & m[1] & m[2] & m[3]) != 0;
}

V4_INLINE v4 v4_abs(v4 x)
{
    return (v4)((m4)x & ~(m4)SPLAT(-0.0));
}

/* dmin, dmax, as__fmin, as__fmax per lane. */
V4_INLINE v4 v4_dmin(v4 a, v4 b)
{
    return SEL(b < a, b, a);
}

V4_INLINE v4 v4_dmax(v4 a, v4 b)
{
    return SEL(b > a, b, a);
}

V4_INLINE v4 v4_fmin(v4 a, v4 b)
{
    return SEL((a < b) | (b != b), a, b);
}

V4_INLINE v4 v4_fmax(v4 a, v4 b)
{
    return SEL((a > b) | (b != b), a, b);
}

V4_INLINE m4 v_sign_change(int n, const v4 *c)
{
    m4 pos = {0, 0, 0, 0}, neg = pos;
    _Pragma(LANES_UNROLL) for (int k = 0; k < n; k++) {
        pos |= c[k] > 0.0;
        neg |= c[k] < 0.0;
    }
    return pos & neg;
}

V4_INLINE v4 v_min_abs(int n, const v4 *c)
{
    v4 m = v4_abs(c[0]);
    _Pragma(LANES_UNROLL) for (int k = 1; k < n; k++)
        m = v4_dmin(m, v4_abs(c[k]));
    return m;
}

V4_INLINE v4 v_max_abs(int n, const v4 *c)
{
    v4 m = SPLAT(0.0);
    _Pragma(LANES_UNROLL) for (int k = 0; k < n; k++)
        m = v4_dmax(m, v4_abs(c[k]));
    return m;
}

/* polygon_changes and one_root per lane. */
V4_INLINE m4 v_polygon_changes(int d, const v4 *c)
{
    m4 ch = c[d] == 0.0;
    _Pragma(LANES_UNROLL) for (int i = 0; i < d; i++)
        ch |= (c[i] == 0.0) | ((c[i] > 0.0) ^ (c[i + 1] > 0.0));
    return ch;
}

V4_INLINE m4 v_one_root(int d, const v4 *c)
{
    m4 zero = c[d] == 0.0, changes = {0, 0, 0, 0};
    _Pragma(LANES_UNROLL) for (int k = 0; k < d; k++) {
        zero |= c[k] == 0.0;
        changes -= (c[k] > 0.0) ^ (c[k + 1] > 0.0);
    }
    return ~zero & (changes == 1);
}

/* CASTELJAU_LEFT, CASTELJAU_RIGHT and CASTELJAU_SPLIT per lane. */
V4_INLINE void v_left(int d, v4 *x, v4 t)
{
    v4 s = 1.0 - t;
    _Pragma(LANES_UNROLL) for (int r = 1; r <= d; r++)
        _Pragma(LANES_UNROLL) for (int i = d; i >= r; i--)
            x[i] = s * x[i - 1] + t * x[i];
}

V4_INLINE void v_right(int d, v4 *x, v4 t)
{
    v4 s = 1.0 - t;
    _Pragma(LANES_UNROLL) for (int r = 1; r <= d; r++)
        _Pragma(LANES_UNROLL) for (int i = 0; i <= d - r; i++)
            x[i] = s * x[i] + t * x[i + 1];
}

V4_INLINE void v_split(int d, v4 *x, v4 t, v4 *l)
{
    v4 s = 1.0 - t;
    _Pragma(LANES_UNROLL) for (int r = 0; r <= d; r++) {
        l[r] = x[0];
        _Pragma(LANES_UNROLL) for (int i = 0; i < d - r; i++)
            x[i] = s * x[i] + t * x[i + 1];
    }
}

/* x[k] = m ? y[k] : x[k], k <= d. */
V4_INLINE void v_take(int d, m4 m, const v4 *y, v4 *x)
{
    _Pragma(LANES_UNROLL) for (int k = 0; k <= d; k++)
        x[k] = SEL(m, y[k], x[k]);
}

/* restrict_to per lane. */
V4_INLINE void v_restrict(int d, const v4 *c, v4 ta, v4 tb, v4 *out)
{
    v4 y[NMAX];
    memcpy(out, c, (size_t)(d + 1) * sizeof *c);
    memcpy(y, c, (size_t)(d + 1) * sizeof *c);
    v_left(d, y, tb);
    v_take(d, tb < 1.0, y, out);
    memcpy(y, out, (size_t)(d + 1) * sizeof *c);
    v_right(d, y, ta / tb);
    v_take(d, ta > 0.0, y, out);
}

/* horner per lane: both of its ratios, each lane taking its own. */
V4_INLINE v4 v_horner(int d, const v4 *cb, v4 x)
{
    if (d <= 0)
        return cb[0];
    v4 s = 1.0 - x, q = x / s, v = cb[d], p = SPLAT(1.0);
    _Pragma(LANES_UNROLL) for (int k = d - 1; k >= 0; k--) {
        v = v * q + cb[k];
        p *= s;
    }
    v4 lo = v * p;
    q = s / x, v = cb[0], p = SPLAT(1.0);
    _Pragma(LANES_UNROLL) for (int k = 1; k <= d; k++) {
        v = v * q + cb[k];
        p *= x;
    }
    return SEL(x <= 0.5, lo, v * p);
}

V4_INLINE v4 v_eval(int d, const v4 *c, v4 t)
{
    if (d <= 0)
        return c[0];
    v4 cb[NMAX];
    _Pragma(LANES_UNROLL) for (int k = 0; k <= d; k++)
        cb[k] = c[k] * binom[d][k];
    return v_horner(d, cb, t);
}

/* horner_pair per lane (d >= 1). */
V4_INLINE void v_horner_pair(int d, const v4 *cb, const v4 *db, v4 x, v4 *f,
                             v4 *fp)
{
    v4 s = 1.0 - x, q = x / s, v = cb[d], w = db[d - 1], p = SPLAT(1.0);
    _Pragma(LANES_UNROLL) for (int k = d - 1; k >= 1; k--) {
        v = v * q + cb[k];
        w = w * q + db[k - 1];
        p *= s;
    }
    v4 pw_lo = p;
    v = v * q + cb[0];
    p *= s;
    v4 f_lo = v * p, fp_lo = w * pw_lo;
    q = s / x, v = cb[0], w = db[0], p = SPLAT(1.0);
    _Pragma(LANES_UNROLL) for (int k = 1; k <= d - 1; k++) {
        v = v * q + cb[k];
        w = w * q + db[k];
        p *= x;
    }
    v4 pw_hi = p;
    v = v * q + cb[d];
    p *= x;
    m4 low = x <= 0.5;
    *f = SEL(low, f_lo, v * p);
    *fp = SEL(low, fp_lo, w * pw_hi);
}

/* newton_root per lane, the lanes in act stepping together until each
 * has stopped. */
V4_INLINE v4 v_newton(int d, const v4 *c, v4 x, v4 tol, m4 act)
{
    v4 cb[NMAX], db[NMAX], lo = SPLAT(0.0), hi = SPLAT(1.0), res = x;
    _Pragma(LANES_UNROLL) for (int k = 0; k <= d; k++)
        cb[k] = c[k] * binom[d][k];
    _Pragma(LANES_UNROLL) for (int k = 0; k < d; k++)
        db[k] = (double)d * (c[k + 1] - c[k]) * binom[d - 1][k];
    m4 c0 = c[0] > 0.0;
    for (int it = 0; it < NEWTON_STEPS && m4_any(act); it++) {
        v4 f, fp;
        v_horner_pair(d, cb, db, x, &f, &fp);
        m4 zero = act & (f == 0.0);
        res = SEL(zero, x, res);
        act &= ~zero;
        m4 same = ~((f > 0.0) ^ c0);
        lo = SEL(act & same, x, lo);
        hi = SEL(act & ~same, x, hi);
        v4 xn = x - f / fp;
        xn = SEL((xn > lo) & (xn < hi), xn, 0.5 * (lo + hi));
        m4 stop = act & ((v4_abs(xn - x) <= tol) | (hi - lo <= tol));
        res = SEL(stop, xn, res);
        act &= ~stop;
        x = SEL(act, xn, x);
    }
    return SEL(act, x, res);
}

/* A column's search in one slab, lane by lane: the restricted ray cr
 * with its largest |c_k|, the root (slab t of the piece, or -1), what
 * the search proved (cover), cl left of the root and the least |c_k|
 * that the uncertain test reads. */
typedef struct search4 {
    v4 cr[NMAX], cl[NMAX], crmax, t, floor, upto, near;
} search4;

/* polygon_zero per lane: found, and where, the first zero of the
 * control polygon. */
V4_INLINE m4 v_polygon_zero(int d, const v4 *c, v4 *x)
{
    m4 found = c[0] == 0.0;
    *x = SPLAT(0.0);
    _Pragma(LANES_UNROLL) for (int i = 0; i < d; i++) {
        m4 z = ~found & (c[i + 1] == 0.0);
        *x = SEL(z, SPLAT((double)(i + 1) / d), *x);
        found |= z;
        m4 ch = ~found & ((c[i] > 0.0) ^ (c[i + 1] > 0.0));
        *x = SEL(ch, (i + c[i] / (c[i] - c[i + 1])) / d, *x);
        found |= ch;
    }
    return found;
}

/* converged per lane. */
V4_INLINE m4 v_converged(v4 x, v4 prev, v4 step, double tol)
{
    v4 dd = v4_abs(x - prev);
    v4 ratio = SEL(step != 0.0, v4_fmin(dd / v4_abs(step), SPLAT(0.99)),
                   SPLAT(0.0));
    return (prev >= 0.0) & (dd <= 1e-4) & (dd * ratio / (1.0 - ratio) <= tol);
}

/* lean_root on the lanes of `go` while none of them keeps a piece for
 * later: each step splits at the polygon's first zero and goes on with
 * the right piece where the left one has one sign. The lanes with a root
 * into *hit and the root into *t, what it proved into *floor and *upto;
 * the lanes that would keep a piece, or run out of steps, into *fb. */
V4_INLINE void v_lean_d(int d, const v4 *c, const m4 *gop, v4 *t, m4 *hit,
                        v4 *floor, v4 *upto, m4 *fb)
{
    m4 go = *gop;
    v4 cc[NMAX], l[NMAX], a = SPLAT(0.0), b = SPLAT(1.0);
    v4 prev = SPLAT(NAN), step = SPLAT(NAN);
    memcpy(cc, c, (size_t)(d + 1) * sizeof *cc);
    *floor = SEL(go, SPLAT(HUGE_VAL), *floor);
    *upto = SEL(go, SPLAT(0.0), *upto);
    m4 act = go;
    for (int it = 0; it < LEAN_STEPS && m4_any(act); it++) {
        v4 xl;
        m4 found = v_polygon_zero(d, cc, &xl);
        m4 none = act & ~found;
        *floor = SEL(none, v4_dmin(*floor, v_min_abs(d + 1, cc)), *floor);
        *upto = SEL(none, b, *upto);
        act &= found;
        v4 x = a + xl * (b - a);
        m4 root = act & ((xl <= 0.0) | (xl >= 1.0) |
                         v_converged(x, prev, step, ROOT_TOL) |
                         (b - a <= ROOT_TOL));
        *t = SEL(root, x, *t);
        *hit |= root;
        act &= ~root;
        step = x - prev;
        prev = x;
        v_split(d, cc, xl, l);
        *fb |= act & v_polygon_changes(d, l);
        act &= ~*fb;
        *floor = SEL(act, v4_dmin(*floor, v_min_abs(d + 1, l)), *floor);
        *upto = SEL(act, x, *upto);
        a = SEL(act, x, a);
    }
    *fb |= act;
}

/* v_lean_d out of line, once per degree (its three uses inlined made
 * roots4 a quarter more code to compile; a function with clones is not
 * inlined). */
AS_AVX2_CLONES static void
v_lean(int d, const v4 *c, const m4 *go, v4 *t, m4 *hit, v4 *floor, v4 *upto,
       m4 *fb)
{
    switch (d) {
#define CASE(D)                                                               \
    case D:                                                                   \
        v_lean_d(D, c, go, t, hit, floor, upto, fb);                          \
        return;
        LANES_DEGREES(CASE)
#undef CASE
    default:
        assert(!"roots4 is compiled up to LANES_DEGREE");
    }
}

/* lean_root_on per lane: v_lean on the piece c of [a, b], its root and
 * what it proved mapped back and the cover joined to (*floor, *upto). */
V4_INLINE void v_lean_on(int d, const v4 *c, v4 a, v4 b, m4 go, v4 *t,
                         m4 *hit, v4 *floor, v4 *upto, m4 *fb)
{
    v4 x = SPLAT(-1.0), pf = SPLAT(HUGE_VAL), pu = SPLAT(0.0);
    m4 h = {0, 0, 0, 0};
    v_lean(d, c, &go, &x, &h, &pf, &pu, fb);
    h &= go & ~*fb;
    *t = SEL(h, a + x * (b - a), *t);
    *hit |= h;
    m4 upd = go & ~*fb & (pu > 0.0);
    *floor = SEL(upd, v4_dmin(*floor, pf), *floor);
    *upto = SEL(upd, a + pu * (b - a), *upto);
}

/* near_root on the lanes of `go` (x0 in (0, 1)): the polygon left of
 * the window, its search where it changes sign, then Newton's steps in
 * the window where it holds exactly one root, else the search of the
 * rest. Roots into S->t and *hit, the cover into S->floor and S->upto. */
V4_INLINE void v_near_root(int d, search4 *S, v4 x0, m4 go, m4 *hit,
                           m4 *fb)
{
    v4 l[NMAX], rest[NMAX], y[NMAX];
    v4 q = x0 - NEAR_WINDOW, r = x0 + NEAR_WINDOW;
    q = SEL(0.0 > q, SPLAT(0.0), q);
    r = SEL(1.0 < r, SPLAT(1.0), r);
    m4 qpos = go & (q > 0.0);
    memcpy(rest, S->cr, (size_t)(d + 1) * sizeof *rest);
    memcpy(y, rest, (size_t)(d + 1) * sizeof *y);
    v_split(d, y, q, l);
    v_take(d, qpos, y, rest);
    m4 lch = qpos & v_polygon_changes(d, l);
    S->floor = SEL(qpos & ~lch, v_min_abs(d + 1, l), S->floor);
    S->upto = SEL(qpos & ~lch, q, S->upto);
    if (m4_any(lch)) { /* a root may lie left of the window */
        m4 h = {0, 0, 0, 0};
        v_lean_on(d, l, SPLAT(0.0), q, lch, &S->t, &h, &S->floor, &S->upto,
                  fb);
        *hit |= h;
        S->upto = SEL(lch & ~h & ~*fb, q, S->upto);
        go &= ~h;
    }
    go &= ~*fb;
    v4 m[NMAX]; /* the window's piece */
    memcpy(m, rest, (size_t)(d + 1) * sizeof *m);
    memcpy(y, rest, (size_t)(d + 1) * sizeof *y);
    v_left(d, y, (r - q) / (1.0 - q));
    v_take(d, r < 1.0, y, m);
    m4 newton = go & v_one_root(d, m), other = go & ~newton;
    if (m4_any(other))
        v_lean_on(d, rest, q, SPLAT(1.0), other, &S->t, hit, &S->floor,
                  &S->upto, fb);
    newton &= ~*fb;
    if (m4_any(newton)) {
        v4 w = r - q;
        v4 t = q + v_newton(d, m, (x0 - q) / w, ROOT_TOL / w, newton) * w;
        S->t = SEL(newton, t, S->t);
        *hit |= newton;
    }
}

/* find_root and slab_root's rest on the lanes of `go` (their polygon on
 * the slab changes sign): near_root's path where x0 lies in (0, 1),
 * v_lean's elsewhere; the lanes that leave those paths into *fb. */
V4_INLINE void v_slab_root(int d, const v4 *c, v4 ta, v4 tb, v4 x0, m4 go,
                           search4 *S, m4 *fb)
{
    v_restrict(d, c, ta, tb, S->cr);
    memcpy(S->cl, S->cr, (size_t)(d + 1) * sizeof *S->cl);
    S->crmax = v_max_abs(d + 1, S->cr);
    m4 hinted = go & (x0 > 0.0) & (x0 < 1.0), bare = go & ~hinted;
    S->floor = SPLAT(HUGE_VAL);
    S->upto = SPLAT(0.0);
    S->t = SPLAT(-1.0);
    S->near = v_min_abs(d + 1, S->cr);
    m4 hit = {0, 0, 0, 0};
    if (m4_any(bare))
        v_lean(d, S->cr, &bare, &S->t, &hit, &S->floor, &S->upto, fb);
    if (m4_any(hinted))
        v_near_root(d, S, x0, hinted, &hit, fb);
    m4 act = hit & ~*fb;
    if (!m4_any(act))
        return;
    /* find_root's residual check, then slab_root's range check */
    v4 t = S->t;
    v4 lim = S->crmax * (8.0 * d * (ROOT_TOL + 1e-15) +
                         64.0 * d * 2.220446049250313e-16);
    m4 ok = (v4_abs(v_eval(d, S->cr, t)) <= lim) & (t >= 0.0) & (t <= 1.0);
    *fb |= act & ~ok;
    v_left(d, S->cl, t);
    S->near = SEL(act, v_min_abs(d, S->cl), S->near);
}

/* root_spread per lane. */
V4_INLINE v4 v_root_spread(int d, const v4 *c, v4 s, double err, m4 *quad)
{
    double h = 1.0 / 64;
    v4 dc[NMAX];
    _Pragma(LANES_UNROLL) for (int k = 0; k < d; k++)
        dc[k] = (double)d * (c[k + 1] - c[k]);
    v4 d1 = v4_abs(v_eval(d - 1, dc, s));
    v4 d2 = v4_abs(v_eval(d - 1, dc, v4_fmin(s + h, SPLAT(1.0))) -
                   v_eval(d - 1, dc, v4_fmax(s - h, SPLAT(0.0)))) /
            (2 * h);
    *quad = d2 * err >= 0.1 * d1 * d1;
    v4 g = d1 * d1 + 2 * d2 * err;
    v4 sq = {sqrt(g[0]), sqrt(g[1]), sqrt(g[2]), sqrt(g[3])};
    return SEL(d2 * err < 1e-3 * d1 * d1, err / d1, 2 * err / (d1 + sq));
}

/* ray_uncertain on the lanes of `test` (their polygon on the slab
 * changes sign, their search above stayed on its paths): the doubtful
 * lanes into *unc, those whose answer needs part_in_doubt or the
 * exclusion test into *fb. tt: the slab t of a hit, else negative. */
V4_INLINE void v_uncertain(int d, const search4 *S, v4 ta, v4 tb, v4 tt,
                           double wspan, double e, m4 test, m4 *unc,
                           m4 *fb)
{
    *fb |= test & (S->near < e);
    test &= ~*fb;
    m4 hit = test & (tt >= 0.0), quad;
    v4 wper = (tb - ta) * wspan, s = (tt - ta) / (tb - ta);
    v4 sp = v_root_spread(d, S->cr, s, UNC_SPREAD_SHARE * e, &quad);
    m4 doubt = quad & (sp * wper > UNC_SPREAD);
    v4 g = UNC_GAP / wper;
    doubt |= ~doubt & (v_eval(d, S->cr, v4_fmax(s - g, SPLAT(0.0))) *
                           v_eval(d, S->cr, v4_fmin(s + g, SPLAT(1.0))) >
                       0.0);
    *unc |= hit & doubt;
    /* a hit with a sign change left of it, or a miss: no root hides in
     * [0, hi], by the search's cover where its floor clears twice the
     * typical rounding (else the exclusion test, on root_pixel) */
    m4 rest = (hit & ~doubt & v_sign_change(d, S->cl)) | (test & ~hit);
    v4 hi = s - v4_fmin(v4_fmax(4 * sp, UNC_DW / wper), UNC_GAP / wper);
    hi = SEL(hit, hi, SPLAT(1.0));
    rest &= ~(hit & (hi <= 0.0));
    double typ = UNC_TYPICAL * e;
    m4 covered = S->floor - LEAN_ROUND(d) * S->crmax > 2 * typ;
    v4 lo = SEL(covered, v4_fmin(S->upto, hi), SPLAT(0.0));
    *fb |= rest & ~(lo >= hi);
}

/* Pass 2 for pixels (p, q0..q0+3) of a group whose four rays all lie in
 * one tile and have a part to search (col), on the vector paths above;
 * each lane's result (s->k, s->t, depth, doubt, hint) as root_pixel's,
 * the lanes left to it into the return value's bits. */
V4_INLINE unsigned roots4_d(const frame_in *F, int d, int p, int q0,
                            span_px *const col[4], hint *h)
{
    const as_plan *pl = F->pl;
    int first = col[0]->first;
    m4 fb = {0, 0, 0, 0}, done = fb, unc4 = fb;
    v4 a, b, thit = SPLAT(0.0);
    int unc[4] = {0, 0, 0, 0}, kh[4] = {-1, -1, -1, -1};
    for (int r = 0; r < 4; r++)
        a[r] = col[r]->a, b[r] = col[r]->b;
    for (int k = 0; k < pl->slabs && !m4_all(done | fb); k++) {
        int slot = first + k;
        const float *sl = pl->slots + AS_PLAN_SLOT_FLOATS * slot;
        double span = sl[5] - sl[4], e = F->round_err + sl[8];
        /* slab_interval */
        v4 ta = v4_dmax(SPLAT(0.0), (a - sl[4]) / span);
        v4 tb = v4_dmin(SPLAT(1.0), (b - sl[4]) / span);
        m4 go = ~done & ~fb & (tb > ta);
        if (!m4_any(go))
            continue;
        v4 c[NMAX], x0 = SPLAT(-1.0);
        for (int r = 0; r < 4; r++) {
            ray ry;
            if (!go[r])
                ry.c[0] = 1, memset(ry.c + 1, 0, (size_t)d * sizeof *ry.c);
            else
                ray_poly(F, slot, p - (int)sl[6],
                         row_basis(F, &h[r], k, slot, sl, q0 + r), &ry);
            _Pragma(LANES_UNROLL) for (int i = 0; i <= d; i++)
                c[i][r] = ry.c[i];
        }
        /* certain_miss, then the search where the polygon changes sign */
        m4 changes = v_sign_change(d + 1, c);
        v4 near = v_min_abs(d + 1, c);
        fb |= go & ~changes & (near < e); /* part_in_doubt's question */
        go &= changes & ~fb;
        for (int r = 0; r < 4; r++)
            if (go[r] && h[r].slot == slot)
                x0[r] = (h[r].t - ta[r]) / (tb[r] - ta[r]);
        if (!m4_any(go))
            continue;
        search4 S;
        v_slab_root(d, c, ta, tb, x0, go, &S, &fb);
        go &= ~fb;
        m4 found = go & (S.t >= 0.0);
        v4 tt = SEL(found, ta + S.t * (tb - ta), SPLAT(-1.0));
        m4 u = {0, 0, 0, 0};
        v_uncertain(d, &S, ta, tb, tt, span, e, go & (unc4 == 0), &u, &fb);
        for (int r = 0; r < 4; r++) {
            if (fb[r] || !go[r])
                continue;
            if (u[r] && !unc[r])
                unc[r] = 1 + k;
            if (found[r]) {
                kh[r] = k;
                thit[r] = tt[r];
                done[r] = -1;
            }
        }
        unc4 = (m4){unc[0], unc[1], unc[2], unc[3]};
    }
    unsigned left = 0;
    for (int r = 0; r < 4; r++) {
        if (fb[r]) {
            left |= 1u << r;
            continue;
        }
        size_t idx = (size_t)(q0 + r) * F->fr->width + p;
        col[r]->k = kh[r];
        F->depth[idx] = AS_DEPTH_MISS;
        if (kh[r] >= 0) {
            const float *sl = pl->slots + AS_PLAN_SLOT_FLOATS * (first + kh[r]);
            col[r]->t = thit[r];
            F->depth[idx] = (float)(sl[4] + thit[r] * (sl[5] - sl[4]));
        }
        F->unc[idx] = (unsigned char)unc[r];
        h[r].slot = kh[r] >= 0 ? first + kh[r] : -1;
        h[r].t = kh[r] >= 0 ? thit[r] : 0;
    }
    return left;
}


/* roots4_d with the degree a constant up to LANES_DEGREE, where its
 * loops unroll and the coefficients stay in registers. */
AS_AVX2_CLONES static unsigned roots4(const frame_in *F, int p, int q0,
                                      span_px *const col[4], hint *h)
{
    switch (F->d) {
#define CASE(D)                                                               \
    case D:                                                                   \
        return roots4_d(F, D, p, q0, col, h);
        LANES_DEGREES(CASE)
#undef CASE
    default:
        return 15; /* all four to root_pixel */
    }
}

/* Pass 2 for pixel (p, q): a miss outside the active blocks, else
 * root_pixel. */
static void root_at(const frame_in *F, int p, int q, span_px *s, hint *h)
{
    int W = F->fr->width;
    size_t idx = (size_t)q * W + p;
    if (!s->ok && !F->blocks[(size_t)(q / BLOCK) * F->bx + p / BLOCK]) {
        h->slot = -1;
        F->depth[idx] = AS_DEPTH_MISS;
        F->unc[idx] = 0;
        return;
    }
    root_pixel(F, p, q, s, h);
}

/* Pixels p0..p1-1 (at most SPAN) of rows q0..q0+rows-1 (rows <=
 * ROW_CHUNK, q0 a multiple of it) in the three passes, the root pass
 * column by column: a pixel's hint is the one to its left in its row
 * (h[r], carried from the span before) or the one above, in the group,
 * traced just before it. */
static void trace_group(const frame_in *F, int q0, int rows, int p0, int p1,
                        hint *h)
{
    span_px px[ROW_CHUNK][SPAN];
    for (int r = 0; r < rows; r++)
        span_rays(F, q0 + r, p0, p1, px[r]);
    int lanes = rows == ROW_CHUNK && F->ro.method == AS_ROOT_BEZIER &&
                F->d >= 1 && F->lanes;
    for (int p = p0; p < p1; p++) {
        span_px *col[ROW_CHUNK] = {0};
        unsigned left = (1u << rows) - 1;
        for (int r = 0; r < rows; r++)
            col[r] = &px[r][p - p0];
        if (lanes && col[0]->ok && col[1]->ok && col[2]->ok && col[3]->ok &&
            col[0]->first == col[3]->first)
            left = roots4(F, p, q0, col, h);
        for (int r = 0; r < rows; r++)
            if (left >> r & 1)
                root_at(F, p, q0 + r, col[r], &h[r]);
    }
    for (int r = 0; r < rows; r++)
        shade_span(F, q0 + r, p0, p1, px[r], &h[r]);
}

static void trace_rows(void *arg, int worker, size_t begin, size_t end)
{
    const frame_in *F = arg;
    int W = F->fr->width;
    (void)worker;
    for (size_t q0 = begin; q0 < end; q0 += ROW_CHUNK) {
        int rows = (int)AS_MIN((size_t)ROW_CHUNK, end - q0);
        hint h[ROW_CHUNK];
        for (int r = 0; r < rows; r++)
            hint_reset(&h[r]);
        for (int p0 = 0; p0 < W; p0 += SPAN)
            trace_group(F, (int)q0, rows, p0, AS_MIN(p0 + SPAN, W), h);
    }
}

/* ---- silhouette antialiasing (glsl/edges.comp.glsl, aa.comp.glsl,
 * blend.comp.glsl) ---- */

static int is_edge(const frame_in *F, int p, int q)
{
    int W = F->fr->width, H = F->fr->height;
    size_t idx = (size_t)q * W + p;
    static const int o[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    float d = F->depth[idx];
    for (int i = 0; i < 4; i++) {
        int x = AS_MIN(AS_MAX(p + o[i][0], 0), W - 1);
        int y = AS_MIN(AS_MAX(q + o[i][1], 0), H - 1);
        size_t j = (size_t)y * W + x;
        float e = F->depth[j];
        int jump = (d >= 0) != (e >= 0) || (d >= 0 && fabsf(d - e) > AA_JUMP);
        if (!jump) /* most pixels: the colours need not be compared */
            continue;
        for (int c = 0; c < 3; c++)
            if (abs(F->rgba[4 * idx + c] - F->rgba[4 * j + c]) >
                AA_CONTRAST * 255 + 1e-3)
                return 1;
    }
    return 0;
}

/* A silhouette sample's ray is formed exactly at its own (u, v), not to
 * first order from its pixel's column (c + du c_u): that expansion's
 * error du^2/2 c_uu grows with the degree as (d du)^2 times the form's
 * scale, and from degree 8 on it moved samples visibly (docs/DESIGN.md,
 * "Silhouette antialiasing"). Per slab and sample row the form is
 * contracted with the row's v basis once, T[i][k] = sum_j B_j(v) g_ijk,
 * and each sample of the row then costs one contraction with its u
 * basis, as a pixel's ray costs one with its column table: the listed
 * pixels come in pixel order, so consecutive ones of a row and tile
 * share T. */
enum { SAMPLE_ROWS = 2 };

/* A worker's tables: per sample row (the upper or lower two of a 2x2)
 * and slab, T and, once a hit needs it, TV with B_j'(v); each keyed by
 * the slot and the pixel row it was made for (-1: none). */
typedef struct sample_tables {
    int key[SAMPLE_ROWS][AS_PLAN_MAX_SLABS][2], dkey[SAMPLE_ROWS][AS_PLAN_MAX_SLABS];
    double *t, *tv; /* [SAMPLE_ROWS][slabs][n * rl] each */
} sample_tables;

static size_t sample_table_reals(const frame_in *F)
{
    return (size_t)SAMPLE_ROWS * F->pl->slabs * F->n * F->rl;
}

static void sample_tables_reset(sample_tables *st)
{
    memset(st->key, 0xff, sizeof st->key);
    memset(st->dkey, 0xff, sizeof st->dkey);
}

/* out[i][k] = sum_j b_j g_ijk: slot's form contracted in v. */
static void form_in_v(const frame_in *F, int slot, const double *b,
                      double *out)
{
    const double *g = (const double *)F->pl->g +
                      (size_t)slot * F->n * F->n * F->rl;
    for (int i = 0; i < F->n; i++)
        contract(F->n, F->rl, b, g + (size_t)i * F->n * F->rl,
                 out + (size_t)i * F->rl);
}

/* The T of sample row r (at v) in slab s (slot), for pixel row q. */
static const double *sample_t(const frame_in *F, sample_tables *st, int r,
                              int s, int slot, int q, double v)
{
    double *t = st->t + ((size_t)r * F->pl->slabs + s) * F->n * F->rl;
    int *key = st->key[r][s];
    if (key[0] != slot || key[1] != q) {
        double b[NMAX];
        basis(F->d, v, b);
        form_in_v(F, slot, b, t);
        key[0] = slot, key[1] = q;
        st->dkey[r][s] = -1;
    }
    return t;
}

/* TV of the same row and slab (valid once sample_t made T there). */
static const double *sample_tv(const frame_in *F, sample_tables *st, int r,
                               int s, int slot, double v)
{
    double *tv = st->tv + ((size_t)r * F->pl->slabs + s) * F->n * F->rl;
    if (st->dkey[r][s] != slot) {
        double b[NMAX], db[NMAX];
        basis_d(F->d, v, b, db);
        form_in_v(F, slot, db, tv);
        st->dkey[r][s] = slot;
    }
    return tv;
}

/* A slab error bound (relative to the slab's largest coefficient) from
 * which a sample's answer gets the uncertain test. Below it only a ray
 * that grazes the surface could be in doubt, and a sample is a quarter
 * of its pixel: Chmutov 16 (bound about 1e-13) had 1 sample in doubt of
 * 163,000 at 512², the test cost 8% of its frame's instructions, and the
 * sextic's and Kummer's had none. Chmutov 24 and T_32, whose bounds reach
 * 1e-9 and 1e-8, have thousands (docs/DESIGN.md). */
#define SAMPLE_CHECK_ERR 1e-11
/* The antialiasing pass's flags in frame_in.unc (edge_rows). */
enum { UNC_EDGE = 1, UNC_WAS = 2 };

/* The first root of c on [ta, tb] (slab t), or -1, without the record
 * the uncertain test needs; hint as slab_root's. */
static double sample_root(const frame_in *F, const double *c, double ta,
                          double tb, double hint)
{
    double cr[NMAX], t;
    lean_cover cover;
    if (!sign_change(F->n, c))
        return -1;
    restrict_to(F->d, c, ta, tb, cr);
    hint = hint >= ta && hint <= tb ? (hint - ta) / (tb - ta) : -1;
    if (find_root(F, cr, hint, &t, &cover) == AS_ROOT_NONE ||
        !(t >= 0 && t <= 1))
        return -1;
    return ta + t * (tb - ta);
}

/* A sample's answer: RGBA with alpha 1 on a hit, 0 on a miss, and
 * SAMPLE_IN_DOUBT with the first slab in doubt in out[0] where the
 * uncertain test cannot vouch for it (then it is traced again from f). */
#define SAMPLE_IN_DOUBT (-1.0f)

/* Samples' hits waiting for their colours (shade_hits), four at a time:
 * lane i's colour goes to out[i] (its alpha is set). */
typedef struct sample_batch {
    int m;
    shade_lane lane[4];
    float *out[4];
} sample_batch;

static void flush_samples(const frame_in *F, sample_batch *b)
{
    if (!b->m)
        return;
    shade_hits(F, b->m, b->lane);
    for (int i = 0; i < b->m; i++) {
        float *out = b->out[i];
        if (b->lane[i].ok)
            memcpy(out, b->lane[i].rgb, sizeof b->lane[i].rgb);
        else
            out[0] = out[2] = 1, out[1] = 0;
    }
    b->m = 0;
}

/* Sample k (2x2 at +-1/4 pixel) of pixel (p, q) into out: a miss, a
 * sample in doubt, or a hit whose colour b brings later. */
static void trace_sample(const frame_in *F, sample_tables *st,
                         sample_batch *sb, int p, int q, int k, float out[4])
{
    const as_plan *pl = F->pl;
    int first = pl->tile_slot[(size_t)(q / pl->th) * pl->tx + p / pl->tw];
    int r = k >> 1;
    double ox = (k & 1) * 0.5 - 0.25, oy = r * 0.5 - 0.25;
    double px = p + ox, py = q + oy, n[3], f[3], a, b;
    size_t idx = (size_t)q * F->fr->width + p;
    double w = F->depth[idx]; /* the pixel's hit */
    int was = F->unc[idx] & UNC_WAS;
    double bu[NMAX], dbu[NMAX];
    for (int i = 0; i < 3; i++)
        out[i] = F->style.background[i];
    out[3] = 0;
    col_ray_at(F, p, k & 1 ? 2 : 1, py, n, f); /* at px */
    if (!ray_interval(F, p, q, n, f, &a, &b))
        return;
    const float *sl0 = pl->slots + AS_PLAN_SLOT_FLOATS * first;
    double u = (p - (int)sl0[6] + 0.5 + ox) / (sl0[1] - sl0[0]);
    double v = (py - sl0[2]) / (sl0[3] - sl0[2]);
    basis_d(F->d, u, bu, dbu);
    for (int s = 0; s < pl->slabs; s++) {
        const float *sl = sl0 + AS_PLAN_SLOT_FLOATS * s;
        double ta, tb, e = F->round_err + sl[8];
        int checked = was || e > SAMPLE_CHECK_ERR;
        search S;
        shade_lane *l = sb->lane + sb->m; /* this hit's, if it is one */
        ray *rr = &l->r;
        if (!slab_interval(sl, a, b, &ta, &tb))
            continue;
        const double *t = sample_t(F, st, r, s, first + s, q, v);
        contract(F->n, F->rl, bu, t, rr->c);
        /* the pixel's own hit, where it lies in this slab, starts the
         * search (near_root checks that nothing lies before it) */
        double hint = (w - sl[4]) / (sl[5] - sl[4]), th;
        hint = w >= 0 && hint >= 0 && hint <= 1 ? hint : -1;
        if (checked) {
            if (certain_miss(F->n, rr->c, e, &S))
                continue; /* a certain miss in this slab */
            th = slab_root(F, rr->c, ta, tb, hint, &S);
            if (ray_uncertain(F->d, rr->c, &S, ta, tb, th, sl[5] - sl[4],
                              e)) {
                out[0] = (float)s;
                out[3] = SAMPLE_IN_DOUBT;
                return;
            }
        } else
            th = sample_root(F, rr->c, ta, tb, hint);
        if (th < 0)
            continue;
        contract(F->n, F->rl, dbu, t, rr->cu);
        contract(F->n, F->rl, bu, sample_tv(F, st, r, s, first + s, v),
                 rr->cv);
        l->sl = sl;
        l->px = px, l->py = py, l->t = th;
        memcpy(l->n, n, sizeof l->n);
        memcpy(l->f, f, sizeof l->f);
        out[3] = 1;
        sb->out[sb->m++] = out;
        if (sb->m == 4)
            flush_samples(F, sb);
        return;
    }
}

typedef struct aa_job {
    const frame_in *F;
    const as_equation *eq;
    const uint32_t *edges;
    float *samples;
    double *tables; /* per worker sample_table_reals x 2               */
} aa_job;

/* The four samples of pixel (p, q) in vector lanes (the lanes of
 * roots4's searches, started from the pixel's own hit as trace_sample's
 * are) where none needs the uncertain test: each lane's answer as
 * trace_sample's, the same bits; the samples left to it in the return
 * value's bits (all four where the test is due). */
V4_INLINE unsigned samples4_d(const frame_in *F, int d, sample_tables *st,
                              sample_batch *sb, int p, int q, float *out)
{
    const as_plan *pl = F->pl;
    int first = pl->tile_slot[(size_t)(q / pl->th) * pl->tx + p / pl->tw];
    size_t idx = (size_t)q * F->fr->width + p;
    double w = F->depth[idx]; /* the pixel's hit */
    const float *sl0 = pl->slots + AS_PLAN_SLOT_FLOATS * first;
    if (F->unc[idx] & UNC_WAS)
        return 15;
    for (int s = 0; s < pl->slabs; s++)
        if (F->round_err + sl0[AS_PLAN_SLOT_FLOATS * s + 8] > SAMPLE_CHECK_ERR)
            return 15;
    double n[4][3], f[4][3], bu[4][NMAX], dbu[4][NMAX], v[2];
    m4 fb = {0, 0, 0, 0}, done = fb;
    v4 a = SPLAT(0.0), b = SPLAT(0.0);
    for (int k = 0; k < 4; k++) {
        double ox = (k & 1) * 0.5 - 0.25, oy = (k >> 1) * 0.5 - 0.25;
        float *o = out + 4 * k;
        for (int i = 0; i < 3; i++)
            o[i] = F->style.background[i];
        o[3] = 0;
        double ak, bk;
        col_ray_at(F, p, k & 1 ? 2 : 1, q + oy, n[k], f[k]); /* at px */
        if (!ray_interval(F, p, q, n[k], f[k], &ak, &bk)) {
            done[k] = -1;
            continue;
        }
        a[k] = ak, b[k] = bk;
        double u = (p - (int)sl0[6] + 0.5 + ox) / (sl0[1] - sl0[0]);
        v[k >> 1] = (q + oy - sl0[2]) / (sl0[3] - sl0[2]);
        basis_d(d, u, bu[k], dbu[k]);
    }
    for (int s = 0; s < pl->slabs && !m4_all(done | fb); s++) {
        const float *sl = sl0 + AS_PLAN_SLOT_FLOATS * s;
        double span = sl[5] - sl[4];
        v4 ta = v4_dmax(SPLAT(0.0), (a - sl[4]) / span);
        v4 tb = v4_dmin(SPLAT(1.0), (b - sl[4]) / span);
        m4 go = ~done & ~fb & (tb > ta);
        if (!m4_any(go))
            continue;
        ray ry[4];
        const double *t[4];
        v4 c[NMAX], x0 = SPLAT(-1.0);
        double hint = (w - sl[4]) / (sl[5] - sl[4]);
        hint = w >= 0 && hint >= 0 && hint <= 1 ? hint : -1;
        for (int k = 0; k < 4; k++) {
            if (!go[k]) {
                ry[k].c[0] = 1, memset(ry[k].c + 1, 0, (size_t)d * sizeof *ry[k].c);
            } else {
                t[k] = sample_t(F, st, k >> 1, s, first + s, q, v[k >> 1]);
                contract(F->n, F->rl, bu[k], t[k], ry[k].c);
                if (hint >= ta[k] && hint <= tb[k])
                    x0[k] = (hint - ta[k]) / (tb[k] - ta[k]);
            }
            for (int i = 0; i <= d; i++)
                c[i][k] = ry[k].c[i];
        }
        go &= v_sign_change(d + 1, c); /* sample_root's first test */
        if (!m4_any(go))
            continue;
        search4 S;
        v_slab_root(d, c, ta, tb, x0, go, &S, &fb);
        m4 hit = go & ~fb & (S.t >= 0.0);
        for (int k = 0; k < 4; k++) {
            if (!hit[k])
                continue;
            shade_lane *l = sb->lane + sb->m;
            memcpy(l->r.c, ry[k].c, sizeof ry[k].c);
            contract(F->n, F->rl, dbu[k], t[k], l->r.cu);
            contract(F->n, F->rl, bu[k],
                     sample_tv(F, st, k >> 1, s, first + s, v[k >> 1]),
                     l->r.cv);
            l->sl = sl;
            l->px = p + ((k & 1) * 0.5 - 0.25);
            l->py = q + ((k >> 1) * 0.5 - 0.25);
            l->t = ta[k] + S.t[k] * (tb[k] - ta[k]);
            memcpy(l->n, n[k], sizeof l->n);
            memcpy(l->f, f[k], sizeof l->f);
            out[4 * k + 3] = 1;
            sb->out[sb->m++] = out + 4 * k;
            if (sb->m == 4)
                flush_samples(F, sb);
        }
        done |= hit;
    }
    return (unsigned)(fb[0] & 1) | (unsigned)(fb[1] & 1) << 1 |
           (unsigned)(fb[2] & 1) << 2 | (unsigned)(fb[3] & 1) << 3;
}

/* samples4_d at a constant degree up to LANES_DEGREE (as roots4). */
AS_AVX2_CLONES static unsigned samples4(const frame_in *F, sample_tables *st,
                                        sample_batch *sb, int p, int q,
                                        float *out)
{
    switch (F->d) {
#define CASE(D)                                                               \
    case D:                                                                   \
        return samples4_d(F, D, st, sb, p, q, out);
        LANES_DEGREES(CASE)
#undef CASE
    default:
        return 15;
    }
}

/* The 2x2 samples of silhouette pixels begin..end-1. */
static void aa_body(void *arg, int worker, size_t begin, size_t end)
{
    const aa_job *j = arg;
    size_t m = sample_table_reals(j->F);
    sample_tables st = {.t = j->tables + 2 * m * (size_t)worker};
    st.tv = st.t + m;
    sample_batch sb = {.m = 0};
    sample_tables_reset(&st);
    for (size_t i = begin; i < end; i++) {
        uint32_t e = j->edges[i];
        int p = (int)(e & 0xffffu), q = (int)(e >> 16);
        float *out = j->samples + 16 * i;
        unsigned left = 15;
        if (j->F->lanes && j->F->ro.method == AS_ROOT_BEZIER)
            left = samples4(j->F, &st, &sb, p, q, out);
        for (int k = 0; k < 4; k++)
            if (left >> k & 1)
                trace_sample(j->F, &st, &sb, p, q, k, out + 4 * k);
    }
    flush_samples(j->F, &sb);
}

/* Rows begin..end-1: unc[pixel] = UNC_EDGE where the pixel is a
 * silhouette's (is_edge) in an active tile, plus UNC_WAS where it was in
 * doubt in the ray pass (its samples then get the uncertain test). */
static void edge_rows(void *arg, int worker, size_t begin, size_t end)
{
    const frame_in *F = arg;
    const as_plan *pl = F->pl;
    int W = F->fr->width, H = F->fr->height;
    (void)worker;
    for (size_t q = begin; q < end; q++) {
        const float *row = F->depth + q * W;
        const float *up = F->depth + (q > 0 ? q - 1 : q) * W;
        const float *down = F->depth + (q + 1 < (size_t)H ? q + 1 : q) * W;
        for (int p = 0; p < W; p++) {
            unsigned char *u = F->unc + q * W + p;
            int l = p > 0 ? p - 1 : p, r = p + 1 < W ? p + 1 : p;
            /* a miss among misses jumps nowhere (is_edge's test): most
             * pixels, without the tile lookup and the clamps */
            int edge = !(row[p] < 0 && row[l] < 0 && row[r] < 0 &&
                         up[p] < 0 && down[p] < 0) &&
                       pl->tile_slot[(q / pl->th) * pl->tx + p / pl->tw] >=
                           0 &&
                       is_edge(F, p, (int)q);
            *u = (unsigned char)((*u ? UNC_WAS : 0) | edge);
        }
    }
}

/* The samples in doubt listed (4 x edge + k) into r->doubt and traced
 * again on the pool; the count into *count. */
static as_status aa_doubts(as_cpu_renderer *r, aa_job *j, size_t ne,
                           size_t *count)
{
    size_t m = 0;
    for (size_t i = 0; i < 4 * ne; i++)
        m += j->samples[4 * i + 3] == SAMPLE_IN_DOUBT;
    *count = m;
    if (m == 0)
        return AS_OK;
    if (!as__grow((void **)&r->doubt, &r->doubt_cap, m * sizeof *r->doubt))
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu samples", m);
    m = 0;
    for (size_t i = 0; i < 4 * ne; i++)
        if (j->samples[4 * i + 3] == SAMPLE_IN_DOUBT)
            r->doubt[m++] = (uint32_t)i;
    const frame_in *F = j->F;
    as__sample_list l = {.pixels = j->edges, .npixels = ne,
                         .ids = r->doubt, .nids = m, .rgba = F->rgba,
                         .depth = F->depth, .width = F->fr->width,
                         .samples = j->samples};
    return as__retrace_samples(F->pl, j->eq, F->fr, &F->clip, &F->style,
                               r->pool, &l);
}

/* The listed pixels' samples traced (aa_body, then aa_doubts) and
 * blended into the frame. */
static as_status antialias(as_cpu_renderer *r, const frame_in *F,
                           const as_equation *eq, as_render_stats *stats)
{
    int W = F->fr->width, H = F->fr->height;
    size_t ne = 0;
    if (!as__grow((void **)&r->edges, &r->edges_cap,
                  (size_t)W * H * sizeof *r->edges))
        return as__fail(AS_ERR_NOMEM, "out of memory for the silhouette");
    /* the edges found on the pool (into unc: its doubts are settled),
     * then listed in pixel order */
    as__pool_run(r->pool, &(as__pool_loop){.n = (size_t)H, .chunk = ROW_CHUNK,
                                           .body = edge_rows, .arg = (void *)F});
    for (int q = 0; q < H; q++)
        for (int p = 0; p < W; p++)
            if (F->unc[(size_t)q * W + p] & UNC_EDGE)
                r->edges[ne++] = (uint32_t)p | (uint32_t)q << 16;
    stats->aa_pixels = (int)ne;
    if (ne == 0)
        return AS_OK;
    int nt = as__pool_threads(r->pool);
    size_t tables = 2 * sample_table_reals(F) * (size_t)nt;
    if (!as__grow((void **)&r->samples, &r->samples_cap,
                  ne * 16 * sizeof *r->samples) ||
        !as__grow((void **)&r->aa_tables, &r->aa_tables_cap,
                  tables * sizeof *r->aa_tables))
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu samples",
                        4 * ne);
    aa_job j = {.F = F, .eq = eq, .edges = r->edges, .samples = r->samples,
                .tables = r->aa_tables};
    /* claims of 64 pixels: most of a row's pixels in one tile share
     * their sample tables */
    as__pool_run(r->pool, &(as__pool_loop){.n = ne, .chunk = AA_CHUNK,
                                           .body = aa_body, .arg = &j});
    size_t doubts;
    as_status st = aa_doubts(r, &j, ne, &doubts);
    if (st != AS_OK)
        return st;
    stats->aa_retraced = (int)doubts;
    for (size_t i = 0; i < ne; i++) {
        float acc[4] = {0, 0, 0, 0};
        for (int k = 0; k < 4; k++) {
            const float *s = r->samples + 16 * i + 4 * k;
            for (int c = 0; c < 4; c++)
                acc[c] += 0.25f * (s[3] > 0.5f ? s[c] : F->style.background[c]);
        }
        uint32_t e = r->edges[i];
        put_rgba(F->rgba + 4 * ((size_t)(e >> 16) * W + (e & 0xffffu)), acc);
    }
    return AS_OK;
}

/* ---- the frame ---- */

/* The pixels in doubt, traced again from f and written over the frame. */
static as_status retrace(as_cpu_renderer *r, const frame_in *F,
                         const as_equation *eq, as_render_stats *stats)
{
    int W = F->fr->width, H = F->fr->height;
    size_t count = 0, balled = 0;
    for (size_t i = 0; i < (size_t)W * H; i++)
        count += F->unc[i] != 0;
    stats->uncertain_pixels = (int)count;
    if (count == 0)
        return AS_OK;
    if (!as__grow((void **)&r->list, &r->list_cap,
                  count * 5 * sizeof *r->list))
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu pixels", count);
    uint32_t *list = r->list, *patches = list + count;
    size_t m = 0;
    for (int q = 0; q < H; q++)
        for (int p = 0; p < W; p++) {
            unsigned k = F->unc[(size_t)q * W + p];
            if (k--)
                list[m++] = (uint32_t)p | (k & 3u) << 14 |
                            (uint32_t)q << 16 | (k >> 2) << 30;
        }
    double t0 = now_ms();
    as_status st = as__retrace_pixels(F->pl, eq, F->fr, &F->clip, &F->style,
                                      r->pool, count, list, patches, &balled);
    stats->t_retrace_ms = now_ms() - t0;
    stats->ball_pixels = (int)balled;
    if (st != AS_OK)
        return st;
    stats->retraced_pixels = (int)count;
    for (size_t i = 0; i < count; i++) {
        const uint32_t *pt = patches + 4 * i;
        size_t idx = (size_t)(pt[0] >> 16) * W + (pt[0] & 0xffffu);
        memcpy(&F->depth[idx], &pt[1], sizeof(float));
        for (int c = 0; c < 4; c++)
            F->rgba[4 * idx + c] = (uint8_t)(pt[2] >> (8 * c));
    }
    return AS_OK;
}

static as_status check_opts(const as_render_opts *o)
{
    if (o->singularities != AS_SING_OFF)
        return as__fail(AS_ERR_ARG, "singularity detection needs a GL back "
                        "end (the CPU ray caster has none)");
    if (o->threads < 0)
        return as__fail(AS_ERR_ARG, "threads %d: not 0 (one per CPU) or "
                        "a count", o->threads);
    if ((unsigned)o->method > AS_ROOT_KNOT)
        return as__fail(AS_ERR_ARG, "root finder %d: not bezier or knot",
                        (int)o->method);
    return AS_OK;
}

static void ensure_pool(as_cpu_renderer *r, int asked)
{
    int n = as__threads_resolve(asked);
    if (r->pool_threads == n)
        return;
    as__pool_destroy(r->pool);
    r->pool = as__pool_create(n);
    r->pool_threads = n;
}

/* The plan's frame drawn into rgba and depth. */
static as_status draw_planned(as_cpu_renderer *r, const as_scene *scene,
                              const as_frustum *fr, const as_render_opts *o,
                              uint8_t *rgba, float *depth,
                              as_render_stats *stats)
{
    as_plan *pl = &r->plan;
    int W = fr->width, H = fr->height, bx = (W + BLOCK - 1) / BLOCK;
    int by = (H + BLOCK - 1) / BLOCK;
    if (!as__grow((void **)&r->blocks, &r->blocks_cap, (size_t)bx * by) ||
        !as__grow((void **)&r->block_w, &r->block_w_cap,
                  (size_t)bx * by * 2 * sizeof *r->block_w) ||
        !as__grow((void **)&r->unc, &r->unc_cap, (size_t)W * H) ||
        !as__grow((void **)&r->cols, &r->cols_cap,
                  3 * (size_t)W * sizeof *r->cols))
        return as__fail(AS_ERR_NOMEM, "out of memory for a %dx%d frame", W,
                        H);
    col_rays(fr, r->cols);
    as__plan_blocks(pl, pl->oct_built && pl->oct.valid ? &pl->oct : NULL,
                    BLOCK, bx, by, r->blocks, r->block_w);
    frame_in F = {.pl = pl, .fr = fr, .d = pl->deg, .n = pl->deg + 1,
                  .rl = as__plan_row_len(pl->deg), .rgba = rgba,
                  .depth = depth, .unc = r->unc, .blocks = r->blocks,
                  .block_w = r->block_w, .bx = bx, .cols = r->cols,
                  .lanes = !r->one_ray};
    binom_init();
    as_clip_resolve(&scene->clip, &F.clip);
    as_style_resolve(&scene->style, &F.style);
    for (int l = 0; l < F.style.nlights; l++)
        as__light_world(fr, F.style.light[l].dir, F.light[l]);
    F.ro.method = o->method;
    F.ro.tol = ROOT_TOL;
    F.per_cols = (size_t)pl->tw * F.n * F.rl;
    F.h = pl->h;
    F.hu = (const double *)((const char *)pl->h + pl->h_bytes);
    F.round_err = 8.0 * F.n * 2.220446049250313e-16;
    double t0 = now_ms();
    as__pool_run(r->pool, &(as__pool_loop){.n = (size_t)H, .chunk = ROW_CHUNK,
                                           .body = trace_rows, .arg = &F});
    as_status st = retrace(r, &F, scene->eq, stats);
    if (st == AS_OK && !o->no_antialias)
        st = antialias(r, &F, scene->eq, stats);
    stats->t_gpu_ms = now_ms() - t0;
    return st;
}

/* The octree's levels at most: fewer than the GL renderer's, whose
 * pixels cost as much for a miss as for a hit (SIMD groups in lock-step);
 * here a miss beside the surface costs a fraction of a hit, and the
 * octree's set-up (from degree 7 a Bernstein form from f per cell) is not
 * hidden behind a GL context's start. Whole processes on 2 cores
 * (docs/DESIGN.md, "The CPU ray caster"): the Barth sextic 0.97x with 5
 * levels instead of 6 (4: 1.02x); from degree 7, 3 levels against 4:
 * 0.81-1.01x (decic, Chmutov 8 and 12, Endrass, Sarti), and against 5 at
 * degree 16 0.89x. */
static int caster_levels(int d)
{
    return d <= 6 ? 5 : 3;
}

/* Screen tiles per side where the caller asks for none: fewer than the
 * GL renderer's, whose float needs small tiles. In double one form of the
 * whole view stays well inside its error bound up to degree 12 (a few
 * pixels in doubt, traced again from f), and every tile costs its slabs'
 * forms and column tables; the octree's pixel blocks do the culling that
 * small tiles did. From degree 13 the error grows with a tile's extent:
 * Chmutov 16 in a sphere of radius 3 at 512^2 (unsplit slabs) leaves
 * 9486 pixels in doubt with 4 tiles, 1239 with 6, 276 with 8; above
 * degree 16 the plan's own count. Whole processes at 512^2, 2 cores
 * (docs/DESIGN.md, "The caster's tiles and slabs"). */
static int caster_tiles(int d)
{
    if (d <= 12)
        return 1;
    return d <= 16 ? 6 : 0;
}

as_status as_cpu_renderer_draw(as_cpu_renderer *r, const as_scene *scene,
                               int width, int height,
                               const as_render_opts *opts, uint8_t *rgba,
                               float *depth, as_render_stats *stats_out)
{
    as_render_opts o = opts ? *opts : (as_render_opts){0};
    as_render_stats stats = {0};
    as_frustum fr;
    if (!scene->eq)
        return as__fail(AS_ERR_ARG, "the scene has no compiled equation");
    if (width < 1 || height < 1 || width > AS_MAX_IMAGE_SIDE ||
        height > AS_MAX_IMAGE_SIDE)
        return as__fail(AS_ERR_ARG, "image size %dx%d: each side must be "
                        "1..%d", width, height, AS_MAX_IMAGE_SIDE);
    as_status st = check_opts(&o);
    if (st != AS_OK || (st = as_frustum_fit(&scene->camera, &scene->clip,
                                            width, height, &fr)) != AS_OK)
        return st;
    /* the caller's depth buffer, or the renderer's own (kept for the
     * next frame) */
    if (!depth && !(depth = as__grow((void **)&r->depth, &r->depth_cap,
                                     (size_t)width * height * sizeof *depth)))
        return as__fail(AS_ERR_NOMEM, "out of memory for a %dx%d frame",
                        width, height);
    ensure_pool(r, o.threads);
    double t0 = now_ms();
    int deg = as_equation_degree(scene->eq);
    as_plan_opts po = {.tiles = o.tiles ? o.tiles : caster_tiles(deg),
                       .slabs = o.slabs,
                       .precision = AS_PRECISION_DOUBLE,
                       .coeffs = AS_COEFFS_COLUMNS_CPU, .pool = r->pool,
                       .draft = o.draft,
                       .max_levels = caster_levels(deg),
                       .skip_float_splits = 1};
    st = as__plan_frame(&r->plan, scene->eq, &fr, &scene->clip, &po);
    stats.t_setup_ms = now_ms() - t0;
    if (st == AS_OK) {
        double setup = stats.t_setup_ms;
        stats = r->plan.stats; /* the planning part, untimed */
        stats.t_setup_ms = setup;
        st = draw_planned(r, scene, &fr, &o, rgba, depth, &stats);
    }
    if (stats_out)
        *stats_out = stats;
    return st;
}
