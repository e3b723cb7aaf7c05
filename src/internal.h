/* Internal declarations shared by the library's source files. The GL
 * layer's own declarations are in gl_internal.h. */
#ifndef ALGSURF_INTERNAL_H
#define ALGSURF_INTERNAL_H

#include "algsurf_advanced.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>

#define AS_MIN(a, b) ((a) < (b) ? (a) : (b))
#define AS_MAX(a, b) ((a) > (b) ? (a) : (b))
#define AS_XSTR(x) #x
#define AS_STR(x) AS_XSTR(x)
/* fmin and fmax, NaN rules and all (a NaN operand gives the other one),
 * inline where the library's are calls: what glibc's x86-64 code
 * returns, the second operand where the two compare equal (so signed
 * zeros come out the same too). For the per-pixel code. */
static inline double as__fmin(double a, double b)
{
    return a < b || isnan(b) ? a : b;
}

static inline double as__fmax(double a, double b)
{
    return a > b || isnan(b) ? a : b;
}

/* A loop kernel compiled twice, for AVX2 and for any x86-64, the one the
 * CPU can run picked at load time (an ifunc); elsewhere compiled once.
 * Only for kernels whose lanes do what the scalar code does, in its
 * order (-std=c11 contracts nothing into FMA): the same bits either way. */
#ifndef AS_AVX2_CLONES /* -DAS_AVX2_CLONES= builds the SSE2 code alone */
#if defined(__x86_64__) && defined(__GLIBC__) && defined(__has_attribute)
#if __has_attribute(target_clones) /* GCC 6, clang 14; ifuncs need glibc */
#define AS_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#endif
#endif
#endif
#ifndef AS_AVX2_CLONES
#define AS_AVX2_CLONES
#endif
/* Four doubles in one vector (GCC's vector extension: SSE2 pairs, or one
 * AVX register in an AVX2 clone), and the same at any double's address,
 * for loads and stores: AS_V4(p) = a vector at p. */
typedef double as__v4d __attribute__((vector_size(4 * sizeof(double))));
typedef double as__v4du
    __attribute__((vector_size(4 * sizeof(double)), aligned(8), may_alias));
#define AS_V4(p) (*(as__v4du *)(p))
/* A vector of four x. */
#define AS_V4_SPLAT(x) ((as__v4d){(x), (x), (x), (x)})
/* A comparison's lanes (all ones where true) and the lanes of a where m
 * is true, of b elsewhere. */
typedef long long as__v4l __attribute__((vector_size(4 * sizeof(long long))));
#define AS_V4_SEL(m, a, b)                                                    \
    ((as__v4d)(((as__v4l)(a) & (m)) | ((as__v4l)(b) & ~(m))))
/* AS_FOR4(i, n, V, S): V for i = 0, 4, 8, ... while i + 4 <= n (the
 * vector statement for i .. i + 3), then S for each i left below n. */
#define AS_FOR4(i, n, V, S)                                                   \
    do {                                                                      \
        int i = 0;                                                            \
        for (; i + 4 <= (n); i += 4)                                          \
            V;                                                                \
        for (; i < (n); i++)                                                  \
            S;                                                                \
    } while (0)

/* ---- errors (error.c) ---- */

/* Record a message for as_error_message() and return `s`. */
as_status as__fail(as_status s, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
/* Prefix the current message with "prefix: " (the certified renderer
 * names the file this way). */
void as__error_prefix(const char *fmt, ...)
    __attribute__((format(printf, 1, 2)));
/* Forget the current message (after a failure that was handled). */
void as__error_clear(void);
/* as__fail and as__error_prefix on a va_list (the certified module's
 * messages come through these: see as__exact_host). */
as_status as__vfail(as_status s, const char *fmt, va_list ap)
    __attribute__((format(printf, 2, 0)));
void as__verror_prefix(const char *fmt, va_list ap)
    __attribute__((format(printf, 1, 0)));

/* ---- the thread pool of the CPU side of a frame (pool.c) ---- */

/* Threads a pool has by default (one per online CPU) at most; the most
 * asked for is AS_MAX_THREADS (algsurf.h). */
#define AS_DEFAULT_MAX_THREADS 32

/* A parallel loop over items 0..n-1: body(arg, worker, begin, end) runs
 * each chunk of `chunk` items (0: 1) on some thread, worker (0 for the
 * caller, below as__pool_threads) naming the thread for per-worker
 * scratch; every thread that joined the run then calls finish (if not
 * NULL) once, on that thread. */
typedef struct as__pool_loop {
    size_t n, chunk;
    void (*body)(void *arg, int worker, size_t begin, size_t end);
    void (*finish)(void *arg, int worker);
    void *arg;
} as__pool_loop;

typedef struct as__pool as__pool;

/* The thread count for an asked one: itself (at most AS_MAX_THREADS), or
 * for 0 one per online CPU, at most AS_DEFAULT_MAX_THREADS. */
int as__threads_resolve(int asked);
/* A pool of `threads` workers, the caller included (threads - 1 of its
 * own, fewer if some cannot start). NULL for one worker or when none
 * could start: a NULL pool runs every loop in the caller. */
as__pool *as__pool_create(int threads);
void as__pool_destroy(as__pool *p);
/* Workers, the caller included (1 for NULL). */
int as__pool_threads(const as__pool *p);
/* Run the loop; returns when every item is done. Not reentrant: one run
 * at a time per pool. */
void as__pool_run(as__pool *p, const as__pool_loop *loop);

/* ---- trivariate polynomials in monomial form (poly.c) ---- */

/* Coefficients of x^i y^j z^k, i+j+k <= deg, in a cube of side deg+1:
 * c[(i*(deg+1)+j)*(deg+1)+k]; entries with i+j+k > deg are zero. */
typedef struct as_poly {
    int deg;
    double *c;
} as_poly;

static inline int as__poly_index(int deg, int i, int j, int k)
{
    return (i * (deg + 1) + j) * (deg + 1) + k;
}

/* (d+1)^3: entries of a degree-d cube of coefficients (a polynomial's, or
 * a view frustum form's). */
static inline size_t as__cube(int d)
{
    size_t n = (size_t)d + 1;
    return n * n * n;
}

as_status as__poly_alloc(as_poly *p, int deg);
void as__poly_free(as_poly *p);
as_status as__poly_const(as_poly *p, double v);
as_status as__poly_var(as_poly *p, int axis);
as_status as__poly_copy(as_poly *dst, const as_poly *src);
/* acc += s*b, growing acc's degree if needed. */
as_status as__poly_add_to(as_poly *acc, double s, const as_poly *b);
as_status as__poly_mul(const as_poly *a, const as_poly *b, as_poly *out);
void as__poly_scale(as_poly *p, double s);
/* out = a^n; the degree limit is checked by the caller. */
as_status as__poly_pow(const as_poly *a, int n, as_poly *out);
/* Partial derivative along axis 0, 1, 2. */
as_status as__poly_diff(const as_poly *a, int axis, as_poly *out);
/* Lower deg to the true degree (largest i+j+k with a nonzero coefficient). */
as_status as__poly_trim(as_poly *p);
double as__poly_eval(const as_poly *p, double x, double y, double z);
/* sum |c_ijk| x^i y^j z^k: a bound on |p| for |x| <= x, ... */
double as__poly_eval_abs(const as_poly *p, double x, double y, double z);
/* Nonzero if every coefficient is finite. */
int as__poly_finite(const as_poly *p);

/* ---- compiled evaluation programs (program.c) ---- */

enum {
    AS_OP_CONST, /* push consts[arg]        */
    AS_OP_VAR,   /* push coordinate arg     */
    AS_OP_ADD,
    AS_OP_SUB,
    AS_OP_MUL,
    AS_OP_NEG,
    AS_OP_POW,   /* top = top^arg, arg >= 2 */
    AS_OP_STORE, /* pop into slot arg       */
    AS_OP_LOAD   /* push slot arg           */
};

typedef struct as_op {
    int op, arg;
} as_op;

typedef struct as_program {
    as_op *ops;
    int nops;
    double *consts;
    int nconsts;
    size_t ops_cap, consts_cap; /* bytes allocated (as__grow) */
    int nslots;
    int max_stack; /* computed by as__program_finish */
} as_program;

/* Points evaluated per batch by as__program_eval. */
#define AS_PROGRAM_BATCH 64

as_status as__program_emit(as_program *p, int op, int arg);
as_status as__program_const(as_program *p, double v);
void as__program_truncate(as_program *p, int nops);
/* Shares repeated subexpressions (program_share.c), then checks the
 * stack. */
as_status as__program_finish(as_program *p);
/* Rewrites p with each distinct subexpression computed once; values are
 * bit for bit the same. */
as_status as__program_share(as_program *p);
void as__program_free(as_program *p);
/* Doubles of work space for one batch. */
size_t as__program_work_size(const as_program *p);
/* out[i] = f(x[i], y[i], z[i]) for i < n <= AS_PROGRAM_BATCH. */
void as__program_eval(const as_program *p, int n, const double *x,
                      const double *y, const double *z, double *work,
                      double *out);

/* as__program_eval's values (the same bits) and into err[i] a bound on
 * |out[i] - f(x[i], y[i], z[i])|, f's exact value at the point, with
 * each constant taken as rounded once: a running error bound carried
 * through the operations from the values computed (Higham, "Accuracy and
 * Stability of Numerical Algorithms", 3.3), where an a-priori bound
 * grows with the operands' magnitudes: the Chebyshev recurrence's at
 * |x| = 1 as (1 + sqrt 2)^d. work: as__program_err_work_size doubles. */
void as__program_eval_err(const as_program *p, int n, const double *x,
                          const double *y, const double *z, double *work,
                          double *out, double *err);
size_t as__program_err_work_size(const as_program *p);

/* f and its gradient at x by forward differentiation (program_grad.c):
 * out = (f, df/dx, df/dy, df/dz); work holds as__program_work_size
 * doubles. The cost is about as__program_gradient_cost multiply-adds. */
void as__program_gradient(const as_program *p, const double x[3],
                          double *work, double out[4]);
size_t as__program_gradient_cost(const as_program *p);

/* ---- equations (parse.c) ---- */

struct as_equation {
    as_poly poly;
    as_poly grad[3];
    as_program prog;
    double scale; /* max |coefficient|, for relative tolerances */
    unsigned params_used; /* bit i: the text reads params[i]        */
};

/* Nonzero if name is a function or constant of the equation language. */
int as__reserved_name(const char *name);

/* Evaluate the compiled program at n points (any n); work as in
 * as__program_work_size. */
void as__equation_eval_points(const as_equation *eq, int n, const double *x,
                              const double *y, const double *z, double *work,
                              double *out);

/* ---- small vector helpers (camera.c) ---- */

static inline double as__dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline void as__cross(const double a[3], const double b[3],
                             double out[3])
{
    double r[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    out[0] = r[0], out[1] = r[1], out[2] = r[2];
}

/* v scaled to length 1 where it is not zero; its length. as__normalize
 * is this out of line (the certified module reaches it through its host
 * table); the per-pixel shading inlines it. */
static inline double as__unit3(double v[3])
{
    double n = sqrt(as__dot(v, v));
    if (n > 0)
        for (int i = 0; i < 3; i++)
            v[i] /= n;
    return n;
}
double as__normalize(double v[3]);

/* as__dot and as__unit3 on four 3-vectors at once (lane k: vector k),
 * the same bits per lane; *len: the lengths. Vectors go by address or
 * in macros: a vector argument's ABI differs between AVX2 clones and the
 * rest. */
#define AS_V4_DOT(a, b) ((a)[0] * (b)[0] + (a)[1] * (b)[1] + (a)[2] * (b)[2])

static inline void as__v4_unit3(as__v4d v[3], as__v4d *len)
{
    as__v4d d = AS_V4_DOT(v, v);
    as__v4d n = {sqrt(d[0]), sqrt(d[1]), sqrt(d[2]), sqrt(d[3])};
    as__v4l pos = n > 0.0;
    as__v4d by = AS_V4_SEL(pos, n, AS_V4_SPLAT(1.0));
    for (int i = 0; i < 3; i++)
        v[i] = AS_V4_SEL(pos, v[i] / by, v[i]);
    *len = n;
}

/* as_clip_interval's part after as_clip_resolve, for a clip already
 * resolved (the CPU ray caster's per ray: the resolve's copy was a tenth
 * of the work). */
static inline int as__clip_span(const as_clip *clip, const double n[3],
                                const double f[3], double *w0, double *w1)
{
    double d[3] = {f[0] - n[0], f[1] - n[1], f[2] - n[2]};
    double a = 0, b = 1;
    if (clip->kind == AS_CLIP_SPHERE) {
        double oc[3] = {n[0] - clip->center[0], n[1] - clip->center[1],
                        n[2] - clip->center[2]};
        double A = as__dot(d, d), B = as__dot(oc, d);
        double C = as__dot(oc, oc) - clip->radius * clip->radius;
        double disc = B * B - A * C;
        if (A == 0 || disc < 0)
            return 0;
        double sq = sqrt(disc);
        a = as__fmax(a, (-B - sq) / A);
        b = as__fmin(b, (-B + sq) / A);
    } else if (clip->kind == AS_CLIP_BOX) {
        for (int i = 0; i < 3; i++) {
            if (d[i] == 0) {
                if (n[i] < clip->lo[i] || n[i] > clip->hi[i])
                    return 0;
                continue;
            }
            double t0 = (clip->lo[i] - n[i]) / d[i];
            double t1 = (clip->hi[i] - n[i]) / d[i];
            a = as__fmax(a, as__fmin(t0, t1));
            b = as__fmin(b, as__fmax(t0, t1));
        }
    }
    *w0 = a;
    *w1 = b;
    return b > a;
}

/* ---- tiles of an image (camera.c) ---- */

typedef struct as_tile {
    int p0, q0, p1, q1;     /* pixel range, inclusive                       */
    double pa, pb, qa, qb;  /* fractional pixel extent of the VFF domain    */
    double w0, w1;          /* global ray parameter range of the domain     */
    int active;             /* some pixel ray crosses the clip region       */
} as_tile;

/* Tile the image into tx * ty tiles and fit each tile's depth range to
 * the part of the clip region its pyramid crosses. tiles has tx*ty
 * entries, row-major from the bottom-left. */
void as__tiles_fit(const as_frustum *fr, const as_clip *clip, int tx, int ty,
                   as_tile *tiles);
/* The trilinear map of a tile's VFF domain. */
void as__tile_map(const as_frustum *fr, const as_tile *t, as_trilinear *L);
/* Tiles per side and depth slabs per tile chosen by degree (plan.c; the
 * measurements in docs/DESIGN.md). */
int as__tiles_for_degree(int d);
/* The tiles per side the plan uses by default: by degree, and up to
 * degree 12 tiles of at most AS_TILE_PIXELS pixels a side (at most 16). */
int as__tiles_for_frame(int d, int width, int height);
#define AS_TILE_PIXELS 64
int as__slabs_for_degree(int d);
/* Octree levels by degree (at most AS_OCTREE_LEVELS + 1; docs/DESIGN.md
 * has the measurements behind each). */
int as__octree_levels_for_degree(int d);

/* ---- object-space bounds (octree.c) ---- */

/* The cells of the clip region's octree that may hold part of the
 * surface: boxes lo[3], hi[3], 6 doubles each. valid = 0 (no clip region,
 * or a constant) means "no bound": every tile keeps its clip depth. */
typedef struct as_octree {
    double *cells;
    int ncells;
    int level;     /* subdivision levels reached                    */
    int evaluated; /* cells whose Bernstein coefficients were formed */
    int valid;
} as_octree;

/* Degrees up to which the octree subdivides its parents' forms (octree.c):
 * at degree 6 a parent's eight children cost 1.5 forms from f instead of 8
 * (less those the sign samples keep); from degree 7 the forms of the big
 * first cells are too ill-conditioned to subdivide (most children would
 * need their own form) and the sign samples keep most cells for nothing
 * (docs/DESIGN.md, "Object-space bounds"). */
#define AS_OCTREE_SPLIT_MAX_DEGREE 6

/* Most cells an octree keeps. */
#define AS_OCTREE_MAX_CELLS 65536
/* Depth bins per tile for the occupancy masks. */
#define AS_OCC_BINS 64

/* Doubles of work space for as__cell_bernstein. */
size_t as__cell_work_size(int d);
/* Tensor Bernstein coefficients (degree p->deg per axis) of p over the box
 * lo..hi, out[(i*(d+1)+j)*(d+1)+k]; returns a bound on their rounding. */
double as__cell_bernstein(const as_poly *p, const double lo[3],
                          const double hi[3], double *work, double *out);
/* Nonzero if every coefficient has the same sign beyond margin. */
int as__cell_empty(int d, const double *b, double margin);
/* Subdivide the clip region up to max_level levels (and a budget of
 * Bernstein forms by degree) and keep the cells not shown empty. */
as_status as__octree_build(const as_equation *eq, const as_clip *clip,
                           int max_level, as__pool *pool, as_octree *o);
void as__octree_free(as_octree *o);
/* A cell's (lo[3], hi[3]) image rectangle (px0, px1, py0, py1; all of
 * the plane if it straddles the eye's plane) and its range of w. */
void as__cell_footprint(const as_frustum *fr, const double *cell,
                        double rect[4], double *wlo, double *whi);
/* Narrow each active tile's w0..w1 (fitted to the clip region) to the
 * cells in its pyramid, deactivate tiles that see none, and set occ[i]
 * to the depth bins of w0..w1 that cells occupy (all bits without a
 * valid octree). foot gets each cell's footprint, 6 doubles a cell
 * (rect[4], wlo, whi as as__cell_footprint gives them), for the frame's
 * other uses. */
as_status as__octree_fit_tiles(const as_frustum *fr, const as_octree *o,
                               int tx, int ty, as_tile *tiles,
                               uint64_t *occ, double *foot);
/* One slab's VFF from f (slab.c): the tile's map between wa and wb, its
 * coefficients g (dense, (d+1)^3) scaled to max |g| = 1, with gmax the
 * scale removed, err max |f/gmax - g| at points off the interpolation
 * grid, zscale the coefficients' size where rows change sign along w,
 * and live = 0 when the slab provably holds no root. work as in
 * as_vff_work_size. */
typedef struct as_slab_est {
    double gmax, err, zscale;
    int live;
} as_slab_est;
void as__slab_map(const as_frustum *fr, const as_tile *t, double wa,
                  double wb, as_trilinear *L);
as_status as__slab_vff(const as_equation *eq, const as_trilinear *L,
                       double *work, double *g, as_slab_est *e);
/* The front (back = 0) or back half in w of a slab's scaled form g with
 * estimate e, by de Casteljau subdivision in double (out may be g for
 * the front half only after the back half is taken), scaled again to
 * max |g| = 1. Its error estimate is e's, carried over: the restriction
 * of the interpolant misses f by no more on the half, plus the
 * subdivision's rounding, both relative to the half's own size. */
void as__slab_half(int d, const double *g, const as_slab_est *e, int back,
                   double *out, as_slab_est *eo);
/* Uncertain pixels traced again in double from f (retrace.c): the first
 * hit of pixel (px, py)'s ray inside the clip region and the intervals
 * wa[k]..wb[k] (global w, front to back), or -1; on a hit the unit normal.
 * work: as__retrace_work_size doubles. */
size_t as__retrace_work_size(const as_equation *eq);
/* Fills the part of a work space that does not change from ray to ray. */
void as__retrace_work_init(const as_equation *eq, double *work);
/* A ray whose double answer the rounding bounds cannot vouch for (see
 * docs/DESIGN.md, "The ball fall-back") is traced in ball arithmetic with
 * *ball, created on first use (the caller destroys it, in the same
 * thread), and *balled set to 1; ball NULL (or one that cannot be made)
 * keeps the double answer and sets *balled to -1. */
typedef struct as__ball_ray as__ball_ray;
double as__retrace_ray(const as_equation *eq, const as_frustum *fr,
                       const as_clip *clip, double px, double py, int nint,
                       const double *wa, const double *wb, double *work,
                       as__ball_ray **ball, int *balled, double normal[3]);
/* The ball fall-back (exact_ray.c): its work space for eq's program. */
as_status as__ball_ray_create(const as_equation *eq, as__ball_ray **out);
void as__ball_ray_destroy(as__ball_ray *B);
/* The first root of f(n + w dir) for w in [a, b], isolated to width tol
 * in ball arithmetic: returns AS_EXACT_HIT (*w set), AS_EXACT_MISS, or
 * AS_EXACT_AMBIGUOUS (undecided at every precision tried). */
int as__ball_ray_first(as__ball_ray *B, const as_equation *eq,
                       const double n[3], const double dir[3], double a,
                       double b, double tol, double *w);

/* ---- the certified module (exact_module.c opens it) ---- */

/* The code that needs FLINT/Arb (src/exact*.c: as_exact_render,
 * as__exact_pixels and the ball fall-back above) is a module of its own,
 * libalgsurf-exact.so, opened with dlopen on first use: linking FLINT
 * costs every process about 6 ms at start-up (its libraries and NTL's
 * are bound at load), and most never need it (docs/DESIGN.md, "The
 * certified module"). The module reaches the library only through the
 * host table below, and the library the module only through the API
 * table; a program linked with the module's objects itself (the tests)
 * uses them directly (as__exact_builtin). */
#define AS__EXACT_MODULE "libalgsurf-exact.so"
/* Its entry point, and the version of both tables (raised whenever
 * either table or a structure they pass changes). */
#define AS__EXACT_ENTRY "as__exact_open"
#define AS__EXACT_ABI 1

typedef struct as__exact_host {
    int abi;            /* AS__EXACT_ABI                                  */
    size_t scene_size;  /* sizeof (as_scene): the layout the module reads */
    as_status (*vfail)(as_status s, const char *fmt, va_list ap);
    void (*verror_prefix)(const char *fmt, va_list ap);
    double (*normalize)(double v[3]);
    void (*clip_resolve)(const as_clip *in, as_clip *out);
    int (*clip_interval)(const as_clip *clip, const double n[3],
                         const double f[3], double *w0, double *w1);
    as_status (*frustum_fit)(const as_camera *cam, const as_clip *clip,
                             int width, int height, as_frustum *out);
    void (*frustum_ray)(const as_frustum *fr, double px, double py,
                        double n[3], double f[3]);
    double (*equation_gradient)(const as_equation *eq, const double p[3],
                                double grad[3]);
} as__exact_host;

typedef struct as__exact_api {
    int abi;            /* AS__EXACT_ABI                                  */
    size_t scene_size;  /* sizeof (as_scene) the module was built with    */
    as_status (*render)(const as_scene *scene, int width, int height,
                        const as_exact_desc *desc, double *w, double *err,
                        float *normal, uint8_t *status,
                        as_exact_stats *stats);
    as_status (*pixels)(const as_scene *scene, int width, int height, int n,
                        const int *pq, double *w, uint8_t *status);
    as_status (*ball_create)(const as_equation *eq, as__ball_ray **out);
    void (*ball_destroy)(as__ball_ray *B);
    int (*ball_first)(as__ball_ray *B, const as_equation *eq,
                      const double n[3], const double dir[3], double a,
                      double b, double tol, double *w);
} as__exact_api;

/* The module's entry (AS__EXACT_ENTRY): keeps *host for the module's
 * calls into the library and returns its API table, or NULL where the
 * host's abi or scene_size differ from its own. */
typedef const as__exact_api *(*as__exact_entry_fn)(
    const as__exact_host *host);

/* The module's API, opened once per process (thread-safe); NULL with the
 * reason as the error message where it cannot be found or opened. */
const as__exact_api *as__exact_module(void);

/* as_exact_render for the n pixels (pq[2i], pq[2i+1]) of a width x height
 * frame only: their entries of w and status (width x height arrays) are
 * filled, the others left as they are. For checks of single rays. */
as_status as__exact_pixels(const as_scene *scene, int width, int height,
                           int n, const int *pq, double *w, uint8_t *status);

/* Up to S slabs wa[k]..wb[k], front to back, covering the occupied bins
 * of a tile in about equal shares; returns how many. */
int as__slabs_fit(const as_tile *t, uint64_t occ, int S, double *wa,
                  double *wb);

/* ---- singularity detection (singular.c; docs/DESIGN.md) ---- */

/* A miss's smallest |g| along the ray (or a slab's piece of it) is
 * searched for within AS_SING_BRACKET control points either side of the
 * control polygon's smallest, by AS_SING_REFINE golden-section steps;
 * AS_SING_KAPPA is the threshold on the measure (all shared with the
 * shaders as SING_*). */
#define AS_SING_BRACKET 2
#define AS_SING_REFINE 20
#define AS_SING_KAPPA 2.0
/* The highlight colour of --singularities mark. */
#define AS_SING_COLOR_R 1.0
#define AS_SING_COLOR_G 0.1
#define AS_SING_COLOR_B 0.1

/* The distance to a singular point from a point with value v, gradient
 * length grad and second derivative |H d| = hd along the ray. */
double as__sing_distance(double v, double grad, double hd);
/* The measure of pixel (p, q) of fr (pixels to a singular point) whose
 * ray polynomial c (degree d) is in Bernstein form on [a, b]; w_hit is
 * the first hit, negative for a miss. Flagged below AS_SING_KAPPA. */
double as__sing_measure(const as_equation *eq, const as_frustum *fr, int p,
                        int q, int d, const double *c, double a, double b,
                        double w_hit);
/* The measure of every pixel of a frame (INFINITY where the ray misses
 * the clip region), rays as in the reference renderer's direct mode. */
as_status as__reference_sing_measure(const as_scene *scene, int width,
                                    int height, const float *depth,
                                    float *measure);
/* mask[i] = 255 where measure[i] < AS_SING_KAPPA, else 0; the count. */
int as__sing_mask(size_t n, const float *measure, uint8_t *mask);

/* ---- files (image.c) ---- */

/* Read a whole file (at most `limit` bytes) into a NUL-terminated buffer. */
as_status as__read_file(const char *path, size_t limit, char **out,
                        size_t *len);
/* Open a temporary file beside `path`; as__atomic_commit renames it. */
FILE *as__atomic_open(const char *path, char *tmp, size_t tmpsize);
as_status as__atomic_commit(FILE *f, const char *tmp, const char *path);
void as__atomic_abort(FILE *f, const char *tmp);

/* ---- importers of other programs' files (import.c, import_jsurf.c,
 * import_pic.c) ---- */

/* A growing NUL-terminated string; zero-initialise. Once a call fails
 * (out of memory, or longer than AS_MAX_SOURCE) the rest do nothing. */
typedef struct as__sb {
    char *s;
    size_t len, cap;
    int failed;
} as__sb;

as_status as__sb_putn(as__sb *b, const char *s, size_t n);
as_status as__sb_printf(as__sb *b, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
void as__sb_free(as__sb *b);

/* Append `text` with every name x, y, z replaced by "(repl[axis])". */
as_status as__subst_xyz(const char *text, const char *const repl[3],
                        as__sb *out);
/* The same with the affine map p -> A[:,0..2] p + A[:,3]: the result is
 * the equation of f(A p + b). */
as_status as__subst_affine(const char *text, const double A[3][4],
                           as__sb *out);
/* On success the scene's equation text becomes `text` (taken); on
 * failure `text` is freed. Returns st (or the string's failure). */
as_status as__take_source(as_scene *s, as_status st, as__sb *text);

/* 4x4 matrices, row-major. */
void as__mat4_identity(double m[16]);
void as__mat4_mul(const double a[16], const double b[16], double out[16]);
as_status as__mat4_inverse(const double m[16], double out[16]);
/* out = m (v, w): w = 1 for a point, 0 for a direction. */
void as__mat4_apply(const double m[16], const double v[3], double w,
                    double out[3]);

typedef enum as__format {
    AS__FORMAT_SURF = 0,
    AS__FORMAT_JSURF,  /* SURFER / jsurf properties file                */
    AS__FORMAT_PIC     /* surf script                                   */
} as__format;

/* By the name's extension (.jsurf, .pic), or a jsurf file's first line. */
as__format as__format_of(const char *name, const char *text);

/* Fill an initialised scene from the text of a file in that format; on
 * failure the scene may hold partial settings (the caller discards it).
 * Messages are "name:line:column: ...". */
as_status as__import_jsurf(as_scene *s, const char *text, const char *name);
as_status as__import_pic(as_scene *s, const char *text, const char *name);

/* ---- the CPU ray caster (cpu_trace.c) ---- */

/* With on, r's ray pass takes one ray at a time everywhere, not four in
 * vector lanes where it can (roots4): the same pictures, bit for bit,
 * which test_caster checks. */
void as__cpu_one_ray(as_cpu_renderer *r, int on);

/* ---- shading (shade.c) ---- */

/* Shade one hit: unit normal n and unit direction towards the eye, both
 * in world coordinates, with the style's lights (as_style_resolve'd). */
void as__shade(const as_style *st, const as_frustum *fr, const double n[3],
               const double view[3], float rgb[3]);
/* The same with the lights' world directions L[l] (as__light_world) given:
 * for a frame's many hits. */
void as__shade_lit(const as_style *st, const double (*L)[3],
                   const double n[3], const double view[3], float rgb[3]);
/* as__shade_lit on four hits at once (lane k of each vector is hit k's),
 * the same bits per lane; the colours into rgb[k]. */
void as__shade_lit4(const as_style *st, const double (*L)[3],
                    const as__v4d n[3], const as__v4d view[3],
                    float rgb[4][3]);
/* A light's direction (camera space: x right, y up, z towards the viewer)
 * in world coordinates, unit length. */
void as__light_world(const as_frustum *fr, const float dir[3],
                     double out[3]);

/* ---- growable buffers ---- */

/* Make *p hold at least `need` bytes, keeping its contents; *cap is its
 * size in bytes (0 with *p NULL at first). A growth at least doubles it.
 * Returns *p, or NULL (with *p and *cap unchanged) when out of memory. */
void *as__grow(void **p, size_t *cap, size_t need);

/* ---- frame planning (plan.c): the GL renderer's CPU side ---- */

/* Most slabs a tile is split into. */
#define AS_PLAN_MAX_SLABS 16
/* Octree levels from degree 7 (one more at degree 5 and 6; the cell
 * budget by degree may stop it sooner). */
#define AS_OCTREE_LEVELS 5
/* Levels at most of an octree built for a draft frame (as_render_opts.
 * draft; docs/DESIGN.md, "The viewer"). */
#define AS_OCTREE_DRAFT_LEVELS 3
/* The rounding bound of a float ray polynomial in slab units (the slab
 * scaled to max |g| = 1): glsl/trace.glsl's POLY_ERR. */
#define AS_FLOAT_POLY_ERR(d) (8.0 * ((d) + 1) * 1.2e-7)
/* A slot's w range starts here (past the frustum's [0, 1]) when the slab
 * cannot hold the surface: no ray enters it. */
#define AS_SLAB_EMPTY_W0 2
/* Floats per slot in as_plan.slots: pa pb qa qb (the tile's fractional
 * pixel extent), w0 w1 (the slab's global ray parameter range), p0 q0
 * (the tile's first pixel), the error its rays have beyond their
 * rounding (slot_error in plan.c) and three zeros. */
#define AS_PLAN_SLOT_FLOATS 12

/* What a frame plan is made from besides the equation, frustum and clip
 * region: the planning part of as_render_opts. Zero fields: chosen by
 * degree / automatic. */
typedef struct as_plan_opts {
    int tiles;                /* tiles per side; 0 = by degree             */
    int slabs;                /* depth slabs per tile; 0 = by degree (<=16) */
    as_precision precision;   /* AUTO plans float, as FLOAT does           */
    as_coeff_path coeffs;     /* COLUMNS_CPU: fill h as well               */
    int whole_depth;          /* nonzero: no octree; slabs cover each
                                 tile's whole depth range (the singularity
                                 measure of a miss looks along all of it) */
    as__pool *pool;           /* the octree and the tiles on these
                                 threads; NULL: on the caller's alone (the
                                 plan is the same either way)             */
    int draft;                /* nonzero: an octree built for this frame
                                 gets AS_OCTREE_DRAFT_LEVELS levels at most
                                 (as_render_opts.draft)                   */
    int max_levels;           /* nonzero: the octree gets at most this many
                                 levels (the CPU ray caster's choice)     */
    int skip_float_splits;    /* nonzero, in double: slabs are not split
                                 by float's rules below degree 17 (the CPU
                                 ray caster's choice; plan.c)             */
} as_plan_opts;

/* One worker's scratch for the tiles' slabs (plan.c): the VFF's work
 * space, a slab's form, the halves of split slabs waiting their turn, and
 * the live slabs' coefficients staged before the layout (nstage of them,
 * of the tiles this worker took); the lowest tile whose slabs failed here
 * (-1: none), with its status and message. */
typedef struct as__plan_scratch {
    double *vff_work, *gtmp, *halves, *stage;
    size_t nstage;
    size_t vff_work_cap, gtmp_cap, halves_cap, stage_cap;
    long fail_tile;
    as_status fail;
    char msg[256];
} as__plan_scratch;

/* A tile's slabs as a worker left them: how many, the worker and the
 * first of its staged slabs that hold the live ones, the splits, the
 * largest |g| before scaling and the largest error estimate of a live
 * slab. */
typedef struct as__plan_tile {
    int count, worker, split;
    size_t first;
    double gmax, err;
} as__plan_tile;

/* One frame, planned on the CPU: the tiles with their own frustum part
 * and near/far range, the depth slabs with their VFF coefficients, the
 * precision decision and its statistics. Made by as__plan_frame; the
 * buffers are kept and reused by the next call on the same plan. */
typedef struct as_plan {
    int deg;             /* degree planned for (1 for a nonzero constant) */
    int tx, ty;          /* tiles per side                                */
    int tw, th;          /* tile size in pixels                           */
    int slabs;           /* depth slabs (slots) per tile                  */
    int nslots;          /* active tiles times slabs                      */
    as_tile *tiles;      /* tx*ty, row-major from the bottom-left         */
    int32_t *tile_slot;  /* tx*ty: the tile's first slot, -1 if inactive  */
    float *slots;        /* AS_PLAN_SLOT_FLOATS per slot                  */
    /* Per slot the slab's VFF, restricted to its w range and scaled to
     * max |g| = 1: (d+1)^2 rows (i, j) of as__plan_row_len(d) reals (k,
     * zero-padded), in the chosen precision. */
    void *g;
    size_t g_bytes;
    /* Per slot (d+1)^2 floats m_ij = max_k |g_ijk|: the scale of a ray's
     * rounding bound. */
    float *gmag;
    size_t real;         /* bytes per real of g and h: 8 or 4             */
    /* Bytes of one column table for all slots (at least one slot): H, and
     * HU likewise. With AS_COEFFS_COLUMNS_CPU, h holds H then HU:
     * H[slot][col][j][k] = sum_i g_ijk B_i(u_col), HU with B_i'. */
    size_t h_bytes;
    void *h;
    as_coeff_path coeffs;
    as_precision precision; /* FLOAT or DOUBLE: what the frame is drawn in */
    int skip_float_splits;  /* as_plan_opts.skip_float_splits, in double   */
    /* The planning part of the frame's statistics: tiles_total,
     * tiles_active, slabs, slabs_empty, slabs_split, octree_cells,
     * vff_max_coef, vff_max_err, precision (the timings stay zero). */
    as_render_stats stats;
    /* The octree of the last equation and clip region (kept while they
     * stay: it does not depend on the view), and each tile's occupied
     * depth bins. */
    as_octree oct;
    uint64_t oct_key;
    int oct_built;
    uint64_t *occ;
    /* this frame's image rectangle and w range of each octree cell, 6
     * doubles a cell (as__octree_fit_tiles; the renderer's pixel blocks) */
    double *foot;
    size_t foot_cap;
    /* scratch and capacities: per worker (nscr made), slab ranges and
     * liveness per tile, each tile's slabs */
    as__plan_scratch *scr;
    int nscr;
    double *slabw;
    as__plan_tile *tout;
    size_t tiles_cap, tile_slot_cap, slots_cap, g_cap, h_cap, occ_cap,
        slabw_cap, gmag_cap, scr_cap, tout_cap;
} as_plan;

void as__plan_init(as_plan *p);
void as__plan_free(as_plan *p);
/* Plan one frame of eq seen through fr (as_frustum_fit) and clipped by
 * clip; opts may be NULL. AS_ERR_ARG if eq is identically zero. */
as_status as__plan_frame(as_plan *p, const as_equation *eq,
                         const as_frustum *fr, const as_clip *clip,
                         const as_plan_opts *opts);
/* The key of the octree a frame of eq through fr in clip (resolved)
 * uses, and its level count into *levels: two frames with the same key
 * use the same octree. */
uint64_t as__plan_octree_id(const as_equation *eq, const as_frustum *fr,
                            const as_clip *clip, int *levels);
/* Give p the octree o built for key (as__plan_octree_id), which the next
 * frame with that key uses instead of building its own; o is left empty
 * (p owns its cells). */
void as__plan_adopt_octree(as_plan *p, as_octree *o, uint64_t key);

/* The pixel blocks of side `side` (bx x by of them, row-major from the
 * bottom-left) that a frame planned in pl must trace: out[b] = 1 where
 * the block meets an active tile and the image rectangle, widened by a
 * pixel, of some cell of the frame's octree o (the surface lies in those
 * cells, so every other ray misses: docs/DESIGN.md, "The ray pass on
 * llvmpipe"); without an octree (o NULL) every block of an active
 * tile. wr (NULL: not wanted) gets per block the range of w of those
 * cells, 2 doubles (lo, hi; without an octree all of w): every hit of a
 * block's rays lies in it. */
void as__plan_blocks(const as_plan *pl, const as_octree *o, int side,
                     int bx, int by, unsigned char *out, double *wr);

/* ---- the first frame's octree built ahead (plan_ahead.c) ---- */

/* The octree of a scene's first frame, built on a thread of its own while
 * the caller goes on (as_renderer_create starts the GL context). */
typedef struct as__plan_ahead as__plan_ahead;
/* Start building the octree of a frame of scene at width x height: the
 * scene's equation text, parameters, camera and clip region are copied,
 * so the scene may change or go at once; from degree 7 on `threads`
 * threads (as_render_opts.threads). *out is NULL where nothing is
 * started (no equation text, no thread, out of memory): the first frame
 * then builds its octree itself, as it would anyway. */
void as__plan_ahead_start(const as_scene *scene, int width, int height,
                          int threads, as__plan_ahead **out);
/* Wait for a, give its octree to p if it was built (p may be NULL: the
 * octree is dropped) and free a; a may be NULL. */
void as__plan_ahead_finish(as__plan_ahead *a, as_plan *p);

/* Reals per (i, j) row of a slot's coefficients: k in groups of four,
 * zero-padded (glsl/common.glsl's NQ). */
int as__plan_row_len(int d);

/* The pixels pixels[0..n-1] of a frame planned in pl, each
 * x | k0 << 14 | y << 16 | (k0 >> 2) << 30 (k0: the tile's first slab in
 * doubt, 0 for all), traced again in double from f over their tiles'
 * live slabs from k0 on (as__retrace_ray), each as a patch of four
 * words: the pixel (x | y << 16), the
 * depth's bits (-1 for a miss), RGBA8 shaded with style, 0 (retrace.c);
 * *balled: how many of them the ball fall-back traced. On the pool's
 * threads (NULL: the caller's alone); the patches are the same either
 * way. */
as_status as__retrace_pixels(const as_plan *pl, const as_equation *eq,
                             const as_frustum *fr, const as_clip *clip,
                             const as_style *style, as__pool *pool,
                             size_t n, const uint32_t *pixels,
                             uint32_t *patches, size_t *balled);

/* Silhouette samples traced from f in double (as__retrace_ray, no ball
 * fall-back: a sample is a quarter of its pixel, a ray in balls costs
 * milliseconds). Sample s = 4 i + k is the k-th of the 2x2 at +-1/4 pixel
 * of listed pixel pixels[i] (x | y << 16); its RGBA goes to samples[4 s],
 * alpha 1 for a hit and 0 for a miss, shaded as retrace.c shades a pixel.
 * ids: the samples to trace, with the first slab of their tile to trace
 * from in samples[4 s] on entry; NULL: all 4 npixels of them, from slab
 * 0. A sample double cannot vouch for takes its pixel's own answer from
 * the frame's rgba (RGBA8) and depth (negative: a miss), width wide.
 * On the pool's threads (NULL: the caller's), the same samples either
 * way. */
typedef struct as__sample_list {
    const uint32_t *pixels;
    size_t npixels;
    const uint32_t *ids;
    size_t nids;
    const uint8_t *rgba;
    const float *depth;
    int width;
    float *samples;
} as__sample_list;

as_status as__retrace_samples(const as_plan *pl, const as_equation *eq,
                              const as_frustum *fr, const as_clip *clip,
                              const as_style *style, as__pool *pool,
                              const as__sample_list *l);

#endif /* ALGSURF_INTERNAL_H */
