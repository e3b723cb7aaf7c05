/* algsurf-view: a live GLFW viewer. The library renders each frame into its
 * own offscreen target on the window's GL context (or, with the CPU ray
 * caster, into memory that goes to a texture of the viewer's); the viewer
 * blits that colour texture to the window, draws its widgets over it
 * (view_overlay.c) and re-renders only when something changed: at reduced
 * resolution while the view or a parameter moves, then once at full
 * quality. */
#include "view.h"
#include "view_script.h"

#include <dirent.h>
#include <getopt.h>
#include <math.h>
#include <stdatomic.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char usage[] =
    "usage: algsurf-view [SURFACE_FILE] [options]\n"
    "Show the algebraic surface f(x,y,z) = 0 of a surface file (or of\n"
    "--equation) in a window, ray cast on the GPU; see docs/FORMAT.md.\n"
    "\n"
    "  -e, --equation EXPR     the equation (replaces the file's, or alone)\n"
    "  -p, --param NAME=VALUE  set a parameter (repeatable)\n"
    "  -s, --size WxH          window size (default: the file's, else\n"
    "                          512x512)\n"
    "      --precision P       auto (default: float, and the pixels float\n"
    "                          cannot be sure of traced again in double),\n"
    "                          float (alone) or double (the same with\n"
    "                          double on the GPU)\n"
    "      --root-finder M     knot (Moerken-Reimers) or bezier (default)\n"
    "      --threads N         CPU threads for each frame's set-up and the\n"
    "                          double re-trace: 0 (default) one per CPU,\n"
    "                          1 to 64\n"
    "  -b, --backend NAME      who draws the frames: auto (default), gl\n"
    "                          (the GL renderer on the window's context)\n"
    "                          or cpu-fast (the CPU ray caster, in double,\n"
    "                          shown in the window); auto takes cpu-fast\n"
    "                          on a machine without a GPU,\n"
    "                          unless --precision float or G (singular\n"
    "                          points, GL only) asks for GL\n"
    "      --script FILE       run the steps of FILE (docs/FORMAT.md)\n"
    "      --kiosk             fullscreen exhibition mode: P saves nothing,\n"
    "                          [ and ] step through the gallery, only\n"
    "                          Ctrl+Q quits\n"
    "      --idle-reset MIN    kiosk: back to the first gallery surface after\n"
    "                          MIN minutes without input\n"
    "      --max-degree N      refuse equations of degree above N\n"
    "      --gallery DIR       the .surf files PageUp/PageDown go through\n"
    "                          (default: the surface file's folder)\n"
    "      --no-ui             no text or sliders over the picture\n"
    "      --frames N          render N frames, turning the camera a little\n"
    "                          each frame, then exit\n"
    "      --screenshot FILE   write the last of those frames to FILE (PNG);\n"
    "                          alone it means --frames 1\n"
    "  -h, --help              this text\n"
    "  -V, --version           the version\n"
    "\n"
    "In the window: left-drag turns, right-drag moves, the wheel zooms;\n"
    "click the equation or press E to edit it (Enter applies, Escape\n"
    "cancels); drag a slider or use Tab and [ ] to change a parameter;\n"
    "R resets the view, S swaps the front and back colours, A cycles the\n"
    "antialiasing, G marks singular points, F shows the frame time, H\n"
    "hides the text, P saves a PNG, PageUp/PageDown go through the\n"
    "folder's surfaces, Q or Escape quits. The surface file is read again\n"
    "when it changes.\n"
    "\n"
    "Exit status: 0 success, 1 bad usage or script, 2 bad surface file or\n"
    "equation, 3 no window or GL context, or rendering failed, 4 a\n"
    "screenshot could not be written, 5 a script check failed.\n";

#define PI 3.14159265358979323846
#define FRAME_STEP_RAD (2 * PI / 180) /* --frames: turn per frame       */
#define POLL_S 0.25                   /* how often the file is looked at */
#define TARGET_MS 40.0  /* frame time aimed at while moving (under 50) */
#define MIN_SIDE 64.0   /* lowest resolution while moving, pixels      */
#define FONT_PX 15
#define KIOSK_FONT_PX 24

/* ---- command line ---- */

static int parse_double(const char *opt, const char *s, double lo, double hi,
                        double *out)
{
    char *end;
    double d = strtod(s, &end);
    if (end == s || *end || !(d >= lo && d <= hi))
        return cli_fail(EXIT_USAGE, "%s wants a number in %g..%g, not '%s'",
                        opt, lo, hi, s);
    *out = d;
    return 0;
}

static int parse_backend(const char *s, int *out)
{
    static const char *const names[] = {"auto", "gl", "cpu-fast"};
    for (int i = 0; i < 3; i++)
        if (strcmp(s, names[i]) == 0) {
            *out = i; /* VIEW_AUTO, VIEW_GL, VIEW_CPU */
            return 0;
        }
    return cli_fail(EXIT_USAGE, "--backend wants auto, gl or cpu-fast, not "
                    "'%s'", s);
}

static int own_option(int c, view_opts *o)
{
    enum { O_FRAMES = CLI_OPT_FREE, O_SHOT, O_SCRIPT, O_KIOSK, O_IDLE,
           O_MAXDEG, O_GALLERY, O_NOUI };
    switch (c) {
    case 'b': return parse_backend(optarg, &o->backend);
    case O_FRAMES:
        return cli_parse_int("--frames", optarg, 1, 1000000, &o->frames);
    case O_SHOT: o->screenshot = optarg; return 0;
    case O_SCRIPT: o->script = optarg; return 0;
    case O_KIOSK: o->kiosk = 1; return 0;
    case O_IDLE:
        return parse_double("--idle-reset", optarg, 0.001, 1e6,
                            &o->idle_reset_min);
    case O_MAXDEG:
        return cli_parse_int("--max-degree", optarg, 1, AS_MAX_DEGREE,
                             &o->max_degree);
    case O_GALLERY: o->gallery = optarg; return 0;
    default: o->no_ui = 1; return 0; /* O_NOUI, the only other */
    }
}

static int parse_args(int argc, char **argv, view_opts *o)
{
    static const struct option longopts[] = {
        CLI_LONGOPTS,
        {"frames", required_argument, 0, CLI_OPT_FREE},
        {"screenshot", required_argument, 0, CLI_OPT_FREE + 1},
        {"script", required_argument, 0, CLI_OPT_FREE + 2},
        {"kiosk", no_argument, 0, CLI_OPT_FREE + 3},
        {"idle-reset", required_argument, 0, CLI_OPT_FREE + 4},
        {"max-degree", required_argument, 0, CLI_OPT_FREE + 5},
        {"gallery", required_argument, 0, CLI_OPT_FREE + 6},
        {"no-ui", no_argument, 0, CLI_OPT_FREE + 7},
        {"backend", required_argument, 0, 'b'},
        {0, 0, 0, 0}};
    int c, r;
    opterr = 0;
    while ((c = getopt_long(argc, argv, CLI_SHORTOPTS "b:", longopts,
                            NULL)) !=
           -1) {
        if ((r = cli_scene_option(c, argv, usage, &o->sc)) == -1)
            r = own_option(c, o);
        if (r)
            return r;
    }
    if (optind < argc || (!o->sc.equation && !o->kiosk))
        if ((r = cli_scene_operands(argc, argv, &o->sc)))
            return r;
    if (o->screenshot && !o->frames)
        o->frames = 1;
    if (o->frames && o->script)
        return cli_fail(EXIT_USAGE, "--frames and --script do not go "
                        "together");
    if (o->idle_reset_min > 0 && !o->kiosk)
        return cli_fail(EXIT_USAGE, "--idle-reset is for --kiosk");
    if (o->backend == VIEW_CPU && o->sc.precision == AS_PRECISION_FLOAT)
        return cli_fail(EXIT_USAGE, "--precision float is the GL renderer's "
                        "(the CPU ray caster draws in double)");
    return 0;
}

/* ---- small things ---- */

double view_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void view_changed(viewer *v)
{
    v->need_frame = 1;
    v->refined = 0;
}

void view_moved(viewer *v)
{
    view_changed(v);
    v->last_move = view_now();
}

void view_note(viewer *v, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->note, sizeof v->note, fmt, ap);
    va_end(ap);
    v->note_until = view_now() + 3;
    v->need_present = 1;
}

static void set_error(viewer *v, int col, const char *msg)
{
    snprintf(v->error, sizeof v->error, "%s", msg);
    v->error_col = col;
    v->need_present = 1;
}

static void clear_error(viewer *v)
{
    v->error[0] = '\0';
    v->error_col = 0;
}

/* Slider ranges: the file's `param:` range, else [0, 1] as in SURFER;
 * either widened to hold the value (a --param may lie outside). */
static void set_ranges(viewer *v)
{
    for (int i = 0; i < v->scene.nparams; i++) {
        double x = v->scene.params[i].value;
        as_param_range r = v->scene.param_range[i];
        if (!(r.min < r.max))
            r = (as_param_range){0, 1};
        v->lo[i] = fmin(r.min, x);
        v->hi[i] = fmax(r.max, x);
    }
}

/* Settings and text of the scene changed: what depends on them. */
static void scene_changed(viewer *v)
{
    if (v->win) {
        char title[512];
        snprintf(title, sizeof title, "algsurf-view: %s",
                 v->scene.title ? v->scene.title
                 : v->path      ? v->path
                                : "<equation>");
        glfwSetWindowTitle(v->win, title);
    }
    set_ranges(v);
    overlay_one_line(v->scene.source, v->line, sizeof v->line);
    if (v->slider >= v->scene.nparams)
        v->slider = 0;
    clear_error(v);
    view_changed(v);
}

/* An equation the viewer refuses although it parses. */
static int degree_refused(viewer *v, const as_equation *eq)
{
    int d = as_equation_degree(eq);
    if (v->o->max_degree && d > v->o->max_degree) {
        char msg[128];
        snprintf(msg, sizeof msg, "degree %d is over this viewer's limit "
                 "(--max-degree %d)", d, v->o->max_degree);
        set_error(v, 0, msg);
        return 1;
    }
    if (d == 0 && as_equation_coef(eq, 0, 0, 0) == 0) {
        set_error(v, 0, "the equation is identically zero (every point is "
                  "on it)");
        return 1;
    }
    return 0;
}

/* ---- changing the surface: load or nothing ---- */

int view_set_param(viewer *v, int i, double value)
{
    as_param *p = &v->scene.params[i];
    double old = p->value;
    if (value == old)
        return 0;
    if (as_scene_set_param(&v->scene, p->name, value) != AS_OK ||
        as_scene_compile(&v->scene) != AS_OK) {
        view_note(v, "%s = %.4g: %s", p->name, value, as_error_message());
        as_scene_set_param(&v->scene, p->name, old);
        return -1;
    }
    view_moved(v);
    return 0;
}

/* The column of a message "<equation>:1:COL: ..." (0 if none). */
static int message_column(const char *msg)
{
    int line, col;
    if (sscanf(msg, "<equation>:%d:%d:", &line, &col) == 2)
        return col;
    return 0;
}

/* Parse `text` in a scene of its own with the current parameters; only a
 * good one replaces the equation shown. */
int view_set_equation(viewer *v, const char *text)
{
    as_scene t;
    as_scene_init(&t);
    t.nparams = v->scene.nparams;
    memcpy(t.params, v->scene.params, sizeof t.params);
    int rc = -1;
    if (as_scene_set_equation(&t, text, "<equation>") != AS_OK ||
        as_scene_compile(&t) != AS_OK) {
        const char *m = as_error_message();
        set_error(v, message_column(m), m);
    } else if (!degree_refused(v, t.eq) &&
               as_scene_set_equation(&v->scene, text, "<equation>") ==
                   AS_OK) {
        as_equation_destroy(v->scene.eq);
        v->scene.eq = t.eq;
        t.eq = NULL;
        scene_changed(v);
        rc = 0;
    }
    as_scene_free(&t);
    return rc;
}

static void remember_file(viewer *v, const char *path)
{
    struct stat sb;
    if (stat(path, &sb) == 0) {
        v->mtime = sb.st_mtim;
        v->fsize = sb.st_size;
    }
}

/* Load a surface file into a scene of its own, swapped in only when it
 * compiles (and is within the degree limit): a bad file keeps the last
 * good surface and shows why. With new_view the camera starts afresh. */
int view_load(viewer *v, const char *path, int new_view)
{
    as_scene t;
    as_scene_init(&t);
    remember_file(v, path);
    int ok = as_scene_load_file(&t, path) == AS_OK &&
             as_scene_compile(&t) == AS_OK;
    if (!ok)
        set_error(v, 0, as_error_message());
    if (!ok || degree_refused(v, t.eq)) {
        as_scene_free(&t);
        return -1;
    }
    as_scene_free(&v->scene);
    v->scene = t;
    if (v->path != path) {
        char *copy = strdup(path);
        if (copy) {
            free(v->path);
            v->path = copy;
        }
    }
    if (new_view)
        orbit_init(&v->orb, &v->scene);
    scene_changed(v);
    return 0;
}

/* Hot reload: look at the file's time and size every POLL_S seconds. */
void view_check_file(viewer *v)
{
    struct stat sb;
    if (!v->path || stat(v->path, &sb) != 0)
        return;
    if (sb.st_mtim.tv_sec == v->mtime.tv_sec &&
        sb.st_mtim.tv_nsec == v->mtime.tv_nsec && sb.st_size == v->fsize)
        return;
    v->reloads++;
    if (view_load(v, v->path, 0) == 0)
        view_note(v, "reloaded %s", v->path);
}

/* ---- the gallery ---- */

static int by_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static void free_gallery(viewer *v)
{
    for (int i = 0; i < v->nfiles; i++)
        free(v->files[i]);
    free(v->files);
    v->files = NULL;
    v->nfiles = 0;
}

/* A file the library reads as a surface: .surf, or imported from jsurf
 * (.jsurf) or surf (.pic). */
static int surface_name(const char *name)
{
    static const char *const ext[] = {".surf", ".jsurf", ".pic"};
    size_t n = strlen(name);
    for (int i = 0; i < 3; i++) {
        size_t k = strlen(ext[i]);
        if (n > k && strcmp(name + n - k, ext[i]) == 0)
            return 1;
    }
    return 0;
}

/* The surface files of `dir`, sorted; the index of `current` among them. */
static void read_gallery(viewer *v, const char *dir, const char *current)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    int cap = 0;
    while ((e = readdir(d))) {
        size_t n = strlen(e->d_name);
        if (!surface_name(e->d_name))
            continue;
        if (v->nfiles == cap) {
            cap = cap ? 2 * cap : 64;
            char **f = realloc(v->files, (size_t)cap * sizeof *f);
            if (!f)
                break;
            v->files = f;
        }
        size_t len = strlen(dir) + n + 2;
        if (!(v->files[v->nfiles] = malloc(len)))
            break;
        snprintf(v->files[v->nfiles++], len, "%s/%s", dir, e->d_name);
    }
    closedir(d);
    qsort(v->files, (size_t)v->nfiles, sizeof *v->files, by_name);
    const char *base = current ? strrchr(current, '/') : NULL;
    base = base ? base + 1 : current;
    for (int i = 0; base && i < v->nfiles; i++)
        if (strcmp(strrchr(v->files[i], '/') + 1, base) == 0)
            v->file_index = i;
}

static void gallery_init(viewer *v)
{
    const char *dir = v->o->gallery;
    char buf[4096];
    if (!dir && v->o->sc.input) {
        snprintf(buf, sizeof buf, "%s", v->o->sc.input);
        char *slash = strrchr(buf, '/');
        if (slash)
            *slash = '\0';
        else
            snprintf(buf, sizeof buf, ".");
        dir = buf;
    }
    read_gallery(v, dir ? dir : "surfaces", v->o->sc.input);
}

void view_gallery_step(viewer *v, int step)
{
    if (v->nfiles == 0) {
        view_note(v, "no surface files in the gallery folder");
        return;
    }
    /* past the files that do not load (or are over the degree limit) */
    for (int tries = 0; tries < v->nfiles; tries++) {
        v->file_index = (v->file_index + step % v->nfiles + v->nfiles) %
                        v->nfiles;
        if (view_load(v, v->files[v->file_index], 1) == 0)
            return;
    }
}

/* ---- drawing ---- */

static int fb_size(viewer *v, int *w, int *h)
{
    glfwGetFramebufferSize(v->win, w, h);
    return *w > 0 && *h > 0;
}

/* Write the back buffer (before the swap) as PNG, with the equation as
 * text chunks like algsurf-render's images. */
static int read_window(viewer *v, int w, int h, const char *path)
{
    uint8_t *rgba = malloc((size_t)w * (size_t)h * 4);
    if (!rgba)
        return cli_fail(EXIT_OUTPUT, "%s: out of memory", path);
    v->gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
    v->gl.ReadBuffer(GL_BACK);
    v->gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    for (size_t i = 0; i < (size_t)w * h; i++)
        rgba[4 * i + 3] = 255; /* the window's alpha means nothing */
    char params[CLI_PARAMS_TEXT];
    as_text_chunk text[4];
    int ntext = cli_png_text(&v->scene, params, text);
    int rc = 0;
    if (as_write_png(path, w, h, 4, rgba, text, ntext) != AS_OK)
        rc = cli_fail(EXIT_OUTPUT, "%s", as_error_message());
    free(rgba);
    return rc;
}

/* Blit the last frame to the window (scaled: a reduced or supersampled
 * frame), draw the widgets over it, and swap. */
int view_present(viewer *v, int with_ui)
{
    int w, h;
    if (!fb_size(v, &w, &h) || !v->drawn_w)
        return 0;
    ui_gl *gl = &v->gl;
    GLuint tex = v->drawn_cpu ? v->cpu_tex : as_renderer_color_texture(v->r);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, v->fbo);
    gl->FramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0,
                             GL_TEXTURE_2D, tex, 0);
    gl->BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    int same = v->drawn_w == w && v->drawn_h == h;
    gl->BlitFramebuffer(0, 0, v->drawn_w, v->drawn_h, 0, 0, w, h,
                        GL_COLOR_BUFFER_BIT, same ? GL_NEAREST : GL_LINEAR);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    v->need_present = 0;
    if (with_ui && v->have_ui && v->show_ui)
        overlay_draw(v, w, h);
    GLenum e = gl->GetError();
    if (e != GL_NO_ERROR)
        return cli_fail(EXIT_RENDER, "GL error 0x%04x showing the frame", e);
    if (v->shot_path) {
        v->shot_rc = read_window(v, w, h, v->shot_path);
        free(v->shot_path);
        v->shot_path = NULL;
    }
    glfwSwapBuffers(v->win);
    gl->Finish();
    return 0;
}

/* The frame size for this frame: reduced while moving, doubled for
 * supersampling. */
static void frame_size(viewer *v, int refined, int w, int h, int *fw,
                       int *fh)
{
    double s = refined ? (v->aa_mode == AA_SUPER ? 2 : 1) : v->scale;
    int max = as_renderer_max_size(v->r);
    *fw = (int)fmax(1, fmin(max, floor(w * s + 0.5)));
    *fh = (int)fmax(1, fmin(max, floor(h * s + 0.5)));
}

/* Aim the next moving frame at TARGET_MS: the time goes with the pixel
 * count, so the side scales with the square root. */
static void adapt_scale(viewer *v, double ms, int w, int h)
{
    double s = v->scale * sqrt(TARGET_MS / fmax(ms, 1));
    double lo = fmin(1, MIN_SIDE / fmax(w, h));
    v->scale = fmax(lo, fmin(1, fmin(2 * v->scale, s)));
}

/* Whether the next frame is the CPU ray caster's: with --backend
 * cpu-fast, or auto on a machine without a GPU, where the caster draws
 * about as fast as llvmpipe or faster, has no shaders to compile and
 * checks its silhouette samples at every degree; never for what only GL draws (float, singular points). Not by
 * the frame's size as algsurf-render picks: a window's moving and still
 * frames stay with one renderer, so a still frame never waits for a
 * compile and looks like the moving ones. */
static int use_caster(const viewer *v)
{
    if (v->mark_singular || v->opts.precision == AS_PRECISION_FLOAT ||
        v->o->backend == VIEW_GL)
        return 0;
    return v->o->backend == VIEW_CPU || !v->gpu;
}

/* The caster's frame of fw x fh into cpu_tex, to be shown as the GL
 * renderer's colour texture is (rows from the bottom in both). NULL, or
 * what went wrong. */
static const char *draw_caster(viewer *v, int fw, int fh,
                               const as_render_opts *o)
{
    size_t bytes = (size_t)fw * fh * 4;
    if (!v->caster && as_cpu_renderer_create(&v->caster) != AS_OK)
        return as_error_message();
    if (bytes > v->cpu_cap) {
        uint8_t *p = realloc(v->cpu_rgba, bytes);
        if (!p)
            return "out of memory for the frame";
        v->cpu_rgba = p;
        v->cpu_cap = bytes;
    }
    if (as_cpu_renderer_draw(v->caster, &v->scene, fw, fh, o, v->cpu_rgba,
                             NULL, &v->stats) != AS_OK)
        return as_error_message();
    ui_gl *gl = &v->gl;
    if (!v->cpu_tex)
        gl->GenTextures(1, &v->cpu_tex);
    gl->BindTexture(GL_TEXTURE_2D, v->cpu_tex);
    gl->PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    if (fw != v->cpu_w || fh != v->cpu_h) {
        gl->TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, fw, fh, 0, GL_RGBA,
                       GL_UNSIGNED_BYTE, v->cpu_rgba);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        v->cpu_w = fw;
        v->cpu_h = fh;
    } else {
        gl->TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, fw, fh, GL_RGBA,
                          GL_UNSIGNED_BYTE, v->cpu_rgba);
    }
    gl->BindTexture(GL_TEXTURE_2D, 0);
    return NULL;
}

/* Render (refined: full resolution with the antialiasing chosen; else at
 * the moving scale, without antialiasing) and present. A new degree's
 * shaders take a while to compile: the old picture is shown with a note
 * first (the caster has none to compile). */
int view_draw_now(viewer *v, int refined)
{
    int w, h, fw, fh;
    v->need_frame = 0;
    if (!fb_size(v, &w, &h))
        return 0;
    int deg = as_equation_degree(v->scene.eq);
    frame_size(v, refined, w, h, &fw, &fh);
    int cpu = use_caster(v);
    int compiling = !cpu && v->drawn_w && deg != v->gl_degree;
    if (compiling) {
        view_note(v, "compiling the shaders for degree %d", deg);
        view_present(v, 1);
    }
    double t0 = view_now();
    as_render_opts o = v->opts;
    o.no_antialias = !refined || v->aa_mode == AA_OFF;
    o.singularities = v->mark_singular ? AS_SING_MARK : AS_SING_OFF;
    if (!cpu && !refined && v->tiles_side > 0) /* fewer for fewer pixels */
        o.tiles = (int)fmax(2, ceil(v->tiles_side * v->scale));
    o.draft = !refined; /* a slider's new octrees coarse while it moves */
    v->scene.camera = orbit_camera(&v->orb);
    const char *err =
        cpu ? draw_caster(v, fw, fh, &o)
            : as_renderer_draw(v->r, &v->scene, fw, fh, &o, &v->stats) != AS_OK
                  ? as_error_message()
                  : NULL;
    if (err) {
        if (!v->drawn_w)
            return cli_fail(EXIT_RENDER, "%s", err);
        set_error(v, 0, err);
        v->need_frame = 0;
        return view_present(v, 1);
    }
    if (compiling)
        v->note[0] = '\0'; /* the compiling note */
    if (!cpu && refined && w == fw) /* the library's tiles for this degree */
        v->tiles_side = (int)sqrt((double)v->stats.tiles_total);
    v->drawn_cpu = cpu;
    v->drawn_w = fw;
    v->drawn_h = fh;
    if (!cpu)
        v->gl_degree = deg;
    v->refined = refined;
    int rc = view_present(v, 1);
    v->frame_ms = 1000 * (view_now() - t0);
    v->fps = 1000 / fmax(v->frame_ms, 1e-3);
    if (!refined && v->stats.t_compile_ms == 0)
        adapt_scale(v, v->frame_ms, w, h);
    return rc;
}

/* One pass of the loop: a frame if one is wanted; a refined one when the
 * movement has stopped. */
int view_frame(viewer *v)
{
    int moving = input_moving(v);
    if (!moving && !v->refined)
        v->need_frame = 1;
    if (v->need_frame)
        return view_draw_now(v, !moving);
    if (v->note[0] && v->note_until && view_now() > v->note_until) {
        v->note[0] = '\0';
        v->need_present = 1;
    }
    if (v->need_present)
        return view_present(v, 1);
    return 0;
}

/* The window as it is shown (with_ui), or the picture alone as P saves
 * it. */
int view_screenshot(viewer *v, const char *path, int with_ui)
{
    free(v->shot_path);
    if (!(v->shot_path = strdup(path)))
        return cli_fail(EXIT_OUTPUT, "%s: out of memory", path);
    v->shot_rc = 0;
    int rc = view_present(v, with_ui);
    free(v->shot_path);
    v->shot_path = NULL;
    v->need_present = 1; /* put the widgets back */
    return rc ? rc : v->shot_rc;
}

/* ---- main loops ---- */

static void kiosk_idle(viewer *v, double now)
{
    if (!v->o->kiosk || v->o->idle_reset_min <= 0 ||
        now - v->last_input < 60 * v->o->idle_reset_min)
        return;
    v->last_input = now;
    v->editing = 0;
    if (v->nfiles > 0) {
        v->file_index = 0;
        view_load(v, v->files[0], 1);
    } else {
        orbit_reset(&v->orb);
        view_moved(v);
    }
}

static void wait_events(viewer *v)
{
    if (v->need_frame || v->need_present || v->orb.spin_rate > 0 ||
        v->script)
        glfwPollEvents();
    else if (!v->refined)
        glfwWaitEventsTimeout(0.05);
    else
        glfwWaitEventsTimeout(POLL_S);
}

static int run_loop(viewer *v)
{
    int rc = 0;
    double last = view_now();
    while (!rc && !v->quit && !glfwWindowShouldClose(v->win)) {
        double now = view_now();
        if (now >= v->next_poll) {
            view_check_file(v);
            v->next_poll = now + POLL_S;
        }
        kiosk_idle(v, now);
        if (orbit_spin(&v->orb, fmin(now - last, 0.1)))
            view_moved(v);
        last = now;
        if (v->script && (rc = script_step(v, v->script)) != 0)
            break;
        if (!rc)
            rc = view_frame(v);
        if (!rc && !v->quit)
            wait_events(v);
    }
    return rc < 0 ? 0 : rc; /* a script's quit is -1 */
}

/* --frames: render and show N frames, turning a little after each, and
 * write the last one if asked. */
static int run_frames(viewer *v, int frames, const char *shot)
{
    glfwSwapInterval(0);
    int rc = 0;
    static const double up[3] = {0, 1, 0};
    for (int i = 0; i < frames && !rc; i++) {
        if (i > 0)
            orbit_turn(&v->orb, up, FRAME_STEP_RAD);
        rc = view_draw_now(v, 1);
        glfwPollEvents();
    }
    if (!rc && shot && !v->drawn_w)
        rc = cli_fail(EXIT_RENDER, "the window has no area to render into");
    if (!rc && shot)
        rc = view_screenshot(v, shot, 0);
    return rc;
}

static char glfw_msg[512] = "no details";

static void glfw_error(int code, const char *desc)
{
    (void)code;
    snprintf(glfw_msg, sizeof glfw_msg, "%s", desc);
}

/* A window with a 4.5 (else 4.3) core context: full screen, or hidden and
 * sharing objects with `share` (NULL: neither). */
static GLFWwindow *open_window(int w, int h, int fullscreen,
                               GLFWwindow *share)
{
    static const int versions[2][2] = {{4, 5}, {4, 3}};
    GLFWmonitor *mon = fullscreen ? glfwGetPrimaryMonitor() : NULL;
    const GLFWvidmode *mode = mon ? glfwGetVideoMode(mon) : NULL;
    if (mode) {
        w = mode->width;
        h = mode->height;
    }
    for (int i = 0; i < 2; i++) {
        glfwDefaultWindowHints();
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, versions[i][0]);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, versions[i][1]);
        glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
        glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
        glfwWindowHint(GLFW_DEPTH_BITS, 0);
        glfwWindowHint(GLFW_STENCIL_BITS, 0);
        if (share)
            glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
        GLFWwindow *win = glfwCreateWindow(w, h, "algsurf-view", mode ? mon
                                                                      : NULL,
                                           share);
        if (win)
            return win;
    }
    return NULL;
}

/* A build context for the renderer's threads, when it starts them: a
 * hidden window sharing the main one's objects (GLFW makes windows only
 * on the main thread, which is the renderer's); NULL if none can be made,
 * and the renderer then builds on this thread. */
static void *make_build_context(void *user)
{
    viewer *v = user;
    GLFWwindow *w = v->nbuild < VIEW_BUILD_MAX ? open_window(16, 16, 0,
                                                             v->win)
                                               : NULL;
    if (w)
        v->nbuild++;
    glfwMakeContextCurrent(v->win);
    return w;
}

static void destroy_build_context(void *user, void *context)
{
    (void)user;
    glfwDestroyWindow(context);
}

/* The renderer's make_current for a build context (from its threads;
 * GLFW allows that from any thread). */
static int bind_build_context(void *user, void *context)
{
    viewer *v = user;
    glfwMakeContextCurrent(context);
    if (!context)
        return 0;
    atomic_fetch_add(&v->build_binds, 1);
    return glfwGetCurrentContext() == context ? 0 : -1;
}

/* GLFW hands out function pointers; the loaders want void *. */
static void *get_proc(const char *name)
{
    GLFWglproc f = glfwGetProcAddress(name);
    void *p;
    _Static_assert(sizeof f == sizeof p, "function and data pointers differ");
    memcpy(&p, &f, sizeof p);
    return p;
}

/* Window, context, renderer, widgets and the viewer's framebuffer. */
static int open_viewer(viewer *v, int w, int h)
{
    if (!glfwInit())
        return cli_fail(EXIT_RENDER, "cannot start GLFW (is there a display?): "
                    "%s", glfw_msg);
    if (!(v->win = open_window(w, h, v->o->kiosk, NULL)))
        return cli_fail(EXIT_RENDER, "cannot open a window with an OpenGL 4.5 "
                    "or 4.3 core context: %s", glfw_msg);
    glfwMakeContextCurrent(v->win);
    const char *missing = ui_gl_load(&v->gl, get_proc);
    if (missing)
        return cli_fail(EXIT_RENDER, "GL function %s is missing", missing);
    as_renderer_desc desc = {.backend = AS_BACKEND_CURRENT,
                             .get_proc = get_proc,
                             .build_context_create = make_build_context,
                             .build_context_destroy = destroy_build_context,
                             .make_current = bind_build_context,
                             .build_user = v};
    if (as_renderer_create(&desc, &v->r) != AS_OK)
        return cli_fail(EXIT_RENDER, "%s", as_error_message());
    v->gl.GenFramebuffers(1, &v->fbo);
    v->gpu = cli_gpu_present();
    if (!v->o->no_ui) {
        char err[1024];
        int px = v->o->kiosk ? KIOSK_FONT_PX : FONT_PX;
        if (ui_create(&v->ui, &v->gl, px, err, sizeof err))
            return cli_fail(EXIT_RENDER, "%s (--no-ui runs without text)",
                            err);
        v->have_ui = v->show_ui = 1;
    }
    return 0;
}

static void close_viewer(viewer *v)
{
    if (v->win) {
        ui_destroy(&v->ui);
        if (v->fbo)
            v->gl.DeleteFramebuffers(1, &v->fbo);
        if (v->cpu_tex)
            v->gl.DeleteTextures(1, &v->cpu_tex);
        as_renderer_destroy(v->r); /* and its build contexts */
        glfwDestroyWindow(v->win);
    }
    glfwTerminate();
}

/* The scene of the command line; in kiosk mode without one, the first
 * gallery surface. */
static int first_scene(viewer *v, const view_opts *o)
{
    if (!o->sc.input && !o->sc.equation) {
        if (v->nfiles == 0)
            return cli_fail(EXIT_USAGE, "--kiosk: no surface file given and "
                            "no .surf files in %s", o->gallery ? o->gallery
                                                               : "surfaces");
        cli_scene_opts sc = o->sc;
        sc.input = v->files[0];
        if (cli_load_scene(&sc, &v->scene))
            return EXIT_INPUT;
        v->path = strdup(sc.input);
    } else {
        if (cli_load_scene(&o->sc, &v->scene))
            return EXIT_INPUT;
        if (o->sc.input && !o->sc.equation)
            v->path = strdup(o->sc.input);
    }
    if (v->path)
        remember_file(v, v->path);
    if (degree_refused(v, v->scene.eq))
        return cli_fail(EXIT_INPUT, "%s", v->error);
    scene_changed(v);
    orbit_init(&v->orb, &v->scene);
    return 0;
}

int main(int argc, char **argv)
{
    view_opts o = {0};
    cli_program = "algsurf-view";
    int rc = parse_args(argc, argv, &o);
    if (rc || (rc = cli_check_writable("--screenshot", o.screenshot)))
        return rc;
    viewer v = {.o = &o, .scale = 0.5, .slider = 0,
                .opts = {.precision = o.sc.precision, .method = o.sc.method,
                         .threads = o.sc.threads}};
    script *sc = NULL;
    if (o.script && (rc = script_load(o.script, &sc)))
        return rc;
    gallery_init(&v);
    rc = first_scene(&v, &o);
    int w = o.sc.width ? o.sc.width : v.scene.width ? v.scene.width : 512;
    int h = o.sc.width ? o.sc.height : v.scene.height ? v.scene.height : 512;
    glfwSetErrorCallback(glfw_error);
    if (!rc)
        rc = open_viewer(&v, w, h);
    if (!rc) {
        scene_changed(&v); /* the window's title */
        v.script = sc;
        v.last_input = view_now();
        input_install(&v);
        glfwSwapInterval(o.frames || sc ? 0 : 1);
        rc = o.frames ? run_frames(&v, o.frames, o.screenshot)
                      : run_loop(&v);
    }
    close_viewer(&v);
    as_cpu_renderer_destroy(v.caster);
    free(v.cpu_rgba);
    script_free(sc);
    free_gallery(&v);
    free(v.path);
    free(v.shot_path);
    as_scene_free(&v.scene);
    return rc;
}
