// One ray through a tile: clip, restrict, find the first root, compute
// the normal from the view frustum form's partial derivatives, shade.
// The caller supplies the ray polynomial c (in the tile's w), its
// v-derivative cv, and a function for the u-derivative at the hit.

int column_base(int slot, int col)
{
    return (slot * dims.z + col) * N * NQ;
}

#if FULL_PIXEL
// The ray polynomials from the slot's VFF directly, all (DEG+1)^3 terms:
// c with B_i(u) B_j(v), cu with B_i'(u) B_j(v), cv with B_i(u) B_j'(v).
// Only for measuring against the column tables (docs/DESIGN.md).
void contract_full(int slot, REAL bu[N], REAL dbu[N], REAL bv[N],
                   REAL dbv[N], out REAL c[N], out REAL cu[N], out REAL cv[N])
{
    for (int k = 0; k < N; k++) {
        c[k] = 0.0;
        cu[k] = 0.0;
        cv[k] = 0.0;
    }
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) {
            REAL a = bu[i] * bv[j], au = dbu[i] * bv[j], av = bu[i] * dbv[j];
            int base = ((slot * N + i) * N + j) * NQ;
            for (int q = 0; q < NQ; q++) {
                VEC4 g = G4[base + q];
                for (int e = 0; e < 4; e++)
                    if (4 * q + e < N) {
                        c[4 * q + e] += a * g[e];
                        cu[4 * q + e] += au * g[e];
                        cv[4 * q + e] += av * g[e];
                    }
            }
        }
}
#endif

// dg/du at (v, t): sum_j B_j(v) sum_k HU[j][k] B_k(t).
REAL contract_u(int base, REAL bv[N], REAL bt[N])
{
    REAL cu[N];
    contract_u_poly(base, bv, cu);
    REAL gu = 0.0;
    for (int k = 0; k < N; k++)
        gu += cu[k] * bt[k];
    return gu;
}

// The part [ta, tb] of a slab (info: see Slot) that the clip interval
// [a, b] (in w) covers, in the slab's t; false if none.
bool slab_interval(float a, float b, vec4 info, out REAL ta, out REAL tb)
{
    float span = info.y - info.x;
    ta = REAL(max(0.0, (a - info.x) / span));
    tb = REAL(min(1.0, (b - info.x) / span));
    return tb > ta;
}

// A bound on the rounding of a ray's control polygon relative to the
// size of the coefficients it combines: the ray's are convex combinations
// of the slab's, formed and restricted in sums of convex weights, so a
// few ulps per degree (AS_FLOAT_POLY_ERR in src/internal.h).
#define ROUND_ERR (8.0 * REAL(N) * EPS)
// How far a slot's interpolant may miss f (scaled to max |g| = 1, so
// absolute): zero in float, whose split rule keeps it below a tenth of
// ROUND_ERR; in double far above ROUND_ERR (slot_error in src/plan.c).
#define SLAB_ERR(slot) REAL(slots[slot].err.x)
// The whole bound where the coefficients' size is at most 1 (the cheap
// tests): rounding and interpolation.
#define POLY_ERR(slot) (ROUND_ERR + SLAB_ERR(slot))

// The error bound of the ray polynomial of a slot's pixel column col at v
// (basis bv): sum_ij B_i(u) B_j(v) m_ij (m_ij = max_k |g_ijk|, see
// common.glsl) bounds the size of the ray's coefficients, and pass 1 has
// summed it over i into the column's hmag row: N loads, not N^2. The
// interpolation error adds to the values, so to every coefficient.
REAL poly_err(int slot, int col, REAL bv[N])
{
    int base = (slot * dims.z + col) * N;
    REAL m = 0.0;
    for (int j = 0; j < N; j++)
        m += bv[j] * REAL(hmag[base + j]);
    return ROUND_ERR * m + SLAB_ERR(slot);
}

// The rounding bound per coefficient of the same ray polynomial (before
// its restriction): c_k = sum_ij B_i(u) B_j(v) g_ijk is formed in sums of
// convex weights, so its rounding is within POLY_ERR sum_ij B_i(u) B_j(v)
// |g_ijk|, pass 1's HA table contracted with bv: the bound of poly_err
// with each coefficient's own sizes instead of the largest over k. A
// restriction to [ta, tb] takes convex combinations of the c_k, so the
// same restriction of e bounds the restricted polygon's rounding (its
// own rounding within POLY_ERR, as poly_err's). The factor covers the
// rounding of these sums of non-negative terms.
// Without COEFF_BOUND (programs whose uncertain pixels are only counted,
// never traced again) e is poly_err for every coefficient: the bound
// before, weaker but cheaper (no HA table, no restrictions of e).
#if COEFF_BOUND
void coeff_err(int slot, int col, REAL bv[N], out REAL e[N])
{
    contract_abs_poly(column_base(slot, col), bv, e);
    for (int k = 0; k < N; k++)
        e[k] = e[k] * ROUND_ERR * (1.0 + 4.0 * REAL(N) * EPS) + SLAB_ERR(slot);
}
#else
void coeff_err(int slot, int col, REAL bv[N], out REAL e[N])
{
    REAL b = poly_err(slot, col, bv);
    for (int k = 0; k < N; k++)
        e[k] = b;
}
#endif

// The smallest |c_k| over k < kmax.
REAL min_abs(REAL c[N], int kmax)
{
    REAL m = abs(c[0]);
    for (int k = 1; k < N; k++)
        if (k < kmax)
            m = min(m, abs(c[k]));
    return m;
}

// Root of c on [ta, tb] in tile coordinates, or -1. near: how close the
// polygon comes to zero where it decides the answer: without a sign
// change (a near-tangency, or two roots lost), or left of the root (a
// near-node, or a sign change made by rounding); the answer is uncertain
// when near is within the rounding bound (poly_err). lost: the root
// finder ran out of steps. Adds the root finder's iterations to iters.
// hint: the neighbouring rays' interpolated first root as [w, w], in
// slab coordinates (see root_near; x > y: none).
REAL tile_root_near(REAL c[N], REAL ta, REAL tb, vec2 hint, out REAL near,
                    out bool lost, inout int iters)
{
    lost = false;
    if (!has_sign_change(c)) {
        near = min_abs(c, N);
        return -1.0; // no root in the whole slab, so none in [ta, tb]
    }
    REAL cr[N];
    bern_restrict(c, ta, tb, cr);
    int it;
    vec2 h = vec2((REAL(hint.x) - ta) / (tb - ta),
                  (REAL(hint.y) - ta) / (tb - ta));
    REAL t = root_near(cr, h, it, lost);
    iters += it;
    if (t < 0.0) {
        near = min_abs(cr, N);
        return t;
    }
    REAL cl[N] = cr;
    bern_left(cl, t);
    near = min_abs(cl, DEG);
    return ta + t * (tb - ta);
}

REAL tile_root(REAL c[N], REAL ta, REAL tb, out REAL near, out bool lost,
               inout int iters)
{
    return tile_root_near(c, ta, tb, vec2(1.0, 0.0), near, lost, iters);
}

// Uncertain pixels (docs/DESIGN.md, "Uncertain pixels"). In w: the
// smallest and largest gap left before a root by the exclusion test, and
// the spread of a root beyond which it is in doubt.
#define UNC_DW 1.0e-5
#define UNC_GAP 5.0e-5
#define UNC_SPREAD 2.0e-5
// Typical rounding as a share of the worst case POLY_ERR bounds (the
// estimates below; the bound itself keeps the cheap test of tile_root).
#define UNC_TYPICAL 0.125
// The rounding the spread of a root is taken for: half the bound.
#define UNC_SPREAD_SHARE 0.5
// The exclusion test's smallest piece (2^-UNC_DEPTH) and its pieces at most.
#define UNC_DEPTH 16
#define UNC_STEPS 96

// Whether c changes sign among c[0..kmax).
bool sign_change_below(REAL c[N], int kmax)
{
    bool pos = false, neg = false;
    for (int k = 0; k < N; k++)
        if (k < kmax) {
            pos = pos || c[k] > 0.0;
            neg = neg || c[k] < 0.0;
        }
    return pos && neg;
}

// The smallest |p_k| / e_k.
REAL min_ratio(REAL p[N], REAL e[N])
{
    REAL m = abs(p[0]) / e[0];
    for (int k = 1; k < N; k++)
        m = min(m, abs(p[k]) / e[k]);
    return m;
}

// How close c comes to zero on [0, hi] where it has no root, measured in
// units of the bound e on its coefficients' rounding, by the exclusion
// test the root finder relies on: [0, hi] is halved until each piece's
// polygon (restricted from c, so its rounding does not grow with the
// depth) has one sign; the result is the smallest |p_k| / e_k of those
// pieces p (e restricted alike: a piece's coefficients are convex
// combinations of c's, so their rounding is within e's as restricted; a
// constant e, vary false, stays as it is), or 0 where a piece of width
// 2^-UNC_DEPTH still changes sign (a root, or roots closer than that) or
// the steps run out.
REAL exclusion_near(REAL c[N], REAL e[N], bool vary, REAL hi)
{
    REAL near = 3.0e38;
    int level = 0;
    uint idx = 0u;
    for (int it = 0; it < UNC_STEPS; it++) {
        REAL w = hi / REAL(1u << uint(level));
        REAL p[N];
        bern_restrict(c, REAL(idx) * w, REAL(idx + 1u) * w, p);
        if (has_sign_change(p)) {
            if (level == UNC_DEPTH)
                return 0.0;
            level++;
            idx *= 2u;
            continue;
        }
        REAL ep[N] = e;
        if (vary)
            bern_restrict(e, REAL(idx) * w, REAL(idx + 1u) * w, ep);
        near = min(near, min_ratio(p, ep));
        while ((idx & 1u) == 1u) {
            idx >>= 1;
            level--;
        }
        if (level == 0)
            return near;
        idx++;
    }
    return 0.0;
}

// How far the root s of c may move when the coefficients move by err:
// the d with |c'(s)| d + |c''(s)| d^2 / 2 = err (a root near a double one,
// or a tangency taken for a root, moves by about the square root of err).
REAL root_spread(REAL c[N], REAL s, REAL err, out bool quad)
{
    REAL h = 1.0 / 64.0;
    REAL d1 = abs(bern_eval_deriv(c, s));
    REAL d2 = abs(bern_eval_deriv(c, min(s + h, REAL(1.0))) -
                  bern_eval_deriv(c, max(s - h, REAL(0.0)))) / (2.0 * h);
    quad = d2 * err >= 0.1 * d1 * d1;
    if (d2 * err < 1e-3 * d1 * d1)
        return err / d1; // the linear term rules
    return 2.0 * err / (d1 + sqrt(d1 * d1 + 2.0 * d2 * err));
}

// The cheap test's doubt: near within the rounding bound (at most
// POLY_ERR, so the bound's sum only where that is in doubt).
bool near_in_doubt(REAL near, int slot, int col, REAL bv[N])
{
    return near < POLY_ERR(slot) && near < poly_err(slot, col, bv);
}

// Whether the rounding bound casts doubt on the answer t (slab t, -1 for
// a miss) through the part of [ta, tb] where closeness to zero matters:
// for a hit, up to UNC_GAP in w before the root (a sheet nearer than that
// is within the depth tolerance, as the exclusion's gap below); for a
// miss, [ta, tb] (near came from the whole slab's polygon where that has
// one sign, but outside the clip interval no root counts). That part's
// polygon, restricted from c in convex weights as tile_root's are, has its
// rounding bounded by poly_err too, and per coefficient by e (coeff_err,
// restricted alike); where it still comes within that of zero, the part
// is halved as by the exclusion test, and each piece (rounded once more)
// must stay twice its bound away from zero: a proof, within the bound,
// that the exact ray polynomial has no root there.
bool part_in_doubt(REAL c[N], REAL ta, REAL tb, REAL t, float wspan,
                   int slot, int col, REAL bv[N], REAL e[N])
{
    REAL hi = t >= 0.0 ? t - REAL(UNC_GAP) / REAL(wspan) : tb;
    if (hi <= ta)
        return false; // the root is within the gap of the start
    REAL p[N], ep[N];
    bern_restrict(c, ta, hi, p);
    if (!near_in_doubt(min_abs(p, N), slot, col, bv))
        return false;
#if COEFF_BOUND
    bern_restrict(e, ta, hi, ep);
#else
    ep = e; // a constant restricts to itself
#endif
    if (!has_sign_change(p) && min_ratio(p, ep) > 1.0)
        return false;
    return exclusion_near(p, ep, COEFF_BOUND != 0, 1.0) < 2.0;
}

// Whether the answer t (tile coordinates, -1 for a miss) of the ray
// polynomial c on [ta, tb] may be wrong within the rounding bound of its
// control polygon: near and lost from tile_root; col, bv the ray's pixel
// column and v basis in the slot; wspan the slab's depth in w. First the cheap test (the
// polygon's own coefficients, see tile_root); where the polygon changes
// sign and the answer is a miss, or its part left of the root changes
// sign, the pieces a root finder would discard are examined too — a
// grazing pair of roots, or a root passed, hides there behind large
// coefficients of both signs.
bool ray_uncertain(int slot, int col, REAL bv[N], REAL c[N], REAL ta,
                   REAL tb, REAL t, REAL near, bool lost, float wspan)
{
    if (lost)
        return true;
    // the bound per coefficient, formed only where a test needs it
    REAL e[N];
    bool have_e = false;
    if (near_in_doubt(near, slot, col, bv)) {
        coeff_err(slot, col, bv, e);
        have_e = true;
        if (part_in_doubt(c, ta, tb, t, wspan, slot, col, bv, e))
            return true;
    }
    if (!has_sign_change(c))
        return false; // one sign on the whole slab: near said it all
    REAL cr[N];
    bern_restrict(c, ta, tb, cr);
    REAL hi = 1.0, wper = (tb - ta) * REAL(wspan); // w per unit of cr's t
    if (t >= 0.0) {
        REAL s = (t - ta) / (tb - ta);
        // how far the root may lie from s; only a root near a double one
        // (or a tangency taken for one) is in doubt
        bool quad;
        REAL sp = root_spread(cr, s, UNC_SPREAD_SHARE * POLY_ERR(slot), quad);
        if (quad && sp * wper > REAL(UNC_SPREAD)) {
            // the polygon's rounding at s: e restricted to [ta, tb] there
            if (!have_e)
                coeff_err(slot, col, bv, e);
            have_e = true;
#if COEFF_BOUND
            REAL er[N];
            bern_restrict(e, ta, tb, er);
            REAL es = min(poly_err(slot, col, bv), bern_eval(er, s));
#else
            REAL es = e[0];
#endif
            sp = root_spread(cr, s, UNC_SPREAD_SHARE * es, quad);
            if (quad && sp * wper > REAL(UNC_SPREAD))
                return true;
        }
        // a root taken where c only touches zero (an even multiplicity,
        // or a tangency) does not change sign across its neighbourhood
        REAL g = REAL(UNC_GAP) / wper;
        if (bern_eval(cr, max(s - g, REAL(0.0))) *
                bern_eval(cr, min(s + g, REAL(1.0))) > 0.0)
            return true;
        REAL cl[N] = cr;
        bern_left(cl, s);
        if (!sign_change_below(cl, DEG))
            return false;
        // [0, s - gap] must be free of roots; the gap is the root's own
        // neighbourhood, where |c| is below the rounding anyway
        hi = s - clamp(4.0 * sp, REAL(UNC_DW) / wper, REAL(UNC_GAP) / wper);
        if (hi <= 0.0)
            return false; // the root is within UNC_GAP of the start
    }
    // the pieces' restriction rounds once more: twice the typical rounding
    // (the bound per coefficient instead, where smaller, let a hit of the
    // Chmutov surface of degree 24 through: docs/DESIGN.md)
    REAL typ[N], tp = UNC_TYPICAL * poly_err(slot, col, bv);
    for (int k = 0; k < N; k++)
        typ[k] = tp;
    return exclusion_near(cr, typ, false, hi) < 2.0;
}

// The Jacobian J of the tile's map at tile coordinates (u, v, t) of pixel
// position pq, and dJ = dJ/dt (the map is trilinear: only the u and v
// columns change along the ray).
void tile_jacobian(vec2 pq, Slot s, REAL t, vec3 n, vec3 f, out mat3 J,
                   out mat3 dJ)
{
    vec2 m = vec2(max(dims.xy - 1, ivec2(1)));
    vec2 uv = pq / m;
    float span = s.info.y - s.info.x, w = s.info.x + float(t) * span;
    vec3 dn_du = mix(near_c[1].xyz - near_c[0].xyz, near_c[3].xyz - near_c[2].xyz, uv.y);
    vec3 df_du = mix(far_c[1].xyz - far_c[0].xyz, far_c[3].xyz - far_c[2].xyz, uv.y);
    vec3 dn_dv = mix(near_c[2].xyz - near_c[0].xyz, near_c[3].xyz - near_c[1].xyz, uv.x);
    vec3 df_dv = mix(far_c[2].xyz - far_c[0].xyz, far_c[3].xyz - far_c[1].xyz, uv.x);
    float su = (s.ext.y - s.ext.x) / m.x, sv = (s.ext.w - s.ext.z) / m.y;
    J = mat3(su * mix(dn_du, df_du, w), sv * mix(dn_dv, df_dv, w),
             span * (f - n));
    dJ = mat3(su * span * (df_du - dn_du), sv * span * (df_dv - dn_dv),
              vec3(0.0));
}

// The unit normal at tile coordinates (u, v, t) from dg/du, dg/dv, dg/dt:
// grad f = J^-T grad g. A zero gradient (a singular point hit exactly)
// faces the viewer instead of becoming NaN, as in the CPU reference.
vec3 surface_normal(vec2 pq, vec3 n, vec3 f, Slot s, REAL t, vec3 dg)
{
    mat3 J, dJ;
    tile_jacobian(pq, s, t, n, f, J, dJ);
    vec3 g = inverse(transpose(J)) * dg;
    return dot(g, g) > 0.0 ? normalize(g) : -cam_fwd.xyz;
}

#if SING
// Singularity detection (docs/DESIGN.md, "Singularities"; src/singular.c
// is the CPU twin, with the same measure).

// Smallest |g| on [lo, hi], by golden sections.
REAL sing_refine(REAL c[N], REAL lo, REAL hi)
{
    const REAL r = 0.6180339887498949;
    REAL x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo);
    REAL f1 = abs(bern_eval(c, x1)), f2 = abs(bern_eval(c, x2));
    for (int i = 0; i < SING_REFINE; i++) {
        if (f1 < f2) {
            hi = x2; x2 = x1; f2 = f1;
            x1 = hi - r * (hi - lo);
            f1 = abs(bern_eval(c, x1));
        } else {
            lo = x1; x1 = x2; f1 = f2;
            x2 = lo + r * (hi - lo);
            f2 = abs(bern_eval(c, x2));
        }
    }
    return f1 < f2 ? x1 : x2;
}

// The point of the ray's piece [ta, tb] of the slab where the measure is
// taken: the hit, or the smallest |g|, searched for within SING_BRACKET
// control points of the control polygon's smallest |c_k|.
REAL sing_point(REAL c[N], REAL ta, REAL tb, REAL thit)
{
    if (thit >= 0.0)
        return thit;
    REAL cr[N];
    bern_restrict(c, ta, tb, cr);
    int kb = 0;
    for (int k = 1; k < N; k++)
        if (abs(cr[k]) < abs(cr[kb]))
            kb = k;
    REAL h = REAL(SING_BRACKET) / REAL(DEG);
    REAL x = sing_refine(cr, max(REAL(0.0), REAL(kb) / REAL(DEG) - h),
                         min(REAL(1.0), REAL(kb) / REAL(DEG) + h));
    return ta + x * (tb - ta);
}

// The measure of the ray through pq in one slab (pixels from the point to
// a singular point): c, cu, cv the ray polynomials of g, dg/du, dg/dv in
// the slab's t; the ray's piece is [ta, tb], thit the hit or -1.
float sing_slab(vec2 pq, vec3 n, vec3 f, Slot s, REAL c[N], REAL cu[N],
                REAL cv[N], REAL ta, REAL tb, REAL thit)
{
    REAL t = sing_point(c, ta, tb, thit);
    REAL bt[N], dbt[N];
    bern_basis(t, bt, dbt);
    REAL g = 0.0, gu = 0.0, gv = 0.0, gt = 0.0, gut = 0.0, gvt = 0.0;
    for (int k = 0; k < N; k++) {
        g += c[k] * bt[k];
        gu += cu[k] * bt[k];
        gv += cv[k] * bt[k];
        gt += c[k] * dbt[k];
        gut += cu[k] * dbt[k];
        gvt += cv[k] * dbt[k];
    }
    // d2g/dt2 by a central difference of dg/dt (exact for the quadratic
    // part, which dominates near a node)
    REAL e = 1.0 / 64.0;
    REAL gtt = (bern_eval_deriv(c, t + e) - bern_eval_deriv(c, t - e)) /
               (2.0 * e);
    mat3 J, dJ;
    tile_jacobian(pq, s, t, n, f, J, dJ);
    mat3 JiT = inverse(transpose(J));
    vec3 grad = JiT * vec3(gu, gv, gt);
    // d/dt (J^T grad f) = dJ^T grad f + J^T H J e_t: H times the ray's
    // unit direction
    vec3 hd = JiT * (vec3(gut, gvt, gtt) - transpose(dJ) * grad) /
              length(J[2]);
    float pixel = length(J[0]) / (s.ext.y - s.ext.x); // one pixel across
    float h = length(hd);
    if (!(h > 0.0))
        return 3.0e38;
    return (length(grad) / h + sqrt(2.0 * abs(float(g)) / h)) / pixel;
}
#endif

vec3 view_dir(vec3 n, vec3 f)
{
    return normalize(n - f);
}
