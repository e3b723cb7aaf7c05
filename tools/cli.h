/* Command-line helpers shared by the algsurf programs: messages, option
 * values, loading the scene, checking outputs before any work is done. */
#ifndef ALGSURF_CLI_H
#define ALGSURF_CLI_H

#include "algsurf.h"

/* Exit statuses, the same in every program. */
enum {
    EXIT_USAGE = 1,  /* bad option or argument                          */
    EXIT_INPUT = 2,  /* the surface file or equation is bad             */
    EXIT_RENDER = 3, /* no GL back end or window, GL or shader failure  */
    EXIT_OUTPUT = 4  /* an output file could not be written             */
};

/* The program name that starts every message; set it first in main. */
extern const char *cli_program;

/* "PROGRAM: message" on stderr; returns `code`. */
int cli_fail(int code, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
/* The same for something the program goes on after. */
void cli_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* What every program takes: the surface, the image size, how to trace. */
typedef struct cli_scene_opts {
    const char *input, *equation; /* the surface file and/or an equation */
    int width, height;            /* 0: the file's, else 512x512         */
    as_precision precision;
    as_root_method method;
    int threads;                  /* CPU threads; 0: one per CPU        */
    int nparams;
    as_param params[AS_MAX_PARAMS];
    const struct cli_sweep *sweep; /* may be NULL: parameters swept      */
} cli_scene_opts;

/* The shared options, for getopt_long: short options (with the leading ':'
 * that reports a missing argument as ':'), and long ones to put first in a
 * program's table; a program numbers its own from CLI_OPT_FREE. */
#define CLI_SHORTOPTS ":e:p:s:hV"
enum { CLI_OPT_PRECISION = 256, CLI_OPT_ROOT_FINDER, CLI_OPT_THREADS,
       CLI_OPT_FREE };
#define CLI_LONGOPTS                                                         \
    {"equation", required_argument, 0, 'e'},                                 \
    {"param", required_argument, 0, 'p'},                                    \
    {"size", required_argument, 0, 's'},                                     \
    {"precision", required_argument, 0, CLI_OPT_PRECISION},                  \
    {"root-finder", required_argument, 0, CLI_OPT_ROOT_FINDER},              \
    {"threads", required_argument, 0, CLI_OPT_THREADS},                      \
    {"help", no_argument, 0, 'h'}, {"version", no_argument, 0, 'V'}

/* Take getopt_long's result `c` if it is a shared option or an error
 * (-h prints `usage` and -V the version, then exit 0): 0 when taken, an
 * exit status after a message, or -1 when `c` is the program's own. */
int cli_scene_option(int c, char **argv, const char *usage,
                     cli_scene_opts *o);
/* After the options: at most one surface file, and a file or an
 * equation. 0 or EXIT_USAGE. */
int cli_scene_operands(int argc, char **argv, cli_scene_opts *o);

/* The GL back ends by name, in the order of as_backend (auto .. osmesa). */
enum { CLI_NGL_BACKENDS = 5 };
extern const char *const cli_gl_backends[CLI_NGL_BACKENDS];

/* Whether the machine shows a GPU a driver could use: a DRM render node
 * or an NVIDIA device. Without one, GL here is Mesa's llvmpipe on the
 * same cores. */
int cli_gpu_present(void);
/* Whether a frame of w x h is within the pixel count where, without a
 * GPU, --backend auto takes the CPU ray caster (it draws sooner than
 * llvmpipe there). At any degree: above 24 GL's silhouette samples get
 * no uncertain test, the caster's do (docs/DESIGN.md, "When it is
 * chosen"). */
int cli_caster_fits(int w, int h);

/* WxH, each side plain digits in 1..AS_MAX_IMAGE_SIDE; 1 if it is. */
int cli_parse_size(const char *s, int *w, int *h);
/* A whole number in lo..hi for option `opt`; 0 or EXIT_USAGE. */
int cli_parse_int(const char *opt, const char *s, long lo, long hi, int *out);
/* `s` one of names[0..n); its index in *out; 0 or EXIT_USAGE. */
int cli_parse_choice(const char *opt, const char *s, const char *const *names,
                     int n, int *out);
/* NAME=VALUE appended to params[*n] (AS_MAX_PARAMS of them); 0 or
 * EXIT_USAGE. */
int cli_parse_param(const char *s, as_param *params, int *n);

/* A parameter sweep (--sweep NAME=FROM:TO:FRAMES, repeatable): frame k
 * of `frames` sets each swept parameter to FROM + (TO - FROM) * k /
 * (frames - 1), both ends included (one frame: FROM). */
enum { CLI_MAX_FRAMES = 10000 };
typedef struct cli_sweep {
    int frames; /* 0: no sweep; else the same for every range */
    int n;
    struct { char name[AS_MAX_NAME]; double from, to; } p[AS_MAX_PARAMS];
    int turn;                  /* 1: --turn given                      */
    double turn_from, turn_to; /* degrees about the camera's up axis   */
} cli_sweep;
/* One --sweep argument added to `sw`; 0 or EXIT_USAGE (a bad field is
 * shown with its column, as a parse error is). */
int cli_parse_sweep(const char *s, cli_sweep *sw);
/* --turn DEG (every frame, or the one picture, turned by DEG degrees) or
 * --turn FROM:TO:FRAMES (a turn in frames); 0 or EXIT_USAGE. */
int cli_parse_turn(const char *s, cli_sweep *sw);
/* The value of swept parameter i in frame k, and the turn of frame k. */
double cli_sweep_value(const cli_sweep *sw, int i, int k);
double cli_sweep_turn(const cli_sweep *sw, int k);
/* The camera `base` (defaults resolved) with the surface turned by `deg`
 * degrees about the up direction through the target (the eye moves round
 * the other way, a turntable). */
void cli_turn_camera(const as_camera *base, double deg, as_camera *out);
/* Set the swept parameters of `s` to frame k and compile; 0 or
 * EXIT_INPUT after a message naming the frame. */
int cli_sweep_frame(const cli_sweep *sw, int k, as_scene *s);
/* A file name pattern for option `opt` with exactly one frame number,
 * %d or %0Nd (N: 1..9 digits), and %% for a percent sign; 0 or EXIT_USAGE. */
int cli_check_pattern(const char *opt, const char *pattern);
/* The name of frame k from a checked pattern; 0 or EXIT_OUTPUT when it
 * does not fit in `size`. */
int cli_frame_name(const char *pattern, int k, char *out, size_t size);
/* The shortest decimal form of v that reads back as v exactly. */
void cli_format_double(double v, char out[32]);

/* The scene of the surface file and/or equation, with the parameters set
 * (and the swept ones at their first frame's values), compiled. 0, or an exit status after a message; free `s` either way. */
int cli_load_scene(const cli_scene_opts *o, as_scene *s);

/* An output named by option `opt` (NULL path: nothing to check) can be
 * written: a new name or a regular file in a directory we may write.
 * 0 or EXIT_OUTPUT. */
int cli_check_writable(const char *opt, const char *path);

/* The PNG text chunks of a picture of scene `s`: software, equation,
 * parameters (formatted into `params`), and the title if there is one.
 * Returns how many of text[0..4) it filled. */
enum { CLI_PARAMS_TEXT = 512 };
int cli_png_text(const as_scene *s, char params[CLI_PARAMS_TEXT],
                 as_text_chunk text[4]);

/* Milliseconds on clock `c` (CLOCK_MONOTONIC, CLOCK_PROCESS_CPUTIME_ID). */
double cli_clock_ms(int c);
/* The median of v[0..n), n >= 1; sorts v. */
double cli_median(double *v, int n);

#endif
