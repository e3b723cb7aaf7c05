/*
 * Frame planning (src/plan.c) without GL: the tiles and slabs of a frame
 * against the double CPU reference renderer, empty slabs against their
 * coefficients, the float conversion against the double plan, the column
 * tables against as_vff_ray, the precision decision with its slab
 * splitting, and the uncertain pixels traced again against the reference.
 */
#include "util.h"

#include "internal.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 96
#define H 80

static void plan_scene(const as_scene *s, int w, int h,
                       const as_plan_opts *o, as_frustum *fr, as_plan *p)
{
    TU_OK(as_frustum_fit(&s->camera, &s->clip, w, h, fr));
    as__plan_init(p);
    TU_OK(as__plan_frame(p, s->eq, fr, &s->clip, o));
}

/* Slot s's coefficients (double plan) without the row padding: the
 * (d+1)^3 layout of as_vff_compute. */
static void slot_vff(const as_plan *p, int s, double *g)
{
    int n = p->deg + 1, rl = as__plan_row_len(p->deg);
    const double *src = (const double *)p->g + (size_t)s * n * n * rl;
    for (int ij = 0; ij < n * n; ij++)
        memcpy(g + (size_t)ij * n, src + (size_t)ij * rl, n * sizeof *g);
}

/* First hit w of pixel (px, py) through the plan's slabs, clipped to the
 * pixel ray's clip interval, or -1. */
static double plan_first_hit(const as_plan *p, const as_frustum *fr,
                             const as_clip *clip, int px, int py, double *g)
{
    int d = p->deg;
    const as_tile *t = &p->tiles[(py / p->th) * p->tx + px / p->tw];
    int first = p->tile_slot[(py / p->th) * p->tx + px / p->tw];
    if (first < 0)
        return -1;
    double nn[3], ff[3], a, b;
    as_frustum_ray(fr, px, py, nn, ff);
    if (!as_clip_interval(clip, nn, ff, &a, &b))
        return -1;
    double u = (px - t->pa) / (t->pb - t->pa), v = (py - t->qa) / (t->qb - t->qa);
    for (int s = first; s < first + p->slabs; s++) {
        const float *sl = p->slots + AS_PLAN_SLOT_FLOATS * s;
        if (sl[4] >= AS_SLAB_EMPTY_W0)
            continue;
        double span = sl[5] - sl[4];
        double ta = fmax(0, (a - sl[4]) / span), tb = fmin(1, (b - sl[4]) / span);
        if (!(tb > ta))
            continue;
        double c[AS_MAX_DEGREE + 1], r[AS_MAX_DEGREE + 1], x;
        slot_vff(p, s, g);
        as_vff_ray(d, g, u, v, c);
        as_bern_restrict(d, c, ta, tb, r);
        if (as_root_first(d, r, NULL, &x, NULL) == AS_ROOT_FOUND)
            return sl[4] + (ta + x * (tb - ta)) * span;
    }
    return -1;
}

/* Every pixel's first hit through plan p (double) of scene s agrees
 * with the direct reference renderer, which shares no tile or slab
 * code. */
static void plan_hits_agree(const char *name, const as_scene *s,
                            const as_plan *p, const as_frustum *fr)
{
    float *ref = malloc(W * H * sizeof *ref);
    double *g = malloc((AS_MAX_DEGREE + 1) * (AS_MAX_DEGREE + 1) *
                       (AS_MAX_DEGREE + 1) * sizeof *g);
    assert_non_null(ref);
    assert_non_null(g);
    TU_OK(as_reference_render(s, W, H, NULL, ref, NULL, NULL));
    as_clip clip;
    as_clip_resolve(&s->clip, &clip);
    int hitmiss = 0, far = 0, hits = 0;
    for (int q = 0; q < H; q++)
        for (int px = 0; px < W; px++) {
            double w = plan_first_hit(p, fr, &clip, px, q, g);
            double rw = ref[q * W + px];
            hits += rw >= 0;
            if ((w >= 0) != (rw >= 0))
                hitmiss++;
            else if (w >= 0 && fabs(w - rw) > 1e-5)
                far++;
        }
    printf("    %s, %d slab(s): %d hits, %d hit/miss and %d depth "
           "disagreements\n", name, p->slabs, hits, hitmiss, far);
    assert_true(hits > W * H / 10);
    assert_true(hitmiss <= W * H / 1000); /* grazing rays only */
    assert_true(far <= W * H / 1000);
    free(g);
    free(ref);
}

static void agree_with_reference(const char *file, int slabs)
{
    as_scene s;
    tu_load_surface(&s, file);
    as_frustum fr;
    as_plan p;
    as_plan_opts o = {.precision = AS_PRECISION_DOUBLE, .slabs = slabs};
    plan_scene(&s, W, H, &o, &fr, &p);
    plan_hits_agree(file, &s, &p, &fr);
    as__plan_free(&p);
    as_scene_free(&s);
}

static void test_slabs_match_reference(void **state)
{
    (void)state;
    agree_with_reference("sphere.surf", 0);
    agree_with_reference("torus.surf", 3);
    agree_with_reference("clebsch.surf", 0);
    agree_with_reference("chmutov8.surf", 2); /* a box clip region */
}

/* Draft frames (as_render_opts.draft): a frame that needs a new octree
 * (here a new parameter value) builds a coarse one, at most
 * AS_OCTREE_DRAFT_LEVELS levels, whose slabs still find every first hit
 * the reference renderer finds; a kept octree of the same equation, full
 * or coarse, serves a draft frame as it is, and a full frame after a
 * draft one builds the full octree. Below degree 5 drafts change
 * nothing. */
static void test_draft_octree(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "endrass8.surf");
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, W, H, &fr));
    as_plan p;
    as__plan_init(&p);
    as_plan_opts full = {.precision = AS_PRECISION_DOUBLE}, draft = full;
    draft.draft = 1;
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &full));
    int full_level = p.oct.level, full_cells = p.oct.ncells;
    uint64_t full_key = p.oct_key;
    assert_true(full_level > AS_OCTREE_DRAFT_LEVELS);
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &draft));
    assert_int_equal(p.oct.level, full_level); /* kept: no new octree */
    assert_true(p.oct_key == full_key);
    TU_OK(as_scene_set_param(&s, "a", 1.1));
    TU_OK(as_scene_compile(&s));
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &draft));
    assert_true(p.oct.level <= AS_OCTREE_DRAFT_LEVELS);
    assert_true(p.oct.ncells < full_cells / 4);
    uint64_t draft_key = p.oct_key;
    plan_hits_agree("endrass8.surf, a = 1.1, draft", &s, &p, &fr);
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &draft));
    assert_true(p.oct_key == draft_key); /* the coarse one kept */
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &full));
    assert_true(p.oct.level > AS_OCTREE_DRAFT_LEVELS);
    assert_true(p.oct_key != draft_key);
    plan_hits_agree("endrass8.surf, a = 1.1", &s, &p, &fr);
    as__plan_free(&p);
    as_scene_free(&s);
    /* below degree 5 a draft builds the octree a full frame would */
    tu_load_surface(&s, "kummer.surf");
    TU_OK(as_frustum_fit(&s.camera, &s.clip, 4 * W, 4 * H, &fr));
    as_plan q;
    as__plan_init(&p);
    as__plan_init(&q);
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &draft));
    TU_OK(as__plan_frame(&q, s.eq, &fr, &s.clip, &full));
    assert_true(q.oct.level > AS_OCTREE_DRAFT_LEVELS); /* by the size */
    assert_true(p.oct_key == q.oct_key);
    assert_int_equal(p.oct.ncells, q.oct.ncells);
    as__plan_free(&p);
    as__plan_free(&q);
    as_scene_free(&s);
}

/* The layout: tiles cover the image, at most 64 a side and at least 4
 * pixels wide (tiles past the image's edge stay inactive); tile_slot
 * numbers the active tiles' slabs in order. */
static void test_layout(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "torus.surf");
    as_frustum fr;
    as_plan p;
    as_plan_opts o = {.tiles = 100, .slabs = 40};
    plan_scene(&s, 300, 21, &o, &fr, &p);
    assert_int_equal(p.tx, 64);
    assert_int_equal(p.ty, 5);
    /* up to 16 slabs asked for, fitted to the octree's occupied depths */
    assert_true(p.slabs >= 1 && p.slabs <= 16);
    assert_true(p.tx * p.tw >= 300 && p.tw >= 300 / p.tx);
    assert_true(p.ty * p.th >= 21 && p.th >= 4);
    int next = 0, active = 0;
    for (int i = 0; i < p.tx * p.ty; i++) {
        if (!p.tiles[i].active) {
            assert_int_equal(p.tile_slot[i], -1);
            continue;
        }
        assert_int_equal(p.tile_slot[i], next);
        next += p.slabs;
        active++;
    }
    assert_int_equal(p.nslots, next);
    assert_int_equal(p.stats.tiles_active, active);
    assert_int_equal(p.stats.tiles_total, p.tx * p.ty);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* A slab marked empty has coefficients of one sign (so no zero); the count
 * is in the statistics; live slabs have w ranges inside [0, 1]. */
static void test_empty_slabs(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "chmutov16.surf");
    as_frustum fr;
    as_plan p;
    as_plan_opts o = {.precision = AS_PRECISION_DOUBLE, .slabs = 8};
    plan_scene(&s, 64, 64, &o, &fr, &p);
    int n = p.deg + 1, rl = as__plan_row_len(p.deg), empty = 0;
    for (int sl = 0; sl < p.nslots; sl++) {
        const float *f = p.slots + AS_PLAN_SLOT_FLOATS * sl;
        const double *g = (const double *)p.g + (size_t)sl * n * n * rl;
        double lo = INFINITY, hi = -INFINITY;
        for (int ij = 0; ij < n * n; ij++)
            for (int k = 0; k < n; k++) {
                lo = fmin(lo, g[ij * rl + k]);
                hi = fmax(hi, g[ij * rl + k]);
            }
        if (f[4] == AS_SLAB_EMPTY_W0) {
            /* one sign (shown empty), or no coefficients at all (a tile's
             * unused slots, or depths no octree cell reaches) */
            empty++;
            assert_true(lo > 0 || hi < 0 || (lo == 0 && hi == 0));
        } else {
            TU_CLOSE(fmax(fabs(lo), fabs(hi)), 1, 1e-15, 1); /* scaled */
            assert_true(f[4] >= 0 && f[5] <= 1 && f[4] < f[5]);
        }
    }
    printf("    %d of %d slabs empty\n", empty, p.nslots);
    assert_true(empty > 0);
    assert_int_equal(p.stats.slabs_empty, empty);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* Forced float: the same coefficients as the double plan, rounded. */
static void test_float_conversion(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "barth6.surf");
    as_frustum fr;
    as_plan pd, pf;
    as_plan_opts o = {.precision = AS_PRECISION_DOUBLE};
    plan_scene(&s, W, H, &o, &fr, &pd);
    o.precision = AS_PRECISION_FLOAT;
    plan_scene(&s, W, H, &o, &fr, &pf);
    assert_int_equal(pd.real, 8);
    assert_int_equal(pf.real, 4);
    assert_int_equal(pf.precision, AS_PRECISION_FLOAT);
    assert_true(pd.nslots > 0 && pf.nslots == pd.nslots);
    assert_int_equal(2 * pf.g_bytes, pd.g_bytes);
    const double *d = pd.g;
    const float *f = pf.g;
    for (size_t i = 0; i < pd.g_bytes / sizeof(double); i++)
        assert_true(f[i] == (float)d[i]);
    as__plan_free(&pd);
    as__plan_free(&pf);
    as_scene_free(&s);
}

/* The CPU column tables: contracting H over j gives as_vff_ray's ray
 * coefficients at the column's u; HU is their u derivative. */
static void test_column_tables(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "kummer.surf");
    as_frustum fr;
    as_plan p;
    as_plan_opts o = {.precision = AS_PRECISION_DOUBLE,
                      .coeffs = AS_COEFFS_COLUMNS_CPU};
    plan_scene(&s, 40, 40, &o, &fr, &p);
    int d = p.deg, n = d + 1, rl = as__plan_row_len(d);
    assert_true(p.nslots > 0);
    size_t per_cols = (size_t)p.tw * n * rl;
    assert_int_equal(p.h_bytes, p.nslots * per_cols * sizeof(double));
    const double *h = p.h, *hu = h + p.nslots * per_cols;
    double g[(AS_MAX_DEGREE + 1) * (AS_MAX_DEGREE + 1) * (AS_MAX_DEGREE + 1)];
    double v = 0.3, bv[AS_MAX_DEGREE + 1];
    as_bern_basis(d, v, bv);
    for (int sl = 0; sl < p.nslots; sl++) {
        const float *f = p.slots + AS_PLAN_SLOT_FLOATS * sl;
        slot_vff(&p, sl, g);
        for (int col = 0; col < p.tw; col++) {
            double u = (col + 0.5) / (f[1] - f[0]), e = 1e-6;
            double c[AS_MAX_DEGREE + 1], cp[AS_MAX_DEGREE + 1],
                cm[AS_MAX_DEGREE + 1];
            as_vff_ray(d, g, u, v, c);
            as_vff_ray(d, g, u + e, v, cp);
            as_vff_ray(d, g, u - e, v, cm);
            for (int k = 0; k < n; k++) {
                double sh = 0, su = 0;
                for (int j = 0; j < n; j++) {
                    size_t at = (size_t)sl * per_cols +
                                ((size_t)col * n + j) * rl + k;
                    sh += bv[j] * h[at];
                    su += bv[j] * hu[at];
                }
                TU_CLOSE(sh, c[k], 1e-12, 1);
                TU_CLOSE(su, (cp[k] - cm[k]) / (2 * e), 1e-6, 1);
            }
        }
    }
    as__plan_free(&p);
    as_scene_free(&s);
}

/* The Chmutov surface of degree 16 in the default clip sphere (radius 2)
 * instead of its own box, as a user's own equation is drawn. */
static void load_default_clip(as_scene *s)
{
    tu_load_surface(s, "chmutov16.surf");
    memset(&s->clip, 0, sizeof s->clip);
}

/* The precision decision: AUTO plans float (test_gl checks the pictures,
 * with the uncertain pixels traced again); where float would leave rays
 * in doubt (the Chmutov surface of degree 16 in the default sphere, asked
 * for one slab) slabs are split again. */
/* That surface planned with one slab asked for. */
static void plan_default_clip(as_scene *s, as_precision prec, as_frustum *fr,
                              as_plan *p)
{
    load_default_clip(s);
    as_plan_opts o = {.precision = prec, .slabs = 1};
    plan_scene(s, W, H, &o, fr, p);
}

static void test_precision_and_splitting(void **state)
{
    (void)state;
    as_scene s;
    as_frustum fr;
    as_plan p;
    plan_default_clip(&s, AS_PRECISION_AUTO, &fr, &p);
    printf("    one slab asked: %d split, %d slots per tile\n",
           p.stats.slabs_split, p.slabs);
    assert_true(p.stats.slabs_split > 0);
    assert_true(p.slabs > 1);
    assert_int_equal(p.precision, AS_PRECISION_FLOAT);
    assert_int_equal(p.real, 4);
    as__plan_free(&p);
    as_plan_opts o = {.precision = AS_PRECISION_DOUBLE, .slabs = 1};
    plan_scene(&s, W, H, &o, &fr, &p);
    assert_int_equal(p.precision, AS_PRECISION_DOUBLE);
    assert_int_equal(p.real, 8);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* The largest error field of p's slots (float 8 of each; 9-11 zero). */
static double largest_slot_error(const as_plan *p)
{
    double m = 0;
    for (int sl = 0; sl < p->nslots; sl++) {
        const float *f = p->slots + AS_PLAN_SLOT_FLOATS * sl;
        assert_true(f[8] >= 0);
        assert_true(f[9] == 0 && f[10] == 0 && f[11] == 0);
        m = fmax(m, f[8]);
    }
    return m;
}

/* Each slot carries the error its rays have beyond their rounding: in
 * double twice the largest interpolation error estimate, rounded up (the
 * plan's statistics have the largest), which at degree 16 in the default
 * sphere is far above double's rounding bound; in float none. */
static void test_slot_errors(void **state)
{
    (void)state;
    as_scene s;
    as_frustum fr;
    as_plan p;
    plan_default_clip(&s, AS_PRECISION_DOUBLE, &fr, &p);
    double e = p.stats.vff_max_err, m = largest_slot_error(&p);
    printf("    double: largest estimate %.3g, largest slot error %.3g\n", e,
           m);
    assert_true(e > 8.0 * (p.deg + 1) * DBL_EPSILON);
    assert_true(m >= 2 * e && m <= 2 * e * (1 + 1e-5));
    as__plan_free(&p);
    as_scene_free(&s);
    plan_default_clip(&s, AS_PRECISION_AUTO, &fr, &p);
    assert_true(p.stats.vff_max_err > 0);
    assert_true(largest_slot_error(&p) == 0);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* A split slab's halves by subdivision in double (what the plan uses
 * while the carried-over error estimate is small) against the halves
 * interpolated from f directly: the same polynomial on a grid of 512
 * points (the coefficients themselves may differ far more: at degree 16
 * the Bernstein coefficients are ill-conditioned in the values) and size,
 * and a half found empty has one sign of f, for every active tile of the
 * Chmutov surface of degree 16 in the default sphere (where the plan
 * splits). */
static void test_split_halves(void **state)
{
    (void)state;
    as_scene s;
    as_frustum fr;
    as_plan p;
    plan_default_clip(&s, AS_PRECISION_DOUBLE, &fr, &p);
    int d = p.deg, n = d + 1, checked = 0, dead = 0;
    size_t n3 = (size_t)n * n * n;
    double *work = malloc(as_vff_work_size(s.eq) * sizeof *work);
    double *g = malloc(4 * n3 * sizeof *g), *h = g + n3, *ih = h + n3,
           *g2 = ih + n3;
    assert_non_null(work);
    assert_non_null(g);
    for (int ti = 0; ti < p.tx * p.ty; ti++) {
        const as_tile *t = &p.tiles[ti];
        if (!t->active)
            continue;
        as_trilinear L;
        as_slab_est e, eh, ei;
        as__slab_map(&fr, t, t->w0, t->w1, &L);
        TU_OK(as__slab_vff(s.eq, &L, work, g, &e));
        for (int back = 0; back < 2; back++) {
            double mid = 0.5 * (t->w0 + t->w1);
            memcpy(g2, g, n3 * sizeof *g);
            as__slab_half(d, g2, &e, back, back ? h : g2, &eh);
            as__slab_map(&fr, t, back ? mid : t->w0, back ? t->w1 : mid, &L);
            TU_OK(as__slab_vff(s.eq, &L, work, ih, &ei));
            const double *sub = back ? h : g2;
            double diff = 0;
            int sign_kept = 1; /* of a dead half: f's sign on the grid */
            for (int r = 0; r < 64; r++) {
                double u = (r % 8 + 0.37) / 8, v = (r / 8 + 0.71) / 8;
                double c1[AS_MAX_DEGREE + 1], c2[AS_MAX_DEGREE + 1];
                as_vff_ray(d, sub, u, v, c1);
                as_vff_ray(d, ih, u, v, c2);
                for (int k = 0; k < 8; k++) {
                    double w = (k + 0.5 * (r & 1) + 0.2) / 8.5;
                    double fw = as_bern_eval(d, c2, w);
                    diff = fmax(diff, fabs(as_bern_eval(d, c1, w) - fw));
                    sign_kept &= (fw > 0) == (sub[0] > 0);
                }
            }
            assert_true(diff < 1e-9);
            TU_CLOSE(eh.gmax, ei.gmax, 1e-9, ei.gmax);
            assert_true(eh.live || sign_kept);
            dead += !eh.live;
            assert_true(eh.err >= e.err); /* never claims more digits */
            assert_true(eh.err < 0.01 * AS_FLOAT_POLY_ERR(d));
            checked++;
        }
    }
    printf("    %d halves checked, %d without the surface\n", checked, dead);
    assert_true(checked >= 8);
    free(g);
    free(work);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* The Chmutov surface of degree 16 in the default clip sphere, planned
 * at W x H, with its clip region and style resolved for the re-trace. */
static void retrace_setup(as_scene *s, as_frustum *fr, as_plan *p,
                          as_clip *clip, as_style *style)
{
    load_default_clip(s);
    plan_scene(s, W, H, NULL, fr, p);
    as_clip_resolve(&s->clip, clip);
    as_style_resolve(&s->style, style);
}

/* Every pixel traced again in double from f (what the uncertain ones
 * get) agrees with the direct reference renderer, here the Chmutov
 * surface of degree 16 in the default clip sphere. */
static void test_retrace_matches_reference(void **state)
{
    (void)state;
    as_scene s;
    as_frustum fr;
    as_plan p;
    as_clip clip;
    as_style style;
    retrace_setup(&s, &fr, &p, &clip, &style);
    uint32_t *pix = malloc(W * H * 5 * sizeof *pix), *patch = pix + W * H;
    float *ref = malloc(W * H * sizeof *ref);
    assert_non_null(pix);
    assert_non_null(ref);
    for (int i = 0; i < W * H; i++)
        pix[i] = (uint32_t)(i % W) | (uint32_t)(i / W) << 16;
    size_t balled;
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, NULL, W * H,
                             pix, patch, &balled));
    TU_OK(as_reference_render(&s, W, H, NULL, ref, NULL, NULL));
    int hits = 0, hitmiss = 0, far = 0;
    for (int i = 0; i < W * H; i++) {
        float w;
        memcpy(&w, &patch[4 * i + 1], sizeof w);
        assert_int_equal(patch[4 * i], pix[i]);
        hits += ref[i] >= 0;
        if ((w >= 0) != (ref[i] >= 0))
            hitmiss++;
        else if (w >= 0 && fabsf(w - ref[i]) > 1e-5f)
            far++; /* both in double: only ill-conditioned nodes differ */
    }
    printf("    %d hits, %d hit/miss and %d depth disagreements\n", hits,
           hitmiss, far);
    assert_true(hits > W * H / 10);
    assert_true(hitmiss <= W * H / 2000);
    assert_true(far <= W * H / 2000);
    free(pix);
    free(ref);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* The slot of pixel i's tile whose slab holds depth w, as the ray pass
 * counts them (empty slots too), or -1. */
static int slab_of(const as_plan *p, int i, float w)
{
    int first = p->tile_slot[(i / W / p->th) * p->tx + i % W / p->tw];
    for (int k = 0; k < p->slabs && first >= 0; k++) {
        const float *sl = p->slots + AS_PLAN_SLOT_FLOATS * (first + k);
        if (sl[4] < AS_SLAB_EMPTY_W0 && w >= sl[4] && w <= sl[5])
            return k;
    }
    return -1;
}

/* The uncertain list's slab field (the ray pass's first slab in doubt):
 * the re-trace from the slab that holds a pixel's first hit gives the
 * same patch as from the front, bit for bit, and the patch names the
 * pixel alone; from the slab behind it, never that hit (so the field is
 * honoured). */
static void test_retrace_from_slab(void **state)
{
    (void)state;
    enum { N0 = W * H };
    as_plan p;
    as_scene s;
    as_frustum fr;
    as_style style;
    as_clip clip;
    retrace_setup(&s, &fr, &p, &clip, &style);
    assert_true(p.slabs >= 2);
    uint32_t *pix = malloc(N0 * 15 * sizeof *pix), *front = pix + N0;
    uint32_t *from = front + 4 * N0, *list = from + 4 * N0;
    uint32_t *behind = list + N0, *pix2 = behind + N0;
    assert_non_null(pix);
    for (int i = 0; i < N0; i++)
        pix[i] = (uint32_t)(i % W) | (uint32_t)(i / W) << 16;
    size_t balled;
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, NULL, N0, pix,
                             front, &balled));
    int n = 0, nb = 0;
    for (int i = 0; i < N0; i++) {
        float w;
        memcpy(&w, &front[4 * i + 1], sizeof w);
        int k = w >= 0 ? slab_of(&p, i, w) : -1;
        if (k < 1)
            continue; /* a miss, or a hit in the front slab */
        uint32_t f = (uint32_t)k;
        list[n] = pix[i] | (f & 3u) << 14 | (f >> 2) << 30;
        pix2[n++] = (uint32_t)i;
        if (k + 1 < p.slabs)
            behind[nb++] = pix[i] | ((f + 1) & 3u) << 14 | ((f + 1) >> 2) << 30;
    }
    printf("    %d hits behind the front slab\n", n);
    assert_true(n > 50 && nb > 20);
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, NULL, (size_t)n,
                             list, from, &balled));
    for (int j = 0; j < n; j++)
        assert_memory_equal(&from[4 * j], &front[4 * pix2[j]],
                            4 * sizeof *from);
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, NULL, (size_t)nb,
                             behind, from, &balled));
    for (int j = 0; j < nb; j++) {
        float w, w0;
        uint32_t i = from[4 * j] & 0xffffu, q = from[4 * j] >> 16;
        memcpy(&w, &from[4 * j + 1], sizeof w);
        memcpy(&w0, &front[4 * (q * W + i) + 1], sizeof w0);
        assert_true(i < W && q < H);
        assert_true(w != w0);
    }
    free(pix);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* B_0..B_d at t in float, by the recurrence of de Casteljau (a float
 * basis as the shaders form it, with its own rounding). */
static void basis_f(int d, float t, float *b)
{
    float s = 1.0f - t;
    b[0] = 1.0f;
    for (int r = 1; r <= d; r++) {
        b[r] = t * b[r - 1];
        for (int i = r - 1; i > 0; i--)
            b[i] = s * b[i] + t * b[i - 1];
        b[0] *= s;
    }
}

/* c restricted to [a, b] in float: the left piece at b, then its right
 * piece at a / b, as glsl/roots.glsl's bern_restrict. */
static void restrict_f(int d, float *c, float a, float b)
{
    for (int r = 1; r <= d; r++) /* left at b: c[i] on [0, b] */
        for (int i = d; i >= r; i--)
            c[i] = (1.0f - b) * c[i - 1] + b * c[i];
    float t = a / b;
    for (int r = 1; r <= d; r++) /* right at t */
        for (int i = 0; i + r <= d; i++)
            c[i] = (1.0f - t) * c[i] + t * c[i + 1];
}

/* The ray pass's rounding bound per coefficient (glsl/trace.glsl,
 * coeff_err): a ray's polygon formed in float as the shaders form it (H
 * over i per column, then over j, then restricted to [ta, tb]) is within
 * POLY_ERR times the same restriction of M_k = sum_ij B_i B_j |g_ijk| of
 * the polygon computed in double from the same float coefficients, on
 * every coefficient of every sampled ray of every live slab (the Chmutov
 * surface of degree 16 in the default sphere); and that bound is smaller
 * than the one scalar bound (poly_err: M with max_k |g_ijk|) on most. */
static void test_coeff_err_bound(void **state)
{
    (void)state;
    as_scene s;
    load_default_clip(&s);
    as_frustum fr;
    as_plan p;
    plan_scene(&s, W, H, NULL, &fr, &p);
    assert_int_equal(p.real, sizeof(float));
    int d = p.deg, n = d + 1, rl = as__plan_row_len(d);
    double worst = 0;
    long coeffs = 0, sharper = 0;
    for (int sl = 0; sl < p.nslots; sl++) {
        const float *slot = p.slots + AS_PLAN_SLOT_FLOATS * sl;
        if (slot[4] >= AS_SLAB_EMPTY_W0)
            continue;
        const float *g = (const float *)p.g + (size_t)sl * n * n * rl;
        for (int ray = 0; ray < 6; ray++) {
            float u = (float)((ray * 7 % p.tw + 0.5) / (slot[1] - slot[0]));
            float v = (float)((ray * 5 % p.th + 0.5) / (slot[3] - slot[2]));
            float ta = 0.05f * (float)ray, tb = 1.0f - 0.07f * (float)ray;
            float bu[AS_MAX_DEGREE + 1], bv[AS_MAX_DEGREE + 1];
            float cf[AS_MAX_DEGREE + 1] = {0};
            double c[AS_MAX_DEGREE + 1] = {0}, m[AS_MAX_DEGREE + 1] = {0};
            double mscalar = 0, bud[AS_MAX_DEGREE + 1], bvd[AS_MAX_DEGREE + 1];
            basis_f(d, u, bu);
            basis_f(d, v, bv);
            as_bern_basis(d, u, bud);
            as_bern_basis(d, v, bvd);
            for (int j = 0; j < n; j++) {
                float h[AS_MAX_DEGREE + 1] = {0};
                for (int i = 0; i < n; i++) {
                    const float *row = g + (size_t)(i * n + j) * rl;
                    double w = bud[i] * bvd[j], mij = 0;
                    for (int k = 0; k < n; k++) {
                        h[k] += bu[i] * row[k];
                        c[k] += w * row[k];
                        m[k] += w * fabs(row[k]);
                        mij = fmax(mij, fabs(row[k]));
                    }
                    mscalar += w * mij;
                }
                for (int k = 0; k < n; k++)
                    cf[k] += bv[j] * h[k];
            }
            restrict_f(d, cf, ta, tb);
            double cr[AS_MAX_DEGREE + 1], mr[AS_MAX_DEGREE + 1];
            as_bern_restrict(d, c, ta, tb, cr);
            as_bern_restrict(d, m, ta, tb, mr);
            for (int k = 0; k < n; k++) {
                double e = AS_FLOAT_POLY_ERR(d) * mr[k];
                worst = fmax(worst, fabs(cf[k] - cr[k]) / e);
                coeffs++;
                sharper += mr[k] < 0.5 * mscalar;
            }
        }
    }
    printf("    %ld coefficients: largest error %.3g of the bound, %.1f%% "
           "with it below half the scalar one\n", coeffs, worst,
           100.0 * sharper / coeffs);
    assert_true(coeffs > 1000);
    assert_true(worst <= 1.0);
    assert_true(sharper > coeffs / 4);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* The re-trace's normals: the program differentiated forward agrees
 * with the expanded gradient (an independent computation from the
 * expanded coefficients) to rounding, relative to the gradient terms'
 * magnitudes, and its value with the program's own. The equations use
 * bindings (store and load), powers, negation and subtraction. */
static void test_program_gradient(void **state)
{
    (void)state;
    static const char *const eqs[] = {
        "x2 = x^2\ny2 = y^2\n(((32*x2 - 48)*x2 + 18)*x2 - 1) + "
        "(((32*y2 - 48)*y2 + 18)*y2 - 1) - z^6 + 1",
        "a = x - 2*y\nb = -(z + 0.5)\na^3*b^2 - (x*y*z)^2 + 3*a*b - 7",
        "(x^2 + y^2 + z^2 - 1)^4 - x*(y - z)^5",
    };
    for (size_t e = 0; e < sizeof eqs / sizeof *eqs; e++) {
        as_equation *eq = tu_parse(eqs[e]);
        double *work = malloc(as__program_work_size(&eq->prog) * sizeof *work);
        assert_non_null(work);
        for (int k = 0; k < 50; k++) {
            double p[3] = {sin(1.3 * k) * 1.2, cos(0.7 * k + e),
                           sin(0.37 * k * k) * 0.9},
                   fg[4], g[3];
            double ax = fabs(p[0]), ay = fabs(p[1]), az = fabs(p[2]);
            as__program_gradient(&eq->prog, p, work, fg);
            double v = as_equation_gradient(eq, p, g);
            TU_CLOSE(fg[0], v, 1e-13, as__poly_eval_abs(&eq->poly, ax, ay, az));
            for (int a = 0; a < 3; a++)
                TU_CLOSE(fg[1 + a], g[a], 1e-13,
                         as__poly_eval_abs(&eq->grad[a], ax, ay, az));
        }
        free(work);
        as_equation_destroy(eq);
    }
}

/* A zero equation is refused; a nonzero constant plans no slot. */
static void test_constant_and_zero(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_set_equation(&s, "x - x", NULL));
    TU_OK(as_scene_compile(&s));
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, 16, 16, &fr));
    as_plan p;
    as__plan_init(&p);
    assert_int_equal(as__plan_frame(&p, s.eq, &fr, &s.clip, NULL),
                     AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "identically zero"));
    TU_OK(as_scene_set_equation(&s, "3", NULL));
    TU_OK(as_scene_compile(&s));
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, NULL));
    assert_int_equal(p.deg, 1);
    assert_int_equal(p.nslots, 0);
    assert_int_equal(p.stats.tiles_active, 0);
    as__plan_free(&p);
    as_scene_free(&s);
}

/* A frame in which no tile keeps a live slab (found by fuzz_scene:
 * clip: none, the eye outside the cubic surface's part the default sphere
 * holds) once offset a NULL staging buffer for its slots' magnitudes,
 * undefined behaviour that clang's sanitizer reports (the input is also in
 * the fuzz corpus); every slot is then empty and its magnitudes zero. */
static void test_no_live_slab(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_load_text(&s, "clip: none\neye: 0 -5 0\nx*y*z - 11\n",
                             "<t>.surf"));
    TU_OK(as_scene_compile(&s));
    as_plan_opts opts[2] = {{.coeffs = AS_COEFFS_COLUMNS_CPU},
                            {.slabs = 3, .precision = AS_PRECISION_DOUBLE}};
    for (int i = 0; i < 2; i++) {
        as_frustum fr;
        as_plan p;
        plan_scene(&s, 8, 6, &opts[i], &fr, &p);
        int nn = (p.deg + 1) * (p.deg + 1);
        for (int sl = 0; sl < p.nslots; sl++) {
            const float *f = p.slots + AS_PLAN_SLOT_FLOATS * sl;
            if (f[4] != AS_SLAB_EMPTY_W0)
                continue;
            for (int ij = 0; ij < nn; ij++)
                assert_true(p.gmag[(size_t)sl * nn + ij] == 0);
        }
        as__plan_free(&p);
    }
    as_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_slabs_match_reference),
        cmocka_unit_test(test_layout),
        cmocka_unit_test(test_empty_slabs),
        cmocka_unit_test(test_float_conversion),
        cmocka_unit_test(test_column_tables),
        cmocka_unit_test(test_precision_and_splitting),
        cmocka_unit_test(test_split_halves),
        cmocka_unit_test(test_slot_errors),
        cmocka_unit_test(test_retrace_matches_reference),
        cmocka_unit_test(test_retrace_from_slab),
        cmocka_unit_test(test_coeff_err_bound),
        cmocka_unit_test(test_program_gradient),
        cmocka_unit_test(test_constant_and_zero),
        cmocka_unit_test(test_no_live_slab),
        cmocka_unit_test(test_draft_octree),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
