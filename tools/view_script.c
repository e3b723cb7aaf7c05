/* algsurf-view --script (see view_script.h and docs/FORMAT.md). Each step
 * calls the same input functions as the mouse and keys, so a script tests
 * what a person would do. */
#include "view_script.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define SCRIPT_MAX_LINE 4096
#define WAIT_LIMIT_S 60.0   /* wait-refined, resize                   */
#define RELOAD_LIMIT_S 20.0 /* wait-reload                            */
#define EXIT_CHECK 5        /* an expect- step failed, or a wait timed out */
#define BENCH_MAX 1000

enum { ST_DONE = 0, ST_QUIT = -1, ST_WAIT = -2 };

typedef struct step step;
typedef int (*step_fn)(viewer *v, script *s, step *st);

struct step {
    step_fn run;
    const char *name;
    int line;
    double a[5];
    int na;
    char *text;   /* a name, a file or the text typed */
};

struct script {
    char *path;
    step *steps;
    int n, at;
    double started;   /* when the waiting step began */
    int count;        /* frames left, or the reload count waited from */
};

static int fail(script *s, const step *st, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static int fail(script *s, const step *st, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return cli_fail(EXIT_CHECK, "%s:%d: %s: %s", s->path, st->line, st->name,
                    msg);
}

/* Waiting steps: ST_WAIT until done, failing after `limit` seconds. */
static int wait_until(script *s, step *st, int done, double limit)
{
    if (done)
        return ST_DONE;
    if (view_now() - s->started > limit)
        return fail(s, st, "still waiting after %g s", limit);
    return ST_WAIT;
}

static void fb(viewer *v, int *w, int *h)
{
    glfwGetFramebufferSize(v->win, w, h);
}

/* ---- the steps ---- */

static int do_rotate(viewer *v, script *s, step *st)
{
    (void)s;
    static const double up[3] = {0, 1, 0}, right[3] = {1, 0, 0};
    orbit_turn(&v->orb, up, st->a[0] * PI / 180);
    orbit_turn(&v->orb, right, st->a[1] * PI / 180);
    view_moved(v);
    return ST_DONE;
}

static int do_zoom(viewer *v, script *s, step *st)
{
    (void)s;
    input_scroll(v, st->a[0]);
    return ST_DONE;
}

static int do_pan(viewer *v, script *s, step *st)
{
    (void)s;
    input_button(v, GLFW_MOUSE_BUTTON_RIGHT, 1, 0, 0);
    input_move(v, st->a[0], st->a[1]);
    input_button(v, GLFW_MOUSE_BUTTON_RIGHT, 0, st->a[0], st->a[1]);
    return ST_DONE;
}

/* drag X0 Y0 X1 Y1 [N]: a left-button drag in N moves (10), a frame
 * after each, as the mouse would. */
static int do_drag(viewer *v, script *s, step *st)
{
    int n = st->na > 4 ? (int)st->a[4] : 10;
    if (s->count == 0) {
        input_move(v, st->a[0], st->a[1]);
        input_button(v, GLFW_MOUSE_BUTTON_LEFT, 1, st->a[0], st->a[1]);
    }
    double t = (double)++s->count / n;
    input_move(v, st->a[0] + t * (st->a[2] - st->a[0]),
               st->a[1] + t * (st->a[3] - st->a[1]));
    if (s->count < n)
        return ST_WAIT;
    input_button(v, GLFW_MOUSE_BUTTON_LEFT, 0, st->a[2], st->a[3]);
    return ST_DONE;
}

static int do_click(viewer *v, script *s, step *st)
{
    (void)s;
    input_move(v, st->a[0], st->a[1]);
    input_button(v, GLFW_MOUSE_BUTTON_LEFT, 1, st->a[0], st->a[1]);
    input_button(v, GLFW_MOUSE_BUTTON_LEFT, 0, st->a[0], st->a[1]);
    return ST_DONE;
}

static int find_param(viewer *v, const char *name)
{
    for (int i = 0; i < v->scene.nparams; i++)
        if (strcmp(v->scene.params[i].name, name) == 0)
            return i;
    return -1;
}

/* param NAME VALUE: the slider of NAME moved to VALUE. */
static int do_param(viewer *v, script *s, step *st)
{
    int i = find_param(v, st->text);
    if (i < 0)
        return fail(s, st, "the surface has no parameter '%s'", st->text);
    v->slider = i;
    v->drag = DRAG_SLIDER;
    view_set_param(v, i, st->a[0]);
    v->drag = DRAG_NONE;
    return ST_DONE;
}

static int do_type(viewer *v, script *s, step *st)
{
    (void)s;
    const char *p = st->text;
    while (*p)
        input_char(v, text_utf8_next(&p));
    return ST_DONE;
}

static const struct {
    const char *name;
    int key;
} keys[] = {{"ENTER", GLFW_KEY_ENTER},       {"ESCAPE", GLFW_KEY_ESCAPE},
            {"BACKSPACE", GLFW_KEY_BACKSPACE}, {"DELETE", GLFW_KEY_DELETE},
            {"LEFT", GLFW_KEY_LEFT},         {"RIGHT", GLFW_KEY_RIGHT},
            {"UP", GLFW_KEY_UP},             {"DOWN", GLFW_KEY_DOWN},
            {"HOME", GLFW_KEY_HOME},         {"END", GLFW_KEY_END},
            {"TAB", GLFW_KEY_TAB},           {"PAGEUP", GLFW_KEY_PAGE_UP},
            {"PAGEDOWN", GLFW_KEY_PAGE_DOWN}};

static int key_code(const char *name)
{
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (strcmp(keys[i].name, name) == 0)
            return keys[i].key;
    return -1;
}

/* key NAME: a named key, CTRL+ a letter, or one character as typed. */
static int do_key(viewer *v, script *s, step *st)
{
    (void)s;
    const char *name = st->text;
    int k = key_code(name);
    if (strncmp(name, "CTRL+", 5) == 0 && isupper((unsigned char)name[5]) &&
        !name[6])
        input_key(v, GLFW_KEY_A + (name[5] - 'A'), GLFW_MOD_CONTROL);
    else if (k >= 0)
        input_key(v, k, 0);
    else
        input_char(v, (unsigned char)name[0]);
    return ST_DONE;
}

static int do_wait_refined(viewer *v, script *s, step *st)
{
    return wait_until(s, st, v->refined && !v->need_frame && !input_moving(v),
                      WAIT_LIMIT_S);
}

static int do_wait_reload(viewer *v, script *s, step *st)
{
    if (s->count == 0)
        s->count = v->reloads + 1;
    int done = v->reloads >= s->count;
    int rc = wait_until(s, st, done, RELOAD_LIMIT_S);
    if (rc != ST_WAIT)
        s->count = 0;
    return rc;
}

static int do_reload(viewer *v, script *s, step *st)
{
    (void)s;
    (void)st;
    view_check_file(v);
    return ST_DONE;
}

static int do_frames(viewer *v, script *s, step *st)
{
    if (s->count == 0)
        s->count = (int)st->a[0];
    v->need_frame = 1;
    return --s->count > 0 ? ST_WAIT : ST_DONE;
}

static int do_sleep(viewer *v, script *s, step *st)
{
    (void)v;
    return view_now() - s->started >= st->a[0] / 1000 ? ST_DONE : ST_WAIT;
}

static int do_resize(viewer *v, script *s, step *st)
{
    int w, h;
    if (s->count == 0) {
        glfwSetWindowSize(v->win, (int)st->a[0], (int)st->a[1]);
        s->count = 1;
    }
    glfwPollEvents();
    fb(v, &w, &h);
    int rc = wait_until(s, st, w == (int)st->a[0] && h == (int)st->a[1],
                        WAIT_LIMIT_S);
    if (rc != ST_WAIT) {
        s->count = 0;
        view_changed(v);
    }
    return rc;
}

static int do_ui(viewer *v, script *s, step *st)
{
    if (strcmp(st->text, "on") && strcmp(st->text, "off"))
        return fail(s, st, "wants on or off, not '%s'", st->text);
    v->show_ui = strcmp(st->text, "on") == 0;
    v->need_present = 1;
    return ST_DONE;
}

/* screenshot FILE: the window as shown, widgets included (unless ui off),
 * after any frame that is due. */
static int do_screenshot(viewer *v, script *s, step *st)
{
    (void)s;
    int rc = 0;
    if (v->need_frame)
        rc = view_draw_now(v, !input_moving(v));
    return rc ? rc : view_screenshot(v, st->text, 1);
}

static int do_print_camera(viewer *v, script *s, step *st)
{
    (void)s;
    (void)st;
    as_camera c = orbit_camera(&v->orb);
    printf("eye: %.17g %.17g %.17g\ntarget: %.17g %.17g %.17g\n"
           "up: %.17g %.17g %.17g\n",
           c.eye[0], c.eye[1], c.eye[2], c.target[0], c.target[1],
           c.target[2], c.up[0], c.up[1], c.up[2]);
    if (c.orthographic) /* zoomed by its visible height */
        printf("height: %.17g\n", c.ortho_height);
    for (int i = 0; i < v->scene.nparams; i++)
        printf("param: %s %.17g\n", v->scene.params[i].name,
               v->scene.params[i].value);
    fflush(stdout);
    return ST_DONE;
}

static int do_print_gl(viewer *v, script *s, step *st)
{
    (void)s;
    (void)st;
    printf("gl: %s\n", as_renderer_gl_string(v->r));
    fflush(stdout);
    return ST_DONE;
}

/* Who drew the last frame: cpu-fast (the CPU ray caster) or gl. */
static int do_print_backend(viewer *v, script *s, step *st)
{
    (void)s;
    (void)st;
    printf("backend: %s\n", v->drawn_cpu ? "cpu-fast" : "gl");
    fflush(stdout);
    return ST_DONE;
}

/* The build contexts made for the renderer and how many times its
 * threads have bound one (none: the programs were built serially). */
static int do_print_build(viewer *v, script *s, step *st)
{
    (void)s;
    (void)st;
    printf("build contexts: %d made, %d bound\n", v->nbuild,
           v->build_binds);
    fflush(stdout);
    return ST_DONE;
}

static int do_expect_error(viewer *v, script *s, step *st)
{
    int want = strcmp(st->name, "expect-error") == 0;
    if (want && !v->error[0])
        return fail(s, st, "the window shows no error");
    if (!want && v->error[0])
        return fail(s, st, "the window shows an error: %s", v->error);
    return ST_DONE;
}

static int do_quit(viewer *v, script *s, step *st)
{
    (void)v;
    (void)s;
    (void)st;
    return ST_QUIT;
}

/* ---- benchmarks: frames drawn back to back, times printed ---- */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, cmp_double);
    return n % 2 ? t[n / 2] : (t[n / 2 - 1] + t[n / 2]) / 2;
}

/* bench-still N: full-quality frames, the view turning 0.5 degree each
 * so that each one recomputes the view frustum form. bench-drag N: the
 * same at the moving resolution, as while dragging. */
static int do_bench_view(viewer *v, script *s, step *st)
{
    (void)s;
    int n = (int)st->a[0], still = strcmp(st->name, "bench-still") == 0;
    double t[BENCH_MAX];
    static const double up[3] = {0, 1, 0};
    int w, h;
    fb(v, &w, &h);
    for (int i = 0; i < n; i++) {
        orbit_turn(&v->orb, up, 0.5 * PI / 180);
        int rc = view_draw_now(v, still);
        if (rc)
            return rc;
        t[i] = v->frame_ms;
    }
    printf("%s %dx%d degree %d: median %.1f ms over %d frames (drawn at "
           "%dx%d)\n", st->name, w, h, as_equation_degree(v->scene.eq),
           median(t, n), n, v->drawn_w, v->drawn_h);
    fflush(stdout);
    v->last_move = 0;
    return ST_DONE;
}

/* bench-overlay N: the last frame shown N times with the widgets and N
 * times without: what drawing them costs. */
static int do_bench_overlay(viewer *v, script *s, step *st)
{
    (void)s;
    int n = (int)st->a[0], ui = v->show_ui;
    double t[2][BENCH_MAX];
    for (int k = 0; k < n; k++)
        for (int with = 0; with < 2; with++) {
            double t0 = view_now();
            v->show_ui = with;
            int rc = view_present(v, 1);
            if (rc)
                return rc;
            t[with][k] = 1000 * (view_now() - t0);
        }
    v->show_ui = ui;
    printf("bench-overlay: median %.2f ms to show the frame with the "
           "widgets, %.2f ms without (%d times)\n", median(t[1], n),
           median(t[0], n), n);
    fflush(stdout);
    return ST_DONE;
}

/* bench-param NAME V0 V1 N: the slider moved in N steps from V0 to V1;
 * the time from each move to its frame on screen, at the moving
 * resolution, and once more at full quality. */
static int do_bench_param(viewer *v, script *s, step *st)
{
    int i = find_param(v, st->text), n = (int)st->a[2];
    if (i < 0)
        return fail(s, st, "the surface has no parameter '%s'", st->text);
    double t[2][BENCH_MAX];
    for (int pass = 0; pass < 2; pass++)
        for (int k = 0; k < n; k++) {
            double x = st->a[0] + (st->a[1] - st->a[0]) * k / (n - 1);
            double t0 = view_now();
            if (view_set_param(v, i, x) != 0)
                return fail(s, st, "%s = %g does not compile", st->text, x);
            int rc = view_draw_now(v, pass == 1);
            if (rc)
                return rc;
            t[pass][k] = 1000 * (view_now() - t0);
        }
    printf("bench-param %s: median %.1f ms to the moving frame, %.1f ms to "
           "the full-quality frame (%d moves)\n", st->text, median(t[0], n),
           median(t[1], n), n);
    fflush(stdout);
    v->last_move = 0;
    return ST_DONE;
}

/* ---- parsing ---- */

typedef struct step_kind {
    const char *name;
    step_fn run;
    int nmin, nmax; /* numbers                                  */
    int text;       /* 1: a word first; 2: the rest of the line */
} step_kind;

static const step_kind kinds[] = {
    {"rotate", do_rotate, 2, 2, 0},
    {"zoom", do_zoom, 1, 1, 0},
    {"pan", do_pan, 2, 2, 0},
    {"drag", do_drag, 4, 5, 0},
    {"click", do_click, 2, 2, 0},
    {"param", do_param, 1, 1, 1},
    {"type", do_type, 0, 0, 2},
    {"key", do_key, 0, 0, 1},
    {"wait-refined", do_wait_refined, 0, 0, 0},
    {"wait-reload", do_wait_reload, 0, 0, 0},
    {"reload", do_reload, 0, 0, 0},
    {"touch", do_reload, 0, 0, 0},
    {"frames", do_frames, 1, 1, 0},
    {"sleep", do_sleep, 1, 1, 0},
    {"resize", do_resize, 2, 2, 0},
    {"ui", do_ui, 0, 0, 1},
    {"screenshot", do_screenshot, 0, 0, 1},
    {"print-camera", do_print_camera, 0, 0, 0},
    {"print-gl", do_print_gl, 0, 0, 0},
    {"print-backend", do_print_backend, 0, 0, 0},
    {"print-build", do_print_build, 0, 0, 0},
    {"expect-error", do_expect_error, 0, 0, 0},
    {"expect-no-error", do_expect_error, 0, 0, 0},
    {"bench-still", do_bench_view, 1, 1, 0},
    {"bench-drag", do_bench_view, 1, 1, 0},
    {"bench-param", do_bench_param, 3, 3, 1},
    {"bench-overlay", do_bench_overlay, 1, 1, 0},
    {"quit", do_quit, 0, 0, 0},
};

static int bad_line(const char *path, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static int bad_line(const char *path, int line, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return cli_fail(EXIT_USAGE, "%s:%d: %s", path, line, msg);
}

static const char *skip_space(const char *p)
{
    while (*p == ' ' || *p == '\t')
        p++;
    return p;
}

/* One line "name [word] [numbers]" or "type TEXT" into st. */
static int parse_step(const char *path, int line, const char *p, step *st)
{
    char name[32];
    size_t n = strcspn(p, " \t");
    snprintf(name, sizeof name, "%.*s", (int)(n < 31 ? n : 31), p);
    const step_kind *k = NULL;
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
        if (strlen(kinds[i].name) == n && !strncmp(kinds[i].name, p, n))
            k = &kinds[i];
    if (!k)
        return bad_line(path, line, "unknown step '%s'", name);
    *st = (step){.run = k->run, .name = k->name, .line = line};
    p = skip_space(p + n);
    if (k->text) {
        size_t len = k->text == 2 ? strlen(p) : strcspn(p, " \t");
        if (len == 0)
            return bad_line(path, line, "%s: wants %s", k->name,
                            k->text == 2 ? "the text to type" : "a word");
        if (!(st->text = strndup(p, len)))
            return bad_line(path, line, "out of memory");
        p = skip_space(p + len);
    }
    while (k->text != 2 && *p) {
        char *end;
        double d = strtod(p, &end);
        if (end == p || !isfinite(d) || st->na == k->nmax)
            return bad_line(path, line, "%s: '%s' is not %s", k->name, p,
                            st->na == k->nmax ? "wanted" : "a number");
        st->a[st->na++] = d;
        p = skip_space(end);
    }
    if (k->run == do_key && strlen(st->text) > 1 && key_code(st->text) < 0 &&
        !(strncmp(st->text, "CTRL+", 5) == 0 &&
          isupper((unsigned char)st->text[5]) && !st->text[6]))
        return bad_line(path, line, "key: unknown key '%s'", st->text);
    if (st->na < k->nmin)
        return bad_line(path, line, "%s wants %d number%s", k->name, k->nmin,
                        k->nmin > 1 ? "s" : "");
    /* the counts: the last number of these steps, the fifth of drag */
    int lo = st->run == do_bench_param ? 2 : 1;
    int counted = st->run == do_frames || st->run == do_bench_view ||
                  st->run == do_bench_param || st->run == do_bench_overlay ||
                  st->na == 5;
    double c = st->na ? st->a[st->na - 1] : 1;
    if (counted && (c < lo || c > BENCH_MAX || c != floor(c)))
        return bad_line(path, line, "%s: the count must be a whole number "
                        "in %d..%d", k->name, lo, BENCH_MAX);
    return 0;
}

static int read_lines(script *s, FILE *f)
{
    char buf[SCRIPT_MAX_LINE];
    int line = 0, cap = 0;
    while (fgets(buf, sizeof buf, f)) {
        line++;
        size_t len = strlen(buf);
        if (len == sizeof buf - 1 && buf[len - 1] != '\n')
            return bad_line(s->path, line, "line too long (limit %d bytes)",
                            SCRIPT_MAX_LINE - 2);
        while (len > 0 && isspace((unsigned char)buf[len - 1]))
            buf[--len] = '\0';
        const char *p = skip_space(buf);
        if (!*p || *p == '#')
            continue;
        if (s->n == cap) {
            cap = cap ? 2 * cap : 32;
            step *ns = realloc(s->steps, (size_t)cap * sizeof *ns);
            if (!ns)
                return bad_line(s->path, line, "out of memory");
            s->steps = ns;
        }
        int rc = parse_step(s->path, line, p, &s->steps[s->n]);
        if (rc) {
            free(s->steps[s->n].text);
            return rc;
        }
        s->n++;
    }
    return 0;
}

int script_load(const char *path, script **out)
{
    script *s = calloc(1, sizeof *s);
    if (!s || !(s->path = strdup(path))) {
        free(s);
        return cli_fail(EXIT_USAGE, "%s: out of memory", path);
    }
    FILE *f = fopen(path, "r");
    if (!f) {
        int rc = cli_fail(EXIT_USAGE, "%s: cannot read the script: %s", path,
                          strerror(errno));
        script_free(s);
        return rc;
    }
    int rc = read_lines(s, f);
    fclose(f);
    if (rc) {
        script_free(s);
        return rc;
    }
    *out = s;
    return 0;
}

void script_free(script *s)
{
    if (!s)
        return;
    for (int i = 0; i < s->n; i++)
        free(s->steps[i].text);
    free(s->steps);
    free(s->path);
    free(s);
}

int script_step(viewer *v, script *s)
{
    if (s->started == 0)
        s->started = view_now();
    while (s->at < s->n) {
        step *st = &s->steps[s->at];
        int rc = st->run(v, s, st);
        if (rc == ST_WAIT)
            return 0;
        s->at++;
        s->started = view_now();
        s->count = 0;
        if (rc != ST_DONE)
            return rc;
        if (v->quit)
            return ST_QUIT;
    }
    return ST_QUIT; /* the end of the script */
}
