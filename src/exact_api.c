/* The certified module's API table (internal.h, as__exact_api): what the
 * library calls once it has opened libalgsurf-exact.so, and what a
 * program linked with the module's objects uses directly. */
#include "exact.h"

const as__exact_api as__exact_builtin = {
    .abi = AS__EXACT_ABI,
    .scene_size = sizeof(as_scene),
    .render = as__x_render,
    .pixels = as__x_pixels,
    .ball_create = as__x_ball_create,
    .ball_destroy = as__x_ball_destroy,
    .ball_first = as__x_ball_first,
};
