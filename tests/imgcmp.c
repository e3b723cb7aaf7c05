/* Image checks for the viewer's command-line test (tests/cli_view.sh).
 * Regions are X Y W H in pixels from the top-left corner, as the images
 * are seen; a channel "differs" when it differs by more than TOL.
 *   imgcmp diff A.png B.png [X Y W H]   pixels of the region that differ
 *   imgcmp near A.png R G B [X Y W H]   pixels within TOL of colour R G B
 *   imgcmp golden A.png B.png DIFF.png  the golden-image check of test_gl:
 *       exit 1 (and DIFF.png, red where they differ) if more than 0.3 %
 *       of the pixels differ
 *   imgcmp supersampled REF.png A.png   A against REF (twice A's size)
 *       averaged over 2x2 blocks: the mean absolute error per channel
 *       and the channels off by more than 2 TOL (how the antialiasing
 *       is measured against the reference renderer without it, whose
 *       pixels (2p + i, 2q + j) are the samples' rays; docs/DESIGN.md)
 * Counts go to stdout; exit 2 on bad arguments or unreadable images. */
#include "algsurf.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define TOL 8             /* as GOLDEN_TOL in tests/test_gl.c     */
#define MAX_BAD 0.003     /* as GOLDEN_MAX_BAD                    */

typedef struct img {
    int w, h;
    uint8_t *p; /* rows bottom to top, as as_read_png gives them */
} img;

static int load(const char *path, img *im)
{
    if (as_read_png(path, &im->w, &im->h, &im->p) != AS_OK) {
        fprintf(stderr, "imgcmp: %s\n", as_error_message());
        return 0;
    }
    return 1;
}

static const uint8_t *at(const img *im, int x, int y)
{
    return im->p + 4 * ((size_t)(im->h - 1 - y) * im->w + x);
}

static int region(char **argv, int argc, int i, const img *im, int r[4])
{
    r[0] = 0, r[1] = 0, r[2] = im->w, r[3] = im->h;
    if (argc > i + 3)
        for (int k = 0; k < 4; k++)
            r[k] = atoi(argv[i + k]);
    if (r[0] < 0 || r[1] < 0 || r[2] < 0 || r[3] < 0 ||
        r[0] + r[2] > im->w || r[1] + r[3] > im->h) {
        fprintf(stderr, "imgcmp: region %d %d %d %d is not inside the %dx%d "
                "image\n", r[0], r[1], r[2], r[3], im->w, im->h);
        return 0;
    }
    return 1;
}

static int differs(const uint8_t *a, const uint8_t *b)
{
    for (int c = 0; c < 3; c++)
        if (abs(a[c] - b[c]) > TOL)
            return 1;
    return 0;
}

static int same_size(const img *a, const img *b)
{
    if (a->w == b->w && a->h == b->h)
        return 1;
    fprintf(stderr, "imgcmp: sizes differ: %dx%d and %dx%d\n", a->w, a->h,
            b->w, b->h);
    return 0;
}

static long count_diff(const img *a, const img *b, const int r[4])
{
    long n = 0;
    for (int y = r[1]; y < r[1] + r[3]; y++)
        for (int x = r[0]; x < r[0] + r[2]; x++)
            n += differs(at(a, x, y), at(b, x, y));
    return n;
}

static int golden(const img *a, const img *b, const char *diff_path)
{
    int r[4] = {0, 0, a->w, a->h};
    long bad = count_diff(a, b, r), n = (long)a->w * a->h;
    printf("%ld of %ld pixels differ by more than %d\n", bad, n, TOL);
    if (bad <= MAX_BAD * n)
        return 0;
    uint8_t *d = malloc((size_t)n * 4);
    if (!d)
        return 1;
    for (long i = 0; i < n; i++) {
        int off = differs(a->p + 4 * i, b->p + 4 * i);
        uint8_t g = (uint8_t)(a->p[4 * i + 1] / 3);
        uint8_t px[4] = {off ? 255 : g, g, g, 255};
        memcpy(d + 4 * i, px, 4);
    }
    if (as_write_png(diff_path, a->w, a->h, 4, d, NULL, 0) != AS_OK)
        fprintf(stderr, "imgcmp: %s\n", as_error_message());
    free(d);
    return 1;
}

static int supersampled(const img *ref, const img *a)
{
    if (ref->w != 2 * a->w || ref->h != 2 * a->h) {
        fprintf(stderr, "imgcmp: %dx%d is not twice %dx%d\n", ref->w,
                ref->h, a->w, a->h);
        return 2;
    }
    double sum = 0;
    long off = 0;
    for (int y = 0; y < a->h; y++)
        for (int x = 0; x < a->w; x++)
            for (int c = 0; c < 3; c++) {
                double m = 0;
                for (int k = 0; k < 4; k++)
                    m += at(ref, 2 * x + (k & 1), 2 * y + (k >> 1))[c];
                double e = fabs(at(a, x, y)[c] - 0.25 * m);
                sum += e;
                off += e > 2 * TOL;
            }
    printf("mean error per channel %.3f, %ld channels off by more than %d\n",
           sum / (3.0 * a->w * a->h), off, 2 * TOL);
    return 0;
}

int main(int argc, char **argv)
{
    img a = {0}, b = {0};
    int rc = 2, r[4];
    const char *cmd = argc > 2 ? argv[1] : "";
    if (!strcmp(cmd, "diff") && argc >= 4 && load(argv[2], &a) &&
        load(argv[3], &b) && same_size(&a, &b) &&
        region(argv, argc, 4, &a, r)) {
        printf("%ld\n", count_diff(&a, &b, r));
        rc = 0;
    } else if (!strcmp(cmd, "near") && argc >= 6 && load(argv[2], &a) &&
               region(argv, argc, 6, &a, r)) {
        uint8_t want[3];
        for (int c = 0; c < 3; c++)
            want[c] = (uint8_t)atoi(argv[3 + c]);
        long n = 0;
        for (int y = r[1]; y < r[1] + r[3]; y++)
            for (int x = r[0]; x < r[0] + r[2]; x++)
                n += !differs(at(&a, x, y), want);
        printf("%ld\n", n);
        rc = 0;
    } else if (!strcmp(cmd, "golden") && argc == 5 && load(argv[2], &a) &&
               load(argv[3], &b) && same_size(&a, &b)) {
        rc = golden(&a, &b, argv[4]);
    } else if (!strcmp(cmd, "supersampled") && argc == 4 &&
               load(argv[2], &a) && load(argv[3], &b)) {
        rc = supersampled(&a, &b);
    } else if (!a.p) {
        fprintf(stderr, "usage: imgcmp diff|near|golden|supersampled ... (see "
                "tests/imgcmp.c)\n");
    }
    free(a.p);
    free(b.p);
    return rc;
}
