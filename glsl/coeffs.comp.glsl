// Pass 1: for every slot (a depth slab of an active tile) and every pixel
// column of it, the partial contraction over i of the slot's VFF,
//   H[col][j][k] = sum_i g_ijk B_i(u_col),  HU[col][j][k] = sum_i g_ijk B_i'(u_col),
// so that a pixel needs (DEG+1)^2 products instead of (DEG+1)^3. One
// invocation computes four k at once for every j of a column, so that the
// column's basis is formed once: H4[((slot*TW + col)*N + j)*NQ + k/4].
// The first of a column's NQ invocations also sums the rows' coefficient
// sizes, hmag[(slot*TW + col)*N + j] = sum_i B_i(u_col) m_ij, so that the
// ray pass's rounding bound costs N loads instead of N^2 (docs/DESIGN.md).
// With abs_tables, also HA[col][j][k] = sum_i |g_ijk| B_i(u_col), for the
// ray pass's rounding bound per coefficient (glsl/trace.glsl, coeff_err).
// With sample_cols, H and HU instead at the silhouette samples' 2 TW
// columns of each slot, u = (col2/2 + 1/4)/width, after all slots' pixel
// columns (trace.glsl, sample_column_base): the antialiasing pass forms
// its samples' rays from them exactly (docs/DESIGN.md).
layout(local_size_x = 64) in;
// Nonzero: only the size tables (the column tables came from the CPU).
layout(location = 0) uniform int sizes_only;
// Nonzero: the HA tables too (the ray pass lists uncertain pixels).
layout(location = 1) uniform int abs_tables;
// Nonzero: the samples' column tables (H and HU only).
layout(location = 2) uniform int sample_cols;
// G through a buffer texture in float, like H in the later passes
// (glsl/common.glsl says why).
#if defined(REAL_IS_DOUBLE)
#define G_FETCH(i) G4[i]
#else
layout(binding = AS_UNIT_G_TEX) uniform samplerBuffer g_tex;
#define G_FETCH(i) texelFetch(g_tex, int(i))
#endif

void main()
{
    uint id = gl_GlobalInvocationID.x +
              gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    uint cols = uint(dims.z) * (sample_cols != 0 ? 2u : 1u);
    uint per_col = uint(N * NQ), per_slot = cols * uint(NQ);
    uint slot = id / per_slot;
    if (slot >= uint(grid.z))
        return;
    uint rem = id - slot * per_slot;
    uint col = rem / uint(NQ), q = rem - col * uint(NQ);
    Slot s = slots[slot];
    if (s.info.x >= float(AS_SLAB_EMPTY_W0))
        return; // the slab cannot hold the surface (see src/plan.c)
    float x = sample_cols != 0 ? 0.5 * float(col) + 0.25 : float(col) + 0.5;
    REAL u = REAL(x / (s.ext.y - s.ext.x));
    REAL b[N], db[N];
    bern_basis(u, b, db);
    uint cbase = (slot * uint(dims.z) + col) * uint(N);
    uint gbase = slot * uint(N * N);
    if (q == 0u && sample_cols == 0)
        for (int j = 0; j < N; j++) {
            float m = 0.0;
            for (int i = 0; i < N; i++)
                m += float(b[i]) * gmag[gbase + uint(i * N + j)];
            hmag[cbase + uint(j)] = m;
        }
    for (int j = 0; j < N; j++) {
        VEC4 h = VEC4(0.0), hu = VEC4(0.0), ha = VEC4(0.0);
        uint base = slot * uint(N * N * NQ) + uint(j * NQ) + q;
        for (int i = 0; i < N; i++) {
            VEC4 g = G_FETCH(base + uint(i) * per_col);
            h += b[i] * g;
            hu += db[i] * g;
            ha += b[i] * abs(g);
        }
        uint o = (cbase + uint(j)) * uint(NQ) + q;
        if (sample_cols != 0) {
            o = uint(sample_column_base(int(slot), int(col)) + j * NQ) + q;
            H4[o] = h;
            HU4[o] = hu;
            continue;
        }
        if (sizes_only == 0) {
            H4[o] = h;
            HU4[o] = hu;
        }
        if (abs_tables != 0)
            HA4[o] = ha;
    }
}
