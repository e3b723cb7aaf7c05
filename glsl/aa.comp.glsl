// Pass 3b: silhouette antialiasing, one invocation per sample of a listed
// pixel (2x2 samples at +-1/4 pixel) and one dispatch per depth slab: a
// sample not yet hit in a slab in front is traced in this one. A sample's
// ray polynomial comes from its pixel's column table to first order in u:
// c(u + du) = c(u) + du c_u(u), with c_u from the u-derivative table; the
// error, du^2/2 c_uu with du a quarter pixel in tile units, is far below
// what coverage needs.
//
// One root search per invocation on purpose: with two in one invocation
// (two samples, or a loop over slabs) llvmpipe (Mesa 22.3) returned roots
// that depended on which samples shared a SIMD group, so the pictures
// changed from run to run.
layout(local_size_x = 64) in;
layout(location = 0) uniform int slab;

void main()
{
    uint id = gl_GlobalInvocationID.x;
    if (id >= 4u * count || (slab > 0 && samples[id].a > 0.5))
        return;
    uint p = pixels[id >> 2], k = id & 3u;
    ivec2 pix = ivec2(p & 0xffffu, p >> 16);
    ivec2 tile = pix / dims.zw;
    int slot = tile_slot[tile.y * grid.x + tile.x] + slab;
    vec2 off = vec2(float(k & 1u), float(k >> 1)) * 0.5 - 0.25;
    vec2 pq = vec2(pix) + off;
    Slot s = slots[slot];
    int base = column_base(slot, pix.x - int(s.info.z));
    REAL v = REAL((pq.y - s.ext.z) / (s.ext.w - s.ext.z));
    REAL bv[N], dbv[N], c[N], cv[N], cu[N];
    bern_basis(v, bv, dbv);
    contract(base, bv, dbv, c, cv);
    contract_u_poly(base, bv, cu);
    REAL du = REAL(off.x / (s.ext.y - s.ext.x));
    for (int i = 0; i < N; i++)
        c[i] += du * cu[i];
    vec4 color = vec4(col_bg.rgb, 0.0);
    vec3 n, f;
    frustum_ray(pq, n, f);
    REAL ta, tb;
    if (tile_interval(n, f, s, ta, tb)) {
        REAL near;
        bool lost;
        int iters = 0;
        REAL t = tile_root(c, ta, tb, near, lost, iters);
        if (t >= 0.0) {
            vec3 dg = vec3(bern_eval(cu, t), bern_eval(cv, t),
                           bern_eval_deriv(c, t));
            vec3 nrm = surface_normal(pq, n, f, s, t, dg);
            color = any(isnan(nrm)) || any(isinf(nrm))
                        ? vec4(1.0, 0.0, 1.0, 1.0)
                        : vec4(shade(nrm, view_dir(n, f)), 1.0);
        }
    }
    samples[id] = color;
}
