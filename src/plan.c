/*
 * Frame planning: everything the GL renderer computes on the CPU before it
 * touches GL. From an equation, the image frustum and the clip region it
 * tiles the image, fits each tile's depth range and depth slabs to the
 * octree cells that may hold the surface (src/octree.c), interpolates
 * each slab's view frustum form from f in double (src/slab.c), halves
 * slabs where float would be in doubt, converts to float unless double
 * is asked for, and (for AS_COEFFS_COLUMNS_CPU) computes the column
 * tables. The octree's levels, the tiles' slabs and their layout run on
 * a thread pool when the options give one (src/pool.c), with the same
 * result for any thread count. Nothing here needs a
 * GL context, so it is unit-tested (tests/test_plan.c) and fuzzed alone.
 * docs/DESIGN.md gives the measurements behind each choice.
 */
#include "internal.h"

#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void as__plan_init(as_plan *p)
{
    memset(p, 0, sizeof *p);
}

void as__plan_free(as_plan *p)
{
    free(p->tiles);
    free(p->tile_slot);
    free(p->slots);
    free(p->g);
    free(p->h);
    for (int w = 0; w < p->nscr; w++) {
        free(p->scr[w].vff_work);
        free(p->scr[w].gtmp);
        free(p->scr[w].halves);
        free(p->scr[w].stage);
    }
    free(p->scr);
    free(p->tout);
    free(p->occ);
    free(p->foot);
    free(p->gmag);
    free(p->slabw);
    as__octree_free(&p->oct);
    as__plan_init(p);
}

int as__plan_row_len(int d)
{
    return (d + 1 + 3) / 4 * 4;
}

static void set4(float *d, double a, double b, double c, double e)
{
    d[0] = (float)a;
    d[1] = (float)b;
    d[2] = (float)c;
    d[3] = (float)e;
}

/* Tile and slab counts, and room for the per-tile tables. */
static as_status plan_layout(as_plan *p, const as_frustum *fr,
                             const as_plan_opts *o)
{
    int k = o->tiles > 0 ? o->tiles
                         : as__tiles_for_frame(p->deg, fr->width, fr->height);
    /* at least 4 pixels a tile, at most 64 tiles a side */
    p->slabs = o->slabs > 0 ? AS_MIN(o->slabs, 16)
                            : as__slabs_for_degree(p->deg);
    p->tx = AS_MAX(1, AS_MIN(AS_MIN(k, 64), fr->width / 4));
    p->ty = AS_MAX(1, AS_MIN(AS_MIN(k, 64), fr->height / 4));
    p->tw = (fr->width + p->tx - 1) / p->tx;
    p->th = (fr->height + p->ty - 1) / p->ty;
    size_t nt = (size_t)p->tx * p->ty;
    if (!as__grow((void **)&p->tiles, &p->tiles_cap, nt * sizeof *p->tiles) ||
        !as__grow((void **)&p->tile_slot, &p->tile_slot_cap,
                  nt * sizeof *p->tile_slot) ||
        !as__grow((void **)&p->slots, &p->slots_cap,
                  nt * p->slabs * AS_PLAN_SLOT_FLOATS * sizeof(float)))
        return as__fail(AS_ERR_NOMEM, "out of memory");
    return AS_OK;
}

/* ---- object-space bounds, kept while the equation and clip stay ---- */

static uint64_t fnv(uint64_t h, const double *v, size_t n)
{
    const unsigned char *b = (const void *)v;
    for (size_t i = 0; i < n * sizeof *v; i++)
        h = (h ^ b[i]) * 1099511628211u;
    return h;
}

/* FNV-1a over the expansion and the clip region: the octree's key. */
static uint64_t octree_key(const as_equation *eq, const as_clip *clip)
{
    size_t n = (size_t)eq->poly.deg + 1;
    double geo[11] = {clip->kind, clip->radius};
    memcpy(geo + 2, clip->center, sizeof clip->center);
    memcpy(geo + 5, clip->lo, sizeof clip->lo);
    memcpy(geo + 8, clip->hi, sizeof clip->hi);
    uint64_t h = fnv(1469598103934665603u, geo, 11);
    return fnv(h, eq->poly.c, n * n * n) ^ (uint64_t)eq->poly.deg;
}

/* The octree's levels for this frame: by degree, and at degree 4 and
 * below more while a cell's image stays at least a pixel block (8
 * pixels) wide: the ray pass draws the blocks that the kept cells'
 * images meet, so finer cells draw fewer pixels until they are about a
 * block (docs/DESIGN.md, "Object-space bounds"). The clip region's
 * bounding box's image gives the cells' size. */
static int octree_levels(int d, const as_frustum *fr, const as_clip *clip)
{
    int base = as__octree_levels_for_degree(d);
    if (d > 4 || clip->kind == AS_CLIP_NONE)
        return base;
    double box[6], rect[4], wlo, whi;
    for (int i = 0; i < 3; i++) {
        int sphere = clip->kind == AS_CLIP_SPHERE;
        box[i] = sphere ? clip->center[i] - clip->radius : clip->lo[i];
        box[3 + i] = sphere ? clip->center[i] + clip->radius : clip->hi[i];
    }
    as__cell_footprint(fr, box, rect, &wlo, &whi);
    double side = fmax(rect[1] - rect[0], rect[3] - rect[2]);
    if (!(side < 1e6)) /* the eye inside the box: cells of any size */
        return AS_OCTREE_LEVELS;
    int by_size = side > 16 ? (int)ceil(log2(side / 16)) : 0;
    return AS_MAX(base, AS_MIN(AS_OCTREE_LEVELS, by_size));
}

uint64_t as__plan_octree_id(const as_equation *eq, const as_frustum *fr,
                            const as_clip *clip, int *levels)
{
    *levels = octree_levels(eq->poly.deg, fr, clip);
    return octree_key(eq, clip) ^ ((uint64_t)*levels << 56);
}

void as__plan_adopt_octree(as_plan *p, as_octree *o, uint64_t key)
{
    as__octree_free(&p->oct);
    p->oct = *o;
    p->oct_key = key;
    p->oct_built = 1;
    memset(o, 0, sizeof *o);
}

/* The octree of eq in clip (built once per equation, clip region and
 * level count: it does not depend on the view otherwise), and the tiles
 * fitted to it. */
static as_status fit_to_octree(as_plan *p, const as_equation *eq,
                               const as_frustum *fr, const as_clip *clip,
                               int whole_depth, int draft, int max_levels,
                               as__pool *pool)
{
    size_t nt = (size_t)p->tx * p->ty;
    if (whole_depth) { /* every depth bin of every tile, no octree */
        if (!as__grow((void **)&p->occ, &p->occ_cap, nt * sizeof *p->occ))
            return as__fail(AS_ERR_NOMEM, "out of memory");
        for (size_t i = 0; i < nt; i++)
            p->occ[i] = ~(uint64_t)0;
        return AS_OK;
    }
    int levels;
    uint64_t key = as__plan_octree_id(eq, fr, clip, &levels);
    if (draft && levels > AS_OCTREE_DRAFT_LEVELS &&
        as__octree_levels_for_degree(eq->poly.deg) > AS_OCTREE_DRAFT_LEVELS &&
        !(p->oct_built && p->oct_key == key)) {
        /* a draft frame takes the kept full octree of its equation and
         * clip region, else a coarse one (kept or built); below degree 5
         * the octree is cheap and its levels follow the image size, so
         * drafts draw as other frames do there */
        key ^= (uint64_t)(levels ^ AS_OCTREE_DRAFT_LEVELS) << 56;
        levels = AS_OCTREE_DRAFT_LEVELS;
    }
    if (max_levels > 0 && levels > max_levels) {
        key ^= (uint64_t)(levels ^ max_levels) << 56;
        levels = max_levels;
    }
    if (!p->oct_built || p->oct_key != key) {
        as__octree_free(&p->oct);
        p->oct_built = 0;
        as_status st = as__octree_build(eq, clip, levels, pool, &p->oct);
        if (st != AS_OK)
            return st;
        p->oct_built = 1;
        p->oct_key = key;
    }
    if (!as__grow((void **)&p->occ, &p->occ_cap, nt * sizeof *p->occ) ||
        !as__grow((void **)&p->foot, &p->foot_cap,
                  AS_MAX(p->oct.ncells, 1) * 6 * sizeof *p->foot))
        return as__fail(AS_ERR_NOMEM, "out of memory");
    p->stats.octree_cells = p->oct.ncells;
    return as__octree_fit_tiles(fr, &p->oct, p->tx, p->ty, p->tiles, p->occ,
                                p->foot);
}

/* ---- slabs: each interpolated from f, split where float is in doubt ---- */

/* sum_ij B_i(u) B_j(v) max_k |g_ijk| for dense coefficients g: the
 * size that scales a ray's rounding bound (as the shader's poly_err). */
static double ray_magnitude(int d, const double *g, double u, double v)
{
    double bu[AS_MAX_DEGREE + 1], bv[AS_MAX_DEGREE + 1], m = 0;
    int n = d + 1;
    as_bern_basis(d, u, bu);
    as_bern_basis(d, v, bv);
    for (int ij = 0; ij < n * n; ij++) {
        double r = 0;
        for (int k = 0; k < n; k++)
            r = fmax(r, fabs(g[(size_t)ij * n + k]));
        m += bu[ij / n] * bv[ij % n] * r;
    }
    return m;
}

/* The rays of a 4x4 grid of the slab's (over its whole w range) whose
 * answer in float would be uncertain, as a mask: the test of
 * glsl/trace.glsl's tile_root, with its bound AS_FLOAT_POLY_ERR scaled by
 * the ray's coefficient size. Rays in `skip` (found to hit in a slab in
 * front) are not traced: the ray pass stops at their hit. *hits gets the
 * rays that hit in this slab. g: dense (d+1)^3. */
static unsigned uncertain_rays(int d, const double *g, unsigned skip,
                               unsigned *hits)
{
    as_root_opts ro = {.tol = 1e-10};
    unsigned bad = 0;
    *hits = 0;
    for (int r = 0; r < 16; r++) {
        double c[AS_MAX_DEGREE + 1], l[AS_MAX_DEGREE + 1],
            rr[AS_MAX_DEGREE + 1], x, m = INFINITY;
        double u = ((r & 3) + 0.5) / 4, v = ((r >> 2) + 0.5) / 4;
        if (skip >> r & 1)
            continue;
        as_vff_ray(d, g, u, v, c);
        int kmax = d + 1;
        if (as_root_first(d, c, &ro, &x, NULL) != AS_ROOT_NONE) {
            as_bern_subdivide(d, c, x, l, rr);
            memcpy(c, l, sizeof l);
            kmax = d; /* the polygon left of the root, less the root */
            *hits |= 1u << r;
        }
        for (int k = 0; k < kmax; k++)
            m = fmin(m, fabs(c[k]));
        if (m < AS_FLOAT_POLY_ERR(d) &&
            m < AS_FLOAT_POLY_ERR(d) * ray_magnitude(d, g, u, v))
            bad |= 1u << r;
    }
    return bad;
}

static int popcount16(unsigned m)
{
    int n = 0;
    for (; m; m &= m - 1)
        n++;
    return n;
}

/* Whether a slab is split again: its interpolant misses f by more than a
 * tenth of float's rounding bound, or (from degree 10, where float loses
 * digits to the range of f along the rays) float would leave more than
 * two of its sample rays in doubt, not counting those that hit in a slab
 * in front (`resolved`: the ray pass never reaches this slab for them).
 * Below degree 10 the rays in doubt are mostly grazing ones, which no
 * split helps, and the pixel re-trace is cheaper than more slabs
 * (docs/DESIGN.md). *hits: the sample rays that hit here (0 where not
 * traced). Both tests are float's: with skip_float_splits (a frame in
 * double) neither applies below degree FLOAT_SPLITS_FROM, where double's
 * own bound (the slot's error) leaves about as few pixels in doubt
 * unsplit as split (Chmutov 16 at 512^2 in the caster's 6 x 6 tiles: 1
 * and 1) for half the set-up (docs/DESIGN.md, "The caster's tiles and
 * slabs"); from there on they stay (Chmutov 24 unsplit leaves 63,498
 * pixels in doubt, split 40,317). */
#define FLOAT_SPLITS_FROM 17
static int split_again(const as_plan *p, const double *g,
                       const as_slab_est *e, unsigned resolved,
                       unsigned *hits)
{
    int d = p->deg;
    *hits = 0;
    if (!e->live || (p->skip_float_splits && d < FLOAT_SPLITS_FROM))
        return 0;
    return e->err > 0.1 * AS_FLOAT_POLY_ERR(d) ||
           (d >= 10 && popcount16(uncertain_rays(d, g, resolved, hits)) > 2);
}

/* Store a slab's scaled coefficients (dense) in rows of the plan's row
 * length. */
static void store_slab(int d, const double *g, double *dst)
{
    int n = d + 1, rl = as__plan_row_len(d);
    for (int ij = 0; ij < n * n; ij++)
        for (int k = 0; k < rl; k++)
            dst[(size_t)ij * rl + k] = k < n ? g[(size_t)ij * n + k] : 0;
}

/* A half that subdivision gives is used as it is while its carried-over
 * error estimate stays this far below the split rule's: the interpolated
 * one would not decide otherwise. */
#define HALF_ERR_MAX(d) (0.01 * AS_FLOAT_POLY_ERR(d))

/* Slab k's form into s->gtmp with its estimate: with pop, the back half
 * that a split left on top of the stack (slab k's), else interpolated
 * from f. */
static as_status slab_form(as__plan_scratch *s, const as_equation *eq,
                           const as_frustum *fr, const as_tile *t,
                           double wa, double wb, int pop, int *npend,
                           as_slab_est *pend, as_slab_est *e)
{
    int d = eq->poly.deg;
    size_t n3 = as__cube(d);
    if (pop && *npend > 0) {
        *e = pend[--*npend];
        if (e->err <= HALF_ERR_MAX(d)) {
            memcpy(s->gtmp, s->halves + *npend * n3, n3 * sizeof *s->gtmp);
            return AS_OK;
        }
    }
    as_trilinear L;
    as__slab_map(fr, t, wa, wb, &L);
    return as__slab_vff(eq, &L, s->vff_work, s->gtmp, e);
}

/* Halve slab k (its form in s->gtmp, estimate *e): the back half goes
 * on the stack, the front half and its estimate replace slab k's.
 * Returns whether the front half may be used as it is (else it is
 * interpolated from f). */
static int halve(as__plan_scratch *s, int d, as_slab_est *e, int *npend,
                 as_slab_est *pend)
{
    size_t n3 = as__cube(d);
    as_slab_est ef;
    as__slab_half(d, s->gtmp, e, 1, s->halves + *npend * n3, &pend[*npend]);
    ++*npend;
    as__slab_half(d, s->gtmp, e, 0, s->gtmp, &ef);
    *e = ef;
    return ef.err <= HALF_ERR_MAX(d);
}

/* One tile's slabs, front to back: the octree's bins in p->slabs shares,
 * each halved while split_again says so and room is left. A half comes
 * from its slab by subdivision in double where that keeps the error
 * estimate small (docs/DESIGN.md, "Per-slab precision"), else from f.
 * Each live slab's coefficients go to the worker's staging buffer s;
 * ranges, liveness and error estimates to wa, wb, live, err; the splits,
 * largest |g| and largest live error to *out. Returns the count. */
static int tile_slabs(const as_plan *p, as__plan_scratch *s,
                      const as_equation *eq, const as_frustum *fr,
                      size_t ti, double *wa, double *wb, int *live,
                      double *err, as__plan_tile *out, as_status *st)
{
    const as_tile *t = &p->tiles[ti];
    int d = p->deg, ns = as__slabs_fit(t, p->occ[ti], p->slabs, wa, wb);
    /* splitting may double the slabs asked for, or reach 8 */
    int most = AS_MIN(AS_PLAN_MAX_SLABS, AS_MAX(2 * p->slabs, 8));
    size_t per = (size_t)(d + 1) * (d + 1) * as__plan_row_len(d);
    as_slab_est pend[AS_PLAN_MAX_SLABS], e;
    /* have: p->gtmp holds slab k's form; pop: slab k is on the stack if
     * a split left one there */
    int npend = 0, have = 0, pop = 1;
    unsigned resolved = 0, hits; /* sample rays that hit in front */
    *st = AS_OK;
    for (int k = 0; k < ns;) {
        if (!have &&
            (*st = slab_form(s, eq, fr, t, wa[k], wb[k], pop, &npend, pend,
                             &e)) != AS_OK)
            return 0;
        have = 0;
        pop = 1;
        hits = 0;
        if (ns < most && wb[k] - wa[k] > 1e-6 &&
            split_again(p, s->gtmp, &e, resolved, &hits)) {
            memmove(wa + k + 1, wa + k, (size_t)(ns - k) * sizeof *wa);
            memmove(wb + k + 1, wb + k, (size_t)(ns - k) * sizeof *wb);
            wb[k] = wa[k + 1] = 0.5 * (wa[k] + wb[k]);
            ns++;
            out->split++;
            have = halve(s, d, &e, &npend, pend);
            pop = have; /* a front half to interpolate is not stacked */
            continue;   /* the front half first */
        }
        out->gmax = fmax(out->gmax, e.gmax);
        resolved |= hits;
        live[k] = e.live;
        err[k] = e.err;
        if (e.live) {
            out->err = fmax(out->err, e.err);
            if (!as__grow((void **)&s->stage, &s->stage_cap,
                          (s->nstage + 1) * per * sizeof(double))) {
                *st = as__fail(AS_ERR_NOMEM, "out of memory for slabs");
                return 0;
            }
            store_slab(d, s->gtmp, s->stage + s->nstage * per);
            s->nstage++;
        }
        k++;
    }
    return ns;
}

/* m_ij = max_k |g_ijk| of a slot, rounded up to float: the bound
 * sum_ij B_i(u) B_j(v) m_ij on a ray's coefficients scales its rounding
 * bound (glsl/trace.glsl). */
static void slot_magnitudes(int d, const double *g, int live, float *m)
{
    int n = d + 1, rl = as__plan_row_len(d);
    for (int ij = 0; ij < n * n; ij++) {
        double v = 0;
        for (int k = 0; k < n && live; k++)
            v = fmax(v, fabs(g[(size_t)ij * rl + k]));
        m[ij] = (float)(v * (1 + 1e-6));
    }
}

/* The error of a slot's rays beyond their rounding, as the ray pass
 * takes it (glsl/trace.glsl, SLAB_ERR): in float none, the split rule
 * keeping the slab's interpolation error below a tenth of float's
 * rounding bound; in double, where that error is far above double's
 * rounding (docs/DESIGN.md, "Double that vouches for itself"), twice its
 * estimate err, rounded up. */
static float slot_error(const as_plan *p, double err)
{
    if (p->precision != AS_PRECISION_DOUBLE)
        return 0;
    return (float)(2 * err) * (1 + 0x1p-20f);
}

/* Slot `slot` from a tile's live slab src (NULL: an empty one, its w
 * range past the frustum: no ray enters it) with its error estimate err,
 * in the plan's precision. */
static void fill_slot(as_plan *p, const as_tile *t, int slot, size_t per,
                      const double *src, double wa, double wb, double err)
{
    size_t nn = (size_t)(p->deg + 1) * (p->deg + 1);
    float *sl = p->slots + AS_PLAN_SLOT_FLOATS * slot;
    char *dst = (char *)p->g + (size_t)slot * per * p->real;
    set4(sl, t->pa, t->pb, t->qa, t->qb);
    set4(sl + 8, src ? slot_error(p, err) : 0, 0, 0, 0);
    slot_magnitudes(p->deg, src, src != NULL, p->gmag + (size_t)slot * nn);
    if (!src) {
        memset(dst, 0, per * p->real);
        set4(sl + 4, AS_SLAB_EMPTY_W0, AS_SLAB_EMPTY_W0 + 1, t->p0, t->q0);
        return;
    }
    if (p->real == sizeof(double))
        memcpy(dst, src, per * sizeof *src);
    else
        for (size_t i = 0; i < per; i++)
            ((float *)dst)[i] = (float)src[i];
    set4(sl + 4, wa, wb, t->p0, t->q0);
}

/* Tiles begin..end-1 of the layout: each active tile's slots from its
 * worker's staging buffer. */
static void layout_body(void *arg, int w, size_t begin, size_t end)
{
    as_plan *p = arg;
    (void)w;
    int n = p->deg + 1;
    size_t ntiles = (size_t)p->tx * p->ty,
           per = (size_t)n * n * as__plan_row_len(p->deg);
    const double *wa = p->slabw, *wb = wa + ntiles * AS_PLAN_MAX_SLABS,
                 *lv = wb + ntiles * AS_PLAN_MAX_SLABS,
                 *er = lv + ntiles * AS_PLAN_MAX_SLABS;
    for (size_t i = begin; i < end; i++) {
        const as__plan_tile *to = &p->tout[i];
        if (p->tile_slot[i] < 0)
            continue;
        /* (no stage where no slab of the worker's tiles is live) */
        const double *stage = p->scr[to->worker].stage;
        const double *src = stage ? stage + to->first * per : NULL;
        for (int k = 0; k < p->slabs; k++) {
            size_t o = i * AS_PLAN_MAX_SLABS + k;
            int live = k < to->count && lv[o];
            fill_slot(p, &p->tiles[i], p->tile_slot[i] + k, per,
                      live ? src : NULL, wa[o], wb[o], er[o]);
            if (live)
                src += per;
        }
    }
}

/* The slots: smax per active tile, its slabs from its worker's staging
 * buffer in order, the rest marked empty, in the plan's precision;
 * tile_slot gets each tile's first slot. Tiles fill their own slots, on
 * the pool. */
static as_status lay_out_slots(as_plan *p, int smax, size_t per,
                               as__pool *pool)
{
    size_t ntiles = (size_t)p->tx * p->ty, nact = 0;
    for (size_t i = 0; i < ntiles; i++)
        nact += p->tout[i].count > 0;
    size_t bytes = AS_MAX(nact, 1) * smax * per * p->real;
    size_t nn = (size_t)(p->deg + 1) * (p->deg + 1);
    if (!as__grow(&p->g, &p->g_cap, bytes) ||
        !as__grow((void **)&p->gmag, &p->gmag_cap,
                  AS_MAX(nact, 1) * smax * nn * sizeof(float)) ||
        !as__grow((void **)&p->slots, &p->slots_cap,
                  AS_MAX(nact, 1) * smax * AS_PLAN_SLOT_FLOATS *
                      sizeof(float)))
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu slots",
                        nact * smax);
    p->slabs = smax;
    p->nslots = 0;
    const double *lv = p->slabw + 2 * ntiles * AS_PLAN_MAX_SLABS;
    for (size_t i = 0; i < ntiles; i++) {
        int c = p->tout[i].count;
        p->tile_slot[i] = c > 0 ? p->nslots : -1;
        if (c == 0) {
            p->tiles[i].active = 0;
            continue;
        }
        p->nslots += smax;
        p->stats.slabs_empty += smax;
        for (int k = 0; k < c; k++)
            p->stats.slabs_empty -= lv[i * AS_PLAN_MAX_SLABS + k] != 0;
    }
    as__pool_run(pool, &(as__pool_loop){.n = ntiles, .chunk = 1,
                                        .body = layout_body, .arg = p});
    p->g_bytes = (size_t)p->nslots * per * p->real;
    return AS_OK;
}

/* Per-worker scratch for `workers` workers: the work space of the VFF,
 * a slab's form and the stack of halves, grown here; the staging buffer
 * (grown by its worker), emptied. */
static as_status plan_scratch(as_plan *p, const as_equation *eq,
                              int workers)
{
    size_t n3 = as__cube(p->deg);
    if (workers > p->nscr) {
        if (!as__grow((void **)&p->scr, &p->scr_cap,
                      (size_t)workers * sizeof *p->scr))
            return as__fail(AS_ERR_NOMEM, "out of memory");
        memset(p->scr + p->nscr, 0,
               (size_t)(workers - p->nscr) * sizeof *p->scr);
        p->nscr = workers;
    }
    for (int w = 0; w < workers; w++) {
        as__plan_scratch *s = &p->scr[w];
        if (!as__grow((void **)&s->vff_work, &s->vff_work_cap,
                      as_vff_work_size(eq) * sizeof(double)) ||
            !as__grow((void **)&s->gtmp, &s->gtmp_cap, n3 * sizeof(double)) ||
            !as__grow((void **)&s->halves, &s->halves_cap,
                      AS_PLAN_MAX_SLABS * n3 * sizeof(double)))
            return as__fail(AS_ERR_NOMEM, "out of memory for the slabs of "
                            "degree %d", p->deg);
        s->nstage = 0;
        s->fail_tile = -1;
    }
    return AS_OK;
}

typedef struct tiles_job {
    as_plan *p;
    const as_equation *eq;
    const as_frustum *fr;
} tiles_job;

/* Tiles begin..end-1 on worker w: their slabs into the tile's part of
 * slabw, tout[i] and the worker's stage. A failure is kept with its
 * message (this thread's) for the caller. */
static void tiles_body(void *arg, int w, size_t begin, size_t end)
{
    tiles_job *j = arg;
    as_plan *p = j->p;
    as__plan_scratch *s = &p->scr[w];
    size_t ntiles = (size_t)p->tx * p->ty;
    double *wa = p->slabw, *wb = wa + ntiles * AS_PLAN_MAX_SLABS,
           *lv = wb + ntiles * AS_PLAN_MAX_SLABS,
           *er = lv + ntiles * AS_PLAN_MAX_SLABS;
    for (size_t i = begin; i < end; i++) {
        as__plan_tile *to = &p->tout[i];
        *to = (as__plan_tile){.worker = w, .first = s->nstage};
        if (!p->tiles[i].active)
            continue;
        int live[AS_PLAN_MAX_SLABS];
        as_status st;
        size_t o = i * AS_PLAN_MAX_SLABS;
        to->count = tile_slabs(p, s, j->eq, j->fr, i, wa + o, wb + o, live,
                               er + o, to, &st);
        if (st != AS_OK) {
            to->count = 0;
            if (s->fail_tile < 0 || (size_t)s->fail_tile > i) {
                s->fail_tile = (long)i;
                s->fail = st;
                snprintf(s->msg, sizeof s->msg, "%s", as_error_message());
            }
            continue;
        }
        for (int k = 0; k < to->count; k++)
            lv[o + k] = live[k];
    }
}

/* Multiply-adds of the tiles' slabs below which they are computed on the
 * caller's thread alone: waking the pool costs more than it saves
 * (docs/DESIGN.md, "The CPU side on all cores"). */
#define PLAN_PARALLEL_WORK 2e5

/* Every active tile's slabs, fitted to the octree's cells, each with its
 * own VFF interpolated from f in double, with the same number of
 * slots per tile (the most any tile needed; the rest marked empty).
 * Tiles are independent, so they go to the pool's workers; the layout
 * takes them in tile order, whichever worker made them, and converts
 * them to the plan's precision. */
static as_status compute_tiles(as_plan *p, const as_equation *eq,
                               const as_frustum *fr, as__pool *pool)
{
    int d = p->deg, n = d + 1;
    size_t ntiles = (size_t)p->tx * p->ty, nact = 0;
    size_t per = (size_t)n * n * as__plan_row_len(d);
    for (size_t i = 0; i < ntiles; i++)
        nact += p->tiles[i].active != 0;
    /* a slab: f at (d+1)^3 points, and three passes of (d+1)^4 */
    double work = (double)nact * p->slabs * as__cube(d) *
                  (eq->prog.nops + 3.0 * n);
    if (work < PLAN_PARALLEL_WORK)
        pool = NULL;
    as_status st = plan_scratch(p, eq, as__pool_threads(pool));
    if (st != AS_OK)
        return st;
    if (!as__grow((void **)&p->slabw, &p->slabw_cap,
                  ntiles * AS_PLAN_MAX_SLABS * 4 * sizeof(double)) ||
        !as__grow((void **)&p->tout, &p->tout_cap,
                  ntiles * sizeof *p->tout))
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu tiles of "
                        "degree %d", ntiles, d);
    (void)as_colloc_get(d); /* made here, not in the workers */
    tiles_job job = {p, eq, fr};
    as__pool_run(pool, &(as__pool_loop){.n = ntiles, .chunk = 1,
                                        .body = tiles_body, .arg = &job});
    /* the first failure in tile order, as the serial loop would stop */
    const as__plan_scratch *bad = NULL;
    for (int w = 0; w < as__pool_threads(pool); w++)
        if (p->scr[w].fail_tile >= 0 &&
            (!bad || p->scr[w].fail_tile < bad->fail_tile))
            bad = &p->scr[w];
    if (bad)
        return as__fail(bad->fail, "%s", bad->msg);
    int smax = 1;
    for (size_t i = 0; i < ntiles; i++) {
        smax = AS_MAX(smax, p->tout[i].count);
        p->stats.slabs_split += p->tout[i].split;
        p->stats.vff_max_coef = fmax(p->stats.vff_max_coef, p->tout[i].gmax);
        p->stats.vff_max_err = fmax(p->stats.vff_max_err, p->tout[i].err);
    }
    return lay_out_slots(p, smax, per, pool);
}

/* The precision for this frame: double where asked, else float; with
 * AUTO the renderer traces the pixels that float leaves uncertain again
 * in double. */
static as_precision choose_precision(const as_plan_opts *o)
{
    return o->precision == AS_PRECISION_DOUBLE ? AS_PRECISION_DOUBLE
                                               : AS_PRECISION_FLOAT;
}

static double get_real(const void *p, size_t i, size_t real)
{
    return real == 8 ? ((const double *)p)[i] : ((const float *)p)[i];
}

static void set_real(void *p, size_t i, size_t real, double v)
{
    if (real == 8)
        ((double *)p)[i] = v;
    else
        ((float *)p)[i] = (float)v;
}

/* One column of the tables in double: h[jk] = sum_i b_i g[i][jk] and hu
 * with db, g's n rows of m reals each. Row by row, so that the inner
 * loops run over contiguous reals (the sums in the order of the general
 * loop below, the same bits), four at a time in one vector (AVX2 where
 * the CPU has it): the Barth decic scene's column tables 147 -> 66 M
 * instructions with SSE2. */
AS_AVX2_CLONES static void columns_double(int m, int n,
                                          const double *restrict b,
                                          const double *restrict db,
                                          const double *restrict g,
                                          double *restrict h,
                                          double *restrict hu)
{
    assert(m % 4 == 0); /* rows of as__plan_row_len reals */
    for (int jk = 0; jk < m; jk += 4) {
        AS_V4(h + jk) = 0 + AS_V4_SPLAT(b[0]) * AS_V4(g + jk);
        AS_V4(hu + jk) = 0 + AS_V4_SPLAT(db[0]) * AS_V4(g + jk);
    }
    for (int i = 1; i < n; i++) {
        const double *gi = g + (size_t)i * m;
        as__v4d bi = AS_V4_SPLAT(b[i]), dbi = AS_V4_SPLAT(db[i]);
        for (int jk = 0; jk < m; jk += 4) {
            as__v4d gv = AS_V4(gi + jk);
            AS_V4(h + jk) += bi * gv;
            AS_V4(hu + jk) += dbi * gv;
        }
    }
}

/* The column tables of one slot on the CPU, what pass 1 computes on the
 * GPU: H[col][j][k] = sum_i g_ijk B_i(u_col) and HU with B_i'(u_col), in
 * double, from the slot's coefficients g as uploaded. */
static void column_tables(int d, const void *g, double width, int tw,
                          size_t real, void *h, void *hu)
{
    int n = d + 1, rl = as__plan_row_len(d);
    for (int col = 0; col < tw; col++) {
        double b[AS_MAX_DEGREE + 1], bl[AS_MAX_DEGREE + 1],
            db[AS_MAX_DEGREE + 1];
        double u = (col + 0.5) / width;
        as_bern_basis(d, u, b);
        as_bern_basis(d - 1, u, bl);
        for (int i = 0; i <= d; i++)
            db[i] = d * ((i > 0 ? bl[i - 1] : 0) - (i < d ? bl[i] : 0));
        if (real == sizeof(double)) {
            columns_double(n * rl, n, b, db, g,
                           (double *)h + (size_t)col * n * rl,
                           (double *)hu + (size_t)col * n * rl);
            continue;
        }
        for (int jk = 0; jk < n * rl; jk++) {
            double sh = 0, su = 0;
            for (int i = 0; i < n; i++) {
                double gv = get_real(g, (size_t)i * n * rl + jk, real);
                sh += b[i] * gv;
                su += db[i] * gv;
            }
            size_t o = (size_t)col * n * rl + jk;
            set_real(h, o, real, sh);
            set_real(hu, o, real, su);
        }
    }
}

/* Slots begin..end-1 of the plan's column tables (cpu_columns). */
static void columns_body(void *arg, int worker, size_t begin, size_t end)
{
    as_plan *p = arg;
    int n = p->deg + 1, rl = as__plan_row_len(p->deg);
    size_t per_slot = (size_t)n * n * rl, per_cols = (size_t)p->tw * n * rl;
    char *h = p->h, *hu = h + p->h_bytes;
    (void)worker;
    for (size_t s = begin; s < end; s++) {
        const float *sl = p->slots + AS_PLAN_SLOT_FLOATS * s;
        if (sl[4] >= AS_SLAB_EMPTY_W0) {
            /* an empty slot's g is zero (fill_slot), and so are its
             * tables: no need to sum them (the decic's frame has 48 of
             * 100) */
            memset(h + s * per_cols * p->real, 0, per_cols * p->real);
            memset(hu + s * per_cols * p->real, 0, per_cols * p->real);
            continue;
        }
        column_tables(p->deg, (char *)p->g + s * per_slot * p->real,
                      sl[1] - sl[0], p->tw, p->real,
                      h + s * per_cols * p->real, hu + s * per_cols * p->real);
    }
}

/* With AS_COEFFS_COLUMNS_CPU: every slot's column tables, into p->h (H,
 * then HU, h_bytes each), on the pool's threads. */
static as_status cpu_columns(as_plan *p, as__pool *pool)
{
    if (!as__grow(&p->h, &p->h_cap, 2 * p->h_bytes))
        return as__fail(AS_ERR_NOMEM, "out of memory for column tables");
    as__pool_run(pool, &(as__pool_loop){.n = (size_t)p->nslots, .chunk = 1,
                                        .body = columns_body, .arg = p});
    return AS_OK;
}

as_status as__plan_frame(as_plan *p, const as_equation *eq,
                         const as_frustum *fr, const as_clip *clip_in,
                         const as_plan_opts *opts)
{
    as_plan_opts o = opts ? *opts : (as_plan_opts){0};
    memset(&p->stats, 0, sizeof p->stats);
    p->nslots = 0;
    p->g_bytes = p->h_bytes = 0;
    p->deg = as_equation_degree(eq);
    if (as_equation_is_zero(eq))
        return as__fail(AS_ERR_ARG, "the equation is identically zero "
                        "(every point is on it)");
    /* a nonzero constant has nothing to hit: plan degree 1, no tile */
    as_frustum frc = *fr;
    if (p->deg == 0)
        p->deg = 1, frc.empty = 1;
    p->coeffs = o.coeffs;
    as_clip clip;
    as_clip_resolve(clip_in, &clip);
    as_status st = plan_layout(p, &frc, &o);
    if (st != AS_OK)
        return st;
    as__tiles_fit(&frc, &clip, p->tx, p->ty, p->tiles);
    p->precision = choose_precision(&o);
    p->skip_float_splits =
        o.skip_float_splits && p->precision == AS_PRECISION_DOUBLE;
    p->stats.precision = p->precision;
    p->real = p->precision == AS_PRECISION_DOUBLE ? 8 : 4;
    if ((st = fit_to_octree(p, eq, &frc, &clip, o.whole_depth, o.draft,
                            o.max_levels, o.pool)) != AS_OK ||
        (st = compute_tiles(p, eq, &frc, o.pool)) != AS_OK)
        return st;
    p->h_bytes = (size_t)AS_MAX(p->nslots, 1) * p->tw * (p->deg + 1) *
                 as__plan_row_len(p->deg) * p->real;
    if (o.coeffs == AS_COEFFS_COLUMNS_CPU &&
        (st = cpu_columns(p, o.pool)) != AS_OK)
        return st;
    p->stats.tiles_total = p->tx * p->ty;
    p->stats.tiles_active = p->nslots / p->slabs;
    p->stats.slabs = p->slabs;
    return AS_OK;
}

/* ---- tile and slab counts ---- */

/* Screen tiles per side and depth slabs per tile, by degree. Depth slabs
 * do more for float32 precision per VFF than screen tiles: the range of f
 * along a ray is what costs digits (docs/DESIGN.md, "Tiles and slabs"). */
int as__tiles_for_degree(int d)
{
    if (d <= 4)
        return 2;
    if (d <= 12)
        return 4;
    return 8;
}

/* Tiles per side for a frame of width x height: up to degree 12 also
 * enough for tiles of at most AS_TILE_PIXELS pixels a side, at most 16.
 * Each tile's depth range is fitted to the octree cells its pyramid sees,
 * so smaller tiles narrow the range of f along their rays: fewer
 * uncertain pixels, and inactive tiles' pixel blocks left undrawn. Above
 * degree 12 a tile's slabs cost more set-up than they save
 * (docs/DESIGN.md, "Tiles and depth slabs"). */
int as__tiles_for_frame(int d, int width, int height)
{
    int k = as__tiles_for_degree(d);
    if (d > 12)
        return k;
    int side = AS_MAX(width, height);
    return AS_MAX(k, AS_MIN(16, (side + AS_TILE_PIXELS - 1) / AS_TILE_PIXELS));
}

int as__slabs_for_degree(int d)
{
    if (d <= 8)
        return 1;
    if (d <= 16)
        return 2;
    return 4;
}

/* The octree's levels: at low degree float is right over the whole clip
 * region, so the octree only narrows the depth ranges and, through the
 * kept cells' image rectangles, the pixel blocks the ray pass draws; a
 * few levels still drop tiles that see no surface. At degree 5 and 6 one
 * level more than elsewhere: the ray pass draws a third fewer pixels and
 * the Barth sextic's warm frame costs about a quarter less, for about
 * 20 ms of one thread more on the first frame (the octree is kept across
 * frames, and built by subdivision up to degree 6; docs/DESIGN.md, "The
 * ray pass on llvmpipe", "The peer scenes' frame"; octree_levels adds
 * levels at low degree on big images). From degree 7 the full
 * depth: with 4 levels the Chmutov surface of degree 8 in the default
 * sphere had 7 hits behind the first sheet instead of 4 (docs/DESIGN.md,
 * "Object-space bounds"). */
int as__octree_levels_for_degree(int d)
{
    if (d <= 2)
        return 2;
    if (d <= 4)
        return 3;
    if (d <= 6)
        return AS_OCTREE_LEVELS + 1;
    return AS_OCTREE_LEVELS;
}

/* ---- the pixel blocks a frame's rays may hit the surface in ---- */

/* Widening of a block's w range beyond its cells' (their corners' depths
 * rounded). */
#define BLOCK_W_MARGIN 1e-9

/* Whether block (i, j) of side `side` meets an active tile of the plan. */
static int block_in_tiles(const as_plan *pl, int side, int i, int j)
{
    int tx0 = i * side / pl->tw, ty0 = j * side / pl->th;
    int tx1 = AS_MIN(((i + 1) * side - 1) / pl->tw, pl->tx - 1);
    int ty1 = AS_MIN(((j + 1) * side - 1) / pl->th, pl->ty - 1);
    for (int ty = ty0; ty <= ty1; ty++)
        for (int tx = tx0; tx <= tx1; tx++)
            if (pl->tile_slot[(size_t)ty * pl->tx + tx] >= 0)
                return 1;
    return 0;
}

void as__plan_blocks(const as_plan *pl, const as_octree *o, int side,
                     int bx, int by, unsigned char *out, double *wr)
{
    size_t nb = (size_t)bx * by;
    memset(out, !o, nb);
    for (size_t b = 0; wr && b < nb; b++) {
        wr[2 * b] = o ? INFINITY : -INFINITY;
        wr[2 * b + 1] = o ? -INFINITY : INFINITY;
    }
    for (int c = 0; o && c < o->ncells; c++) {
        const double *rect = pl->foot + 6 * (size_t)c;
        /* fmax/fmin also map an unbounded (or NaN) side to the image's */
        double x0 = fmax(floor((rect[0] - 1) / side), 0);
        double x1 = fmin(floor((rect[1] + 1) / side), bx - 1);
        double y0 = fmax(floor((rect[2] - 1) / side), 0);
        double y1 = fmin(floor((rect[3] + 1) / side), by - 1);
        for (int j = (int)y0; j <= y1; j++)
            for (int i = (int)x0; i <= x1; i++) {
                size_t b = (size_t)j * bx + i;
                out[b] = 1;
                if (wr) {
                    wr[2 * b] = fmin(wr[2 * b], rect[4] - BLOCK_W_MARGIN);
                    wr[2 * b + 1] =
                        fmax(wr[2 * b + 1], rect[5] + BLOCK_W_MARGIN);
                }
            }
    }
    for (int j = 0; j < by; j++)
        for (int i = 0; i < bx; i++)
            if (out[(size_t)j * bx + i] && !block_in_tiles(pl, side, i, j))
                out[(size_t)j * bx + i] = 0;
}
