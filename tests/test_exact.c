/*
 * The certified renderer (no GL): the exact expansion against the
 * rationals the text spells and against the double parser, rays of a
 * sphere against the closed form, a double root, the double-precision
 * reference renderer on the gallery, and the agreement counts.
 */
#include "util.h"

#include "exact.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the exact expansion ---- */

typedef struct expansion {
    arb_ptr c;
    int deg, exact;
} expansion;

static expansion expand(const char *text, const as_param *p, int np)
{
    expansion e;
    TU_OK(as__exact_expand(text, p, np, &e.c, &e.deg, &e.exact));
    return e;
}

static void expansion_free(expansion *e)
{
    _arb_vec_clear(e->c, (slong)(e->deg + 1) * (e->deg + 1) * (e->deg + 1));
    flint_cleanup();
}

static arb_srcptr coef(const expansion *e, int i, int j, int k)
{
    return e->c + as__poly_index(e->deg, i, j, k);
}

/* The ball holds p/q and is narrower than 2^-480 relative. */
static void assert_rational(arb_srcptr b, long p, unsigned long q)
{
    fmpq_t r;
    fmpq_init(r);
    fmpq_set_si(r, p, q);
    assert_true(arb_contains_fmpq(b, r));
    assert_true(arb_rel_accuracy_bits(b) > 480 || arb_is_exact(b));
    fmpq_clear(r);
}

/* Decimals are the rationals they spell, not their doubles. */
static void test_expand_rational(void **state)
{
    (void)state;
    expansion e = expand("x^2/3 + 0.05*y - 7 + 1.5e-3*z*x", NULL, 0);
    assert_int_equal(e.deg, 2);
    assert_int_equal(e.exact, 1);
    assert_rational(coef(&e, 2, 0, 0), 1, 3);
    assert_rational(coef(&e, 0, 1, 0), 1, 20);
    assert_rational(coef(&e, 0, 0, 0), -7, 1);
    assert_rational(coef(&e, 1, 0, 1), 3, 2000);
    arb_t d;
    arb_init(d);
    arb_set_d(d, 0.05); /* the double 0.05 is not 1/20 */
    assert_false(arb_overlaps(d, coef(&e, 0, 1, 0)));
    arb_clear(d);
    expansion_free(&e);
}

/* Irrational constants are symbols: sqrt(2)^2 - 2 cancels to a ball
 * around zero; pi is a ball around pi; bindings, parameters (as their
 * doubles) and continued lines read as the double parser reads them. */
static void test_expand_irrational(void **state)
{
    (void)state;
    as_param p = {"a", 0.1};
    expansion e = expand("t = 1 +\n  2\ns = sqrt(2)\n"
                         "s*s*x - 2*x + pi*y + a*z + t", &p, 1);
    assert_int_equal(e.exact, 0);
    assert_int_equal(e.deg, 1);
    assert_true(arb_contains_zero(coef(&e, 1, 0, 0)));
    assert_true(mag_cmp_2exp_si(arb_radref(coef(&e, 1, 0, 0)), -480) < 0);
    arb_t pi, a;
    arb_init(pi);
    arb_init(a);
    arb_const_pi(pi, 600);
    assert_true(arb_overlaps(pi, coef(&e, 0, 1, 0)));
    assert_true(arb_rel_accuracy_bits(coef(&e, 0, 1, 0)) > 480);
    arb_set_d(a, 0.1);
    assert_true(arb_equal(a, coef(&e, 0, 0, 1)));
    assert_rational(coef(&e, 0, 0, 0), 3, 1);
    arb_clear(pi);
    arb_clear(a);
    expansion_free(&e);
}

/* What the exact expansion refuses: a power of x that is not exactly
 * whole (its double is 1), and a literal with a power of ten too far. */
static void test_expand_refused(void **state)
{
    (void)state;
    arb_ptr c;
    int d, ex;
    assert_int_equal(as__exact_expand("x^(1 + 1e-20)", NULL, 0, &c, &d, &ex),
                     AS_ERR_NUMERIC);
    assert_int_equal(as__exact_expand("x + 1e-5000", NULL, 0, &c, &d, &ex),
                     AS_ERR_NUMERIC);
    expansion e = expand("x^cos(0) + (2^0.5)^2*y", NULL, 0);
    assert_int_equal(e.deg, 1);
    expansion_free(&e);
}

/* The double parser's expansion eq within tol (relative to its largest
 * coefficient, or 1) of the exact one, of the same degree. */
static void assert_matches(const expansion *e, const as_equation *eq,
                           double tol, const char *text)
{
    int d = as_equation_degree(eq);
    if (e->deg != d)
        fail_msg("'%s': degree %d exact, %d double", text, e->deg, d);
    for (int i = 0; i <= d; i++)
        for (int j = 0; i + j <= d; j++)
            for (int k = 0; i + j + k <= d; k++) {
                double x = arf_get_d(arb_midref(coef(e, i, j, k)),
                                     ARF_RND_NEAR);
                TU_CLOSE(x, as_equation_coef(eq, i, j, k), tol,
                         fmax(1, eq->scale));
            }
}

static const char *const gallery[] = {
    "sphere.surf",   "torus.surf",     "clebsch.surf",   "kummer.surf",
    "barth6.surf",   "chmutov8.surf",  "barth10.surf",   "chmutov12.surf",
    "chmutov16.surf", "chmutov20.surf"};
#define NGALLERY ((int)(sizeof gallery / sizeof gallery[0]))

/* Each coefficient of the double parser's expansion lies within its
 * rounding of the exact one, on every gallery surface. */
static void test_expand_matches_double(void **state)
{
    (void)state;
    for (int g = 0; g < NGALLERY; g++) {
        as_scene s;
        tu_load_surface(&s, gallery[g]);
        expansion e = expand(s.source, s.params, s.nparams);
        assert_matches(&e, s.eq, 1e-13, s.source);
        expansion_free(&e);
        as_scene_free(&s);
    }
}

/* Random equations in the whole grammar, expanded by both parsers. */

typedef struct gen {
    char buf[4096];
    int n;
} gen;

static void put(gen *g, const char *s)
{
    int len = (int)strlen(s);
    if (g->n + len < (int)sizeof g->buf - 1) {
        memcpy(g->buf + g->n, s, (size_t)len + 1);
        g->n += len;
    }
}

static int pick(int n)
{
    return (int)tu_uniform(0, n) % n;
}

/* An expression of degree at most *deg (set to a bound of its degree). */
static void gen_expr(gen *g, int depth, int nbind, int *deg)
{
    static const char *const consts[] = {"2", "0.5", "1.25e-1", "3.", "0.3",
                                         "sqrt(2)", "pi", "cos(0.5)",
                                         "2^0.5", "abs(-1.5)", "7E1"};
    static const char *const vars[] = {"x", "y", "z"};
    static const char *const ops[] = {" + ", " - ", "*", " -\n  "};
    int kind = depth <= 0 ? pick(3) : pick(8);
    char tmp[32];
    int a, b;
    switch (kind) {
    case 0: put(g, consts[pick(11)]); *deg = 0; return;
    case 1: put(g, vars[pick(3)]); *deg = 1; return;
    case 2:
        if (nbind) {
            snprintf(tmp, sizeof tmp, "b%d", pick(nbind));
            put(g, tmp);
            *deg = 2; /* bindings are of degree <= 2 */
            return;
        }
        put(g, "y");
        *deg = 1;
        return;
    case 3:
        put(g, "-");
        gen_expr(g, depth - 1, nbind, deg);
        return;
    case 4:
        put(g, "(");
        gen_expr(g, depth - 1, nbind, &a);
        put(g, ")^");
        b = pick(3);
        snprintf(tmp, sizeof tmp, "%d", b);
        put(g, tmp);
        *deg = a * b;
        return;
    case 5:
        put(g, "(");
        gen_expr(g, depth - 1, nbind, &a);
        put(g, ")/");
        put(g, consts[pick(11)]);
        *deg = a;
        return;
    default:
        put(g, "(");
        gen_expr(g, depth - 1, nbind, &a);
        int op = pick(4);
        put(g, ops[op]);
        gen_expr(g, depth - 1, nbind, &b);
        put(g, ")");
        *deg = op == 2 ? a + b : AS_MAX(a, b);
        return;
    }
}

/* A random equation's text into g: up to two bindings, then the
 * equation; its degree bound into *deg. */
static void random_text(gen *g, int *deg)
{
    g->n = 0;
    g->buf[0] = '\0';
    int nbind = pick(3);
    for (int i = 0; i < nbind; i++) {
        char tmp[16];
        snprintf(tmp, sizeof tmp, "b%d = ", i);
        put(g, tmp);
        gen_expr(g, 1, i, deg);
        put(g, i % 2 ? ";" : "\n");
    }
    gen_expr(g, 4, nbind, deg);
}

static void test_expand_random(void **state)
{
    (void)state;
    tu_seed(7);
    int compared = 0;
    for (int t = 0; t < 300; t++) {
        gen g;
        int d;
        random_text(&g, &d);
        if (d > 24)
            continue;
        as_equation *eq = NULL;
        if (as_equation_parse(g.buf, "<random>", 1, NULL, 0, &eq) != AS_OK)
            fail_msg("the double parser refuses '%s': %s", g.buf,
                     as_error_message());
        expansion e = expand(g.buf, NULL, 0);
        assert_matches(&e, eq, 1e-11, g.buf);
        compared++;
        expansion_free(&e);
        as_equation_destroy(eq);
    }
    printf("    %d random equations expanded alike\n", compared);
    assert_true(compared > 200);
}

/* ---- rays ---- */

typedef struct exact_image {
    int w, h;
    double *depth, *err;
    uint8_t *status;
    as_exact_stats st;
} exact_image;

static exact_image exact_render(const as_scene *s, int w, int h, int threads)
{
    exact_image im = {w, h, malloc((size_t)w * h * sizeof(double)),
                      malloc((size_t)w * h * sizeof(double)),
                      malloc((size_t)w * h), {0}};
    assert_true(im.depth && im.err && im.status);
    as_exact_desc d = {.threads = threads};
    TU_OK(as_exact_render(s, w, h, &d, im.depth, im.err, NULL, im.status,
                          &im.st));
    return im;
}

static void exact_image_free(exact_image *im)
{
    free(im->depth);
    free(im->err);
    free(im->status);
}

/* First root in [w0, w1] of |n + w (f - n) - c|^2 = r^2, or -1; *disc
 * gets the discriminant relative to the ray's scale. */
static double sphere_root(const double n[3], const double f[3],
                          const double c[3], double r, double w0, double w1,
                          double *disc)
{
    double d[3], o[3], A = 0, B = 0, C = -r * r;
    for (int i = 0; i < 3; i++) {
        d[i] = f[i] - n[i];
        o[i] = n[i] - c[i];
        A += d[i] * d[i];
        B += o[i] * d[i];
        C += o[i] * o[i];
    }
    *disc = (B * B - A * C) / (A * r * r);
    if (*disc < 0)
        return -1;
    double sq = sqrt(B * B - A * C);
    /* the root away from cancellation, then the other from the product */
    double q = B > 0 ? -(B + sq) : -B + sq, ra = q / A, rb = C / q;
    double lo = fmin(ra, rb), hi = fmax(ra, rb);
    if (lo >= w0 && lo <= w1)
        return lo;
    return hi >= w0 && hi <= w1 ? hi : -1;
}

/* Sphere rays against the closed form: misses where the discriminant is
 * clearly negative, hits within the error bound (and the bound within the
 * tolerance), with a perspective and a parallel camera. `squared` makes
 * every hit a double root: then ambiguous, at the root. */
static void sphere_case(int ortho, int squared)
{
    static const double c[3] = {0.3, -0.2, 0.1};
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_set_equation(&s, squared ?
        "((x - 0.3)^2 + (y + 0.2)^2 + (z - 0.1)^2 - 1.69)^2" :
        "(x - 0.3)^2 + (y + 0.2)^2 + (z - 0.1)^2 - 1.69", "<test>"));
    s.camera.orthographic = ortho;
    TU_OK(as_scene_compile(&s));
    int W = 48, H = 40, hits = 0;
    exact_image im = exact_render(&s, W, H, 0);
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, W, H, &fr));
    for (int q = 0; q < H; q++)
        for (int p = 0; p < W; p++) {
            size_t i = (size_t)q * W + p;
            double n[3], f[3], w0, w1, disc, want = -1;
            as_frustum_ray(&fr, p, q, n, f);
            if (as_clip_interval(&s.clip, n, f, &w0, &w1))
                want = sphere_root(n, f, c, 1.3, w0, w1, &disc);
            else
                disc = -1;
            if (disc < -1e-9 || (want < 0 && disc > 1e-9)) {
                assert_int_equal(im.status[i], AS_EXACT_MISS);
                assert_true(im.depth[i] == -1);
                continue;
            }
            if (disc < 1e-9)
                continue; /* grazing: too close to call in double */
            hits++;
            assert_int_equal(im.status[i],
                             squared ? AS_EXACT_AMBIGUOUS : AS_EXACT_HIT);
            if (!squared)
                assert_true(im.err[i] <= 1e-12);
            TU_CLOSE(im.depth[i], want, squared ? 1e-9 : 1e-12 + im.err[i],
                     1.0);
        }
    printf("    %s%s: %d hits checked\n", ortho ? "parallel" : "perspective",
           squared ? ", double root" : "", hits);
    assert_true(hits > 300);
    assert_int_equal(im.st.exact_coefficients, 1);
    exact_image_free(&im);
    as_scene_free(&s);
}

static void test_sphere_closed_form(void **state)
{
    (void)state;
    sphere_case(0, 0);
    sphere_case(1, 0);
}

static void test_double_root(void **state)
{
    (void)state;
    sphere_case(0, 1);
}

/* The ray through the apex of a cone (a node) along a line that only
 * touches the cone there, and rays crossing two spheres 1e-13 apart: no
 * certified sign change within 1e-12, so ambiguous, at the right w. */
static void test_node_and_close_roots(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    s.camera.eye[1] = -5; /* looking along +y through the origin */
    s.camera.up[2] = 1;
    TU_OK(as_scene_set_equation(&s, "x^2 + y^2 - z^2", "<test>"));
    TU_OK(as_scene_compile(&s));
    exact_image im = exact_render(&s, 33, 33, 0);
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, 33, 33, &fr));
    size_t c = 16 * 33 + 16; /* the centre pixel's ray is the y axis */
    double apex = (5 - fr.depth_near) / (fr.depth_far - fr.depth_near);
    assert_int_equal(im.status[c], AS_EXACT_AMBIGUOUS);
    TU_CLOSE(im.depth[c], apex, 1e-9, 1);
    exact_image_free(&im);

    TU_OK(as_scene_set_equation(&s, "(x^2 + y^2 + z^2 - 1)*"
                                "(x^2 + y^2 + z^2 - 1.0000000000001)",
                                "<test>"));
    TU_OK(as_scene_compile(&s));
    im = exact_render(&s, 33, 33, 0);
    assert_int_equal(im.status[c], AS_EXACT_AMBIGUOUS);
    assert_int_equal(im.st.isolated, 0);
    assert_true(im.st.ambiguous > 300);
    TU_CLOSE(im.depth[c], (4 - fr.depth_near) /
             (fr.depth_far - fr.depth_near), 1e-9, 1);
    exact_image_free(&im);
    as_scene_free(&s);
}

/* The same answer on one thread and on three. */
static void test_threads(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "kummer.surf");
    exact_image a = exact_render(&s, 40, 32, 1), b = exact_render(&s, 40, 32,
                                                                  3);
    assert_int_equal(a.st.threads, 1);
    assert_int_equal(b.st.threads, 3);
    assert_memory_equal(a.status, b.status, 40 * 32);
    assert_memory_equal(a.depth, b.depth, 40 * 32 * sizeof(double));
    assert_true(a.st.isolated > 200 && a.st.missed > 200);
    exact_image_free(&a);
    exact_image_free(&b);
    as_scene_free(&s);
}

/* ---- roots checked by an independent evaluation ---- */

/* 2^(n-1) (T_n(x) + T_n(y) + T_n(z) + 1) at the point n + w (f - n) of a
 * ray, in 256-bit balls from the Chebyshev recurrence: the Chmutov
 * equation without the expansion or the ray polynomials. */
static int chmutov_sign(int deg, const double n[3], const double f[3],
                        double w)
{
    arb_t x, a, b, c, sum;
    arb_init(x);
    arb_init(a);
    arb_init(b);
    arb_init(c);
    arb_init(sum);
    arb_one(sum);
    for (int i = 0; i < 3; i++) {
        arb_set_d(a, f[i]);
        arb_set_d(c, n[i]);
        arb_sub(x, a, c, 256);
        arb_set_d(a, w);
        arb_mul(x, x, a, 256);
        arb_add(x, x, c, 256);
        arb_one(a);
        arb_set(b, x);
        for (int k = 2; k <= deg; k++) { /* T_k = 2 x T_(k-1) - T_(k-2) */
            arb_mul(c, x, b, 256);
            arb_mul_2exp_si(c, c, 1);
            arb_sub(c, c, a, 256);
            arb_swap(a, b);
            arb_swap(b, c);
        }
        arb_add(sum, sum, b, 256);
    }
    int s = arb_is_positive(sum) ? 1 : arb_is_negative(sum) ? -1 : 0;
    arb_clear(x);
    arb_clear(a);
    arb_clear(b);
    arb_clear(c);
    arb_clear(sum);
    return s;
}

/* Every isolated root of the Chmutov dodecic in a sphere of radius 3 (a
 * view where the double reference renderer is off) has f changing sign
 * across [w - err - 1e-12, w + err + 1e-12] along the frustum's ray. */
static void test_roots_change_sign(void **state)
{
    (void)state;
    as_scene s;
    tu_load_surface(&s, "chmutov12.surf");
    memset(&s.clip, 0, sizeof s.clip);
    s.clip.radius = 3;
    TU_OK(as_scene_compile(&s));
    int W = 48, H = 48, checked = 0;
    exact_image im = exact_render(&s, W, H, 0);
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, W, H, &fr));
    for (int i = 0; i < W * H; i++) {
        if (im.status[i] != AS_EXACT_HIT)
            continue;
        double n[3], f[3], m = im.err[i] + 1e-12;
        as_frustum_ray(&fr, i % W, i / W, n, f);
        int lo = chmutov_sign(12, n, f, im.depth[i] - m);
        int hi = chmutov_sign(12, n, f, im.depth[i] + m);
        if (!(lo && hi && lo == -hi))
            fail_msg("pixel %d: no sign change around w = %.15g", i,
                     im.depth[i]);
        checked++;
    }
    printf("    %d roots checked\n", checked);
    assert_true(checked > 300);
    exact_image_free(&im);
    as_scene_free(&s);
}

/* ---- against the double-precision reference renderer ---- */

#define REF_SIZE 96

static void test_against_reference(void **state)
{
    (void)state;
    int n = REF_SIZE * REF_SIZE;
    float *ref = malloc((size_t)n * sizeof *ref);
    assert_non_null(ref);
    for (int g = 0; g < NGALLERY; g++) {
        as_scene s;
        tu_load_surface(&s, gallery[g]);
        exact_image im = exact_render(&s, REF_SIZE, REF_SIZE, 0);
        as_ref_desc d = {0};
        TU_OK(as_reference_render(&s, REF_SIZE, REF_SIZE, &d, ref, NULL,
                                  NULL));
        as_agreement a;
        as_exact_compare(n, im.status, im.depth, ref, 1e-6, &a);
        printf("    %-15s %5d hits, %d ambiguous; hit/miss %.3f%%, |dw| <= "
               "1e-6 on %.3f%%; %.0f ms\n", gallery[g], im.st.isolated,
               a.ambiguous, 100 * a.hitmiss, 100 * a.depth,
               im.st.t_total_ms);
        assert_true(im.st.isolated > 1000);
        if (a.hitmiss < 0.999 || a.depth < 0.999)
            fail_msg("%s: the reference renderer disagrees", gallery[g]);
        exact_image_free(&im);
        as_scene_free(&s);
    }
    free(ref);
}

/* ---- the agreement counts ---- */

static void test_compare(void **state)
{
    (void)state;
    uint8_t st[6] = {AS_EXACT_HIT, AS_EXACT_HIT, AS_EXACT_HIT, AS_EXACT_MISS,
                     AS_EXACT_MISS, AS_EXACT_AMBIGUOUS};
    double w[6] = {0.5, 0.5, 0.5, -1, -1, 0.3};
    float depth[6] = {0.50005f, 0.6f, -1, -1, 0.2f, -1};
    as_agreement a;
    as_exact_compare(6, st, w, depth, 1e-4, &a);
    assert_int_equal(a.pixels, 5);
    assert_int_equal(a.ambiguous, 1);
    assert_int_equal(a.hitmiss_agree, 3);
    assert_int_equal(a.common_hits, 2);
    assert_int_equal(a.depth_close, 1);
    assert_int_equal(a.behind, 1);
    TU_CLOSE(a.hitmiss, 0.6, 1e-15, 1);
    TU_CLOSE(a.depth, 0.5, 1e-15, 1);
}

static void test_bad_arguments(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_set_equation(&s, "x - x + 0*y", "<test>"));
    TU_OK(as_scene_compile(&s));
    double w[4];
    uint8_t st[4];
    assert_int_equal(as_exact_render(&s, 2, 2, NULL, w, NULL, NULL, st, NULL),
                     AS_ERR_ARG);
    TU_OK(as_scene_set_equation(&s, "x", "<test>"));
    TU_OK(as_scene_compile(&s));
    as_exact_desc d = {.tol = 1};
    assert_int_equal(as_exact_render(&s, 2, 2, &d, w, NULL, NULL, st, NULL),
                     AS_ERR_ARG);
    as_scene_free(&s);
}

/* ---- the ball fall-back of the re-trace (src/exact_ray.c) ---- */

/* One ray through the unit sphere, in ball arithmetic: the root where the
 * closed form puts it, and a ray that passes by is a miss. */
static void test_ball_ray_sphere(void **state)
{
    (void)state;
    as_equation *eq;
    TU_OK(as_equation_parse("x^2 + y^2 + z^2 - 1", NULL, 1, NULL, 0, &eq));
    as__ball_ray *B;
    TU_OK(as__ball_ray_create(eq, &B));
    double n[3] = {0.25, 0, -3}, dir[3] = {0, 0, 1}, w;
    assert_int_equal(as__ball_ray_first(B, eq, n, dir, 0.5, 5, 1e-12, &w),
                     AS_EXACT_HIT);
    TU_CLOSE(w, 3 - sqrt(1 - 0.0625), 1e-11, 1);
    double by[3] = {1.5, 0, -3};
    assert_int_equal(as__ball_ray_first(B, eq, by, dir, 0.5, 5, 1e-12, &w),
                     AS_EXACT_MISS);
    as__ball_ray_destroy(B);
    as_equation_destroy(eq);
}

/* ---- f's running rounding bound (as__program_eval_err) ---- */

/* The program at x in balls of `prec` bits, its double constants and x
 * taken exactly: f's exact value there, to within the ball. */
static void program_ball(const as_program *p, const double x[3], arb_t out,
                         slong prec)
{
    arb_ptr st = _arb_vec_init(p->max_stack + p->nslots);
    arb_ptr slot = st + p->max_stack;
    int sp = 0;
    for (int o = 0; o < p->nops; o++) {
        int arg = p->ops[o].arg;
        switch (p->ops[o].op) {
        case AS_OP_CONST: arb_set_d(st + sp++, p->consts[arg]); break;
        case AS_OP_VAR: arb_set_d(st + sp++, x[arg]); break;
        case AS_OP_LOAD: arb_set(st + sp++, slot + arg); break;
        case AS_OP_STORE: arb_set(slot + arg, st + --sp); break;
        case AS_OP_ADD: sp--; arb_add(st + sp - 1, st + sp - 1, st + sp, prec); break;
        case AS_OP_SUB: sp--; arb_sub(st + sp - 1, st + sp - 1, st + sp, prec); break;
        case AS_OP_MUL: sp--; arb_mul(st + sp - 1, st + sp - 1, st + sp, prec); break;
        case AS_OP_NEG: arb_neg(st + sp - 1, st + sp - 1); break;
        case AS_OP_POW: arb_pow_ui(st + sp - 1, st + sp - 1, (ulong)arg, prec); break;
        }
    }
    arb_set(out, st);
    _arb_vec_clear(st, p->max_stack + p->nslots);
}

/* At a batch of random points in [-r, r]^3: as__program_eval_err's values
 * are as__program_eval's bits, and each bound holds against the value in
 * balls (the ball's distance from the double is at most the bound, the
 * ball's own radius counted); the largest bound into *worst. */
static void check_err_bound(const as_equation *eq, double r, const char *what,
                            double *worst)
{
    const as_program *p = &eq->prog;
    enum { N = AS_PROGRAM_BATCH };
    double x[N], y[N], z[N], v[N], ve[N], e[N];
    double *work = malloc(as__program_err_work_size(p) * sizeof *work);
    assert_non_null(work);
    for (int i = 0; i < N; i++) {
        x[i] = tu_uniform(-r, r);
        y[i] = tu_uniform(-r, r);
        z[i] = tu_uniform(-r, r);
    }
    as__program_eval(p, N, x, y, z, work, v);
    as__program_eval_err(p, N, x, y, z, work, ve, e);
    assert_memory_equal(v, ve, sizeof v);
    arb_t b, d;
    arb_init(b);
    arb_init(d);
    for (int i = 0; i < N; i++) {
        const double pt[3] = {x[i], y[i], z[i]};
        program_ball(p, pt, b, 1024);
        arb_set_d(d, v[i]);
        arb_sub(b, b, d, 1024);
        arf_t ub;
        arf_init(ub);
        arb_get_abs_ubound_arf(ub, b, 64);
        double off = arf_get_d(ub, ARF_RND_UP);
        arf_clear(ub);
        if (!(off <= e[i]))
            fail_msg("%s at (%.17g, %.17g, %.17g): f = %.17g, off by %g, "
                     "bound %g", what, x[i], y[i], z[i], v[i], off, e[i]);
        *worst = fmax(*worst, e[i]);
    }
    arb_clear(b);
    arb_clear(d);
    free(work);
}

/* The bound holds on the gallery, on T_32 (x_k = 2 x x_(k-1) - x_(k-2))
 * from |x| <= 1/4 to |x| <= 3, and on random equations of the whole
 * grammar. It is the point's own: the recurrence's bound grows as
 * (|x| + sqrt(x^2 + 1))^32 u, so at |x| <= 1/2 it stays below 2e-9,
 * where the a-priori bound from |x| that the re-trace took before is
 * 1e-7, and 0.1 for a piece of a ray that reaches |x| = 1.05. */
static void test_program_err_bound(void **state)
{
    (void)state;
    tu_seed(11);
    double worst = 0;
    for (int g = 0; g < NGALLERY; g++) {
        as_scene s;
        tu_load_surface(&s, gallery[g]);
        check_err_bound(s.eq, 2.5, gallery[g], &worst);
        as_scene_free(&s);
    }
    char t32[2048];
    int n = snprintf(t32, sizeof t32, "x0 = 1; x1 = x; y0 = 1; y1 = y; "
                                      "z0 = 1; z1 = z\n");
    for (int k = 2; k <= 32; k++)
        n += snprintf(t32 + n, sizeof t32 - (size_t)n,
                      "x%d = 2*x*x%d - x%d; y%d = 2*y*y%d - y%d; "
                      "z%d = 2*z*z%d - z%d\n",
                      k, k - 1, k - 2, k, k - 1, k - 2, k, k - 1, k - 2);
    snprintf(t32 + n, sizeof t32 - (size_t)n, "x32 + y32 + z32 + 1\n");
    as_equation *eq = NULL;
    TU_OK(as_equation_parse(t32, "<T32>", 1, NULL, 0, &eq));
    assert_int_equal(as_equation_degree(eq), 32);
    static const double range[] = {0.25, 0.5, 0.75, 1.05, 3};
    for (int r = 0; r < 5; r++) {
        worst = 0;
        for (int k = 0; k < 4; k++)
            check_err_bound(eq, range[r], "T_32", &worst);
        printf("    T_32 at |x| <= %g: bound at most %.3g\n", range[r], worst);
        if (range[r] == 0.5)
            assert_true(worst < 1e-8); /* measured 1.6e-9 */
    }
    as_equation_destroy(eq);
    int checked = 0;
    for (int t = 0; t < 200; t++) {
        gen g;
        int d;
        random_text(&g, &d);
        if (as_equation_parse(g.buf, "<random>", 1, NULL, 0, &eq) != AS_OK)
            continue;
        check_err_bound(eq, 4, g.buf, &worst);
        as_equation_destroy(eq);
        checked++;
    }
    printf("    %d random equations: every bound holds\n", checked);
    assert_true(checked > 150);
    flint_cleanup();
}

/* The Chmutov surface of degree 24 in the default clip sphere at 256^2:
 * pixels where the double re-trace without its rounding check drew a hit
 * 0.016 behind the certified first sheet (44, 177) or lost the hit
 * (210, 183 and 153, 191), traced again as the default path traces
 * uncertain pixels, against the certified renderer. */
static void test_retrace_chmutov24(void **state)
{
    (void)state;
    enum { N = 256, NP = 3 };
    const int pq[2 * NP] = {44, 177, 210, 183, 153, 191};
    as_scene s;
    tu_load_surface(&s, "chmutov24.surf");
    memset(&s.clip, 0, sizeof s.clip);
    s.clip.kind = AS_CLIP_SPHERE;
    s.clip.radius = 2;
    as_frustum fr;
    as_plan p;
    as_clip clip;
    as_style style;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, N, N, &fr));
    as__plan_init(&p);
    TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, NULL));
    as_clip_resolve(&s.clip, &clip);
    as_style_resolve(&s.style, &style);
    uint32_t pix[NP], patch[4 * NP];
    for (int i = 0; i < NP; i++)
        pix[i] = (uint32_t)pq[2 * i] | (uint32_t)pq[2 * i + 1] << 16;
    size_t balled;
    TU_OK(as__retrace_pixels(&p, s.eq, &fr, &clip, &style, NULL, NP, pix,
                             patch, &balled));
    double *w = malloc(N * N * sizeof *w);
    uint8_t *st = malloc(N * N);
    assert_non_null(w);
    assert_non_null(st);
    TU_OK(as__exact_pixels(&s, N, N, NP, pq, w, st));
    for (int i = 0; i < NP; i++) {
        size_t at = (size_t)pq[2 * i + 1] * N + pq[2 * i];
        float depth;
        memcpy(&depth, &patch[4 * i + 1], sizeof depth);
        printf("    pixel (%d, %d): re-traced %.9f, certified %.9f\n",
               pq[2 * i], pq[2 * i + 1], depth, w[at]);
        assert_int_equal(st[at], AS_EXACT_HIT);
        assert_true(depth >= 0);
        TU_CLOSE(depth, w[at], 1e-6, 1);
    }
    printf("    %zu of %d traced in ball arithmetic\n", balled, NP);
    free(w);
    free(st);
    as__plan_free(&p);
    as_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_expand_rational),
        cmocka_unit_test(test_expand_irrational),
        cmocka_unit_test(test_expand_refused),
        cmocka_unit_test(test_expand_matches_double),
        cmocka_unit_test(test_expand_random),
        cmocka_unit_test(test_sphere_closed_form),
        cmocka_unit_test(test_double_root),
        cmocka_unit_test(test_node_and_close_roots),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_roots_change_sign),
        cmocka_unit_test(test_against_reference),
        cmocka_unit_test(test_compare),
        cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_ball_ray_sphere),
        cmocka_unit_test(test_program_err_bound),
        cmocka_unit_test(test_retrace_chmutov24),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
