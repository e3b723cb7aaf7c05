// The silhouette passes' shared buffers: the list of pixels that pass 3a
// (edges.comp.glsl) finds and the samples that pass 3b (aa.comp.glsl)
// traces for pass 3c (blend.comp.glsl). Read-only, except in the pass
// that writes them: the host defines EDGES_ACCESS or SAMPLES_ACCESS there.
#ifndef EDGES_ACCESS
#define EDGES_ACCESS readonly
#endif
#ifndef SAMPLES_ACCESS
#define SAMPLES_ACCESS readonly
#endif
layout(std430, binding = AS_BIND_EDGES) EDGES_ACCESS buffer EdgeList {
    uint count;          // silhouette pixels listed
    uint nonfinite;      // pixels flagged not a finite number
    uint singular;       // pixels flagged singular (with SING)
    uint pad;
    uint pixels[];       // packed x | y << 16
};
// Per sample (4 per listed pixel): its colour, alpha 1 once a slab has hit.
layout(std430, binding = AS_BIND_SAMPLES) SAMPLES_ACCESS buffer Samples {
    vec4 samples[];
};
