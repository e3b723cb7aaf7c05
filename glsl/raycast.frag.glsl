// Pass 2: one fragment per pixel. The ray polynomial comes from the column
// table H that pass 1 filled: c_k = sum_j H[col][j][k] B_j(v), slab by
// slab from the front until one holds a root.


layout(location = 0) out vec4 out_color;
layout(location = 1) out float out_depth;
// Nonzero: add each pixel's root-finder iterations to iter_total (for
// measuring; as_render_stats.iterations_per_pixel).
layout(location = 0) uniform int count_iters;
layout(std430, binding = AS_BIND_ITERS) buffer Iters { uint iter_total; };
#if SING
// The singularity measure (docs/DESIGN.md): flagged below SING_KAPPA.
layout(location = 2) out float out_sing;
#endif

// Pixels whose answer may be wrong within the rounding bound of their
// control polygons (see tile_root), listed for tracing again in double:
// x | y << 16 with the tile's first slab in doubt in the two bits above
// each (x, y < 2^14; see uncertain_entry).
layout(std430, binding = AS_BIND_UNCERTAIN) buffer Uncertain {
    uint ucount;
    uint upad[3];
    uint upixels[];
};
layout(location = 1) uniform bool list_uncertain;

// Preconditioning (root_near in roots.glsl): a coarse pass first traces
// every coarse-th pixel each way (coarse > 0: this is that pass, drawn
// into a target of about 1/coarse² the size); the full pass then starts
// each ray from the depths of the four coarse pixels around it (precond:
// their stride, 0 for none).
layout(location = 3) uniform int coarse;
layout(location = 4) uniform int precond;
layout(binding = AS_UNIT_COARSE_TEX) uniform sampler2D coarse_depth;

// The depth w of the first hit near pix: the bilinear interpolation of
// the four coarse pixels around it where all four hit, as [w, w]; x > y
// where any missed (near a silhouette the start is poor and the ray often
// misses: Newton's steps there only cost).
vec2 coarse_hint(ivec2 pix)
{
    if (precond <= 0)
        return vec2(1.0, 0.0);
    ivec2 q = pix / precond, qmax = textureSize(coarse_depth, 0) - 1;
    vec2 f = vec2(pix - q * precond) / float(precond);
    float sum = 0.0;
    for (int k = 0; k < 4; k++) {
        ivec2 o = ivec2(k & 1, k >> 1);
        float w = texelFetch(coarse_depth, min(q + o, qmax), 0).r;
        if (!(w >= 0.0 && w <= 1.0))
            return vec2(1.0, 0.0);
        vec2 d = mix(1.0 - f, f, vec2(o)); // bilinear weights
        sum += d.x * d.y * w;
    }
    return vec2(sum);
}

// The ray polynomials of pixel pix in one slab, as the hit's normal
// needs them again: c (in the slab's t), cv = dc/dv, the v basis bv and,
// with FULL_PIXEL, cu = dc/du.
struct Ray {
    REAL c[N], cv[N], bv[N];
#if FULL_PIXEL
    REAL cu[N];
#endif
};

// The ray polynomials of pixel pix in one slab and its part [ta, tb] of
// the pixel's clip interval [a, b] (in w), in the slab's t; false if the
// ray does not enter the slab.
bool slab_ray(ivec2 pix, int slot, float a, float b, out Ray r, out REAL ta,
              out REAL tb)
{
    Slot s = slots[slot];
    vec2 pq = vec2(pix);
    if (!slab_interval(a, b, s.info, ta, tb))
        return false;
    REAL v = REAL((pq.y - s.ext.z) / (s.ext.w - s.ext.z));
    REAL dbv[N];
    bern_basis(v, r.bv, dbv);
#if FULL_PIXEL
    REAL bu[N], dbu[N];
    bern_basis(REAL((pq.x - s.ext.x) / (s.ext.y - s.ext.x)), bu, dbu);
    contract_full(slot, bu, dbu, r.bv, dbv, r.c, r.cu, r.cv);
#else
    contract(column_base(slot, pix.x - int(s.info.z)), r.bv, dbv, r.c, r.cv);
#endif
    return true;
}

// Whether search_slab has anything to do for the ray polynomial c: where
// c has one sign over the whole slab, and is not within the rounding
// bound of zero (see ray_uncertain), the answer is a certain miss. With
// SING every slab adds to the measure.
bool slab_searched(int slot, REAL c[N])
{
    return SING != 0 || has_sign_change(c) ||
           (list_uncertain && min_abs(c, N) < POLY_ERR(slot));
}

// Trace pixel pix through one slab, its ray r and clip interval [ta, tb]
// from slab_ray: the first root in the slab's t, or -1. uncertain: see
// ray_uncertain. With SING, add the slab's measure to the ray's
// (sing_slab in trace.glsl); iters gains the root finder's iterations.
// hint: see coarse_hint.
REAL search_slab(ivec2 pix, int slot, Ray r, REAL ta, REAL tb, vec2 hint,
                 out bool uncertain, inout float sing, inout int iters)
{
    Slot s = slots[slot];
    int col = pix.x - int(s.info.z);
    REAL near;
    bool lost;
    REAL t = tile_root_near(r.c, ta, tb,
                            (hint - s.info.x) / (s.info.y - s.info.x), near,
                            lost, iters);
    uncertain = list_uncertain &&
        ray_uncertain(slot, col, r.bv, r.c, ta, tb, t, near, lost,
                      s.info.y - s.info.x);
#if SING
    vec2 pq = vec2(pix);
    vec3 n, f;
    frustum_ray(pq, n, f);
#if FULL_PIXEL
    REAL cu[N] = r.cu;
#else
    REAL cu[N];
    contract_u_poly(column_base(slot, col), r.bv, cu);
#endif
    // a miss keeps the smallest over the slabs, a hit its own (the CPU's)
    float ms = sing_slab(pq, n, f, s, r.c, cu, r.cv, ta, tb, t);
    sing = t >= 0.0 ? ms : min(sing, ms);
#endif
    return t;
}

// The first hit of pixel pix's ray among the slabs of its tile (slots
// first, first + 1, ...): its slot (-1 for none, hit then unset), t and
// ray polynomials; uncertain: any searched slab's answer in doubt.
// llvmpipe runs a loop's body until the last of its 8 lanes leaves it, and
// both arms of a branch, so the slabs the root finder has nothing to do in
// are passed over in an inner loop that only forms their polynomials (and
// the slabs the ray does not enter in a loop of its own, from the clip
// interval); the search, the uncertain test and the rest run once for each
// slab that needs them (docs/DESIGN.md, "The ray pass on llvmpipe").
int trace_pixel(ivec2 pix, int first, vec2 hint, out REAL t, out Ray hit,
                out bool uncertain, out int k_unc, inout float sing,
                inout int iters)
{
    uncertain = false;
    k_unc = 0;
    t = -1.0;
    vec3 n, f;
    frustum_ray(vec2(pix), n, f);
    float a, b;
    bool clipped = clip_interval(n, f, a, b);
    int k = 0;
    for (int pass = 0; first >= 0 && pass < grid.w; pass++) {
        Ray r;
        REAL ta, tb;
        bool found = false;
        for (int j = 0; j < grid.w; j++) {
            // first the slabs the ray does not enter (the empty ones
            // among them), for the price of their clip interval
            REAL sa, sb;
            for (int e = 0; e < grid.w; e++) {
                if (k >= grid.w || (clipped && slab_interval(
                                        a, b, slots[first + k].info, sa, sb)))
                    break;
                k++;
            }
            if (k >= grid.w)
                break;
            found = clipped &&
                    slab_ray(pix, first + k, a, b, r, ta, tb) &&
                    slab_searched(first + k, r.c);
            if (found)
                break;
            k++;
        }
        if (!found)
            break;
        bool unc;
        REAL tk = search_slab(pix, first + k, r, ta, tb, hint, unc, sing,
                              iters);
        if (unc && !uncertain)
            k_unc = k;
        uncertain = uncertain || unc;
        if (tk >= 0.0) {
            t = tk;
            hit = r;
            return first + k;
        }
        k++;
    }
    return -1;
}

// Colour and depth of the hit at t of pixel pix's ray r in slot. Once per
// pixel, after the slab loop: llvmpipe runs a loop's body for every lane
// until the last lane leaves it, so shading inside the loop would cost
// once per slab that any pixel of the SIMD group traces.
void shade_hit(ivec2 pix, int slot, REAL t, Ray r, out vec4 color,
               out float depth)
{
    Slot s = slots[slot];
    vec2 pq = vec2(pix);
    vec3 n, f;
    frustum_ray(pq, n, f);
    // dg/du at the hit from the u-derivative table, dg/dv and dg/dt from
    // the ray polynomials.
    REAL bt[N], dbt[N];
    bern_basis(t, bt, dbt);
#if FULL_PIXEL
    REAL gu = 0.0;
    for (int k = 0; k < N; k++)
        gu += r.cu[k] * bt[k];
#else
    REAL gu = contract_u(column_base(slot, pix.x - int(s.info.z)), r.bv, bt);
#endif
    REAL gv = 0.0, gt = 0.0;
    for (int k = 0; k < N; k++) {
        gv += r.cv[k] * bt[k];
        gt += r.c[k] * dbt[k];
    }
    vec3 nrm = surface_normal(pq, n, f, s, t, vec3(gu, gv, gt));
    depth = s.info.x + float(t) * (s.info.y - s.info.x);
    if (isnan(depth) || isinf(depth) || any(isnan(nrm)) || any(isinf(nrm))) {
        color = vec4(1.0, 0.0, 1.0, 1.0);
        depth = float(AS_DEPTH_NONFINITE); // flagged: not a finite number
        return;
    }
    color = vec4(shade(nrm, view_dir(n, f)), 1.0);
}

// The uncertain list's entry of pixel pix whose first slab in doubt is
// the tile's k-th: the slabs in front of it are certain misses, so the
// double re-trace starts there (src/retrace.c, retrace_one).
uint uncertain_entry(ivec2 pix, int k)
{
    uint uk = uint(k);
    return uint(pix.x) | (uk & 3u) << 14 | uint(pix.y) << 16 |
           (uk >> 2) << 30;
}

void main()
{
    ivec2 pix = ivec2(gl_FragCoord.xy);
    if (coarse > 0)
        pix = min(pix * coarse, dims.xy - 1);
    vec2 hint = coarse_hint(pix);
    ivec2 tile = pix / dims.zw;
    int first = tile_slot[tile.y * grid.x + tile.x], iters = 0;
    out_color = col_bg;
    out_depth = float(AS_DEPTH_MISS);
    float sing = 3.0e38;
#if SING
    out_sing = sing;
#endif
    // An uncertain miss in a slab in front makes the hit behind it
    // uncertain too: it may lie on the wrong sheet.
    bool any_uncertain;
    int k_unc;
    REAL hit_t;
    Ray hit;
    int hit_slot = trace_pixel(pix, first, hint, hit_t, hit, any_uncertain,
                               k_unc, sing, iters);
    if (hit_slot >= 0)
        shade_hit(pix, hit_slot, hit_t, hit, out_color, out_depth);
    if (any_uncertain && list_uncertain)
        upixels[atomicAdd(ucount, 1u)] = uncertain_entry(pix, k_unc);
    if (count_iters != 0 && iters > 0)
        atomicAdd(iter_total, uint(iters));
#if SING
    out_sing = sing;
#if SING == 2
    if (out_sing < SING_KAPPA)
        out_color = SING_COLOR;
#endif
#endif
}
