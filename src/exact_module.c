/*
 * The certified module, libalgsurf-exact.so (internal.h, "the certified
 * module"): found and opened on first use, then the library's entry
 * points into it. It is looked for, in this order:
 *   1. $ALGSURF_EXACT_MODULE, the file's path, where it is set (then
 *      nowhere else);
 *   2. beside the file that holds this code (the program, or
 *      libalgsurf.so): the build directory;
 *   3. in algsurf/ beside it (libalgsurf.so installed in LIBDIR);
 *   4. in ../lib/algsurf/ from it (a program installed in BINDIR);
 *   5. in the LIBDIR/algsurf the library was built for (a program linked
 *      with libalgsurf.a elsewhere).
 * A program linked with the module's objects (as__exact_builtin) uses
 * them without opening anything.
 */
#define _GNU_SOURCE /* dladdr */
#include "internal.h"

#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "module_dir.h" /* AS_EXACT_MODULE_DIR, from the Makefile's LIBDIR */

/* Defined where the module's objects are linked in (exact_api.c). */
extern const as__exact_api as__exact_builtin __attribute__((weak));

static const as__exact_host host = {
    .abi = AS__EXACT_ABI,
    .scene_size = sizeof(as_scene),
    .vfail = as__vfail,
    .verror_prefix = as__verror_prefix,
    .normalize = as__normalize,
    .clip_resolve = as_clip_resolve,
    .clip_interval = as_clip_interval,
    .frustum_fit = as_frustum_fit,
    .frustum_ray = as_frustum_ray,
    .equation_gradient = as_equation_gradient,
};

static pthread_once_t module_once = PTHREAD_ONCE_INIT;
static const as__exact_api *module_api;
static char module_error[4 * PATH_MAX]; /* why module_api is NULL */

/* The directory of the file that holds this code, into dir (PATH_MAX). */
static int code_dir(char *dir)
{
    Dl_info info;
    if (!dladdr((void *)as__exact_module, &info) || !info.dli_fname ||
        !strchr(info.dli_fname, '/'))
        return 0;
    char *real = realpath(info.dli_fname, NULL);
    if (!real)
        return 0;
    snprintf(dir, PATH_MAX, "%s", real);
    free(real);
    *strrchr(dir, '/') = '\0';
    return 1;
}

/* Open the module at path and take its API; 0 with module_error set. */
static int open_at(const char *path)
{
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        snprintf(module_error, sizeof module_error,
                 "cannot open the certified module %s: %s", path, dlerror());
        return 0;
    }
    as__exact_entry_fn entry;
    *(void **)&entry = dlsym(h, AS__EXACT_ENTRY);
    const as__exact_api *api = entry ? entry(&host) : NULL;
    if (!api || api->abi != AS__EXACT_ABI ||
        api->scene_size != sizeof(as_scene)) {
        snprintf(module_error, sizeof module_error,
                 "the certified module %s belongs to another build of "
                 "algsurf (reinstall both)", path);
        dlclose(h);
        return 0;
    }
    module_api = api; /* stays open for the process */
    return 1;
}

/* Append ", item" (or the first item) to the list in buf, if it fits. */
static void list_add(char *buf, size_t cap, const char *item)
{
    size_t n = strlen(buf), m = strlen(item);
    if (n + m + 3 > cap)
        return;
    if (n) {
        memcpy(buf + n, ", ", 2);
        n += 2;
    }
    memcpy(buf + n, item, m + 1);
}

/* Open the module at path if the file is there (1, opened or not); else
 * add path to the list of places tried. */
static int try_at(const char *path, char *tried, size_t cap)
{
    if (access(path, F_OK) == 0) {
        open_at(path);
        return 1;
    }
    list_add(tried, cap, path);
    return 0;
}

static void module_find(void)
{
    if (&as__exact_builtin) {
        module_api = &as__exact_builtin;
        return;
    }
    const char *env = getenv("ALGSURF_EXACT_MODULE");
    if (env && *env) {
        open_at(env);
        return;
    }
    char dir[PATH_MAX], path[3 * PATH_MAX], tried[3 * PATH_MAX] = "";
    static const char *const beside[] = {"", "/algsurf", "/../lib/algsurf"};
    if (code_dir(dir))
        for (size_t i = 0; i < sizeof beside / sizeof *beside; i++) {
            snprintf(path, sizeof path, "%s%s/" AS__EXACT_MODULE, dir,
                     beside[i]);
            if (try_at(path, tried, sizeof tried))
                return;
        }
    if (try_at(AS_EXACT_MODULE_DIR "/" AS__EXACT_MODULE, tried, sizeof tried))
        return;
    snprintf(module_error, sizeof module_error,
             "the certified module " AS__EXACT_MODULE " was not found "
             "(tried %s; ALGSURF_EXACT_MODULE may name it)", tried);
}

const as__exact_api *as__exact_module(void)
{
    pthread_once(&module_once, module_find);
    if (!module_api)
        as__fail(AS_ERR_IO, "%s", module_error);
    return module_api;
}

/* ---- the library's entry points into the module ---- */

as_status as_exact_render(const as_scene *scene, int width, int height,
                          const as_exact_desc *desc, double *w, double *err,
                          float *normal, uint8_t *status,
                          as_exact_stats *stats)
{
    const as__exact_api *m = as__exact_module();
    return m ? m->render(scene, width, height, desc, w, err, normal, status,
                         stats)
             : AS_ERR_IO;
}

as_status as__exact_pixels(const as_scene *scene, int width, int height,
                           int n, const int *pq, double *w, uint8_t *status)
{
    const as__exact_api *m = as__exact_module();
    return m ? m->pixels(scene, width, height, n, pq, w, status) : AS_ERR_IO;
}

as_status as__ball_ray_create(const as_equation *eq, as__ball_ray **out)
{
    const as__exact_api *m = as__exact_module();
    return m ? m->ball_create(eq, out) : AS_ERR_IO;
}

void as__ball_ray_destroy(as__ball_ray *B)
{
    if (B) /* made by the module, which is open then */
        module_api->ball_destroy(B);
}

int as__ball_ray_first(as__ball_ray *B, const as_equation *eq,
                       const double n[3], const double dir[3], double a,
                       double b, double tol, double *w)
{
    return module_api->ball_first(B, eq, n, dir, a, b, tol, w);
}

/* Needs no ball arithmetic, so it stays in the library. */
void as_exact_compare(int n, const uint8_t *status, const double *w,
                      const float *depth, double tol, as_agreement *out)
{
    memset(out, 0, sizeof *out);
    for (int i = 0; i < n; i++) {
        if (status[i] == AS_EXACT_AMBIGUOUS) {
            out->ambiguous++;
            continue;
        }
        int hit = status[i] == AS_EXACT_HIT, other = depth[i] >= 0;
        out->pixels++;
        out->hitmiss_agree += hit == other;
        if (!hit || !other)
            continue;
        out->common_hits++;
        out->depth_close += fabs(depth[i] - w[i]) <= tol;
        out->behind += depth[i] > w[i] + tol;
    }
    out->hitmiss = out->pixels ? (double)out->hitmiss_agree / out->pixels : 1;
    out->depth = out->common_hits ? (double)out->depth_close / out->common_hits
                                  : 1;
}
