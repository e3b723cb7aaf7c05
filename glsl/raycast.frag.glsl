// Pass 2: one fragment per pixel. The ray polynomial comes from the column
// table H that pass 1 filled: c_k = sum_j H[col][j][k] B_j(v), slab by
// slab from the front until one holds a root.
//
// The silhouette pass (3b) draws with this program too, with aa_samples
// > 0: each fragment is then one sample of the packed list
// (glsl/silhouette.glsl), 2x2 samples at +-1/4 pixel per listed pixel,
// traced through the slabs like a pixel and written to samples[] instead
// of the targets (the fragment is discarded). One program for both, drawn
// into the same framebuffer, is one llvmpipe variant: LLVM generates the
// root finder once (docs/DESIGN.md, "Cold compiles").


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
// control polygons (see tile_root), listed for tracing again in double.
layout(std430, binding = AS_BIND_UNCERTAIN) buffer Uncertain {
    uint ucount;
    uint upad[3];
    uint upixels[]; // packed x | y << 16
};
layout(location = 1) uniform bool list_uncertain;
// The silhouette pass: the number of samples listed (0 in the ray pass),
// the first sample of this draw, and the height of a band of rows whose
// columns hold consecutive samples (4, or 1 in an image under 4 rows).
layout(location = 2) uniform int aa_samples;
layout(location = 3) uniform int aa_base;
layout(location = 4) uniform int aa_band;

// Trace pixel pix, at offset off from its centre, through one slab; true
// on a hit. uncertain: see tile_root. With SING, add the slab's measure
// to the ray's (sing_slab in trace.glsl); iters gains the root finder's
// iterations.
bool cast_slab(ivec2 pix, vec2 off, int slot, out vec4 color,
               out float depth, out bool uncertain, inout float sing,
               inout int iters)
{
    uncertain = false;
    Slot s = slots[slot];
    vec2 pq = vec2(pix) + off;
    vec3 n, f;
    frustum_ray(pq, n, f);
    REAL ta, tb;
    if (!tile_interval(n, f, s, ta, tb))
        return false;
    REAL v = REAL((pq.y - s.ext.z) / (s.ext.w - s.ext.z));
    REAL bv[N], dbv[N], c[N], cv[N];
    bern_basis(v, bv, dbv);
    int base = column_base(slot, pix.x - int(s.info.z));
#if FULL_PIXEL
    REAL bu[N], dbu[N], cu[N];
    bern_basis(REAL((pq.x - s.ext.x) / (s.ext.y - s.ext.x)), bu, dbu);
    contract_full(slot, bu, dbu, bv, dbv, c, cu, cv);
#else
    contract(base, bv, dbv, c, cv);
    // cu for the normal at a hit, and off the pixel's column (a silhouette
    // sample) c(u + du) = c(u) + du c_u(u); the error du^2/2 c_uu, du a
    // quarter pixel in tile units, is far below what coverage needs. Here
    // for every ray, not only at hits: one inlined copy of the contraction
    // instead of two saves LLVM about 1.5 s at degree 16, and the frame
    // time did not change measurably (docs/DESIGN.md, "Cold compiles").
    REAL cu[N];
    contract_u_poly(base, bv, cu);
    if (off.x != 0.0) {
        REAL du = REAL(off.x / (s.ext.y - s.ext.x));
        for (int i = 0; i < N; i++)
            c[i] += du * cu[i];
    }
#endif
    REAL near;
    bool lost;
    REAL t = tile_root(c, ta, tb, near, lost, iters);
    // the bound is at most POLY_ERR: its sum only where that is in doubt
    uncertain = lost || (near < POLY_ERR &&
        near < poly_err(slot, REAL((pq.x - s.ext.x) / (s.ext.y - s.ext.x)), bv));
#if SING
    // a miss keeps the smallest over the slabs, a hit its own (the CPU's)
    float ms = sing_slab(pq, n, f, s, c, cu, cv, ta, tb, t);
    sing = t >= 0.0 ? ms : min(sing, ms);
#endif
    if (t < 0.0)
        return false;
    // dg/du at the hit from the u-derivative table, dg/dv and dg/dt from
    // the ray polynomials.
    REAL bt[N], dbt[N];
    bern_basis(t, bt, dbt);
    REAL gu = 0.0;
    for (int k = 0; k < N; k++)
        gu += cu[k] * bt[k];
    REAL gv = 0.0, gt = 0.0;
    for (int k = 0; k < N; k++) {
        gv += cv[k] * bt[k];
        gt += c[k] * dbt[k];
    }
    vec3 nrm = surface_normal(pq, n, f, s, t, vec3(gu, gv, gt));
    depth = s.info.x + float(t) * (s.info.y - s.info.x);
    if (isnan(depth) || isinf(depth) || any(isnan(nrm)) || any(isinf(nrm))) {
        color = vec4(1.0, 0.0, 1.0, 1.0);
        depth = float(AS_DEPTH_NONFINITE); // flagged: not a finite number
        return true;
    }
    color = vec4(shade(nrm, view_dir(n, f)), 1.0);
    return true;
}

void main()
{
    ivec2 pix = ivec2(gl_FragCoord.xy);
    vec2 off = vec2(0.0);
    int id = 0;
    bool spare = false; // past the list: traces nothing
    if (aa_samples > 0) { // the silhouette pass: sample id of the list
        // a column of a band: one listed pixel's 4 samples, so a 4x4
        // block of fragments (shaded together) traces 4 listed pixels
        id = aa_base + (pix.y / aa_band) * aa_band * dims.x +
             pix.x * aa_band + pix.y % aa_band;
        spare = id >= aa_samples;
        // no discard here: an early one made the ray pass 1.8x slower
        id = min(id, aa_samples - 1);
        uint p = pixels[id >> 2], k = uint(id) & 3u;
        pix = ivec2(p & 0xffffu, p >> 16);
        off = vec2(float(k & 1u), float(k >> 1)) * 0.5 - 0.25;
    }
    ivec2 tile = pix / dims.zw;
    int first = spare ? -1 : tile_slot[tile.y * grid.x + tile.x], iters = 0;
    out_color = col_bg;
    out_depth = float(AS_DEPTH_MISS);
    float sing = 3.0e38;
#if SING
    out_sing = sing;
#endif
    // An uncertain miss in a slab in front makes the hit behind it
    // uncertain too: it may lie on the wrong sheet.
    bool any_uncertain = false, any_hit = false;
    for (int k = 0; first >= 0 && k < grid.w; k++) {
        vec4 color;
        float depth;
        bool unc;
        bool hit = cast_slab(pix, off, first + k, color, depth, unc, sing,
                             iters);
        any_uncertain = any_uncertain || unc;
        if (hit) {
            out_color = color;
            out_depth = depth;
            any_hit = true;
            break;
        }
    }
    if (aa_samples > 0) { // alpha 1 marks a hit for the blend pass
        if (!spare)
            samples[id] = any_hit ? out_color : vec4(col_bg.rgb, 0.0);
        discard;
    }
    if (any_uncertain && list_uncertain)
        upixels[atomicAdd(ucount, 1u)] = uint(pix.x) | uint(pix.y) << 16;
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
