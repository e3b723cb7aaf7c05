/*
 * Uncertain pixels traced again in double, from f itself: the ray's part
 * inside the clip region and the tile's slabs is interpolated at d+1
 * Chebyshev points of each piece and its first root sought; the answer is
 * checked against a rounding bound of f carried through the interpolation,
 * and a piece whose answer the bound cannot vouch for is halved (down to a
 * limit). A ray still in doubt is traced in ball arithmetic instead
 * (exact_ray.c). docs/DESIGN.md ("Uncertain pixels", "The double
 * re-trace's check and the ball fall-back").
 */
#include "internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Halvings of a piece at most (2^12 pieces per interval). */
#define RETRACE_DEPTH 12
/* Interpolation error at the check points, relative to the piece's
 * largest coefficient, above which a piece is halved untried. */
#define RETRACE_TOL 1e-6
/* Half-width in w of the bracket a double root must be certain in: a
 * tenth of the 1e-4 depth tolerance of the accuracy tests (1e-6 sent 5x
 * as many rays of surf's chmutov_pn_16 scene to the ball fall-back, 13,092
 * against 2,523 at 809^2, for the same picture). */
#define CHECK_BRACKET_W 1e-5
/* Halvings, and pieces, of the check that a polygon hides no root. */
#define CHECK_DEPTH 10
#define CHECK_PIECES 64
/* Width in w the ball fall-back isolates the root to. */
#define BALL_TOL_W 1e-12

/* The work space: the m = d+3 points' x, y, z, f and f's rounding bound,
 * the Bernstein basis at the d+1 nodes (as__retrace_work_init), and the
 * program's stacks (as__program_eval_err's). */
static size_t basis_at(int d)
{
    return 5 * (size_t)(d + 3);
}

static size_t stacks_at(int d)
{
    return basis_at(d) + (size_t)(d + 1) * (d + 1);
}

size_t as__retrace_work_size(const as_equation *eq)
{
    return stacks_at(eq->poly.deg) + as__program_err_work_size(&eq->prog);
}

void as__retrace_work_init(const as_equation *eq, double *work)
{
    int d = eq->poly.deg;
    const as_colloc *col = as_colloc_get(d);
    for (int r = 0; col && r <= d; r++)
        as_bern_basis(d, col->t[r], work + basis_at(d) + (size_t)r * (d + 1));
}

typedef struct ray_ctx {
    const as_equation *eq;
    double n[3], dir[3];
    double *work;
    as_root_opts ro;
    int doubt; /* an answer the rounding bound cannot vouch for */
} ray_ctx;

#define U_DBL (0.5 * 2.220446049250313e-16) /* unit roundoff */

/* The ray's point at global w. */
static void ray_point(const ray_ctx *R, double w, double x[3])
{
    for (int i = 0; i < 3; i++)
        x[i] = R->n[i] + w * R->dir[i];
}

/* f at the n points x, y, z (any n) into v, with a bound on each value's
 * rounding into ev (as__program_eval_err). */
static void eval_err(const ray_ctx *R, int n, const double *x,
                     const double *y, const double *z, double *v, double *ev)
{
    double *stack = R->work + stacks_at(R->eq->poly.deg);
    for (int i = 0; i < n; i += AS_PROGRAM_BATCH)
        as__program_eval_err(&R->eq->prog, AS_MIN(AS_PROGRAM_BATCH, n - i),
                             x + i, y + i, z + i, stack, v + i, ev + i);
}

/* Bernstein coefficients of f on the ray's piece [a, b] (global w), with
 * f's values and their rounding bounds left in the work space; the
 * return value
 * is the interpolation error at two check points relative to the largest
 * coefficient. */
static double piece_coeffs(ray_ctx *R, double a, double b, double *c)
{
    int d = R->eq->poly.deg, n = d + 1, m = n + 2;
    const as_colloc *col = as_colloc_get(d);
    double *x = R->work, *y = x + m, *z = y + m, *v = z + m, *ev = v + m;
    double t[AS_MAX_DEGREE + 3];
    memcpy(t, col->t, (size_t)n * sizeof *t);
    t[n] = 0.25 * (col->t[0] + col->t[1]); /* off the nodes */
    t[n + 1] = 0.5 * (col->t[d / 2] + col->t[d / 2 + 1]);
    for (int r = 0; r < m; r++) {
        double p[3];
        ray_point(R, a + t[r] * (b - a), p);
        x[r] = p[0];
        y[r] = p[1];
        z[r] = p[2];
    }
    eval_err(R, m, x, y, z, v, ev);
    double cmax = 0;
    for (int k = 0; k < n; k++) {
        double s = 0;
        for (int r = 0; r < n; r++)
            s += col->inv[k * n + r] * v[r];
        c[k] = s;
        cmax = fmax(cmax, fabs(s));
    }
    double err = 0;
    for (int r = n; r < m; r++)
        err = fmax(err, fabs(as_bern_eval(d, c, t[r]) - v[r]));
    if (!isfinite(err) || !isfinite(cmax))
        return INFINITY;
    return cmax > 0 ? err / cmax : 0;
}

/* A bound on |p - q| over the piece [a, b], p f's ray polynomial there
 * and q = sum c_k B_k the interpolant: p - q has degree d, so it is at
 * most the Lebesgue constant of the d+1 Chebyshev nodes (Rivlin: below
 * (2/pi) ln(d+1) + 1) times its largest value at the nodes, and at a node
 * it is at most f's rounding bound there plus q's measured residual (and
 * the rounding of measuring it). The values and bounds are
 * piece_coeffs'. */
static double interp_bound(const ray_ctx *R, const double *c, double cmax)
{
    int d = R->eq->poly.deg, n = d + 1, m = n + 2;
    const double *v = R->work + 3 * m, *ev = v + m;
    const double *basis = R->work + basis_at(d);
    double worst = 0;
    for (int r = 0; r < n; r++) {
        double q = 0;
        for (int k = 0; k < n; k++)
            q += basis[r * n + k] * c[k];
        worst = fmax(worst, fabs(q - v[r]) + ev[r]);
    }
    double lebesgue = 2 / M_PI * log(d + 1.0) + 1;
    return lebesgue * (worst + 4 * (d + 1) * U_DBL * cmax);
}

/* f's signs at global w0 and w1 where its rounding bound makes them
 * certain, else 0: one batch of the program for both points. */
static void certain_signs(ray_ctx *R, double w0, double w1, int s[2])
{
    double p[2][3], x[2], y[2], z[2], v[2], e[2];
    ray_point(R, w0, p[0]);
    ray_point(R, w1, p[1]);
    for (int k = 0; k < 2; k++) {
        x[k] = p[k][0];
        y[k] = p[k][1];
        z[k] = p[k][2];
    }
    eval_err(R, 2, x, y, z, v, e);
    for (int k = 0; k < 2; k++)
        s[k] = v[k] > e[k] ? 1 : v[k] < -e[k] ? -1 : 0;
}

/* 1 if the polygon c, within margin of f's, proves no root: every piece
 * of at most CHECK_DEPTH halvings has one strict sign beyond the margin. */
static int no_root(int d, const double *c, double margin, int depth,
                   int *pieces)
{
    int pos = 1, neg = 1;
    for (int k = 0; k <= d; k++) {
        pos &= c[k] > margin;
        neg &= c[k] < -margin;
    }
    if (pos || neg)
        return 1;
    if (depth == 0 || --*pieces < 0)
        return 0;
    double l[AS_MAX_DEGREE + 1], r[AS_MAX_DEGREE + 1];
    as_bern_subdivide(d, c, 0.5, l, r);
    return no_root(d, l, margin, depth - 1, pieces) &&
           no_root(d, r, margin, depth - 1, pieces);
}

/* Whether the double answer on the piece [a, b] (coefficients c, the root
 * finder's result res at t) is certain: a miss only if q's polygon, with
 * the margin of interp_bound, proves p has no root; a hit only if f's
 * sign, certain at both ends of a bracket of CHECK_BRACKET_W either side
 * of t, changes and the polygon left of the bracket proves no root there.
 * Subdividing c takes convex combinations, so the margin carries over,
 * plus their own rounding. */
static int certain(ray_ctx *R, double a, double b, const double *c,
                   as_root_result res, double t)
{
    int d = R->eq->poly.deg, pieces = CHECK_PIECES;
    double cmax = 0;
    for (int k = 0; k <= d; k++)
        cmax = fmax(cmax, fabs(c[k]));
    double margin = interp_bound(R, c, cmax) +
                    4 * (CHECK_DEPTH + 2) * (d + 1) * U_DBL * cmax;
    if (!isfinite(margin))
        return 0;
    if (res == AS_ROOT_NONE)
        return no_root(d, c, margin, CHECK_DEPTH, &pieces);
    double h = CHECK_BRACKET_W / (b - a), t0 = fmax(0, t - h);
    double t1 = fmin(1, t + h);
    int sg[2];
    certain_signs(R, a + t0 * (b - a), a + t1 * (b - a), sg);
    if (sg[0] == 0 || sg[1] != -sg[0])
        return 0;
    if (t0 <= 0)
        return 1;
    double left[AS_MAX_DEGREE + 1];
    as_bern_subdivide(d, c, t0, left, NULL);
    return no_root(d, left, margin, CHECK_DEPTH, &pieces);
}

/* First root in [a, b] (global w), or -1: the answer on the whole piece
 * if it is certain, else on its halves (the interpolant fits a half
 * better, down to RETRACE_DEPTH halvings; past that R->doubt is set and
 * the search stops). An interpolant that misses f by more than
 * RETRACE_TOL at the check points is halved without a try. */
static double trace_piece(ray_ctx *R, double a, double b, int depth)
{
    int d = R->eq->poly.deg;
    double c[AS_MAX_DEGREE + 1], t = 0;
    double err = piece_coeffs(R, a, b, c);
    int tried = err <= RETRACE_TOL || depth == RETRACE_DEPTH, ok = 0;
    as_root_result res = AS_ROOT_NONE;
    if (tried) {
        res = as_root_first(d, c, &R->ro, &t, NULL);
        ok = certain(R, a, b, c, res, t);
    }
    if (!ok && depth < RETRACE_DEPTH) {
        double m = 0.5 * (a + b), w = trace_piece(R, a, m, depth + 1);
        return w >= 0 || R->doubt ? w : trace_piece(R, m, b, depth + 1);
    }
    R->doubt |= !ok;
    if (res == AS_ROOT_NONE)
        return -1;
    return a + t * (b - a);
}

/* f's gradient at x, by whichever is cheaper: the program differentiated
 * forward, or the expanded gradient (three dense polynomials of degree
 * d-1, 2 multiply-adds a term). The two agree to rounding. */
static void ray_gradient(const as_equation *eq, const double x[3],
                         double *work, double g[3])
{
    int d = eq->poly.deg;
    size_t terms = (size_t)d * (d + 1) * (d + 2) / 6;
    if (as__program_gradient_cost(&eq->prog) < 6 * terms) {
        double fg[4];
        as__program_gradient(&eq->prog, x, work, fg);
        memcpy(g, fg + 1, 3 * sizeof *g);
        return;
    }
    for (int i = 0; i < 3; i++) /* without f itself */
        g[i] = as__poly_eval(&eq->grad[i], x[0], x[1], x[2]);
}

double as__retrace_ray(const as_equation *eq, const as_frustum *fr,
                       const as_clip *clip, double px, double py, int nint,
                       const double *wa, const double *wb, double *work,
                       as__ball_ray **ball, int *balled, double normal[3])
{
    ray_ctx R = {.eq = eq, .work = work,
                 .ro = {.tol = 1e-12, .no_multiplicity = 1}};
    double f[3], a, b;
    *balled = 0;
    as_frustum_ray(fr, px, py, R.n, f);
    for (int i = 0; i < 3; i++)
        R.dir[i] = f[i] - R.n[i];
    if (!as_clip_interval(clip, R.n, f, &a, &b))
        return -1;
    double w = -1;
    for (int k = 0; k < nint && w < 0 && !R.doubt; k++) {
        double lo = fmax(a, wa[k]), hi = fmin(b, wb[k]);
        if (hi > lo)
            w = trace_piece(&R, lo, hi, 0);
    }
    if (R.doubt && ball && (*ball || as__ball_ray_create(eq, ball) ==
                                         AS_OK)) {
        double wb_ = -1;
        int st = as__ball_ray_first(*ball, eq, R.n, R.dir, a, b,
                                    BALL_TOL_W, &wb_);
        *balled = 1;
        if (st != AS_EXACT_AMBIGUOUS) /* else the double answer stays */
            w = st == AS_EXACT_HIT ? wb_ : -1;
    } else if (R.doubt)
        *balled = -1;
    if (w < 0)
        return -1;
    double x[3];
    ray_point(&R, w, x);
    ray_gradient(eq, x, work + stacks_at(eq->poly.deg), normal);
    if (as__normalize(normal) == 0)
        for (int i = 0; i < 3; i++) /* singular point: face the viewer */
            normal[i] = -fr->forward[i];
    return w;
}

/* An uncertain list's entry: x | k0 << 14 | y << 16 | (k0 >> 2) << 30. */
_Static_assert(AS_MAX_IMAGE_SIDE <= 1 << 14, "pixel coordinates in 14 bits");
_Static_assert(AS_PLAN_MAX_SLABS <= 16, "a tile's slab index in 4 bits");

/* What a pixel's or a sample's re-trace needs of its frame. */
typedef struct frame_ctx {
    const as_plan *pl;
    const as_equation *eq;
    const as_frustum *fr;
    const as_clip *clip;
    const as_style *style;
} frame_ctx;

/* The w intervals of pixel (p, q)'s tile's live slabs from slab k0 on
 * into wa, wb; their count (0 in an inactive tile). */
static int live_slabs(const as_plan *pl, int p, int q, int k0, double *wa,
                      double *wb)
{
    int first = pl->tile_slot[(q / pl->th) * pl->tx + p / pl->tw], ns = 0;
    for (int k = k0; k < pl->slabs && first >= 0; k++) {
        const float *sl = pl->slots + AS_PLAN_SLOT_FLOATS * (first + k);
        if (sl[4] < AS_SLAB_EMPTY_W0) {
            wa[ns] = sl[4];
            wb[ns++] = sl[5];
        }
    }
    return ns;
}

/* A hit's colour at (px, py) with normal nrm into rgb. */
static void shade_at(const frame_ctx *c, double px, double py,
                     const double nrm[3], float rgb[3])
{
    double n[3], f[3], view[3];
    as_frustum_ray(c->fr, px, py, n, f);
    for (int i = 0; i < 3; i++)
        view[i] = n[i] - f[i];
    as__normalize(view);
    as__shade(c->style, c->fr, nrm, view, rgb);
}

/* Pixel (p, q)'s patch: its tile's live slabs as the intervals, from
 * the first one the ray pass was in doubt in (the slabs in front of it
 * are certain misses: glsl/raycast.frag.glsl, uncertain_entry). */
static int retrace_one(const frame_ctx *c, uint32_t pix, double *work,
                       as__ball_ray **ball, uint32_t out[4])
{
    int p = (int)(pix & 0x3fffu), q = (int)(pix >> 16 & 0x3fffu);
    int k0 = (int)(pix >> 14 & 3u) | (int)(pix >> 30) << 2;
    double wa[AS_PLAN_MAX_SLABS], wb[AS_PLAN_MAX_SLABS], nrm[3];
    int ns = live_slabs(c->pl, p, q, k0, wa, wb), balled;
    double w = as__retrace_ray(c->eq, c->fr, c->clip, p, q, ns, wa, wb, work,
                               ball, &balled, nrm);
    float rgb[4] = {c->style->background[0], c->style->background[1],
                    c->style->background[2], c->style->background[3]};
    if (w >= 0) {
        shade_at(c, p, q, nrm, rgb);
        rgb[3] = 1;
    }
    float depth = (float)w;
    out[0] = (uint32_t)p | (uint32_t)q << 16;
    memcpy(&out[1], &depth, sizeof depth);
    out[2] = out[3] = 0;
    for (int i = 0; i < 4; i++)
        out[2] |= (uint32_t)lrintf(255 * fminf(1, fmaxf(0, rgb[i])))
                  << (8 * i);
    return balled > 0;
}

/* nt work spaces for as__retrace_ray, made ready (*ws doubles each);
 * NULL when out of memory. */
static double *work_spaces(const as_equation *eq, int nt, size_t *ws)
{
    *ws = as__retrace_work_size(eq);
    double *work = malloc((size_t)nt * *ws * sizeof *work);
    if (!work)
        return NULL;
    (void)as_colloc_get(eq->poly.deg); /* built here, not in the workers */
    for (int t = 0; t < nt; t++)
        as__retrace_work_init(eq, work + t * *ws);
    return work;
}

/* The list on the pool: chunks of pixels to any worker, each patch
 * written at its pixel's place, so the result is the same for any thread
 * count. Per worker: its work space, its ball fall-back (made on first use,
 * destroyed on the same thread: FLINT's caches are per thread) and its
 * count of balled pixels. */
typedef struct retrace_job {
    frame_ctx c;
    const uint32_t *pixels;
    uint32_t *patches;
    double *work;
    size_t ws;
    as__ball_ray *ball[AS_MAX_THREADS];
    size_t balled[AS_MAX_THREADS];
} retrace_job;

static void retrace_body(void *arg, int w, size_t begin, size_t end)
{
    retrace_job *j = arg;
    for (size_t i = begin; i < end; i++)
        j->balled[w] += (size_t)retrace_one(
            &j->c, j->pixels[i], j->work + (size_t)w * j->ws, &j->ball[w],
            j->patches + 4 * i);
}

static void retrace_finish(void *arg, int w)
{
    retrace_job *j = arg;
    as__ball_ray_destroy(j->ball[w]);
    j->ball[w] = NULL;
}

/* Pixels a claim takes: a pixel costs 10-30 us in double, a ray in balls
 * some milliseconds, so claims stay small for the balance. */
#define RETRACE_CHUNK 16

as_status as__retrace_pixels(const as_plan *pl, const as_equation *eq,
                             const as_frustum *fr, const as_clip *clip,
                             const as_style *style, as__pool *pool,
                             size_t n, const uint32_t *pixels,
                             uint32_t *patches, size_t *balled)
{
    if (n <= RETRACE_CHUNK)
        pool = NULL;
    int nt = as__pool_threads(pool);
    size_t ws;
    retrace_job *j = calloc(1, sizeof *j);
    double *work = j ? work_spaces(eq, nt, &ws) : NULL;
    if (!work) {
        free(j);
        return as__fail(AS_ERR_NOMEM, "out of memory");
    }
    *j = (retrace_job){{pl, eq, fr, clip, style}, pixels, patches, work, ws,
                       {0}, {0}};
    as__pool_run(pool, &(as__pool_loop){.n = n, .chunk = RETRACE_CHUNK,
                                        .body = retrace_body,
                                        .finish = retrace_finish, .arg = j});
    *balled = 0;
    for (int t = 0; t < nt; t++)
        *balled += j->balled[t];
    free(work);
    free(j);
    return AS_OK;
}

/* ---- silhouette samples (as__retrace_samples) ---- */

typedef struct sample_job {
    frame_ctx c;
    const as__sample_list *l;
    double *work;
    size_t ws;
} sample_job;

/* Sample s of the list, traced over its tile's live slabs from s0. */
static void sample_one(const sample_job *j, size_t s, int s0, double *work)
{
    const as__sample_list *l = j->l;
    uint32_t e = l->pixels[s >> 2];
    int k = (int)(s & 3u), p = (int)(e & 0xffffu), q = (int)(e >> 16);
    float *out = l->samples + 4 * s;
    double wa[AS_PLAN_MAX_SLABS], wb[AS_PLAN_MAX_SLABS], nrm[3];
    int ns = live_slabs(j->c.pl, p, q, s0, wa, wb), balled;
    double px = p + (k & 1) * 0.5 - 0.25, py = q + (k >> 1) * 0.5 - 0.25;
    double w = as__retrace_ray(j->c.eq, j->c.fr, j->c.clip, px, py, ns, wa,
                               wb, work, NULL, &balled, nrm);
    if (balled < 0) { /* in doubt still: the pixel's own answer */
        size_t at = (size_t)q * l->width + p;
        for (int c = 0; c < 3; c++)
            out[c] = l->rgba[4 * at + c] / 255.0f;
        out[3] = l->depth[at] >= 0;
        return;
    }
    for (int c = 0; c < 3; c++)
        out[c] = j->c.style->background[c];
    out[3] = w >= 0;
    if (w >= 0)
        shade_at(&j->c, px, py, nrm, out);
}

static void samples_body(void *arg, int w, size_t begin, size_t end)
{
    const sample_job *j = arg;
    double *work = j->work + (size_t)w * j->ws;
    for (size_t i = begin; i < end; i++) {
        size_t s = j->l->ids ? j->l->ids[i] : i;
        int s0 = j->l->ids ? (int)j->l->samples[4 * s] : 0;
        sample_one(j, s, s0, work);
    }
}

as_status as__retrace_samples(const as_plan *pl, const as_equation *eq,
                              const as_frustum *fr, const as_clip *clip,
                              const as_style *style, as__pool *pool,
                              const as__sample_list *l)
{
    size_t n = l->ids ? l->nids : 4 * l->npixels, ws;
    if (n == 0)
        return AS_OK;
    if (n <= RETRACE_CHUNK)
        pool = NULL;
    double *work = work_spaces(eq, as__pool_threads(pool), &ws);
    if (!work)
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu samples", n);
    sample_job j = {{pl, eq, fr, clip, style}, l, work, ws};
    as__pool_run(pool, &(as__pool_loop){.n = n, .chunk = RETRACE_CHUNK,
                                        .body = samples_body, .arg = &j});
    free(work);
    return AS_OK;
}
