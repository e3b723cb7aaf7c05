/* Inputs that once crashed, leaked, ran for seconds or ran into undefined
 * behaviour in the parser and the surface file reader, most of them found
 * by the fuzz targets (tests/fuzz/), kept so they stay fixed. The leaks
 * and the undefined behaviour show only under the sanitizers
 * (make test SANITIZE=1); the other checks hold in every build. */
#include "util.h"

#include "internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The program evaluator computed a pointer one stack row before its work
 * buffer when the stack was empty (every program's first op): undefined
 * even though it was never dereferenced (clang's UBSan reports it; GCC's
 * drops the unused pointer first). */
static void test_program_empty_stack(void **state)
{
    (void)state;
    const char *texts[] = {"x^2 + y^2 + z^2 - 1", "2.5", "t = x*y; t - z"};
    const double p[3] = {0.5, -2, 3};
    const double want[] = {0.25 + 4 + 9 - 1, 2.5, -1 - 3};
    for (int i = 0; i < 3; i++) {
        as_equation *eq = tu_parse(texts[i]);
        TU_CLOSE(as_equation_eval_program(eq, p), want[i], 1e-15, 16);
        as_equation_destroy(eq);
    }
}

/* A byte the lexer refuses right after a function call leaked the call's
 * value ("... abs(-2)\xe6 + ..."). */
static void test_bad_token_after_call(void **state)
{
    (void)state;
    const char *texts[] = {"x + abs(-2)\xe6 + y", "sqrt(4)@", "cos(0)\x01"};
    for (int i = 0; i < 3; i++) {
        as_equation *eq = NULL;
        assert_int_equal(as_equation_parse(texts[i], "<t>", 1, NULL, 0, &eq),
                         AS_ERR_PARSE);
        assert_null(eq);
        assert_non_null(strstr(as_error_message(), "unexpected"));
    }
}

/* Refusing a statement after the equation leaked the equation. */
static void test_statement_after_equation(void **state)
{
    (void)state;
    const struct {
        const char *text, *message;
    } bad[] = {
        {"x^2 - 1; c = 3", "definitions must come before the equation"},
        {"x; y", "more than one equation"},
    };
    for (int i = 0; i < 2; i++) {
        as_equation *eq = NULL;
        assert_int_equal(as_equation_parse(bad[i].text, "<t>", 1, NULL, 0,
                                           &eq),
                         AS_ERR_PARSE);
        assert_null(eq);
        assert_non_null(strstr(as_error_message(), bad[i].message));
    }
}

/* Function calls did not count as nesting: "sin(sin(sin(... 1)))" in a
 * source under the size limit overflowed the stack. */
static void test_deep_calls(void **state)
{
    (void)state;
    size_t n = 200000;
    char *text = malloc(5 * n + 2);
    assert_non_null(text);
    for (size_t i = 0; i < n; i++)
        memcpy(text + 4 * i, "sin(", 4);
    text[4 * n] = '1';
    memset(text + 4 * n + 1, ')', n);
    text[5 * n + 1] = '\0';
    as_equation *eq = NULL;
    assert_int_equal(as_equation_parse(text, "<deep>", 1, NULL, 0, &eq),
                     AS_ERR_LIMIT);
    assert_null(eq);
    assert_non_null(strstr(as_error_message(), "nested too deeply"));
    /* 200 nested calls are fine: sin applied 200 times to 0 is 0. */
    n = 200;
    for (size_t i = 0; i < n; i++)
        memcpy(text + 4 * i, "sin(", 4);
    text[4 * n] = '0';
    memset(text + 4 * n + 1, ')', n);
    memcpy(text + 5 * n + 1, " + x", 5);
    TU_OK(as_equation_parse(text, "<deep>", 1, NULL, 0, &eq));
    assert_int_equal(as_equation_degree(eq), 1);
    assert_true(as_equation_coef(eq, 0, 0, 0) == 0);
    as_equation_destroy(eq);
    free(text);
}

/* Expansion work had no bound: 4 KB of "(x+y+z+1)^32 + ..." took 6 s in
 * the fuzz build, and 1 MB of "x^32 + ..." 45 s in a release build. Such a
 * source is now refused after about a second's work, while every monomial
 * of degree <= 32 written out still parses. */
static void test_expansion_budget(void **state)
{
    (void)state;
    size_t n = AS_MAX_SOURCE / 8, len = 0;
    char *text = malloc(AS_MAX_SOURCE + 1);
    assert_non_null(text);
    for (size_t i = 0; i < n; i++) {
        memcpy(text + len, "x^32 + ", 7);
        len += 7;
    }
    memcpy(text + len, "1", 2);
    as_equation *eq = NULL;
    assert_int_equal(as_equation_parse(text, "<big>", 1, NULL, 0, &eq),
                     AS_ERR_LIMIT);
    assert_null(eq);
    assert_non_null(strstr(as_error_message(), "too much work to expand"));

    len = 0;
    for (int i = 0; i <= AS_MAX_DEGREE; i++)
        for (int j = 0; i + j <= AS_MAX_DEGREE; j++)
            for (int k = 0; i + j + k <= AS_MAX_DEGREE; k++)
                len += (size_t)snprintf(text + len, AS_MAX_SOURCE - len,
                                        "%s%d*x^%d*y^%d*z^%d", len ? "+" : "",
                                        1 + (i + 2 * j + 3 * k) % 7, i, j, k);
    TU_OK(as_equation_parse(text, "<dense>", 1, NULL, 0, &eq));
    assert_int_equal(as_equation_degree(eq), AS_MAX_DEGREE);
    assert_true(as_equation_coef(eq, 2, 3, 4) == 1 + (2 + 6 + 12) % 7);
    as_equation_destroy(eq);
    free(text);
}

/* A refused "param:" line formatted the message buffer into itself, so the
 * reason was lost (undefined behaviour). */
static void test_param_message(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    assert_int_equal(as_scene_load_text(&s, "param: x 1\nx^2 - 1\n",
                                        "p.surf"),
                     AS_ERR_PARSE);
    const char *msg = as_error_message();
    if (strncmp(msg, "p.surf:1:8: param: ", 19) != 0 ||
        !strstr(msg, "'x' is a coordinate, not a parameter"))
        fail_msg("unexpected message: %s", msg);
    as_scene_free(&s);
}

/* A frame plan in which no slab of a tile was live left its worker no
 * staging buffer, and the layout still offset that NULL pointer by zero
 * (clang's UBSan reports it): every slot is empty, with zero
 * coefficients, on one thread and on a pool. */
static void test_plan_no_stage(void **state)
{
    (void)state;
    as_scene s;
    as_scene_init(&s);
    TU_OK(as_scene_load_text(&s, "clip: none\neye: 0 -5 0\nx*y*z - 11\n",
                             "f.surf"));
    TU_OK(as_scene_compile(&s));
    as_frustum fr;
    TU_OK(as_frustum_fit(&s.camera, &s.clip, 8, 6, &fr));
    as__pool *pool = as__pool_create(3);
    for (int k = 0; k < 2; k++) {
        as_plan p;
        as__plan_init(&p);
        as_plan_opts o = {.pool = k ? pool : NULL};
        TU_OK(as__plan_frame(&p, s.eq, &fr, &s.clip, &o));
        assert_true(p.nslots > 0);
        for (int i = 0; i < p.nslots; i++)
            assert_true(p.slots[AS_PLAN_SLOT_FLOATS * i + 4] >=
                        AS_SLAB_EMPTY_W0);
        for (size_t b = 0; b < p.g_bytes; b++)
            assert_int_equal(((const unsigned char *)p.g)[b], 0);
        as__plan_free(&p);
    }
    as__pool_destroy(pool);
    as_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_program_empty_stack),
        cmocka_unit_test(test_bad_token_after_call),
        cmocka_unit_test(test_statement_after_equation),
        cmocka_unit_test(test_deep_calls),
        cmocka_unit_test(test_expansion_budget),
        cmocka_unit_test(test_param_message),
        cmocka_unit_test(test_plan_no_stage),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
