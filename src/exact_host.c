/*
 * The certified module's way back into the library (built into
 * libalgsurf-exact.so only). The module's code calls the library's
 * functions by their names; here those names forward to the host table
 * that the library passed to as__exact_open, so the module needs no
 * symbol of the program that opened it (it is linked -z defs and
 * -Bsymbolic: these definitions are the ones it uses). A program linked
 * with the module's objects itself leaves this file out and has the
 * library's own definitions.
 */
#include "exact.h"

static as__exact_host host;

__attribute__((visibility("default"))) const as__exact_api *
as__exact_open(const as__exact_host *h)
{
    if (h->abi != AS__EXACT_ABI || h->scene_size != sizeof(as_scene))
        return NULL;
    host = *h;
    return &as__exact_builtin;
}

as_status as__fail(as_status s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    s = host.vfail(s, fmt, ap);
    va_end(ap);
    return s;
}

void as__error_prefix(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    host.verror_prefix(fmt, ap);
    va_end(ap);
}

double as__normalize(double v[3])
{
    return host.normalize(v);
}

void as_clip_resolve(const as_clip *in, as_clip *out)
{
    host.clip_resolve(in, out);
}

int as_clip_interval(const as_clip *clip, const double n[3],
                     const double f[3], double *w0, double *w1)
{
    return host.clip_interval(clip, n, f, w0, w1);
}

as_status as_frustum_fit(const as_camera *cam, const as_clip *clip,
                         int width, int height, as_frustum *out)
{
    return host.frustum_fit(cam, clip, width, height, out);
}

void as_frustum_ray(const as_frustum *fr, double px, double py, double n[3],
                    double f[3])
{
    host.frustum_ray(fr, px, py, n, f);
}

double as_equation_gradient(const as_equation *eq, const double p[3],
                            double grad[3])
{
    return host.equation_gradient(eq, p, grad);
}
