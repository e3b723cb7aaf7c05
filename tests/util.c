#include "util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static uint64_t state = 0x9E3779B97F4A7C15ull;

void tu_seed(uint64_t s)
{
    state = s ? s : 0x9E3779B97F4A7C15ull;
}

double tu_uniform(double lo, double hi)
{
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return lo + (hi - lo) * (double)(state >> 11) / 9007199254740992.0;
}

as_equation *tu_parse(const char *text)
{
    as_equation *eq = NULL;
    if (as_equation_parse(text, "<test>", 1, NULL, 0, &eq) != AS_OK)
        fail_msg("parse of '%s' failed: %s", text, as_error_message());
    return eq;
}

void tu_load_surface(as_scene *s, const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "surfaces/%s", name);
    as_scene_init(s);
    TU_OK(as_scene_load_file(s, path));
    TU_OK(as_scene_compile(s));
}

char *tu_random_poly(int d)
{
    size_t cap = 64 * (size_t)(d + 1) * (d + 2) * (d + 3) / 6 + 64, n = 0;
    char *t = malloc(cap);
    assert_non_null(t);
    for (int i = 0; i <= d; i++)
        for (int j = 0; i + j <= d; j++)
            for (int k = 0; i + j + k <= d; k++)
                n += (size_t)snprintf(t + n, cap - n,
                                      "%s%.17g*x^%d*y^%d*z^%d", n ? "+" : "",
                                      tu_uniform(-1, 1), i, j, k);
    return t;
}

static int gl_probed, gl_ok;

int tu_gl_available(void)
{
    if (!gl_probed) {
        as_renderer *r = NULL;
        as_renderer_desc d = {0};
        gl_probed = 1;
        gl_ok = as_renderer_create(&d, &r) == AS_OK;
        if (!gl_ok)
            printf("skipped: no GL back end: %s\n", as_error_message());
        as_renderer_destroy(r);
    }
    return gl_ok;
}

int tu_gl_exit(int failed)
{
    if (failed == 0 && !tu_gl_available()) {
        printf("skipped: no GL back end; the GL tests did not run\n");
        return TU_EXIT_SKIPPED;
    }
    return failed;
}

void tu_aa_vs_supersampled(int w, const uint8_t *aa, const uint8_t *plain,
                           const uint8_t *sup, int moved, double near,
                           tu_aa_check *out)
{
    int big = 2 * w;
    double err_aa = 0, err_plain = 0;
    *out = (tu_aa_check){0, 0, 0, 0};
    for (int q = 1; q < w - 1; q++)
        for (int p = 1; p < w - 1; p++) {
            const uint8_t *a = aa + 4 * ((size_t)q * w + p);
            const uint8_t *c = plain + 4 * ((size_t)q * w + p);
            int changed = 0;
            double worst = 0;
            for (int k = 0; k < 3; k++)
                changed |= abs(a[k] - c[k]) > moved;
            if (!changed)
                continue;
            for (int k = 0; k < 3; k++) {
                int sum = 0;
                for (int j = 0; j < 4; j++) {
                    int x = 2 * p + (j & 1), y = 2 * q + (j >> 1);
                    sum += sup[4 * ((size_t)y * big + x) + k];
                }
                double want = sum / 4.0;
                worst = fmax(worst, fabs(a[k] - want));
                err_aa += fabs(a[k] - want);
                err_plain += fabs(c[k] - want);
            }
            out->changed++;
            out->close += worst <= near;
        }
    if (out->changed) {
        out->err_aa = err_aa / (3.0 * out->changed);
        out->err_plain = err_plain / (3.0 * out->changed);
    }
}

unsigned char *tu_slurp(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    *len = (size_t)ftell(fp);
    rewind(fp);
    unsigned char *buf = malloc(*len ? *len : 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, *len, fp), *len);
    fclose(fp);
    return buf;
}
