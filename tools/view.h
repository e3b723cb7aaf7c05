/* algsurf-view's state, shared by its parts: view.c (window, frames,
 * loading), view_input.c (mouse, keys, editing), view_overlay.c (what is
 * drawn over the picture) and view_script.c (--script). */
#ifndef ALGSURF_VIEW_H
#define ALGSURF_VIEW_H

#include "cli.h"
#include "orbit.h"
#include "ui.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <sys/types.h>
#include <time.h>

#define VIEW_EDIT_MAX 4096
#define VIEW_MSG_MAX 2048

/* Antialiasing modes, cycled by A. */
enum { AA_EDGES, AA_OFF, AA_SUPER, AA_NMODES };

/* --backend: who draws the frames (the window shows them either way). */
enum { VIEW_AUTO, VIEW_GL, VIEW_CPU };

typedef struct view_opts {
    cli_scene_opts sc;
    const char *screenshot, *script, *gallery;
    int backend;            /* VIEW_* */
    int frames;
    int kiosk, max_degree, no_ui;
    double idle_reset_min;
} view_opts;

struct script;

#define VIEW_BUILD_MAX 4 /* the renderer uses at most 4 build contexts */

typedef struct viewer {
    GLFWwindow *win;
    as_renderer *r;
    ui_gl gl;
    ui ui;
    int have_ui, show_ui;
    ui_rect params_panel;   /* where the last frame drew it             */
    GLuint fbo;             /* reads the frame's colour texture          */
    /* the CPU ray caster's frames (made on first use), uploaded to cpu_tex
       (cpu_w x cpu_h) to be shown as the GL renderer's are */
    as_cpu_renderer *caster;
    uint8_t *cpu_rgba;
    size_t cpu_cap;
    GLuint cpu_tex;
    int cpu_w, cpu_h;
    int drawn_cpu;          /* the last frame is the caster's             */
    int gpu;                /* the machine shows a GPU (cli_gpu_present)  */
    const view_opts *o;

    /* the surface */
    as_scene scene;
    char *path;             /* the surface file shown (owned), or NULL    */
    struct timespec mtime;  /* of that file when it was last read         */
    off_t fsize;
    double next_poll;       /* time of the next look at the file          */
    int reloads;            /* file changes taken (loaded or refused)     */
    double lo[AS_MAX_PARAMS], hi[AS_MAX_PARAMS]; /* slider ranges         */
    char line[VIEW_EDIT_MAX]; /* the equation on one line                 */

    /* the view and how it is drawn */
    orbit orb;
    as_render_opts opts;
    as_render_stats stats;
    int aa_mode;
    int mark_singular;      /* G: singular points in the highlight colour */
    int drawn_w, drawn_h;   /* the renderer's last frame                  */
    int gl_degree;          /* of GL's last frame (0: none yet)        */
    double scale;           /* resolution while moving                    */
    int tiles_side;         /* tiles a side of the last full frame        */
    int refined;            /* the last frame is at full quality          */
    int need_frame;         /* render the surface again                  */
    int need_present;       /* only the widgets changed                  */
    double last_move;       /* when the view or a parameter last moved    */
    double frame_ms;        /* the last frame, render to swap             */
    double fps;             /* the rate that frame time allows           */
    int show_fps;
    char *shot_path;        /* read the next presented frame into this   */
    int shot_rc;

    /* input */
    int drag;               /* DRAG_* */
    int slider;             /* the slider dragged or selected             */
    double mx, my;          /* cursor, framebuffer pixels                 */
    double move_t;          /* time of the last drag move                 */
    double vel_axis[3], vel_rate; /* turning speed of the drag, rad/s     */
    double vel_angle, vel_t0;     /* turned since vel_t0, radians         */
    double last_input;      /* for --idle-reset                           */
    int editing;
    char edit[VIEW_EDIT_MAX];
    int cursor;             /* byte offset in edit                        */
    char error[VIEW_MSG_MAX]; /* shown in the window; "" none             */
    int error_col;          /* edited equation: caret column (1-based)    */
    char note[256];         /* a short message, until note_until          */
    double note_until;
    int shots;              /* screenshots saved with P                   */

    /* the gallery: .surf files of one folder */
    char **files;
    int nfiles, file_index;

    struct script *script;
    int quit;

    /* hidden windows made for the renderer's program-building threads
       (view.c), which it destroys */
    int nbuild;
    _Atomic int build_binds; /* contexts the renderer's threads bound */
} viewer;

enum { DRAG_NONE, DRAG_TURN, DRAG_PAN, DRAG_SLIDER };

/* view.c */
double view_now(void);
void view_changed(viewer *v);            /* the picture must be redrawn  */
void view_moved(viewer *v);              /* ... while the view moves     */
void view_note(viewer *v, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
int view_set_param(viewer *v, int i, double value);
int view_set_equation(viewer *v, const char *text);
int view_load(viewer *v, const char *path, int new_view);
void view_check_file(viewer *v);
void view_gallery_step(viewer *v, int step);
int view_screenshot(viewer *v, const char *path, int with_ui);
int view_frame(viewer *v);               /* render if needed, present    */
int view_present(viewer *v, int with_ui); /* the last frame, swapped     */
int view_draw_now(viewer *v, int refined);

/* view_input.c */
void input_install(viewer *v);
void input_button(viewer *v, int button, int press, double x, double y);
void input_move(viewer *v, double x, double y);
void input_scroll(viewer *v, double dy);
void input_key(viewer *v, int key, int mods);
void input_char(viewer *v, unsigned cp);
int input_moving(const viewer *v);
void input_edit_begin(viewer *v);

/* view_overlay.c */
typedef struct overlay_layout {
    ui_rect equation;             /* the equation field               */
    ui_rect slider[AS_MAX_PARAMS];
    ui_rect prev, next;           /* kiosk: gallery arrows             */
    float line_h, value_w;
} overlay_layout;

void overlay_layout_get(const viewer *v, int w, int h, overlay_layout *l);
void overlay_draw(viewer *v, int w, int h);
/* The equation on one line: bindings joined by "; ", comments dropped. */
void overlay_one_line(const char *source, char *out, size_t size);

#endif
