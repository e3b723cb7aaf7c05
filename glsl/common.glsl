// Shared declarations: the frame's data, Bernstein helpers, rays.
// The host defines DEG (the degree), REAL (float or double) and KMAX, and
// every value shared with the C code under its C name (AS_GLSL_SHARED in
// src/gl_internal.h: clip kinds, root finders, depth markers, bindings).
//
// Every loop has constant bounds: Mesa 22.3's llvmpipe miscompiled nested
// loops whose bounds depend on the outer index. The hot Bernstein and
// contraction loops are generated fully unrolled for the degree (the file
// kernels.glsl that follows this one, from src/gl_kernels.c):
//   bern_basis(t, b, db)    B_i(t) and B_i'(t)
//   bern_eval(c, t), bern_eval_deriv(c, t), bern_eval2(c, t, p, dp)
//   bern_split(c, t, l, r), bern_left(c, t), bern_right(c, t)
//   first_zero_uniform(c, x), has_sign_change(c), isolated(c)
//   contract(base, bv, dbv, c, cv), contract_u_poly(base, bv, cu)
//   first_change(c), knot_window, knot_first_change, knot_shift,
//   knot_greville, knot_insert, knot_cluster (knot insertion only)
#define N (DEG + 1)
// The knot-insertion window (glsl/roots.glsl): coefficient and knot slots.
#define KW (2 * DEG + 2)
#define KT (KW + DEG - 1)
// Coefficient tables hold k in groups of four: one vector load per group.
#define NQ ((N + 3) / 4)
#if defined(REAL_IS_DOUBLE)
#define VEC4 dvec4
#else
#define VEC4 vec4
#endif

// One record per frame (std140; mirrors as_gl_frame in src/renderer.c).
// A uniform block: the same for every pixel, so llvmpipe reads it once.
layout(std140, binding = AS_BIND_FRAME) uniform Frame {
    vec4 near_c[4];    // image frustum corners, pixel (0,0) (W-1,0) (0,H-1) (W-1,H-1)
    vec4 far_c[4];
    vec4 clip_a;       // sphere: centre, radius | box: min corner
    vec4 clip_b;       // box: max corner; .w: the clip kind, AS_CLIP_*
    vec4 cam_eye;      // .w: 1 for parallel projection
    vec4 cam_right;
    vec4 cam_up;
    vec4 cam_fwd;
    vec4 col_front;
    vec4 col_back;
    vec4 col_bg;
    vec4 light_dir[AS_MAX_LIGHTS];
    vec4 light_col[AS_MAX_LIGHTS];
    vec4 shading;      // ambient, specular, shininess, number of lights
    ivec4 dims;        // image width, height, tile width, tile height
    ivec4 grid;        // tiles across, tiles up, slots, slabs per tile
};

// Slots: one depth slab of an active tile, the tile's slabs consecutive
// from front to back. ext = pixel extent (pa, pb, qa, qb) of the VFF
// domain, info = (w0, w1, first pixel column, first pixel row), w the
// image frustum's ray parameter; w0 = AS_SLAB_EMPTY_W0 (past 1) marks a
// slab that cannot hold the surface, which no ray enters.
struct Slot {
    vec4 ext;
    vec4 info;
    vec4 err; // .x: its rays' error beyond their rounding (trace.glsl)
};
layout(std430, binding = AS_BIND_SLOTS) readonly buffer Slots { Slot slots[]; };
// Each slot's VFF coefficients g_ijk: G4[((slot*N + i)*N + j)*NQ + k/4].
layout(std430, binding = AS_BIND_G) readonly buffer Gbuf { VEC4 G4[]; };
// First slot of each grid tile, -1 for none.
layout(std430, binding = AS_BIND_TILESLOT) readonly buffer TileSlot { int tile_slot[]; };
// The column tables of pass 1 (written there, read by the later passes):
// H4[((slot*TW + col)*N + j)*NQ + k/4], HU4 the same with B_i'(u).
#ifndef H_ACCESS
#define H_ACCESS readonly
#endif
layout(std430, binding = AS_BIND_H) H_ACCESS buffer Hbuf { VEC4 H4[]; };

// The silhouette samples' column tables (pass 1's second dispatch), after
// every slot's pixel columns: per slot 2 TW columns, col2 = 2 col + 0 for
// the samples a quarter pixel left of column col's centre, + 1 for those
// a quarter pixel right of it.
int sample_column_base(int slot, int col2)
{
    return ((grid.z + 2 * slot) * dims.z + col2) * N * NQ;
}
layout(std430, binding = AS_BIND_HU) H_ACCESS buffer HUbuf { VEC4 HU4[]; };
// HA4 the same with |g_ijk|: the sizes that bound the ray's rounding per
// coefficient (glsl/trace.glsl, coeff_err).
layout(std430, binding = AS_BIND_HA) H_ACCESS buffer HAbuf { VEC4 HA4[]; };
// The passes after pass 1 read the tables through buffer textures over the
// same buffers: llvmpipe (Mesa 22.3) loads a storage buffer at per-pixel
// addresses one lane at a time, and a texel fetch as one gather, which
// made the contraction about 2x cheaper (docs/DESIGN.md). There is no
// texture format for doubles, so double reads the buffers.
#if defined(REAL_IS_DOUBLE)
#define H_FETCH(i) H4[i]
#define HU_FETCH(i) HU4[i]
#define HA_FETCH(i) HA4[i]
#else
layout(binding = AS_UNIT_H_TEX) uniform samplerBuffer h_tex;
layout(binding = AS_UNIT_HU_TEX) uniform samplerBuffer hu_tex;
layout(binding = AS_UNIT_HA_TEX) uniform samplerBuffer ha_tex;
#define H_FETCH(i) texelFetch(h_tex, i)
#define HU_FETCH(i) texelFetch(hu_tex, i)
#define HA_FETCH(i) texelFetch(ha_tex, i)
#endif
// The sizes that scale a ray's rounding bound: per slot m_ij = max_k |g_ijk|,
// gmag[(slot*N + i)*N + j] (from the plan), and their column tables of
// pass 1, hmag[(slot*TW + col)*N + j] = sum_i B_i(u_col) m_ij.
layout(std430, binding = AS_BIND_GMAG) readonly buffer Gmag { float gmag[]; };
layout(std430, binding = AS_BIND_HMAG) H_ACCESS buffer Hmag { float hmag[]; };

// Near and far points of the image ray through pixel position pq.
void frustum_ray(vec2 pq, out vec3 n, out vec3 f)
{
    vec2 uv = pq / vec2(max(dims.xy - 1, ivec2(1)));
    n = mix(mix(near_c[0].xyz, near_c[1].xyz, uv.x),
            mix(near_c[2].xyz, near_c[3].xyz, uv.x), uv.y);
    f = mix(mix(far_c[0].xyz, far_c[1].xyz, uv.x),
            mix(far_c[2].xyz, far_c[3].xyz, uv.x), uv.y);
}

// Parameter interval of n->f inside the clip region, within [0,1].
bool clip_interval(vec3 n, vec3 f, out float a, out float b)
{
    vec3 d = f - n;
    a = 0.0;
    b = 1.0;
    if (clip_b.w == float(AS_CLIP_SPHERE)) {
        vec3 oc = n - clip_a.xyz;
        float A = dot(d, d), B = dot(oc, d);
        float C = dot(oc, oc) - clip_a.w * clip_a.w;
        float disc = B * B - A * C;
        if (disc < 0.0)
            return false;
        float sq = sqrt(disc);
        a = max(a, (-B - sq) / A);
        b = min(b, (-B + sq) / A);
    } else if (clip_b.w == float(AS_CLIP_BOX)) {
        vec3 inv = 1.0 / d; // +-inf on axis-parallel rays is fine here
        vec3 t0 = (clip_a.xyz - n) * inv, t1 = (clip_b.xyz - n) * inv;
        vec3 lo = min(t0, t1), hi = max(t0, t1);
        a = max(a, max(lo.x, max(lo.y, lo.z)));
        b = min(b, min(hi.x, min(hi.y, hi.z)));
    }
    return b > a;
}
