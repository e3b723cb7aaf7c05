// Pass 3a: count the pixels flagged not a finite number, and find the
// pixels on silhouettes (a neighbour differs in hit/miss, or its depth
// jumps) and list them for pass 3b, so that the supersampling runs on a
// packed list instead of leaving most SIMD lanes idle.
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = AS_UNIT_DEPTH_TEX) uniform sampler2D depth_tex;
#if SING
layout(binding = AS_UNIT_SING_TEX) uniform sampler2D sing_tex;
#endif

// A neighbour across a silhouette or a depth jump makes the pixel an edge
// only if their colours differ by more than CONTRAST in some channel:
// samples of two sheets in about the same shade would change nothing
// visible (surf and jsurf decide by colour alone; docs/DESIGN.md).
#define JUMP 0.004
#define CONTRAST (4.0 / 255.0)
layout(location = 0) uniform bool antialias;
layout(binding = AS_UNIT_COLOR_TEX) uniform sampler2D color_tex;

void main()
{
    ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(pix, dims.xy)))
        return;
    ivec2 tile = pix / dims.zw;
    if (tile_slot[tile.y * grid.x + tile.x] < 0)
        return;
    float d = texelFetch(depth_tex, pix, 0).r;
    if (d == float(AS_DEPTH_NONFINITE))
        atomicAdd(nonfinite, 1u);
#if SING
    if (texelFetch(sing_tex, pix, 0).r < SING_KAPPA)
        atomicAdd(singular, 1u);
#endif
    if (!antialias)
        return;
    bool edge = false;
    vec3 cp = texelFetch(color_tex, pix, 0).rgb;
#if SING
    bool flagged = texelFetch(sing_tex, pix, 0).r < SING_KAPPA;
#endif
    ivec2 o[4] = ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));
    for (int i = 0; i < 4; i++) {
        ivec2 q = clamp(pix + o[i], ivec2(0), dims.xy - 1);
        float e = texelFetch(depth_tex, q, 0).r;
        vec3 dc = abs(texelFetch(color_tex, q, 0).rgb - cp);
        bool jump = (d >= 0.0) != (e >= 0.0) || (d >= 0.0 && abs(d - e) > JUMP);
        bool differ = max(dc.r, max(dc.g, dc.b)) > CONTRAST;
#if SING
        // a marked pixel has the highlight's colour: flagged pixels are
        // judged by the geometry alone, so that marking lists the same
        // pixels as detecting
        differ = differ || flagged || texelFetch(sing_tex, q, 0).r < SING_KAPPA;
#endif
        edge = edge || (jump && differ);
    }
    if (edge)
        pixels[atomicAdd(count, 1u)] = uint(pix.x) | uint(pix.y) << 16;
}
