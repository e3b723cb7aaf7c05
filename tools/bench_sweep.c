/* bench-sweep: one row of `make bench`'s sweeps, as CSV on stdout.
 *
 *   bench-sweep degree D SIZE [FRAMES]   T_D(x) + T_D(y) + T_D(z) + 1 = 0
 *   bench-sweep file PATH SIZE [FRAMES]  a surface file
 *   bench-sweep --header                 the CSV header
 *   bench-sweep surface D                the surface file of degree D
 *                                        (for whole-process runs)
 *
 * One process per row, so that its peak RSS is the row's own. The frame
 * times are medians over FRAMES (3) frames with silhouette antialiasing
 * after the first; every frame plans the view anew (the renderer keeps no
 * frame data), so the medians are what a turning camera costs. The first
 * frame's time includes compiling the shaders (from the caches if they
 * hold them). Accuracy: the GPU depth against the double-precision
 * reference renderer at 128x128, the share of pixels whose hit or miss
 * differs and the share of common hits more than 1e-4 apart in w. */
#include "cli.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#define ACC_SIZE 128
#define MAX_FRAMES 32

/* T_d(x) + T_d(y) + T_d(z) + 1 by the three-term recurrence, clipped to
 * the cube [-1.05, 1.05]^3: a surface of every degree with the same
 * frame (the gallery's Chmutov surfaces). */
static char *chebyshev_text(int d)
{
    size_t cap = 64 * (size_t)(d + 2) * 3 + 256, n = 0;
    char *t = malloc(cap);
    if (!t)
        return NULL;
    n += (size_t)snprintf(t + n, cap - n, "clip: box 1.05\n");
    const char *v = "xyz";
    for (int a = 0; a < 3; a++) {
        n += (size_t)snprintf(t + n, cap - n, "%c0 = 1\n%c1 = %c\n", v[a],
                              v[a], v[a]);
        for (int k = 2; k <= d; k++)
            n += (size_t)snprintf(t + n, cap - n, "%c%d = 2*%c*%c%d - %c%d\n",
                                  v[a], k, v[a], v[a], k - 1, v[a], k - 2);
    }
    snprintf(t + n, cap - n, "x%d + y%d + z%d + 1\n", d, d, d);
    return t;
}

/* The surface text of degree `arg`; NULL, with a message, for none. */
static char *degree_text(const char *arg)
{
    int d = atoi(arg);
    char *text = d >= 1 && d <= AS_MAX_DEGREE ? chebyshev_text(d) : NULL;
    if (!text)
        fprintf(stderr, "bench-sweep: degree 1..%d\n", AS_MAX_DEGREE);
    return text;
}

static int load(const char *kind, const char *arg, as_scene *s)
{
    as_scene_init(s);
    as_status st;
    if (strcmp(kind, "degree") == 0) {
        char *text = degree_text(arg);
        if (!text)
            return -1;
        st = as_scene_load_text(s, text, "<chebyshev>");
        free(text);
    } else {
        st = as_scene_load_file(s, arg);
    }
    if (st == AS_OK)
        st = as_scene_compile(s);
    if (st != AS_OK) {
        fprintf(stderr, "bench-sweep: %s\n", as_error_message());
        return -1;
    }
    return 0;
}

typedef struct accuracy {
    double hitmiss, depth; /* shares of pixels, see the header comment */
} accuracy;

static int measure_accuracy(as_renderer *r, const as_scene *s, accuracy *a)
{
    size_t n = (size_t)ACC_SIZE * ACC_SIZE;
    float *gpu = malloc(n * sizeof *gpu), *ref = malloc(n * sizeof *ref);
    int rc = -1;
    as_render_opts o = {.no_antialias = 1};
    if (gpu && ref &&
        as_renderer_draw(r, s, ACC_SIZE, ACC_SIZE, &o, NULL) == AS_OK &&
        as_renderer_read(r, NULL, gpu) == AS_OK &&
        as_reference_render(s, ACC_SIZE, ACC_SIZE, NULL, ref, NULL, NULL) ==
            AS_OK) {
        size_t hm = 0, both = 0, far = 0;
        for (size_t i = 0; i < n; i++) {
            int hg = gpu[i] >= 0, hr = ref[i] >= 0;
            hm += hg != hr;
            both += hg && hr;
            far += hg && hr && fabsf(gpu[i] - ref[i]) > 1e-4f;
        }
        a->hitmiss = (double)hm / n;
        a->depth = both ? (double)far / both : 0;
        rc = 0;
    }
    if (rc)
        fprintf(stderr, "bench-sweep: %s\n", as_error_message());
    free(gpu);
    free(ref);
    return rc;
}

static void header(void)
{
    puts("case,degree,size,frames,first_frame_ms,compile_ms,setup_ms,"
         "upload_ms,gpu_ms,frame_ms,frame_cpu_ms,peak_rss_kb,gpu_bytes,"
         "precision,hitmiss_off,depth_off");
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--header") == 0) {
        header();
        return 0;
    }
    if (argc == 3 && strcmp(argv[1], "surface") == 0) {
        char *text = degree_text(argv[2]);
        if (!text)
            return 1;
        fputs(text, stdout);
        free(text);
        return 0;
    }
    if (argc < 4 || argc > 5) {
        fprintf(stderr, "usage: bench-sweep degree D|file PATH SIZE "
                        "[FRAMES] | surface D | --header\n");
        return 1;
    }
    int size = atoi(argv[3]), frames = argc == 5 ? atoi(argv[4]) : 3;
    if (size < 1 || frames < 1 || frames > MAX_FRAMES) {
        fprintf(stderr, "bench-sweep: bad size or frame count\n");
        return 1;
    }
    as_scene s;
    as_renderer *r = NULL;
    if (load(argv[1], argv[2], &s) != 0 ||
        as_renderer_create(NULL, &r) != AS_OK) {
        if (r == NULL)
            fprintf(stderr, "bench-sweep: %s\n", as_error_message());
        as_scene_free(&s);
        return 1;
    }
    double setup[MAX_FRAMES], upl[MAX_FRAMES], gpu[MAX_FRAMES],
        wall[MAX_FRAMES], cpu[MAX_FRAMES], first = 0, compile = 0;
    as_render_stats st = {0};
    int rc = 0;
    for (int f = -1; f < frames && !rc; f++) {
        double w0 = cli_clock_ms(CLOCK_MONOTONIC);
        double c0 = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID);
        if (as_renderer_draw(r, &s, size, size, NULL, &st) != AS_OK) {
            fprintf(stderr, "bench-sweep: %s\n", as_error_message());
            rc = 1;
            break;
        }
        double w = cli_clock_ms(CLOCK_MONOTONIC) - w0;
        if (f < 0) {
            first = w;
            compile = st.t_compile_ms;
            continue;
        }
        setup[f] = st.t_setup_ms;
        upl[f] = st.t_upload_ms;
        gpu[f] = st.t_gpu_ms;
        wall[f] = w;
        cpu[f] = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0;
    }
    accuracy acc = {0, 0};
    if (!rc)
        rc = measure_accuracy(r, &s, &acc) != 0;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    if (!rc)
        printf("%s,%d,%d,%d,%.1f,%.1f,%.2f,%.2f,%.2f,%.2f,%.2f,%ld,%zu,%s,"
               "%.5f,%.5f\n",
               strcmp(argv[1], "degree") == 0 ? "chebyshev" : argv[2],
               as_equation_degree(s.eq), size, frames, first, compile,
               cli_median(setup, frames), cli_median(upl, frames),
               cli_median(gpu, frames),
               cli_median(wall, frames), cli_median(cpu, frames), ru.ru_maxrss,
               st.gpu_bytes,
               st.precision == AS_PRECISION_DOUBLE ? "double" : "float",
               acc.hitmiss, acc.depth);
    as_renderer_destroy(r);
    as_scene_free(&s);
    return rc;
}
