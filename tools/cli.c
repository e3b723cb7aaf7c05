/* Command-line helpers shared by algsurf-render and algsurf-view. */
#include "cli.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

const char *cli_program = "algsurf";

const char *const cli_gl_backends[CLI_NGL_BACKENDS] = {
    "auto", "egl", "egl-device", "egl-surfaceless", "osmesa"};

static void vmessage(const char *fmt, va_list ap)
{
    fprintf(stderr, "%s: ", cli_program);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
}

int cli_fail(int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vmessage(fmt, ap);
    va_end(ap);
    return code;
}

void cli_warn(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vmessage(fmt, ap);
    va_end(ap);
}

/* Plain digits (strtol alone would also take " 5" and "+5") as a long;
 * the end of them in *end; 0 on no digits or overflow. */
static int parse_digits(const char *s, long *v, char **end)
{
    if (!isdigit((unsigned char)*s))
        return 0;
    errno = 0;
    *v = strtol(s, end, 10);
    return errno == 0;
}

int cli_parse_size(const char *s, int *w, int *h)
{
    char *end;
    long a, b;
    if (!parse_digits(s, &a, &end) || (*end != 'x' && *end != 'X'))
        return 0;
    if (!parse_digits(end + 1, &b, &end) || *end)
        return 0;
    if (a < 1 || b < 1 || a > AS_MAX_IMAGE_SIDE || b > AS_MAX_IMAGE_SIDE)
        return 0;
    *w = (int)a;
    *h = (int)b;
    return 1;
}

int cli_parse_int(const char *opt, const char *s, long lo, long hi, int *out)
{
    char *end;
    long v;
    if (!parse_digits(s, &v, &end) || *end || v < lo || v > hi)
        return cli_fail(EXIT_USAGE, "%s wants %ld..%ld, not '%s'", opt, lo, hi,
                        s);
    *out = (int)v;
    return 0;
}

int cli_parse_choice(const char *opt, const char *s, const char *const *names,
                     int n, int *out)
{
    for (int i = 0; i < n; i++)
        if (strcmp(s, names[i]) == 0) {
            *out = i;
            return 0;
        }
    return cli_fail(EXIT_USAGE, "%s: unknown value '%s'", opt, s);
}

int cli_parse_param(const char *s, as_param *params, int *n)
{
    const char *eq = strchr(s, '=');
    if (!eq || eq == s)
        return cli_fail(EXIT_USAGE, "--param wants NAME=VALUE, not '%s'", s);
    if (eq - s >= AS_MAX_NAME)
        return cli_fail(EXIT_USAGE, "--param: parameter name '%.*s' must have "
                        "1 to %d characters", (int)(eq - s), s,
                        AS_MAX_NAME - 1);
    char *end;
    double v = strtod(eq + 1, &end);
    if (end == eq + 1 || *end)
        return cli_fail(EXIT_USAGE, "--param %s: '%s' is not a number", s,
                        eq + 1);
    /* Overflow gives inf; underflow to (nearly) zero is a fine value. */
    if (!isfinite(v))
        return cli_fail(EXIT_USAGE, "--param %s: '%s' is not a finite number",
                        s, eq + 1);
    if (*n == AS_MAX_PARAMS)
        return cli_fail(EXIT_USAGE, "too many --param (limit %d)",
                        AS_MAX_PARAMS);
    as_param *p = &params[(*n)++];
    memcpy(p->name, s, (size_t)(eq - s));
    p->name[eq - s] = '\0';
    p->value = v;
    return 0;
}

/* "OPT:1:COL: what", then the argument and a caret under COL (1-based),
 * as the equation's parse errors are shown. */
static int range_fail(const char *opt, const char *s, const char *at,
                      const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static int range_fail(const char *opt, const char *s, const char *at,
                      const char *fmt, ...)
{
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int col = (int)(at - s);
    if (col > 160) /* a long argument: the message alone */
        return cli_fail(EXIT_USAGE, "%s:1:%d: %s", opt, col + 1, msg);
    return cli_fail(EXIT_USAGE, "%s:1:%d: %s\n    %s\n    %*s^", opt,
                    col + 1, msg, s, col, "");
}

/* The number in s[from, to) of argument `s` of option `opt`, finite; 0 or
 * EXIT_USAGE. */
static int range_number(const char *opt, const char *s, const char *from,
                        const char *to, double *v)
{
    char buf[64], *end;
    int len = (int)(to - from);
    if (len == 0)
        return range_fail(opt, s, from, "a number is missing");
    if (len >= (int)sizeof buf || isspace((unsigned char)*from))
        return range_fail(opt, s, from, "'%.*s' is not a number", len, from);
    memcpy(buf, from, (size_t)len);
    buf[len] = '\0';
    *v = strtod(buf, &end);
    if (end == buf || *end)
        return range_fail(opt, s, from, "'%s' is not a number", buf);
    if (!isfinite(*v))
        return range_fail(opt, s, from, "'%s' is not a finite number", buf);
    return 0;
}

/* FROM:TO:FRAMES at `at` in argument `s` of option `opt`, its frame count
 * the same as the sweep's other ranges; 0 or EXIT_USAGE. */
static int parse_range(const char *opt, const char *s, const char *at,
                       const cli_sweep *sw, double *from, double *to,
                       int *frames)
{
    const char *c1 = strchr(at, ':');
    const char *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
    int r;
    if (!c2)
        return cli_fail(EXIT_USAGE, "%s wants %sFROM:TO:FRAMES (%s), not "
                        "'%s'", opt, at == s ? "" : "NAME=",
                        at == s ? "0:360:36" : "mu=1:1.5:10", s);
    if ((r = range_number(opt, s, at, c1, from)) ||
        (r = range_number(opt, s, c1 + 1, c2, to)))
        return r;
    char *end;
    long n = 0;
    if (!parse_digits(c2 + 1, &n, &end) || *end || n < 1 ||
        n > CLI_MAX_FRAMES)
        return range_fail(opt, s, c2 + 1, "the number of frames must be "
                          "1..%d, not '%s'", CLI_MAX_FRAMES, c2 + 1);
    if (sw->frames && n != sw->frames)
        return cli_fail(EXIT_USAGE, "%s %s: %ld frames, but the other ranges "
                        "have %d (all of them move together)", opt, s, n,
                        sw->frames);
    *frames = (int)n;
    return 0;
}

int cli_parse_sweep(const char *s, cli_sweep *sw)
{
    const char *eq = strchr(s, '=');
    if (!eq || eq == s)
        return cli_fail(EXIT_USAGE, "--sweep wants NAME=FROM:TO:FRAMES "
                        "(mu=1:1.5:10), not '%s'", s);
    if (eq - s >= AS_MAX_NAME)
        return range_fail("--sweep", s, s, "the parameter name must have 1 "
                          "to %d characters", AS_MAX_NAME - 1);
    double from, to;
    int frames, r;
    if ((r = parse_range("--sweep", s, eq + 1, sw, &from, &to, &frames)))
        return r;
    for (int i = 0; i < sw->n; i++)
        if (strlen(sw->p[i].name) == (size_t)(eq - s) &&
            strncmp(sw->p[i].name, s, (size_t)(eq - s)) == 0)
            return cli_fail(EXIT_USAGE, "--sweep %s: the parameter '%s' is "
                            "swept twice", s, sw->p[i].name);
    if (sw->n == AS_MAX_PARAMS)
        return cli_fail(EXIT_USAGE, "too many --sweep (limit %d)",
                        AS_MAX_PARAMS);
    memcpy(sw->p[sw->n].name, s, (size_t)(eq - s));
    sw->p[sw->n].name[eq - s] = '\0';
    sw->p[sw->n].from = from;
    sw->p[sw->n++].to = to;
    sw->frames = frames;
    return 0;
}

int cli_parse_turn(const char *s, cli_sweep *sw)
{
    if (sw->turn)
        return cli_fail(EXIT_USAGE, "--turn given twice");
    sw->turn = 1;
    if (!strchr(s, ':')) { /* one angle: a still picture */
        int r = range_number("--turn", s, s, s + strlen(s), &sw->turn_from);
        sw->turn_to = sw->turn_from;
        return r;
    }
    return parse_range("--turn", s, s, sw, &sw->turn_from, &sw->turn_to,
                       &sw->frames);
}

/* Frame k of `frames` between a and b, both ends exact. */
static double frame_value(double a, double b, int k, int frames)
{
    if (frames < 2 || k == 0)
        return a;
    if (k == frames - 1)
        return b;
    return a + (b - a) * k / (frames - 1);
}

double cli_sweep_value(const cli_sweep *sw, int i, int k)
{
    return frame_value(sw->p[i].from, sw->p[i].to, k, sw->frames);
}

double cli_sweep_turn(const cli_sweep *sw, int k)
{
    return frame_value(sw->turn_from, sw->turn_to, k, sw->frames);
}

void cli_turn_camera(const as_camera *base, double deg, as_camera *out)
{
    /* Rodrigues: the eye turns by -deg about the unit up through the
     * target, so the surface seems to turn by +deg. */
    double u[3], d[3], len = 0, a = -deg * (M_PI / 180);
    for (int i = 0; i < 3; i++)
        len += base->up[i] * base->up[i];
    len = sqrt(len);
    for (int i = 0; i < 3; i++) {
        u[i] = base->up[i] / len;
        d[i] = base->eye[i] - base->target[i];
    }
    double c = cos(a), s = sin(a), ud = u[0] * d[0] + u[1] * d[1] +
                                        u[2] * d[2];
    double x[3] = {u[1] * d[2] - u[2] * d[1], u[2] * d[0] - u[0] * d[2],
                   u[0] * d[1] - u[1] * d[0]};
    *out = *base;
    for (int i = 0; i < 3; i++)
        out->eye[i] = base->target[i] + d[i] * c + x[i] * s +
                      u[i] * ud * (1 - c);
}

int cli_sweep_frame(const cli_sweep *sw, int k, as_scene *s)
{
    if (sw->n == 0) /* a turn alone: the equation stays */
        return 0;
    for (int i = 0; i < sw->n; i++)
        if (as_scene_set_param(s, sw->p[i].name, cli_sweep_value(sw, i, k)) !=
            AS_OK)
            return cli_fail(EXIT_USAGE, "--sweep: %s", as_error_message());
    if (as_scene_compile(s) != AS_OK) {
        char v[32];
        if (k == 0) /* as without a sweep */
            return cli_fail(EXIT_INPUT, "%s", as_error_message());
        cli_format_double(cli_sweep_value(sw, 0, k), v);
        return cli_fail(EXIT_INPUT, "%s\n    (in frame %d of the sweep, "
                        "%s=%s)", as_error_message(), k, sw->p[0].name, v);
    }
    return 0;
}

void cli_format_double(double v, char out[32])
{
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(out, 32, "%.*g", digits, v);
        if (strtod(out, NULL) == v)
            return;
    }
}

/* The frame number of a pattern: "%d" or "%0Nd"; its length, or 0. */
static int frame_conversion(const char *p)
{
    if (p[1] == 'd')
        return 2;
    if (p[1] == '0' && p[2] >= '1' && p[2] <= '9' && p[3] == 'd')
        return 4;
    return 0;
}

int cli_check_pattern(const char *opt, const char *pattern)
{
    int n = 0;
    for (const char *p = pattern; *p; p++) {
        if (*p != '%')
            continue;
        if (p[1] == '%') {
            p++;
            continue;
        }
        int len = frame_conversion(p);
        if (!len)
            return cli_fail(EXIT_USAGE, "%s %s: '%.4s' is no frame number "
                            "(use %%d or %%0Nd, and %%%% for a percent sign)",
                            opt, pattern, p);
        if (++n == 2)
            return cli_fail(EXIT_USAGE, "%s %s: two frame numbers; a sweep's "
                            "file names need exactly one (%%d or %%0Nd)", opt,
                            pattern);
        p += len - 1;
    }
    if (n == 0)
        return cli_fail(EXIT_USAGE, "%s %s: no frame number; a sweep's file "
                        "names need exactly one (%%d or %%0Nd, as "
                        "frame%%03d.png)", opt, pattern);
    return 0;
}

int cli_frame_name(const char *pattern, int k, char *out, size_t size)
{
    size_t n = 0;
    for (const char *p = pattern; *p && n < size; p++) {
        int len = *p == '%' ? frame_conversion(p) : 0;
        if (len) {
            int w = len == 4 ? p[2] - '0' : 0;
            n += (size_t)snprintf(out + n, size - n, "%0*d", w, k);
            p += len - 1;
        } else {
            p += *p == '%'; /* %% */
            out[n++] = *p;
        }
    }
    if (n >= size)
        return cli_fail(EXIT_OUTPUT, "%s: the name of frame %d is longer "
                        "than %zu bytes", pattern, k, size - 1);
    out[n] = '\0';
    return 0;
}

int cli_scene_option(int c, char **argv, const char *usage,
                     cli_scene_opts *o)
{
    /* in the order of the enums */
    static const char *const precisions[] = {"auto", "float", "double"};
    static const char *const methods[] = {"bezier", "knot"};
    int v = 0, r;
    switch (c) {
    case 'e': o->equation = optarg; return 0;
    case 'p': return cli_parse_param(optarg, o->params, &o->nparams);
    case 's':
        if (!cli_parse_size(optarg, &o->width, &o->height))
            return cli_fail(EXIT_USAGE, "--size wants WxH with each side "
                            "1..%d, not '%s'", AS_MAX_IMAGE_SIDE, optarg);
        return 0;
    case CLI_OPT_PRECISION:
        if ((r = cli_parse_choice("--precision", optarg, precisions, 3, &v)))
            return r;
        o->precision = (as_precision)v;
        return 0;
    case CLI_OPT_ROOT_FINDER:
        if ((r = cli_parse_choice("--root-finder", optarg, methods, 2, &v)))
            return r;
        o->method = (as_root_method)v;
        return 0;
    case CLI_OPT_THREADS:
        return cli_parse_int("--threads", optarg, 0, AS_MAX_THREADS,
                             &o->threads);
    case 'h': fputs(usage, stdout); exit(0);
    case 'V': printf("%s %s\n", cli_program, AS_VERSION); exit(0);
    case ':':
        return cli_fail(EXIT_USAGE, "option %s needs an argument (see --help)",
                        argv[optind - 1]);
    case '?':
        return cli_fail(EXIT_USAGE, "unknown option '%s' (see --help)",
                        argv[optind - 1]);
    default: return -1;
    }
}

int cli_scene_operands(int argc, char **argv, cli_scene_opts *o)
{
    if (optind < argc)
        o->input = argv[optind++];
    if (optind < argc)
        return cli_fail(EXIT_USAGE, "one surface file at most, not also '%s'",
                        argv[optind]);
    if (!o->input && !o->equation)
        return cli_fail(EXIT_USAGE, "give a surface file or --equation (see "
                        "--help)");
    return 0;
}

/* 1 if `s` has a parameter `name` that its equation never reads. */
static int param_unused(const as_scene *s, const char *name)
{
    for (int j = 0; j < s->nparams; j++)
        if (strcmp(name, s->params[j].name) == 0)
            return !as_equation_uses_param(s->eq, j);
    return 0;
}

/* A --param that the equation never reads is most likely a typo. */
static void warn_unused_params(const cli_scene_opts *o, const as_scene *s)
{
    for (int i = 0; i < o->nparams; i++)
        if (param_unused(s, o->params[i].name))
            cli_warn("warning: --param %s: the equation has no parameter "
                     "'%s'", o->params[i].name, o->params[i].name);
}

/* A swept parameter set by --param too is a mistake. */
static int sweep_params_known(const cli_scene_opts *o)
{
    for (int i = 0; i < o->sweep->n; i++)
        for (int j = 0; j < o->nparams; j++)
            if (strcmp(o->sweep->p[i].name, o->params[j].name) == 0)
                return cli_fail(EXIT_USAGE, "--param %s and --sweep %s both "
                                "set '%s'", o->params[j].name,
                                o->params[j].name, o->params[j].name);
    return 0;
}

/* A swept parameter the equation never reads would give equal frames. */
static int sweep_params_used(const cli_sweep *sw, const as_scene *s)
{
    for (int i = 0; i < sw->n; i++)
        if (param_unused(s, sw->p[i].name))
            return cli_fail(EXIT_USAGE, "--sweep %s: the equation has no "
                            "parameter '%s'", sw->p[i].name, sw->p[i].name);
    return 0;
}

int cli_load_scene(const cli_scene_opts *o, as_scene *s)
{
    as_scene_init(s);
    if (o->input && as_scene_load_file(s, o->input) != AS_OK)
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    if (o->equation &&
        as_scene_set_equation(s, o->equation, "<equation>") != AS_OK)
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    for (int i = 0; i < o->nparams; i++)
        if (as_scene_set_param(s, o->params[i].name, o->params[i].value) !=
            AS_OK)
            return cli_fail(EXIT_USAGE, "--param: %s", as_error_message());
    int rc;
    if (o->sweep && o->sweep->n) {
        if ((rc = sweep_params_known(o)) ||
            (rc = cli_sweep_frame(o->sweep, 0, s)))
            return rc;
    } else if (as_scene_compile(s) != AS_OK)
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    warn_unused_params(o, s);
    return o->sweep ? sweep_params_used(o->sweep, s) : 0;
}

/* The directory part of a path ("." for a bare name). */
static void parent_dir(const char *path, char *dir, size_t size)
{
    snprintf(dir, size, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        dir[1] = '\0';
    else if (slash)
        *slash = '\0';
    else
        snprintf(dir, size, ".");
}

/* Outputs are written to a temporary file and renamed into place, so an
 * existing directory, device or FIFO is refused rather than replaced. */
int cli_check_writable(const char *opt, const char *path)
{
    if (!path)
        return 0;
    struct stat sb;
    size_t len = strlen(path);
    if (len == 0)
        return cli_fail(EXIT_OUTPUT, "%s: the file name is empty", opt);
    if (path[len - 1] == '/')
        return cli_fail(EXIT_OUTPUT, "%s: names a directory, not a file",
                        path);
    int exists = stat(path, &sb) == 0;
    if (exists && S_ISDIR(sb.st_mode))
        return cli_fail(EXIT_OUTPUT, "%s: is a directory, not a file", path);
    if (exists && !S_ISREG(sb.st_mode))
        return cli_fail(EXIT_OUTPUT, "%s: not a regular file (outputs are "
                        "written to a temporary file and renamed)", path);
    char dir[4096];
    parent_dir(path, dir, sizeof dir);
    if (stat(dir, &sb) == 0 && !S_ISDIR(sb.st_mode))
        errno = ENOTDIR; /* access() alone would pass a writable file */
    else if (access(dir, W_OK) == 0)
        return 0;
    return cli_fail(EXIT_OUTPUT, "%s: cannot write into %s: %s", path, dir,
                    strerror(errno));
}

int cli_png_text(const as_scene *s, char params[CLI_PARAMS_TEXT],
                 as_text_chunk text[4])
{
    size_t n = 0;
    params[0] = '\0';
    for (int i = 0; i < s->nparams && n < CLI_PARAMS_TEXT; i++)
        n += (size_t)snprintf(params + n, CLI_PARAMS_TEXT - n, "%s%s=%.17g",
                              i ? " " : "", s->params[i].name,
                              s->params[i].value);
    text[0] = (as_text_chunk){"Software", "algsurf " AS_VERSION};
    text[1] = (as_text_chunk){"Equation", s->source};
    text[2] = (as_text_chunk){"Parameters", params};
    text[3] = (as_text_chunk){"Title", s->title ? s->title : ""};
    return s->title ? 4 : 3;
}

double cli_clock_ms(int c)
{
    struct timespec ts;
    clock_gettime((clockid_t)c, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double cli_median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ---- which renderer ---- */

int cli_gpu_present(void)
{
    DIR *dir = opendir("/dev/dri");
    int found = access("/dev/nvidia0", F_OK) == 0;
    for (struct dirent *e; dir && !found && (e = readdir(dir));)
        found = strncmp(e->d_name, "renderD", 7) == 0;
    if (dir)
        closedir(dir);
    return found;
}

/* Up to this pixel count, a single frame's whole process is quicker
 * with the CPU ray caster than with llvmpipe (its GL context
 * costs ~50 ms; per frame the two are about even), and a first picture
 * with empty caches far quicker (no shaders to compile): with
 * antialiasing on 2 cores 0.53-0.84x from degree 2 to 16 at 512^2,
 * 0.81-0.96x at 800^2, 0.94-1.04x at 1024^2, 0.95x at degree 20 and
 * 512^2 (docs/DESIGN.md, "The CPU ray caster"). */
#define CASTER_MAX_PIXELS 800000

int cli_caster_fits(int w, int h)
{
    return (double)w * h <= CASTER_MAX_PIXELS;
}
