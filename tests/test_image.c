/*
 * PNG files as as_write_png writes them (its own writer: the rows cut
 * into parts, each deflated on a thread, joined into one zlib stream),
 * read back by libpng, which checks every chunk's CRC and the stream's
 * Adler-32: the same pixels, the text chunks as given, the same bytes
 * from two writes, and clean refusals.
 */
#include "util.h"

#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* A w x h picture of `channels` channels: smooth where smooth, noise where
 * noise (incompressible data makes the writer grow its buffers), rows
 * bottom to top as as_write_png takes them. */
static uint8_t *picture(int w, int h, int channels, int noise)
{
    uint8_t *px = malloc((size_t)w * h * channels);
    assert_non_null(px);
    tu_seed(42);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            for (int c = 0; c < channels; c++)
                px[((size_t)y * w + x) * channels + c] =
                    noise ? (uint8_t)tu_uniform(0, 256)
                          : (uint8_t)(x * (c + 1) + 3 * y);
    return px;
}

/* as_read_png gives RGBA: the written picture with alpha 255 for RGB. */
static void check_read_back(const char *path, int w, int h, int channels,
                            const uint8_t *px)
{
    int rw, rh;
    uint8_t *got;
    TU_OK(as_read_png(path, &rw, &rh, &got));
    assert_int_equal(rw, w);
    assert_int_equal(rh, h);
    for (size_t i = 0; i < (size_t)w * h; i++)
        for (int c = 0; c < 4; c++) {
            int want = c < channels ? px[i * channels + c] : 255;
            if (got[4 * i + c] != want)
                fail_msg("%s: pixel %zu channel %d is %d, not %d", path, i,
                         c, got[4 * i + c], want);
        }
    free(got);
}

static char *tmp_path(const char *name)
{
    static char buf[4][256];
    static int k;
    char *p = buf[k++ % 4];
    snprintf(p, 256, "%s/algsurf-test-image-%d-%s",
             getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (int)getpid(),
             name);
    return p;
}

/* Sizes from one pixel to more parts than the writer's cap, RGB and RGBA,
 * smooth and noisy. */
static void test_round_trip(void **state)
{
    (void)state;
    static const int sizes[][2] = {{1, 1}, {3, 2}, {301, 257}, {2000, 40},
                                   {40, 1500}, {512, 512}};
    for (size_t s = 0; s < sizeof sizes / sizeof *sizes; s++)
        for (int channels = 3; channels <= 4; channels++)
            for (int noise = 0; noise <= 1; noise++) {
                int w = sizes[s][0], h = sizes[s][1];
                uint8_t *px = picture(w, h, channels, noise);
                const char *path = tmp_path("rt.png");
                TU_OK(as_write_png(path, w, h, channels, px, NULL, 0));
                check_read_back(path, w, h, channels, px);
                unlink(path);
                free(px);
            }
}

/* The tEXt chunks come back through libpng with their keys and texts, in
 * order (an empty text too). */
static void test_text_chunks(void **state)
{
    (void)state;
    const as_text_chunk text[] = {{"Title", "Kummer quartic"},
                                  {"Equation", "x^2 + y^2 + z^2 - 1\n# two"
                                               " lines"},
                                  {"Parameters", ""}};
    uint8_t *px = picture(64, 48, 4, 0);
    const char *path = tmp_path("text.png");
    TU_OK(as_write_png(path, 64, 48, 4, px, text, 3));
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    png_structp png =
        png_create_read_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    assert_true(png && info);
    if (setjmp(png_jmpbuf(png)))
        fail_msg("libpng could not read %s", path);
    png_init_io(png, f);
    png_read_info(png, info);
    png_textp got;
    int n = 0;
    png_get_text(png, info, &got, &n);
    assert_int_equal(n, 3);
    for (int i = 0; i < 3; i++) {
        assert_string_equal(got[i].key, text[i].key);
        assert_string_equal(got[i].text, text[i].text);
    }
    png_destroy_read_struct(&png, &info, NULL);
    fclose(f);
    check_read_back(path, 64, 48, 4, px);
    unlink(path);
    free(px);
}

/* The parts depend on the size alone: two writes give the same bytes. */
static void test_same_bytes(void **state)
{
    (void)state;
    uint8_t *px = picture(700, 333, 4, 1);
    const char *a = tmp_path("a.png"), *b = tmp_path("b.png");
    TU_OK(as_write_png(a, 700, 333, 4, px, NULL, 0));
    TU_OK(as_write_png(b, 700, 333, 4, px, NULL, 0));
    size_t na, nb;
    unsigned char *ba = tu_slurp(a, &na), *bb = tu_slurp(b, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(ba, bb, na);
    free(ba);
    free(bb);
    unlink(a);
    unlink(b);
    free(px);
}

/* Bad channels, sizes and keywords are refused before a file is made; a
 * folder that is not there is an I/O error. */
static void test_refusals(void **state)
{
    (void)state;
    uint8_t px[16] = {0};
    const char *path = tmp_path("bad.png");
    struct stat sb;
    assert_int_equal(as_write_png(path, 2, 2, 2, px, NULL, 0), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "channels"));
    assert_int_equal(as_write_png(path, 0, 2, 4, px, NULL, 0), AS_ERR_ARG);
    char key[90];
    memset(key, 'k', sizeof key - 1);
    key[sizeof key - 1] = '\0';
    as_text_chunk t[] = {{key, "x"}};
    assert_int_equal(as_write_png(path, 2, 2, 4, px, t, 1), AS_ERR_ARG);
    assert_non_null(strstr(as_error_message(), "1 to 79"));
    t[0].key = "";
    assert_int_equal(as_write_png(path, 2, 2, 4, px, t, 1), AS_ERR_ARG);
    assert_int_not_equal(stat(path, &sb), 0);
    assert_int_equal(as_write_png("/nonexistent-dir/x.png", 2, 2, 4, px,
                                  NULL, 0),
                     AS_ERR_IO);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_text_chunks),
        cmocka_unit_test(test_same_bytes),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
