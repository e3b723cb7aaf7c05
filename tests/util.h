/* Helpers shared by the cmocka tests. */
#ifndef ALGSURF_TEST_UTIL_H
#define ALGSURF_TEST_UTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "algsurf_advanced.h"

/* Deterministic uniform numbers in [lo, hi) (xorshift). */
void tu_seed(uint64_t s);
double tu_uniform(double lo, double hi);

/* A whole file's bytes (malloc'ed), its length in *len; fails the test
 * where it cannot be read. */
unsigned char *tu_slurp(const char *path, size_t *len);

/* Fail the test with the library's message unless st == AS_OK. */
#define TU_OK(expr)                                                           \
    do {                                                                      \
        as_status tu_st_ = (expr);                                            \
        if (tu_st_ != AS_OK)                                                  \
            fail_msg("%s failed: %s", #expr, as_error_message());             \
    } while (0)

/* A random polynomial of degree d as text: every monomial, coefficients
 * in [-1, 1] (malloc'ed). */
char *tu_random_poly(int d);
/* Parse an equation with no parameters; fails the test on error. */
as_equation *tu_parse(const char *text);
/* Load and compile a surface file from surfaces/. */
void tu_load_surface(as_scene *s, const char *name);

/* |a - b| <= tol * scale, with a readable failure message. */
#define TU_CLOSE(a, b, tol, scale)                                            \
    do {                                                                      \
        double tu_a_ = (a), tu_b_ = (b), tu_s_ = (scale);                     \
        if (!(fabs(tu_a_ - tu_b_) <= (tol) * tu_s_))                          \
            fail_msg("%s = %.17g, %s = %.17g: difference %.3g > %.3g",       \
                     #a, tu_a_, #b, tu_b_, fabs(tu_a_ - tu_b_),               \
                     (tol) * tu_s_);                                          \
    } while (0)

/* An antialiased picture aa (w x w, RGBA, rows from the bottom) against
 * the same without the pass (plain) and one of twice the side without it
 * (sup, whose four pixels of each pixel are its samples' rays): over the
 * inner pixels the pass moved by more than `moved` in some channel, how
 * many (changed), how many of them lie within `near` of the mean of their
 * four in sup in every channel (close), and the mean per-channel error
 * of aa and of plain there. */
typedef struct tu_aa_check {
    int changed, close;
    double err_aa, err_plain;
} tu_aa_check;
void tu_aa_vs_supersampled(int w, const uint8_t *aa, const uint8_t *plain,
                           const uint8_t *sup, int moved, double near,
                           tu_aa_check *out);

/* GL tests on a machine without a GL back end: TU_NEEDS_GL() first in a
 * test skips it (counted as skipped by cmocka) when no back end starts
 * (probed once, with AS_BACKEND_AUTO), and tu_gl_exit turns the result of
 * the run into the exit status: TU_EXIT_SKIPPED when the tests were
 * skipped for that reason, so the runner reports them as skipped, not
 * passed. */
#define TU_EXIT_SKIPPED 77
int tu_gl_available(void);
int tu_gl_exit(int failed);
#define TU_NEEDS_GL()                                                         \
    do {                                                                      \
        if (!tu_gl_available())                                               \
            skip();                                                           \
    } while (0)

#endif
