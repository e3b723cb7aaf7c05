/*
 * Cameras, image frusta fitted to the clip region, clip intervals of rays,
 * and screen tiles with their own depth range.
 *
 * Depth s of a point X is F.(X - E): the distance along the unit view
 * direction F from the eye E (for parallel projection, from the plane
 * through E). Near and far planes are planes of constant depth, so the
 * global ray parameter w and the depth are related by
 * s = s_near + w (s_far - s_near) on every ray.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

double as__normalize(double v[3])
{
    return as__unit3(v);
}

static void axpy3(const double a[3], double s, const double b[3], double o[3])
{
    for (int i = 0; i < 3; i++)
        o[i] = a[i] + s * b[i];
}

/* ---- defaults ---- */

static int all_zero3(const double v[3])
{
    return v[0] == 0 && v[1] == 0 && v[2] == 0;
}

void as_clip_resolve(const as_clip *in, as_clip *out)
{
    *out = *in;
    if (out->kind == AS_CLIP_BOX) {
        int ok = 1;
        for (int i = 0; i < 3; i++)
            ok &= out->hi[i] > out->lo[i];
        if (!ok)
            out->kind = AS_CLIP_SPHERE;
        else
            for (int i = 0; i < 3; i++)
                out->center[i] = 0.5 * (out->lo[i] + out->hi[i]);
    }
    if (out->kind != AS_CLIP_BOX && !(out->radius > 0))
        out->radius = 2.0;
}

/* Centre and radius of a sphere around the clip region. */
static void clip_bounds(const as_clip *c, double center[3], double *radius)
{
    memcpy(center, c->center, 3 * sizeof(double));
    if (c->kind == AS_CLIP_BOX) {
        double h[3];
        for (int i = 0; i < 3; i++)
            h[i] = 0.5 * (c->hi[i] - c->lo[i]);
        *radius = sqrt(as__dot(h, h));
    } else {
        *radius = c->radius;
    }
}

void as_camera_resolve(const as_camera *in, const as_clip *clip_in,
                       as_camera *out)
{
    as_clip clip;
    as_clip_resolve(clip_in, &clip);
    double c[3], r;
    clip_bounds(&clip, c, &r);
    *out = *in;
    if (!(out->fov_deg > 0 && out->fov_deg < 179))
        out->fov_deg = 30;
    if (all_zero3(out->up))
        out->up[2] = 1;
    if (!(in->given & AS_CAMERA_TARGET) && all_zero3(in->target))
        memcpy(out->target, c, sizeof c);
    if (!(in->given & AS_CAMERA_EYE) && all_zero3(in->eye)) {
        /* An oblique view that fits the clip region's bounding sphere. */
        double dir[3] = {0.52, -0.78, 0.35};
        as__normalize(dir);
        double dist = 1.02 * r / sin(out->fov_deg * M_PI / 360);
        axpy3(out->target, dist, dir, out->eye);
    }
    if (out->orthographic && !(out->ortho_height > 0))
        out->ortho_height = 2.04 * r;
    out->given = AS_CAMERA_EYE | AS_CAMERA_TARGET;
}

/* ---- the image frustum ---- */

/* Ray origin and direction (forward component 1) through pixel position
 * (px, py) of a frustum whose near/far corners are not yet set. */
static void camera_ray(const as_frustum *fr, double px, double py, double o[3],
                       double dir[3])
{
    double tx = fr->extent_x, ty = fr->extent_y;
    double x = fr->width > 0 ? (2 * (px + 0.5) / fr->width - 1) : 0;
    double y = fr->height > 0 ? (2 * (py + 0.5) / fr->height - 1) : 0;
    for (int i = 0; i < 3; i++) {
        double side = x * tx * fr->right[i] + y * ty * fr->up[i];
        if (fr->orthographic) {
            o[i] = fr->eye[i] + side;
            dir[i] = fr->forward[i];
        } else {
            o[i] = fr->eye[i];
            dir[i] = fr->forward[i] + side;
        }
    }
}

static double depth_of(const as_frustum *fr, const double x[3])
{
    double d[3] = {x[0] - fr->eye[0], x[1] - fr->eye[1], x[2] - fr->eye[2]};
    return as__dot(d, fr->forward);
}

/* The pyramid (or prism) of rays through a rectangle of pixel positions. */
typedef struct pyramid {
    double o[4][3], d[4][3];   /* corner rays: o + s d, s = depth        */
    double n[4][3], p0[4][3];  /* inward side planes n.(X - p0) >= 0     */
} pyramid;

static void pyramid_make(const as_frustum *fr, double pa, double pb,
                         double qa, double qb, pyramid *P)
{
    double px[4] = {pa, pb, pa, pb}, py[4] = {qa, qa, qb, qb};
    for (int c = 0; c < 4; c++)
        camera_ray(fr, px[c], py[c], P->o[c], P->d[c]);
    double oc[3], dc[3];
    camera_ray(fr, 0.5 * (pa + pb), 0.5 * (qa + qb), oc, dc);
    static const int edge[4][2] = {{0, 1}, {1, 3}, {3, 2}, {2, 0}};
    for (int f = 0; f < 4; f++) {
        int a = edge[f][0], b = edge[f][1];
        double *n = P->n[f];
        if (fr->orthographic) {
            double ab[3] = {P->o[b][0] - P->o[a][0], P->o[b][1] - P->o[a][1],
                            P->o[b][2] - P->o[a][2]};
            as__cross(ab, fr->forward, n);
        } else {
            as__cross(P->d[a], P->d[b], n);
        }
        as__normalize(n);
        memcpy(P->p0[f], P->o[a], sizeof P->p0[f]);
        double probe[3];
        axpy3(oc, 1.0, dc, probe);
        double rel[3] = {probe[0] - P->p0[f][0], probe[1] - P->p0[f][1],
                         probe[2] - P->p0[f][2]};
        if (as__dot(n, rel) < 0)
            for (int i = 0; i < 3; i++)
                n[i] = -n[i];
    }
}

static double plane_dist(const pyramid *P, int f, const double x[3])
{
    double rel[3] = {x[0] - P->p0[f][0], x[1] - P->p0[f][1],
                     x[2] - P->p0[f][2]};
    return as__dot(P->n[f], rel);
}

static int inside_pyramid(const pyramid *P, const double x[3], double eps)
{
    for (int f = 0; f < 4; f++)
        if (plane_dist(P, f, x) < -eps)
            return 0;
    return 1;
}

typedef struct range {
    double lo, hi;
    int any;
} range;

static void range_add(range *r, double s)
{
    if (!r->any) {
        r->lo = r->hi = s;
        r->any = 1;
    } else {
        r->lo = fmin(r->lo, s);
        r->hi = fmax(r->hi, s);
    }
}

/* Depth range of sphere (c, R) inside the pyramid. */
static void sphere_range(const as_frustum *fr, const pyramid *P,
                         const double c[3], double R, range *out)
{
    double eps = 1e-9 * R, x[3];
    /* Front-most and back-most points of the sphere. */
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        axpy3(c, sgn * R, fr->forward, x);
        if (inside_pyramid(P, x, eps))
            range_add(out, depth_of(fr, x));
    }
    /* Where the corner rays cross the sphere. */
    for (int k = 0; k < 4; k++) {
        double oc[3] = {P->o[k][0] - c[0], P->o[k][1] - c[1],
                        P->o[k][2] - c[2]};
        double a = as__dot(P->d[k], P->d[k]), b = as__dot(oc, P->d[k]);
        double disc = b * b - a * (as__dot(oc, oc) - R * R);
        if (disc < 0)
            continue;
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            double s = (-b + sgn * sqrt(disc)) / a;
            axpy3(P->o[k], s, P->d[k], x);
            range_add(out, depth_of(fr, x));
        }
    }
    /* Depth extremes of each side plane's disk, where inside the face. */
    for (int f = 0; f < 4; f++) {
        double dist = plane_dist(P, f, c), r2 = R * R - dist * dist;
        if (r2 <= 0)
            continue;
        double cc[3], g[3];
        axpy3(c, -dist, P->n[f], cc);
        axpy3(fr->forward, -as__dot(fr->forward, P->n[f]), P->n[f], g);
        if (as__normalize(g) < 1e-12)
            continue;
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            axpy3(cc, sgn * sqrt(r2), g, x);
            if (inside_pyramid(P, x, eps))
                range_add(out, depth_of(fr, x));
        }
    }
}

/* Clip a convex polygon (n <= 16 points) by n.(X - p0) >= 0. */
static int clip_polygon(double (*poly)[3], int n, const double nrm[3],
                        const double p0[3])
{
    double out[16][3], dist[16];
    for (int i = 0; i < n; i++) {
        double rel[3] = {poly[i][0] - p0[0], poly[i][1] - p0[1],
                         poly[i][2] - p0[2]};
        dist[i] = as__dot(nrm, rel);
    }
    int m = 0;
    for (int i = 0; i < n && m < 15; i++) {
        int j = (i + 1) % n;
        if (dist[i] >= 0)
            memcpy(out[m++], poly[i], sizeof out[0]);
        if ((dist[i] >= 0) != (dist[j] >= 0)) {
            double t = dist[i] / (dist[i] - dist[j]);
            for (int k = 0; k < 3; k++)
                out[m][k] = poly[i][k] + t * (poly[j][k] - poly[i][k]);
            m++;
        }
    }
    memcpy(poly, out, (size_t)m * sizeof out[0]);
    return m;
}

/* Depth range of box lo..hi inside the pyramid: the vertices of the box's
 * faces clipped by the side planes include every vertex of the
 * intersection. */
static void box_range(const as_frustum *fr, const pyramid *P,
                      const double lo[3], const double hi[3], range *out)
{
    for (int axis = 0; axis < 3; axis++)
        for (int side = 0; side < 2; side++) {
            int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            double poly[16][3];
            static const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
            for (int v = 0; v < 4; v++) {
                poly[v][axis] = side ? hi[axis] : lo[axis];
                poly[v][a1] = uv[v][0] ? hi[a1] : lo[a1];
                poly[v][a2] = uv[v][1] ? hi[a2] : lo[a2];
            }
            int n = 4;
            for (int f = 0; f < 4 && n > 0; f++)
                n = clip_polygon(poly, n, P->n[f], P->p0[f]);
            for (int v = 0; v < n; v++)
                range_add(out, depth_of(fr, poly[v]));
        }
}

static int point_in_clip(const as_clip *c, const double x[3])
{
    if (c->kind == AS_CLIP_BOX) {
        for (int i = 0; i < 3; i++)
            if (x[i] < c->lo[i] || x[i] > c->hi[i])
                return 0;
        return 1;
    }
    double d[3] = {x[0] - c->center[0], x[1] - c->center[1],
                   x[2] - c->center[2]};
    return as__dot(d, d) <= c->radius * c->radius;
}

/* Depth range of the clip region inside the pixel rectangle's pyramid.
 * Returns 0 if they do not meet. For perspective only depths in front of
 * the eye count. */
static int clip_depth_range(const as_frustum *fr, const as_clip *clip,
                            double pa, double pb, double qa, double qb,
                            double *lo, double *hi)
{
    pyramid P;
    pyramid_make(fr, pa, pb, qa, qb, &P);
    range r = {0, 0, 0};
    double c[3], R;
    clip_bounds(clip, c, &R);
    if (clip->kind == AS_CLIP_BOX)
        box_range(fr, &P, clip->lo, clip->hi, &r);
    else
        sphere_range(fr, &P, c, R, &r);
    double smin = fr->orthographic ? -INFINITY : 1e-4 * R;
    if (!fr->orthographic && point_in_clip(clip, fr->eye))
        range_add(&r, smin);
    if (!r.any || r.hi <= smin)
        return 0;
    *lo = fmax(r.lo, smin);
    *hi = r.hi;
    if (*hi - *lo < 1e-9 * R) /* grazing: give it some thickness */
        *hi = *lo + 1e-9 * R;
    return 1;
}

static void frustum_corners(as_frustum *fr)
{
    /* A one-pixel side takes its second corner one pixel further on. */
    double pw = AS_MAX(fr->width - 1, 1), ph = AS_MAX(fr->height - 1, 1);
    double px[4] = {0, pw, 0, pw}, py[4] = {0, 0, ph, ph};
    for (int c = 0; c < 4; c++) {
        double o[3], d[3];
        camera_ray(fr, px[c], py[c], o, d);
        axpy3(o, fr->depth_near, d, fr->near[c]);
        axpy3(o, fr->depth_far, d, fr->far[c]);
    }
}


as_status as_frustum_fit(const as_camera *cam_in, const as_clip *clip_in,
                         int width, int height, as_frustum *fr)
{
    if (width < 1 || height < 1 || width > AS_MAX_IMAGE_SIDE ||
        height > AS_MAX_IMAGE_SIDE)
        return as__fail(AS_ERR_LIMIT, "image size %dx%d out of range "
                        "(1..%d per side)", width, height, AS_MAX_IMAGE_SIDE);
    as_clip clip;
    as_camera cam;
    as_clip_resolve(clip_in, &clip);
    as_camera_resolve(cam_in, &clip, &cam);
    memset(fr, 0, sizeof *fr);
    fr->width = width;
    fr->height = height;
    fr->orthographic = cam.orthographic;
    memcpy(fr->eye, cam.eye, sizeof fr->eye);
    for (int i = 0; i < 3; i++)
        fr->forward[i] = cam.target[i] - cam.eye[i];
    if (as__normalize(fr->forward) < 1e-12)
        return as__fail(AS_ERR_ARG, "camera eye and target coincide");
    as__cross(fr->forward, cam.up, fr->right);
    if (as__normalize(fr->right) < 1e-9) {
        /* up parallel to the view: pick any perpendicular direction */
        double alt[3] = {1, 0, 0};
        if (fabs(fr->forward[0]) > 0.9)
            alt[0] = 0, alt[1] = 1;
        as__cross(fr->forward, alt, fr->right);
        as__normalize(fr->right);
    }
    as__cross(fr->right, fr->forward, fr->up);

    /* Half-extents of the image: tan of the half angles, or half sizes. */
    fr->extent_y = cam.orthographic ? 0.5 * cam.ortho_height
                                    : tan(cam.fov_deg * M_PI / 360);
    fr->extent_x = fr->extent_y * width / height;
    if (cam.span_centres) {
        /* jsurf's framing: the extent reaches the outermost pixel centres,
         * so the image's edges lie half a pixel further out. */
        fr->extent_x *= width > 1 ? (double)width / (width - 1) : 1;
        fr->extent_y *= height > 1 ? (double)height / (height - 1) : 1;
    }
    double c[3], R;
    clip_bounds(&clip, c, &R);
    as_clip depth_clip = clip;
    if (clip.kind == AS_CLIP_NONE)
        depth_clip.kind = AS_CLIP_SPHERE;
    double lo, hi;
    if (!clip_depth_range(fr, &depth_clip, -0.5, width - 0.5, -0.5,
                          height - 0.5, &lo, &hi)) {
        fr->empty = 1;
        double dc = depth_of(fr, c);
        lo = fmax(dc - R, fr->orthographic ? dc - R : 1e-4 * R);
        hi = fmax(dc + R, lo + R);
    }
    fr->depth_near = lo;
    fr->depth_far = hi;
    frustum_corners(fr);
    return AS_OK;
}

static void bilinear(const double c[4][3], double u, double v, double o[3])
{
    for (int i = 0; i < 3; i++)
        o[i] = (1 - v) * ((1 - u) * c[0][i] + u * c[1][i]) +
               v * ((1 - u) * c[2][i] + u * c[3][i]);
}

void as_frustum_ray(const as_frustum *fr, double px, double py, double n[3],
                    double f[3])
{
    double u = px / AS_MAX(fr->width - 1, 1);
    double v = py / AS_MAX(fr->height - 1, 1);
    bilinear(fr->near, u, v, n);
    bilinear(fr->far, u, v, f);
}

int as_clip_interval(const as_clip *clip_in, const double n[3],
                     const double f[3], double *w0, double *w1)
{
    as_clip clip;
    as_clip_resolve(clip_in, &clip);
    return as__clip_span(&clip, n, f, w0, w1);
}

/* ---- tiles ---- */

void as__tiles_fit(const as_frustum *fr, const as_clip *clip_in, int tx,
                   int ty, as_tile *tiles)
{
    as_clip clip;
    as_clip_resolve(clip_in, &clip);
    int tw = (fr->width + tx - 1) / tx, th = (fr->height + ty - 1) / ty;
    double span = fr->depth_far - fr->depth_near;
    for (int j = 0; j < ty; j++)
        for (int i = 0; i < tx; i++) {
            as_tile *t = &tiles[j * tx + i];
            memset(t, 0, sizeof *t);
            t->p0 = i * tw;
            t->q0 = j * th;
            t->p1 = AS_MIN(fr->width - 1, t->p0 + tw - 1);
            t->q1 = AS_MIN(fr->height - 1, t->q0 + th - 1);
            t->pa = t->p0 - 0.5;
            t->pb = t->p1 + 0.5;
            t->qa = t->q0 - 0.5;
            t->qb = t->q1 + 0.5;
            if (t->p0 > t->p1 || t->q0 > t->q1 || fr->empty)
                continue;
            double lo, hi;
            if (clip.kind == AS_CLIP_NONE) {
                lo = fr->depth_near;
                hi = fr->depth_far;
            } else {
                if (!clip_depth_range(fr, &clip, t->pa, t->pb, t->qa, t->qb,
                                      &lo, &hi))
                    continue;
            }
            t->active = 1;
            t->w0 = fmax(0, (lo - fr->depth_near) / span);
            t->w1 = fmin(1, (hi - fr->depth_near) / span);
            if (t->w1 <= t->w0)
                t->w1 = fmin(1, t->w0 + 1e-9);
        }
}

void as__tile_map(const as_frustum *fr, const as_tile *t, as_trilinear *L)
{
    double px[4] = {t->pa, t->pb, t->pa, t->pb};
    double py[4] = {t->qa, t->qa, t->qb, t->qb};
    for (int c = 0; c < 4; c++) {
        double n[3], f[3];
        as_frustum_ray(fr, px[c], py[c], n, f);
        for (int i = 0; i < 3; i++) {
            L->n[c][i] = n[i] + t->w0 * (f[i] - n[i]);
            L->f[c][i] = n[i] + t->w1 * (f[i] - n[i]);
        }
    }
}

void as_trilinear_eval(const as_trilinear *L, double u, double v, double w,
                       double out[3])
{
    double n[3], f[3];
    bilinear(L->n, u, v, n);
    bilinear(L->f, u, v, f);
    for (int i = 0; i < 3; i++)
        out[i] = (1 - w) * n[i] + w * f[i];
}
