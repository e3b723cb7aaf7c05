// Pass 3b: silhouette antialiasing, one invocation per sample of a listed
// pixel (2x2 samples at +-1/4 pixel) and one dispatch per depth slab. A
// sample's ray polynomial comes from the column table at its own u (pass
// 1 makes them at the samples' half-pixel columns), so it is exact: the
// first-order c(u) + du c_u(u) this pass used before has the error
// du^2/2 c_uu, which grows as (d du)^2 and from degree 8 on moved the
// samples visibly (docs/DESIGN.md, "Silhouette antialiasing").
//
// One root search per invocation on purpose: with two in one invocation
// (two samples, or a loop over slabs) llvmpipe (Mesa 22.3) returned roots
// that depended on which samples shared a SIMD group, so the pictures
// changed from run to run.
//
// The dispatch for slab 0 runs every sample; a sample that misses there
// and whose ray enters a later slab is appended to the next slab's list,
// whose dispatch (indirect, sized by the appends) runs only those.
// llvmpipe runs the whole shader for every invocation, even one that
// returns at once, so a dispatch costs what it launches (docs/DESIGN.md).
layout(local_size_x = 64) in;
layout(location = 0) uniform int slab;
layout(location = 1) uniform int nsamples_i; // 4 x the listed pixels
#define nsamples uint(nsamples_i)
// The samples each slab's dispatch traces after the first: per slab the
// indirect dispatch's work groups, 1, 1 and the list's length; the lists
// of slabs 1, 3, ... and 2, 4, ... take turns in live_ids.
layout(std430, binding = AS_BIND_LIVE) buffer Live {
    uvec4 live[AS_PLAN_MAX_SLABS];
    uint live_ids[];
};

void append_next(uint sid)
{
    uint l = uint(slab + 1);
    uint i = atomicAdd(live[l].w, 1u);
    if ((i & 63u) == 0u)
        atomicAdd(live[l].x, 1u); // one more work group of 64
    live_ids[(l & 1u) * nsamples + i] = sid;
}

// Whether a ray whose clip interval is [a, b] (in w) enters a slab of its
// tile behind the one traced now (an empty slab's w0 lies past 1).
bool enters_later(int first, float a, float b)
{
    bool any = false;
    for (int j = slab + 1; j < grid.w; j++) {
        vec4 w = slots[first + j].info;
        any = any || (w.x < b && w.y > a);
    }
    return any;
}

// The first root of c on [ta, tb] (slab coordinates), or -1: the ray
// pass's search without its preconditioning and rounding bound, which a
// sample does not use (llvmpipe runs that code for every invocation).
REAL sample_root(REAL c[N], REAL ta, REAL tb)
{
    if (!has_sign_change(c))
        return -1.0;
    REAL cr[N];
    bern_restrict(c, ta, tb, cr);
    int iters;
    bool uncertain;
    REAL t = root_first(cr, iters, uncertain);
    return t < 0.0 ? t : ta + t * (tb - ta);
}

void main()
{
    uint id = gl_GlobalInvocationID.x +
              gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    if (id >= (slab == 0 ? nsamples : live[slab].w))
        return;
    uint sid = slab == 0 ? id : live_ids[uint(slab & 1) * nsamples + id];
    uint p = pixels[sid >> 2], k = sid & 3u;
    ivec2 pix = ivec2(p & 0xffffu, p >> 16);
    ivec2 tile = pix / dims.zw;
    int first = tile_slot[tile.y * grid.x + tile.x], slot = first + slab;
    vec2 off = vec2(float(k & 1u), float(k >> 1)) * 0.5 - 0.25;
    vec2 pq = vec2(pix) + off;
    Slot s = slots[slot];
    int base = sample_column_base(slot, 2 * (pix.x - int(s.info.z)) +
                                            int(k & 1u));
    REAL v = REAL((pq.y - s.ext.z) / (s.ext.w - s.ext.z));
    REAL bv[N], dbv[N], c[N], cv[N], cu[N];
    bern_basis(v, bv, dbv);
    contract(base, bv, dbv, c, cv);
    contract_u_poly(base, bv, cu);
    vec4 color = vec4(col_bg.rgb, 0.0);
    vec3 n, f;
    frustum_ray(pq, n, f);
    float a, b;
    bool clipped = clip_interval(n, f, a, b);
    float span = s.info.y - s.info.x;
    REAL ta = REAL(max(0.0, (a - s.info.x) / span));
    REAL tb = REAL(min(1.0, (b - s.info.x) / span));
    if (clipped && tb > ta) {
        REAL t = sample_root(c, ta, tb);
        if (t >= 0.0) {
            // dg/du, dg/dv, dg/dt at the hit from one basis
            REAL bt[N], dbt[N];
            bern_basis(t, bt, dbt);
            vec3 dg = vec3(0.0);
            for (int i = 0; i < N; i++)
                dg += vec3(cu[i] * bt[i], cv[i] * bt[i], c[i] * dbt[i]);
            vec3 nrm = surface_normal(pq, n, f, s, t, dg);
            color = any(isnan(nrm)) || any(isinf(nrm))
                        ? vec4(1.0, 0.0, 1.0, 1.0)
                        : vec4(shade(nrm, view_dir(n, f)), 1.0);
        }
    }
    samples[sid] = color;
    if (clipped && color.a < 0.5 && enters_later(first, a, b))
        append_next(sid);
}
