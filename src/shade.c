/* Default style and Blinn-Phong shading on the CPU (the same model as
 * glsl/shade.glsl). */
#include "internal.h"

#include <math.h>
#include <string.h>

void as_style_default(as_style *out)
{
    static const as_style def = {
        .front = {0.96f, 0.72f, 0.22f},
        .back = {0.30f, 0.52f, 0.86f},
        .background = {1, 1, 1, 1},
        .ambient = 0.2f,
        .specular = 0.35f,
        .shininess = 40,
        .nlights = 3,
        .light = {
            {{-0.45f, 0.6f, 1.0f}, {0.78f, 0.78f, 0.76f}},
            {{0.8f, 0.15f, 0.55f}, {0.32f, 0.33f, 0.36f}},
            {{0.1f, -0.9f, 0.3f}, {0.22f, 0.22f, 0.22f}},
        },
    };
    *out = def;
}

void as_style_resolve(const as_style *in, as_style *out)
{
    as_style def;
    as_style_default(&def);
    *out = *in;
    if (!(out->shininess > 0))
        out->shininess = def.shininess;
    if (out->nlights <= 0 || out->nlights > AS_MAX_LIGHTS) {
        out->nlights = def.nlights;
        memcpy(out->light, def.light, sizeof def.light);
    }
}

void as__light_world(const as_frustum *fr, const float dir[3],
                     double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = dir[0] * fr->right[i] + dir[1] * fr->up[i] -
                 dir[2] * fr->forward[i];
    as__unit3(out);
}

/* e where it is a whole number the highlight's power takes by
 * squaring (spec_pow), else 0. */
static unsigned whole_power(double e)
{
    return e >= 1 && e <= 1024 && e == floor(e) ? (unsigned)e : 0;
}

/* x^e for x in [0, 1], the highlight's power: by squaring where e is a
 * whole number n = whole_power(e) (the default shininess 40 takes 7
 * multiplications; pow was 5% of the Barth sextic's frame on the CPU ray
 * caster), pow elsewhere. Within a few units in the last place of pow,
 * far below a colour level (the 51 gallery surfaces drew the same
 * bytes). */
static double spec_pow(double x, double e, unsigned n)
{
    if (!n)
        return pow(x, e);
    double r = 1;
    for (;;) {
        if (n & 1)
            r *= x;
        n >>= 1;
        if (!n)
            return r;
        x *= x;
    }
}

void as__shade_lit(const as_style *st, const double (*L)[3],
                   const double nrm[3], const double view[3], float rgb[3])
{
    double n[3] = {nrm[0], nrm[1], nrm[2]};
    int front = as__dot(n, view) >= 0;
    if (!front)
        for (int i = 0; i < 3; i++)
            n[i] = -n[i];
    const float *base = front ? st->front : st->back;
    double diff[3] = {st->ambient, st->ambient, st->ambient};
    double spec[3] = {0, 0, 0};
    unsigned whole = whole_power(st->shininess);
    for (int l = 0; l < st->nlights; l++) {
        const as_light *li = &st->light[l];
        double H[3];
        for (int i = 0; i < 3; i++)
            H[i] = L[l][i] + view[i];
        as__unit3(H);
        double nl = as__fmax(0, as__dot(n, L[l]));
        double nh =
            nl > 0 ? spec_pow(as__fmax(0, as__dot(n, H)), st->shininess, whole)
                   : 0;
        for (int i = 0; i < 3; i++) {
            diff[i] += nl * li->color[i];
            spec[i] += nh * li->color[i];
        }
    }
    for (int i = 0; i < 3; i++)
        rgb[i] =
            (float)as__fmin(1, base[i] * diff[i] + st->specular * spec[i]);
}

/* ---- four hits at once (the CPU ray caster's): as__shade_lit's
 * operations in its order on each lane, so the same bits ---- */

/* as__fmax(0, x) and as__fmin(1, x) per lane (x a plain variable). */
#define V4_MAX0(x) AS_V4_SEL((0.0 > (x)) | ((x) != (x)), AS_V4_SPLAT(0.0), (x))
#define V4_MIN1(x) AS_V4_SEL((1.0 < (x)) | ((x) != (x)), AS_V4_SPLAT(1.0), (x))

/* spec_pow per lane, *x replaced: the same squarings for all four where
 * e is whole. */
static inline void v4_spec_pow(as__v4d *x, double e, unsigned n)
{
    if (!n) {
        for (int k = 0; k < 4; k++)
            (*x)[k] = pow((*x)[k], e);
        return;
    }
    as__v4d r = AS_V4_SPLAT(1.0), y = *x;
    for (;;) {
        if (n & 1)
            r *= y;
        n >>= 1;
        if (!n)
            break;
        y *= y;
    }
    *x = r;
}

/* as__shade_lit4's body, cloned: static, as every cloned kernel here is
 * (clang 14 emits no ifunc for an external function with clones that its
 * own file does not call). */
AS_AVX2_CLONES static void shade_lit4(const as_style *st,
                                      const double (*L)[3],
                                      const as__v4d nrm[3],
                                      const as__v4d view[3], float rgb[4][3])
{
    as__v4d nv = AS_V4_DOT(nrm, view), len;
    as__v4l front = nv >= 0.0;
    as__v4d n[3], base[3], diff[3], spec[3];
    for (int i = 0; i < 3; i++) {
        n[i] = AS_V4_SEL(front, nrm[i], -nrm[i]);
        base[i] = AS_V4_SEL(front, AS_V4_SPLAT(st->front[i]),
                             AS_V4_SPLAT(st->back[i]));
        diff[i] = AS_V4_SPLAT(st->ambient);
        spec[i] = AS_V4_SPLAT(0);
    }
    unsigned whole = whole_power(st->shininess);
    for (int l = 0; l < st->nlights; l++) {
        const as_light *li = &st->light[l];
        as__v4d H[3], Ll[3];
        for (int i = 0; i < 3; i++) {
            Ll[i] = AS_V4_SPLAT(L[l][i]);
            H[i] = Ll[i] + view[i];
        }
        as__v4_unit3(H, &len);
        as__v4d nl = AS_V4_DOT(n, Ll), nh = AS_V4_DOT(n, H);
        nl = V4_MAX0(nl);
        nh = V4_MAX0(nh);
        v4_spec_pow(&nh, st->shininess, whole);
        nh = AS_V4_SEL(nl > 0.0, nh, AS_V4_SPLAT(0.0));
        for (int i = 0; i < 3; i++) {
            diff[i] += nl * (double)li->color[i];
            spec[i] += nh * (double)li->color[i];
        }
    }
    for (int i = 0; i < 3; i++) {
        as__v4d c = base[i] * diff[i] + (double)st->specular * spec[i];
        c = V4_MIN1(c);
        for (int k = 0; k < 4; k++)
            rgb[k][i] = (float)c[k];
    }
}

void as__shade_lit4(const as_style *st, const double (*L)[3],
                    const as__v4d nrm[3], const as__v4d view[3],
                    float rgb[4][3])
{
    shade_lit4(st, L, nrm, view, rgb);
}

void as__shade(const as_style *st, const as_frustum *fr, const double nrm[3],
               const double view[3], float rgb[3])
{
    double L[AS_MAX_LIGHTS][3];
    for (int l = 0; l < st->nlights; l++)
        as__light_world(fr, st->light[l].dir, L[l]);
    as__shade_lit(st, (const double(*)[3])L, nrm, view, rgb);
}
