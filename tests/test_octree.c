/* Object-space bounds: the cells' Bernstein coefficients against f, the
 * octree against points on the surface and samples of the dropped cells,
 * and the tiles and slabs fitted to it against rays traced through f. */
#include "util.h"
#include "internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* (T_n(x) + T_n(y) + T_n(z) + 1) / 2^(n-1), T_n Chebyshev, as text. */
static char *chmutov(int n)
{
    const char *v[3] = {"x", "y", "z"};
    size_t k = 0;
    char *t = malloc(16384);
    assert_non_null(t);
    for (int a = 0; a < 3; a++) {
        k += (size_t)snprintf(t + k, 16384 - k, "%s0 = 1\n%s1 = %s\n", v[a],
                              v[a], v[a]);
        for (int m = 2; m <= n; m++)
            k += (size_t)snprintf(t + k, 16384 - k,
                                  "%s%d = 2*%s*%s%d - %s%d\n", v[a], m, v[a],
                                  v[a], m - 1, v[a], m - 2);
    }
    snprintf(t + k, 16384 - k, "(x%d + y%d + z%d + 1)/2^%d\n", n, n, n,
             n - 1);
    return t;
}

static double tensor_eval(int d, const double *b, double s, double t,
                          double r)
{
    double bs[AS_MAX_DEGREE + 1], bt[AS_MAX_DEGREE + 1], br[AS_MAX_DEGREE + 1];
    as_bern_basis(d, s, bs);
    as_bern_basis(d, t, bt);
    as_bern_basis(d, r, br);
    int n = d + 1;
    double v = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            for (int k = 0; k < n; k++)
                v += b[(i * n + j) * n + k] * bs[i] * bt[j] * br[k];
    return v;
}

/* The cell's tensor Bernstein form reproduces f in the cell. */
static void test_cell_bernstein_is_f(void **state)
{
    (void)state;
    int degs[] = {1, 2, 5, 8, 12, 16, 24};
    for (size_t q = 0; q < sizeof degs / sizeof *degs; q++) {
        int d = degs[q], n = d + 1;
        tu_seed(40 + d);
        char *text = tu_random_poly(d);
        as_equation *eq = tu_parse(text);
        free(text);
        double *work = malloc(as__cell_work_size(d) * sizeof *work);
        double *b = malloc((size_t)n * n * n * sizeof *b);
        assert_non_null(work);
        assert_non_null(b);
        for (int c = 0; c < 4; c++) {
            double lo[3], hi[3];
            for (int i = 0; i < 3; i++) {
                lo[i] = tu_uniform(-1.5, 1);
                hi[i] = lo[i] + tu_uniform(0.05, 0.5);
            }
            double margin = as__cell_bernstein(&eq->poly, lo, hi, work, b);
            assert_true(margin > 0 && isfinite(margin));
            for (int s = 0; s < 20; s++) {
                double u[3], p[3];
                for (int i = 0; i < 3; i++) {
                    u[i] = tu_uniform(0, 1);
                    p[i] = lo[i] + u[i] * (hi[i] - lo[i]);
                }
                /* within the rounding bound (f's own rounding is below
                 * it too) */
                TU_CLOSE(tensor_eval(d, b, u[0], u[1], u[2]),
                         as_equation_eval(eq, p), 2, margin);
            }
        }
        free(work);
        free(b);
        as_equation_destroy(eq);
    }
}

/* A cell called empty has one sign on a grid of points. */
static void test_empty_cells_have_one_sign(void **state)
{
    (void)state;
    char *text = chmutov(8);
    as_equation *eq = tu_parse(text);
    free(text);
    int d = eq->poly.deg, n = d + 1, empty = 0, kept = 0;
    assert_int_equal(d, 8);
    double *work = malloc(as__cell_work_size(d) * sizeof *work);
    double *b = malloc((size_t)n * n * n * sizeof *b);
    tu_seed(5);
    for (int c = 0; c < 400; c++) {
        double lo[3], hi[3], h = tu_uniform(0.02, 0.6);
        for (int i = 0; i < 3; i++) {
            lo[i] = tu_uniform(-1.4, 1.4 - h);
            hi[i] = lo[i] + h;
        }
        double margin = as__cell_bernstein(&eq->poly, lo, hi, work, b);
        if (!as__cell_empty(d, b, margin)) {
            kept++;
            continue;
        }
        empty++;
        int sign = 0;
        for (int g = 0; g < 9 * 9 * 9; g++) {
            double p[3];
            int idx[3] = {g % 9, g / 9 % 9, g / 81};
            for (int i = 0; i < 3; i++)
                p[i] = lo[i] + idx[i] / 8.0 * (hi[i] - lo[i]);
            double f = as_equation_eval_program(eq, p);
            int sg = f > 0 ? 1 : -1;
            if (sign == 0)
                sign = sg;
            if (sg != sign || f == 0)
                fail_msg("cell %d called empty but f changes sign at "
                         "(%g, %g, %g)", c, p[0], p[1], p[2]);
        }
    }
    printf("    400 random cells, Chmutov 8: %d empty, %d kept\n", empty,
           kept);
    /* both kinds occur, or the test shows nothing */
    assert_true(empty > 40 && kept > 40);
    free(work);
    free(b);
    as_equation_destroy(eq);
}

static int in_cell(const double *cell, const double p[3], double tol)
{
    for (int i = 0; i < 3; i++)
        if (p[i] < cell[i] - tol || p[i] > cell[3 + i] + tol)
            return 0;
    return 1;
}

static int in_any_cell(const as_octree *o, const double p[3], double tol)
{
    for (int c = 0; c < o->ncells; c++)
        if (in_cell(o->cells + 6 * c, p, tol))
            return 1;
    return 0;
}

/* A point where the segment a..b crosses the surface, by bisection, or 0
 * if f has the same sign at its ends. */
static int surface_point(const as_equation *eq, const double a[3],
                         const double b[3], double p[3])
{
    double fa = as_equation_eval_program(eq, a),
           fb = as_equation_eval_program(eq, b);
    if ((fa > 0) == (fb > 0))
        return 0;
    double lo = 0, hi = 1;
    for (int it = 0; it < 60; it++) {
        double m = 0.5 * (lo + hi), x[3];
        for (int i = 0; i < 3; i++)
            x[i] = a[i] + m * (b[i] - a[i]);
        if ((as_equation_eval_program(eq, x) > 0) == (fa > 0))
            lo = m;
        else
            hi = m;
    }
    for (int i = 0; i < 3; i++)
        p[i] = a[i] + lo * (b[i] - a[i]);
    return 1;
}

/* The kept cells hold every point of the surface found by sampling, and
 * for Chmutov 16 in the default sphere they shrink to about the unit cube
 * (f > 0 wherever a coordinate exceeds 1 in size). */
static void test_octree_keeps_the_surface(void **state)
{
    (void)state;
    char *text = chmutov(16);
    as_equation *eq = tu_parse(text);
    free(text);
    as_clip clip = {AS_CLIP_SPHERE, {0, 0, 0}, 2, {0}, {0}};
    as_octree o;
    TU_OK(as__octree_build(eq, &clip, 5, NULL, &o));
    printf("    Chmutov 16, sphere 2: %d cells kept at level %d, %d "
           "evaluated\n", o.ncells, o.level, o.evaluated);
    assert_true(o.valid && o.level >= 4);
    double side = 0; /* the largest kept cell's */
    for (int c = 0; c < o.ncells; c++)
        side = fmax(side, o.cells[6 * c + 3] - o.cells[6 * c]);
    for (int c = 0; c < o.ncells; c++)
        for (int i = 0; i < 3; i++) {
            assert_true(o.cells[6 * c + i] >= -1 - side - 1e-12);
            assert_true(o.cells[6 * c + 3 + i] <= 1 + side + 1e-12);
        }
    /* far fewer cells than the sphere's: the surface, not the volume */
    assert_true(side <= 0.5 + 1e-12);
    assert_true(o.ncells < 0.5 * (1 << (3 * o.level)));
    tu_seed(11);
    int found = 0;
    for (int s = 0; s < 4000; s++) {
        double a[3], b[3], p[3];
        for (int i = 0; i < 3; i++) {
            a[i] = tu_uniform(-1.1, 1.1);
            b[i] = a[i] + tu_uniform(-0.1, 0.1);
        }
        if (!surface_point(eq, a, b, p))
            continue;
        found++;
        if (!in_any_cell(&o, p, 1e-9))
            fail_msg("surface point (%.9g, %.9g, %.9g) in no kept cell", p[0],
                     p[1], p[2]);
    }
    printf("    %d surface points, all in kept cells\n", found);
    assert_true(found > 500);
    as__octree_free(&o);
    as_equation_destroy(eq);
}

/* Every cell of the last level that was not kept has one sign on a grid
 * (the sphere x^2 + y^2 + z^2 - 1, where the answer is known too). */
static void test_dropped_cells_have_one_sign(void **state)
{
    (void)state;
    as_equation *eq = tu_parse("x^2 + y^2 + z^2 - 1");
    as_clip clip = {AS_CLIP_BOX, {0}, 0, {-1.5, -1.5, -1.5}, {1.5, 1.5, 1.5}};
    as_octree o;
    TU_OK(as__octree_build(eq, &clip, 4, NULL, &o));
    assert_int_equal(o.level, 4);
    int m = 1 << o.level, dropped = 0;
    double h = 3.0 / m;
    for (int c = 0; c < m * m * m; c++) {
        int idx[3] = {c % m, c / m % m, c / (m * m)};
        double centre[3], lo[3];
        for (int i = 0; i < 3; i++) {
            lo[i] = -1.5 + idx[i] * h;
            centre[i] = lo[i] + 0.5 * h;
        }
        if (in_any_cell(&o, centre, 0))
            continue;
        dropped++;
        int sign = 0;
        for (int g = 0; g < 125; g++) {
            double p[3];
            int k[3] = {g % 5, g / 5 % 5, g / 25};
            for (int i = 0; i < 3; i++)
                p[i] = lo[i] + k[i] / 4.0 * h;
            int sg = as_equation_eval(eq, p) > 0 ? 1 : -1;
            if (sign && sg != sign)
                fail_msg("dropped cell at (%g, %g, %g) changes sign", lo[0],
                         lo[1], lo[2]);
            sign = sg;
        }
    }
    /* a cell is kept exactly when it meets the unit sphere */
    int meets = 0;
    for (int c = 0; c < m * m * m; c++) {
        double dmin = 0, dmax = 0;
        for (int i = 0; i < 3; i++) {
            double l = -1.5 + (c / (i == 0 ? 1 : i == 1 ? m : m * m) % m) * h,
                   u = l + h;
            double near = l > 0 ? l : u < 0 ? u : 0;
            double far = fmax(fabs(l), fabs(u));
            dmin += near * near;
            dmax += far * far;
        }
        meets += dmin < 1 && dmax > 1;
    }
    printf("    sphere: %d cells kept, %d dropped, %d meet the sphere\n",
           o.ncells, dropped, meets);
    assert_int_equal(o.ncells + dropped, m * m * m);
    assert_true(o.ncells >= meets && o.ncells <= meets + meets / 4);
    as__octree_free(&o);
    as_equation_destroy(eq);
}

/* Up to degree 6 the children's forms come from their parents' by
 * subdivision: the octree keeps exactly the cells of the grid whose own
 * Bernstein form from f (as__cell_bernstein) does not show one sign, here
 * for the Barth sextic in a box, 4 levels. */
static void test_split_cells_match_forms_from_f(void **state)
{
    (void)state;
    as_equation *eq = tu_parse(
        "t = (1 + sqrt(5))/2\n"
        "4*(t^2*x^2 - y^2)*(t^2*y^2 - z^2)*(t^2*z^2 - x^2)"
        " - (1 + 2*t)*(x^2 + y^2 + z^2 - 1)^2\n");
    int d = eq->poly.deg, m = 16;
    assert_int_equal(d, 6);
    as_clip clip = {AS_CLIP_BOX, {0}, 0, {-2, -2, -2}, {2, 2, 2}};
    as_octree o;
    TU_OK(as__octree_build(eq, &clip, 4, NULL, &o));
    assert_int_equal(o.level, 4);
    double *work = malloc(as__cell_work_size(d) * sizeof *work);
    double *b = malloc(as__cube(d) * sizeof *b);
    assert_true(work && b);
    double h = 4.0 / m;
    int from_f = 0;
    for (int c = 0; c < m * m * m; c++) {
        double lo[3], hi[3], centre[3];
        for (int i = 0; i < 3; i++) {
            lo[i] = -2 + (c / (i == 0 ? 1 : i == 1 ? m : m * m) % m) * h;
            hi[i] = lo[i] + h;
            centre[i] = lo[i] + 0.5 * h;
        }
        double margin = as__cell_bernstein(&eq->poly, lo, hi, work, b);
        int keep = !as__cell_empty(d, b, margin);
        from_f += keep;
        if (keep != in_any_cell(&o, centre, 0))
            fail_msg("cell at (%g, %g, %g): form from f says %s, the "
                     "octree %s", lo[0], lo[1], lo[2],
                     keep ? "keep" : "drop", keep ? "dropped it" : "kept it");
    }
    printf("    Barth sextic: %d cells kept, %d by forms from f\n", o.ncells,
           from_f);
    assert_int_equal(o.ncells, from_f);
    free(work);
    free(b);
    as__octree_free(&o);
    as_equation_destroy(eq);
}

/* The first crossing of f along the pixel's ray inside the clip region,
 * by dense sampling and bisection, or -1. */
static double first_hit(const as_equation *eq, const as_frustum *fr,
                        const as_clip *clip, double px, double py)
{
    double n[3], f[3], a, b;
    as_frustum_ray(fr, px, py, n, f);
    if (!as_clip_interval(clip, n, f, &a, &b))
        return -1;
    int steps = 1500;
    double prev[3];
    for (int i = 0; i < 3; i++)
        prev[i] = n[i] + a * (f[i] - n[i]);
    for (int s = 1; s <= steps; s++) {
        double w = a + (b - a) * s / steps, x[3], p[3];
        for (int i = 0; i < 3; i++)
            x[i] = n[i] + w * (f[i] - n[i]);
        if (surface_point(eq, prev, x, p)) {
            double d[3] = {f[0] - n[0], f[1] - n[1], f[2] - n[2]};
            double e[3] = {p[0] - n[0], p[1] - n[1], p[2] - n[2]};
            return as__dot(e, d) / as__dot(d, d);
        }
        memcpy(prev, x, sizeof x);
    }
    return -1;
}

/* Tiles and slabs fitted to the cells hold every ray's first hit; tiles
 * left inactive see no surface. */
static void test_tiles_and_slabs_hold_the_hits(void **state)
{
    (void)state;
    char *text = chmutov(12);
    as_equation *eq = tu_parse(text);
    free(text);
    as_camera cam = {0}; /* all defaults */
    as_clip clip = {AS_CLIP_SPHERE, {0, 0, 0}, 2, {0}, {0}};
    as_frustum fr;
    int W = 64, H = 48, tx = 8, ty = 8, S = 3;
    TU_OK(as_frustum_fit(&cam, &clip, W, H, &fr));
    as_octree o;
    TU_OK(as__octree_build(eq, &clip, 5, NULL, &o));
    as_tile tiles[64], before[64];
    uint64_t occ[64];
    as__tiles_fit(&fr, &clip, tx, ty, tiles);
    memcpy(before, tiles, sizeof tiles);
    double *foot = malloc(AS_MAX(o.ncells, 1) * 6 * sizeof *foot);
    assert_non_null(foot);
    TU_OK(as__octree_fit_tiles(&fr, &o, tx, ty, tiles, occ, foot));
    free(foot);
    double shrink = 0, total = 0;
    int hits = 0;
    for (int t = 0; t < tx * ty; t++) {
        as_tile *tl = &tiles[t];
        double wa[8], wb[8];
        int ns = tl->active ? as__slabs_fit(tl, occ[t], S, wa, wb) : 0;
        assert_true(ns <= S);
        if (before[t].active) {
            total += before[t].w1 - before[t].w0;
            shrink += tl->active ? tl->w1 - tl->w0 : 0;
        }
        for (int q = tl->q0; q <= tl->q1; q += 2)
            for (int p = tl->p0; p <= tl->p1; p += 2) {
                double w = first_hit(eq, &fr, &clip, p, q);
                if (w < 0)
                    continue;
                hits++;
                int inside = 0;
                for (int k = 0; k < ns; k++)
                    inside |= w >= wa[k] - 1e-9 && w <= wb[k] + 1e-9;
                if (!inside)
                    fail_msg("pixel (%d, %d): hit at w = %.9g in no slab of "
                             "its tile (%d slabs, tile %.6g..%.6g)", p, q, w,
                             ns, tl->w0, tl->w1);
            }
    }
    printf("    %d hits inside their slabs; depth ranges shrink to %.1f%% "
           "of the clip sphere's\n", hits, 100 * shrink / total);
    assert_true(hits > 150);
    assert_true(shrink < 0.8 * total);
    as__octree_free(&o);
    as_equation_destroy(eq);
}

static void test_no_clip_no_bound(void **state)
{
    (void)state;
    as_equation *eq = tu_parse("x^2 + y^2 + z^2 - 1");
    as_clip clip = {AS_CLIP_NONE, {0}, 0, {0}, {0}};
    as_octree o;
    TU_OK(as__octree_build(eq, &clip, 4, NULL, &o));
    assert_false(o.valid);
    as__octree_free(&o);
    as_equation_destroy(eq);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cell_bernstein_is_f),
        cmocka_unit_test(test_empty_cells_have_one_sign),
        cmocka_unit_test(test_octree_keeps_the_surface),
        cmocka_unit_test(test_dropped_cells_have_one_sign),
        cmocka_unit_test(test_split_cells_match_forms_from_f),
        cmocka_unit_test(test_tiles_and_slabs_hold_the_hits),
        cmocka_unit_test(test_no_clip_no_bound),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
