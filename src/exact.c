/*
 * The certified renderer: per pixel a proof, in ball arithmetic (Arb), of
 * where the first root of f along the ray lies, or that there is none.
 *
 * Rays. Pixel (p, q) has the ray X(s) = E + s (F + a R + b U) (perspective)
 * or X(s) = E + a R + b U + s F (orthographic), with E, F, R, U the
 * frustum's eye and axes and a, b the pixel's image-plane offsets, all
 * doubles taken as exact; s = s_near + w (s_far - s_near) gives the
 * frustum's parameter w of the other back ends. Substituting
 * X = E + u F + v R + t U into f once per frame gives a polynomial H(u,v,t)
 * (Horner, in balls); a ray's polynomial is then P(s) = sum_n p_n s^n with
 * p_n = sum_{jk} K_n[jk] a^j b^k, one dot product per n: perspective
 * (u, v, t) = (s, s a, s b), so K_n gathers H's terms of total degree n;
 * orthographic (u, v, t) = (s, a, b), K_n is H's slice u^n.
 *
 * Roots. P restricted to the ray's clip interval [w0, w1] (a Taylor shift)
 * is written in Bernstein form on [0, 1]. Depth first, left half first:
 * an interval whose Bernstein balls all have one strict sign holds no root
 * (certified miss of that part); one with exactly one sign variation and
 * every sign certain holds exactly one root, refined by bisection on
 * certified signs of P to the tolerance; anything else is halved. An
 * interval narrower than the tolerance that is still undecided is a root
 * (certified by opposite signs at its ends, or at its start and one
 * tolerance further) or, without such a sign change, ambiguous: a
 * tangency or a cluster of roots that no finite precision decides.
 * Ambiguous pixels are solved again at twice the working precision.
 */
#include "exact.h"

#include <arb_poly.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

typedef struct frame {
    const as_scene *scene;
    as_clip clip;
    as_frustum fr;
    int d;                /* degree of the exact expansion            */
    double tol;           /* isolating width in w                     */
    slong prec;           /* working precision of the first pass      */
    arb_ptr K[2];         /* per n: (d+1) packed arrays; [0] rounded to
                             prec, [1] at full precision              */
    slong koff[AS_MAX_DEGREE + 2]; /* K_n at K + koff[n], len koff[n+1]-koff[n] */
    /* outputs */
    double *w, *err;
    float *normal;
    uint8_t *status;
    atomic_int next_row;  /* or the next entry of only               */
    const int *only;      /* NULL, or nonly pixels (p, q) to solve     */
    int nonly;
    atomic_int counts[3], retried;
} frame;

/* Index of a^j b^k, j + k = m, in the packed order (m, then k). */
static inline slong jk_index(int j, int k)
{
    int m = j + k;
    return (slong)m * (m + 1) / 2 + k;
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* ---- the substitution X = E + u F + v R + t U ---- */

/* dst = src * L + add on dense cubes of side D+1; src of degree ds. */
static void mul_linear_add(int D, arb_srcptr src, int ds, const arb_t L[4],
                           arb_srcptr add, int da, arb_ptr dst, slong prec)
{
    int dd = AS_MAX(ds + 1, da);
    for (int i = 0; i <= dd; i++)
        for (int j = 0; i + j <= dd; j++)
            for (int k = 0; i + j + k <= dd; k++) {
                arb_ptr o = dst + as__poly_index(D, i, j, k);
                int tot = i + j + k;
                arb_zero(o);
                if (tot <= ds)
                    arb_mul(o, src + as__poly_index(D, i, j, k), L[0], prec);
                if (i > 0 && tot - 1 <= ds)
                    arb_addmul(o, src + as__poly_index(D, i - 1, j, k), L[1],
                               prec);
                if (j > 0 && tot - 1 <= ds)
                    arb_addmul(o, src + as__poly_index(D, i, j - 1, k), L[2],
                               prec);
                if (k > 0 && tot - 1 <= ds)
                    arb_addmul(o, src + as__poly_index(D, i, j, k - 1), L[3],
                               prec);
                if (add && tot <= da)
                    arb_add(o, o, add + as__poly_index(D, i, j, k), prec);
            }
}

typedef struct horner {
    int D;
    slong size, prec;
    arb_t L[3][4];       /* x, y, z as 1 + u + v + t coefficients     */
    arb_ptr tmp;
} horner;

/* acc (degree *dacc) = acc * L + add (degree da), in place. */
static void horner_step(horner *H, arb_ptr acc, int *dacc, const arb_t L[4],
                        arb_srcptr add, int da)
{
    mul_linear_add(H->D, acc, *dacc, L, add, da, H->tmp, H->prec);
    *dacc = AS_MAX(*dacc + 1, da);
    _arb_vec_swap(acc, H->tmp, H->size);
}

/* out = sum_k c[i][j][k] Z^k, a polynomial in (u, v, t) of degree D-i-j. */
static void horner_z(horner *H, arb_srcptr c, int i, int j, arb_ptr out,
                     int *dout)
{
    int D = H->D;
    _arb_vec_zero(out, H->size);
    *dout = 0;
    for (int k = D - i - j; k >= 0; k--) {
        if (k < D - i - j)
            horner_step(H, out, dout, H->L[2], NULL, 0);
        arb_add(out, out, c + as__poly_index(D, i, j, k), H->prec);
    }
}

/* H(u,v,t) = f(E + u F + v R + t U) by Horner in x, then y, then z. */
static void substitute(int D, arb_srcptr c, const double E[3],
                       const double F[3], const double R[3],
                       const double U[3], slong prec, arb_ptr out)
{
    horner H = {.D = D, .prec = prec};
    H.size = (slong)(D + 1) * (D + 1) * (D + 1);
    for (int a = 0; a < 3; a++) {
        double l[4] = {E[a], F[a], R[a], U[a]};
        for (int m = 0; m < 4; m++) {
            arb_init(H.L[a][m]);
            arb_set_d(H.L[a][m], l[m]);
        }
    }
    H.tmp = _arb_vec_init(H.size);
    arb_ptr yacc = _arb_vec_init(H.size), zacc = _arb_vec_init(H.size);
    int dout = 0, dy, dz;
    _arb_vec_zero(out, H.size);
    for (int i = D; i >= 0; i--) {
        _arb_vec_zero(yacc, H.size);
        dy = 0;
        for (int j = D - i; j >= 0; j--) {
            horner_z(&H, c, i, j, zacc, &dz);
            if (j < D - i)
                horner_step(&H, yacc, &dy, H.L[1], zacc, dz);
            else {
                _arb_vec_swap(yacc, zacc, H.size);
                dy = dz;
            }
        }
        if (i < D)
            horner_step(&H, out, &dout, H.L[0], yacc, dy);
        else {
            _arb_vec_swap(out, yacc, H.size);
            dout = dy;
        }
    }
    _arb_vec_clear(yacc, H.size);
    _arb_vec_clear(zacc, H.size);
    _arb_vec_clear(H.tmp, H.size);
    for (int a = 0; a < 3; a++)
        for (int m = 0; m < 4; m++)
            arb_clear(H.L[a][m]);
}

/* Gather H into the per-degree arrays K_n (see the top of the file). */
static void gather(frame *Fm, arb_srcptr Hc)
{
    int D = Fm->d, ortho = Fm->fr.orthographic;
    slong off = 0;
    for (int n = 0; n <= D; n++) {
        int m = ortho ? D - n : n; /* largest j + k */
        Fm->koff[n] = off;
        off += (slong)(m + 1) * (m + 2) / 2;
    }
    Fm->koff[D + 1] = off;
    for (int r = 0; r < 2; r++)
        Fm->K[r] = _arb_vec_init(off);
    for (int n = 0; n <= D; n++) {
        int m = ortho ? D - n : n;
        for (int j = 0; j <= m; j++)
            for (int k = 0; j + k <= m; k++) {
                int i = ortho ? n : n - j - k;
                arb_srcptr h = Hc + as__poly_index(D, i, j, k);
                slong at = Fm->koff[n] + jk_index(j, k);
                arb_set(Fm->K[1] + at, h);
                arb_set_round(Fm->K[0] + at, h, Fm->prec);
            }
    }
}

/* ---- one ray ---- */

typedef struct ray_ws {
    arb_ptr ab, apow, bpow;
    as__isolator iso;     /* iso.q: the ray's polynomial on [0, 1]   */
} ray_ws;

static void ws_init(ray_ws *ws, int d, slong bern_prec)
{
    int n = d + 1;
    ws->ab = _arb_vec_init((slong)n * (n + 1) / 2);
    ws->apow = _arb_vec_init(n);
    ws->bpow = _arb_vec_init(n);
    as__iso_init(&ws->iso, d, bern_prec);
}

static void ws_clear(ray_ws *ws, int d)
{
    int n = d + 1;
    _arb_vec_clear(ws->ab, (slong)n * (n + 1) / 2);
    _arb_vec_clear(ws->apow, n);
    _arb_vec_clear(ws->bpow, n);
    as__iso_clear(&ws->iso);
}

/* The image-plane offsets (a, b) of pixel (p, q): camera.c's rays. */
static void pixel_offsets(const as_frustum *fr, int p, int q, double *a,
                          double *b)
{
    *a = (2 * (p + 0.5) / fr->width - 1) * fr->extent_x;
    *b = (2 * (q + 0.5) / fr->height - 1) * fr->extent_y;
}

/* q(t) = P(s) on the ray's clip interval: s = alpha + beta t. */
static void ray_poly(const frame *Fm, ray_ws *ws, int hi, double a, double b,
                     double w0, double w1, slong prec)
{
    int d = Fm->d;
    arb_srcptr K = Fm->K[hi];
    arb_ptr q = ws->iso.q;
    arb_set_d(ws->iso.x, a);
    arb_set_d(ws->iso.y, b);
    arb_one(ws->apow);
    arb_one(ws->bpow);
    for (int j = 1; j <= d; j++) {
        arb_mul(ws->apow + j, ws->apow + j - 1, ws->iso.x, prec);
        arb_mul(ws->bpow + j, ws->bpow + j - 1, ws->iso.y, prec);
    }
    for (int j = 0; j <= d; j++)
        for (int k = 0; j + k <= d; k++)
            arb_mul(ws->ab + jk_index(j, k), ws->apow + j, ws->bpow + k, prec);
    for (int n = 0; n <= d; n++)
        arb_dot(q + n, NULL, 0, K + Fm->koff[n], 1, ws->ab, 1,
                Fm->koff[n + 1] - Fm->koff[n], prec);
    /* s = s_near + span (w0 + t (w1 - w0)) = alpha + beta t */
    double sn = Fm->fr.depth_near, span = Fm->fr.depth_far - sn;
    arb_t alpha, beta, pw;
    arb_init(alpha);
    arb_init(beta);
    arb_init(pw);
    arb_set_d(pw, w1);
    arb_set_d(alpha, w0);
    arb_sub(beta, pw, alpha, prec);
    arb_set_d(pw, span);
    arb_mul(beta, beta, pw, prec);
    arb_mul(alpha, alpha, pw, prec);
    arb_set_d(pw, sn);
    arb_add(alpha, alpha, pw, prec);
    _arb_poly_taylor_shift(q, alpha, d + 1, prec);
    arb_one(pw);
    for (int n = 1; n <= d; n++) {
        arb_mul(pw, pw, beta, prec);
        arb_mul(q + n, q + n, pw, prec);
    }
    arb_clear(alpha);
    arb_clear(beta);
    arb_clear(pw);
}

/* Solve one ray at precision prec (K[hi]); r->status AS_EXACT_MISS if none. */
static void solve_ray(const frame *Fm, ray_ws *ws, int hi, double a, double b,
                      double w0, double w1, slong prec, as__iso_result *r)
{
    ray_poly(Fm, ws, hi, a, b, w0, w1, prec);
    as__iso_solve(&ws->iso, Fm->tol / (w1 - w0), prec, r);
}

/* ---- pixels ---- */

static void record(frame *Fm, size_t idx, int p, int q, const as__iso_result *r,
                   double w0, double w1)
{
    Fm->status[idx] = (uint8_t)r->status;
    atomic_fetch_add(&Fm->counts[r->status], 1);
    if (r->status == AS_EXACT_MISS) {
        Fm->w[idx] = -1;
        if (Fm->err)
            Fm->err[idx] = 0;
        if (Fm->normal)
            memset(Fm->normal + 3 * idx, 0, 3 * sizeof(float));
        return;
    }
    double lo = w0 + r->t0 * (w1 - w0), hi = w0 + r->t1 * (w1 - w0);
    double w = 0.5 * (lo + hi);
    Fm->w[idx] = w;
    if (Fm->err) /* half the interval, and the rounding of the map to w */
        Fm->err[idx] = 0.5 * (hi - lo) + 4e-16 * (1 + fabs(w0) + fabs(w1));
    if (!Fm->normal)
        return;
    double nn[3], ff[3], x[3], g[3];
    as_frustum_ray(&Fm->fr, p, q, nn, ff);
    for (int i = 0; i < 3; i++)
        x[i] = nn[i] + w * (ff[i] - nn[i]);
    as_equation_gradient(Fm->scene->eq, x, g);
    if (as__normalize(g) == 0)
        for (int i = 0; i < 3; i++)
            g[i] = -Fm->fr.forward[i];
    for (int i = 0; i < 3; i++)
        Fm->normal[3 * idx + i] = (float)g[i];
}

static void pixel(frame *Fm, ray_ws *ws, int p, int q)
{
    size_t idx = (size_t)q * Fm->fr.width + p;
    double nn[3], ff[3], w0, w1, a, b;
    as__iso_result r = {AS_EXACT_MISS, 0, 0};
    as_frustum_ray(&Fm->fr, p, q, nn, ff);
    if (Fm->fr.empty || !as_clip_interval(&Fm->clip, nn, ff, &w0, &w1)) {
        record(Fm, idx, p, q, &r, 0, 1);
        return;
    }
    pixel_offsets(&Fm->fr, p, q, &a, &b);
    solve_ray(Fm, ws, 0, a, b, w0, w1, Fm->prec, &r);
    if (r.status == AS_EXACT_AMBIGUOUS) {
        atomic_fetch_add(&Fm->retried, 1);
        solve_ray(Fm, ws, 1, a, b, w0, w1, 2 * Fm->prec, &r);
    }
    record(Fm, idx, p, q, &r, w0, w1);
}

static void *worker(void *arg)
{
    frame *Fm = arg;
    ray_ws ws;
    ws_init(&ws, Fm->d, 2 * Fm->prec + 64);
    int q;
    if (Fm->only)
        while ((q = atomic_fetch_add(&Fm->next_row, 1)) < Fm->nonly)
            pixel(Fm, &ws, Fm->only[2 * q], Fm->only[2 * q + 1]);
    else
        while ((q = atomic_fetch_add(&Fm->next_row, 1)) < Fm->fr.height)
            for (int p = 0; p < Fm->fr.width; p++)
                pixel(Fm, &ws, p, q);
    ws_clear(&ws, Fm->d);
    flint_cleanup(); /* this thread's caches */
    return NULL;
}

static int thread_count(const as_exact_desc *desc)
{
    long n = desc && desc->threads > 0 ? desc->threads
                                       : sysconf(_SC_NPROCESSORS_ONLN);
    return (int)AS_MAX(1, AS_MIN(n, 64));
}

static as_status run_workers(frame *Fm, int nthreads)
{
    pthread_t th[64];
    int started = 0;
    for (; started < nthreads - 1; started++)
        if (pthread_create(&th[started], NULL, worker, Fm) != 0)
            break;
    worker(Fm); /* this thread takes rows too */
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    return AS_OK;
}

/* ---- the frame ---- */

/* Working bits: the ray coefficients p_n s^n cancel to about
 * d log2(s_far) bits before the roots show (the eye is far out). */
static slong working_precision(const as_frustum *fr, int d)
{
    double s = fmax(fabs(fr->depth_far), 1) + 1;
    return 96 + (slong)(d * ceil(log2(s + 1)));
}

static as_status setup(frame *Fm, const arb_ptr coef, double *t_ms)
{
    int D = Fm->d;
    slong size = (slong)(D + 1) * (D + 1) * (D + 1);
    double t = now_ms();
    const as_frustum *fr = &Fm->fr;
    arb_ptr H = _arb_vec_init(size);
    substitute(D, coef, fr->eye, fr->forward, fr->right, fr->up,
               2 * Fm->prec + 64, H);
    gather(Fm, H);
    _arb_vec_clear(H, size);
    *t_ms = now_ms() - t;
    return AS_OK;
}

static void frame_free(frame *Fm)
{
    for (int r = 0; r < 2; r++)
        if (Fm->K[r])
            _arb_vec_clear(Fm->K[r], Fm->koff[Fm->d + 1]);
}

/* A constant equation: no surface, or every point. */
static as_status render_constant(frame *Fm, arb_srcptr coef)
{
    if (arb_is_zero(coef))
        return as__fail(AS_ERR_ARG, "the equation is identically zero "
                        "(every point is on it)");
    as__iso_result miss = {AS_EXACT_MISS, 0, 0};
    for (int q = 0; q < Fm->fr.height; q++)
        for (int p = 0; p < Fm->fr.width; p++)
            record(Fm, (size_t)q * Fm->fr.width + p, p, q, &miss, 0, 1);
    return AS_OK;
}

/* as_exact_render, or with only its nonly pixels (p, q) solved. */
static as_status exact_render(const as_scene *scene, int width, int height,
                              const as_exact_desc *desc, const int *only,
                              int nonly, double *w, double *err,
                              float *normal, uint8_t *status,
                              as_exact_stats *stats)
{
    if (!scene->eq || !scene->source)
        return as__fail(AS_ERR_ARG, "the scene has no compiled equation");
    frame Fm = {0};
    Fm.scene = scene;
    Fm.w = w;
    Fm.err = err;
    Fm.normal = normal;
    Fm.status = status;
    Fm.only = only;
    Fm.nonly = nonly;
    Fm.tol = desc && desc->tol > 0 ? desc->tol : 1e-12;
    as_clip_resolve(&scene->clip, &Fm.clip);
    as_status st = as_frustum_fit(&scene->camera, &scene->clip, width, height,
                                  &Fm.fr);
    if (st != AS_OK)
        return st;
    if (!(Fm.tol >= 1e-15 && Fm.tol <= 0.5))
        return as__fail(AS_ERR_ARG, "exact tolerance %g out of range "
                        "(1e-15..0.5)", Fm.tol);
    double t0 = now_ms(), t_setup = 0;
    arb_ptr coef;
    int exact;
    st = as__exact_expand(scene->source, scene->params, scene->nparams, &coef,
                          &Fm.d, &exact);
    if (st != AS_OK) {
        flint_cleanup();
        as__error_prefix("%s", scene->source_name ? scene->source_name
                                                  : "<equation>");
        return st;
    }
    slong ncoef = (slong)(Fm.d + 1) * (Fm.d + 1) * (Fm.d + 1);
    Fm.prec = working_precision(&Fm.fr, Fm.d);
    if (Fm.d == 0) {
        st = render_constant(&Fm, coef);
    } else {
        setup(&Fm, coef, &t_setup);
        st = run_workers(&Fm, thread_count(desc));
    }
    _arb_vec_clear(coef, ncoef);
    frame_free(&Fm);
    flint_cleanup();
    if (stats) {
        memset(stats, 0, sizeof *stats);
        stats->missed = Fm.counts[AS_EXACT_MISS];
        stats->isolated = Fm.counts[AS_EXACT_HIT];
        stats->ambiguous = Fm.counts[AS_EXACT_AMBIGUOUS];
        stats->retried = Fm.retried;
        stats->exact_coefficients = exact;
        stats->degree = Fm.d;
        stats->precision_bits = (int)Fm.prec;
        stats->threads = thread_count(desc);
        stats->t_setup_ms = t_setup;
        stats->t_total_ms = now_ms() - t0;
    }
    return st;
}

as_status as__x_render(const as_scene *scene, int width, int height,
                       const as_exact_desc *desc, double *w, double *err,
                       float *normal, uint8_t *status, as_exact_stats *stats)
{
    return exact_render(scene, width, height, desc, NULL, 0, w, err, normal,
                        status, stats);
}

as_status as__x_pixels(const as_scene *scene, int width, int height, int n,
                       const int *pq, double *w, uint8_t *status)
{
    for (int i = 0; i < n; i++)
        if (pq[2 * i] < 0 || pq[2 * i] >= width || pq[2 * i + 1] < 0 ||
            pq[2 * i + 1] >= height)
            return as__fail(AS_ERR_ARG, "pixel (%d, %d) outside %dx%d",
                            pq[2 * i], pq[2 * i + 1], width, height);
    return exact_render(scene, width, height, NULL, pq, n, w, NULL, NULL,
                        status, NULL);
}
