/* bench-sweep: one row of `make bench`'s sweeps, as CSV on stdout.
 *
 *   bench-sweep degree D SIZE [FRAMES]   T_D(x) + T_D(y) + T_D(z) + 1 = 0
 *   bench-sweep file PATH SIZE [FRAMES]  a surface file
 *   bench-sweep --cpu degree|file ...    the same with the CPU ray caster
 *                                        (as_cpu_renderer: no GL; upload
 *                                        0, gpu_ms its tracing)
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

/* The shares of pixels whose hit or miss differs and of common hits
 * more than 1e-4 apart in w, depth against the reference's ref. */
static void compare_depth(const float *depth, const float *ref, size_t n,
                          accuracy *a)
{
    size_t hm = 0, both = 0, far = 0;
    for (size_t i = 0; i < n; i++) {
        int hg = depth[i] >= 0, hr = ref[i] >= 0;
        hm += hg != hr;
        both += hg && hr;
        far += hg && hr && fabsf(depth[i] - ref[i]) > 1e-4f;
    }
    a->hitmiss = (double)hm / n;
    a->depth = both ? (double)far / both : 0;
}

static void header(void)
{
    puts("case,degree,size,frames,first_frame_ms,compile_ms,setup_ms,"
         "upload_ms,gpu_ms,frame_ms,frame_cpu_ms,peak_rss_kb,gpu_bytes,"
         "precision,hitmiss_off,depth_off");
}

/* The renderer a row times: GL (r) or the CPU ray caster (cpu, with its
 * frame's buffers). */
typedef struct bench_target {
    as_renderer *r;
    as_cpu_renderer *cpu;
    uint8_t *rgba;
    float *depth;
} bench_target;

static as_status target_draw(bench_target *t, const as_scene *s, int size,
                             as_render_stats *st)
{
    if (t->cpu)
        return as_cpu_renderer_draw(t->cpu, s, size, size, NULL, t->rgba,
                                    t->depth, st);
    return as_renderer_draw(t->r, s, size, size, NULL, st);
}

static int target_create(bench_target *t, int cpu, int size)
{
    *t = (bench_target){0};
    if (!cpu)
        return as_renderer_create(NULL, &t->r) == AS_OK ? 0 : -1;
    size_t n = (size_t)size * size;
    t->rgba = malloc(4 * n);
    t->depth = malloc(n * sizeof *t->depth);
    if (!t->rgba || !t->depth) {
        fprintf(stderr, "bench-sweep: out of memory for %dx%d\n", size,
                size);
        return -1;
    }
    return as_cpu_renderer_create(&t->cpu) == AS_OK ? 0 : -1;
}

static void target_destroy(bench_target *t)
{
    as_renderer_destroy(t->r);
    as_cpu_renderer_destroy(t->cpu);
    free(t->rgba);
    free(t->depth);
}

/* The target's depth of s at ACC_SIZE² without antialiasing, against
 * the reference renderer's (accuracy's shares). */
static int measure_accuracy(bench_target *t, const as_scene *s, accuracy *a)
{
    size_t n = (size_t)ACC_SIZE * ACC_SIZE;
    float *mine = malloc(n * sizeof *mine), *ref = malloc(n * sizeof *ref);
    uint8_t *rgba = t->cpu ? malloc(4 * n) : NULL;
    int rc = -1, have = mine && ref && (rgba || !t->cpu);
    as_render_opts o = {.no_antialias = 1};
    as_status st = AS_ERR_NOMEM;
    if (have)
        st = t->cpu ? as_cpu_renderer_draw(t->cpu, s, ACC_SIZE, ACC_SIZE, &o,
                                           rgba, mine, NULL)
                    : as_renderer_draw(t->r, s, ACC_SIZE, ACC_SIZE, &o, NULL);
    if (st == AS_OK && !t->cpu)
        st = as_renderer_read(t->r, NULL, mine);
    if (st == AS_OK && as_reference_render(s, ACC_SIZE, ACC_SIZE, NULL, ref,
                                           NULL, NULL) == AS_OK) {
        compare_depth(mine, ref, n, a);
        rc = 0;
    }
    if (rc)
        fprintf(stderr, "bench-sweep: %s\n",
                have ? as_error_message() : "out of memory");
    free(mine);
    free(ref);
    free(rgba);
    return rc;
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
    int cpu = argc > 1 && strcmp(argv[1], "--cpu") == 0;
    argv += cpu;
    argc -= cpu;
    if (argc < 4 || argc > 5) {
        fprintf(stderr, "usage: bench-sweep [--cpu] degree D|file PATH SIZE "
                        "[FRAMES] | surface D | --header\n");
        return 1;
    }
    int size = atoi(argv[3]), frames = argc == 5 ? atoi(argv[4]) : 3;
    if (size < 1 || size > AS_MAX_IMAGE_SIDE || frames < 1 ||
        frames > MAX_FRAMES) {
        fprintf(stderr, "bench-sweep: bad size or frame count\n");
        return 1;
    }
    as_scene s;
    bench_target t = {0};
    if (load(argv[1], argv[2], &s) != 0)
        return 1;
    if (target_create(&t, cpu, size) != 0) {
        fprintf(stderr, "bench-sweep: %s\n", as_error_message());
        target_destroy(&t);
        as_scene_free(&s);
        return 1;
    }
    double setup[MAX_FRAMES], upl[MAX_FRAMES], gpu[MAX_FRAMES],
        wall[MAX_FRAMES], cpus[MAX_FRAMES], first = 0, compile = 0;
    as_render_stats st = {0};
    int rc = 0;
    for (int f = -1; f < frames && !rc; f++) {
        double w0 = cli_clock_ms(CLOCK_MONOTONIC);
        double c0 = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID);
        if (target_draw(&t, &s, size, &st) != AS_OK) {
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
        cpus[f] = cli_clock_ms(CLOCK_PROCESS_CPUTIME_ID) - c0;
    }
    accuracy acc = {0, 0};
    if (!rc)
        rc = measure_accuracy(&t, &s, &acc) != 0;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    if (!rc)
        printf("%s%s,%d,%d,%d,%.1f,%.1f,%.2f,%.2f,%.2f,%.2f,%.2f,%ld,%zu,%s,"
               "%.5f,%.5f\n",
               strcmp(argv[1], "degree") == 0 ? "chebyshev" : argv[2],
               cpu ? " (caster)" : "", as_equation_degree(s.eq), size,
               frames, first, compile, cli_median(setup, frames),
               cli_median(upl, frames), cli_median(gpu, frames),
               cli_median(wall, frames), cli_median(cpus, frames),
               ru.ru_maxrss, st.gpu_bytes,
               st.precision == AS_PRECISION_DOUBLE ? "double" : "float",
               acc.hitmiss, acc.depth);
    target_destroy(&t);
    as_scene_free(&s);
    return rc;
}
