/* libFuzzer target: the surface file reader (as_scene_load_text), the
 * compile step, and for scenes of low degree a tiny reference render
 * (direct path, both root finders) and the GL renderer's frame plan
 * (src/plan.c: octree, tiles, slabs, column tables; also a draft
 * frame's, with its coarse octree) and the CPU ray caster's whole frame
 * (src/cpu_trace.c: plan, rays, the re-trace of its doubts,
 * antialiasing), so the camera fit, the clip intervals, the planning and
 * the root finders see the fuzzed numbers too. */
#include "internal.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Image size and degree bound of the render: a few hundred root finds at
 * most, so one execution stays well under a millisecond. */
enum { W = 4, H = 3, MAX_RENDER_DEGREE = 8 };

static void render(const as_scene *s)
{
    float depth[W * H], normal[3 * W * H];
    uint8_t status[W * H];
    static const as_root_method methods[] = {AS_ROOT_KNOT, AS_ROOT_BEZIER};
    for (size_t m = 0; m < sizeof methods / sizeof methods[0]; m++) {
        as_ref_desc desc = {.method = methods[m]};
        /* A refusal (identically zero, eye on the target) is fine. */
        (void)as_reference_render(s, W, H, &desc, depth, normal, status);
    }
    /* The frame plan, in auto precision with the CPU column tables (every
     * step of it); one plan reused, as the renderer does. */
    as_frustum fr;
    if (as_frustum_fit(&s->camera, &s->clip, 2 * W, 2 * H, &fr) != AS_OK)
        return;
    as_plan plan;
    as__plan_init(&plan);
    as_plan_opts po = {.coeffs = AS_COEFFS_COLUMNS_CPU};
    (void)as__plan_frame(&plan, s->eq, &fr, &s->clip, &po);
    po = (as_plan_opts){.slabs = 3, .precision = AS_PRECISION_DOUBLE};
    (void)as__plan_frame(&plan, s->eq, &fr, &s->clip, &po);
    as__plan_free(&plan);
    /* a draft frame's plan, which builds its own coarse octree */
    as__plan_init(&plan);
    po = (as_plan_opts){.draft = 1};
    (void)as__plan_frame(&plan, s->eq, &fr, &s->clip, &po);
    as__plan_free(&plan);
    /* the CPU ray caster, on this thread */
    as_cpu_renderer *cr;
    if (as_cpu_renderer_create(&cr) == AS_OK) {
        uint8_t rgba[4 * 4 * W * H];
        float d2[4 * W * H];
        as_render_opts ro = {.threads = 1};
        (void)as_cpu_renderer_draw(cr, s, 2 * W, 2 * H, &ro, rgba, d2, NULL);
        as_cpu_renderer_destroy(cr);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    as_scene s;
    as_scene_init(&s);
    if (as_scene_load_text(&s, text, "<fuzz>.surf") == AS_OK &&
        as_scene_compile(&s) == AS_OK &&
        as_equation_degree(s.eq) <= MAX_RENDER_DEGREE)
        render(&s);
    as_scene_free(&s);
    free(text);
    return 0;
}
