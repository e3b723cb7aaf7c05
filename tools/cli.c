/* Command-line helpers shared by algsurf-render and algsurf-view. */
#include "cli.h"

#include <ctype.h>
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

/* A --param that the equation never reads is most likely a typo. */
static void warn_unused_params(const cli_scene_opts *o, const as_scene *s)
{
    for (int i = 0; i < o->nparams; i++)
        for (int j = 0; j < s->nparams; j++)
            if (strcmp(o->params[i].name, s->params[j].name) == 0 &&
                !as_equation_uses_param(s->eq, j))
                cli_warn("warning: --param %s: the equation has no "
                         "parameter '%s'", o->params[i].name,
                         o->params[i].name);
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
    if (as_scene_compile(s) != AS_OK)
        return cli_fail(EXIT_INPUT, "%s", as_error_message());
    warn_unused_params(o, s);
    return 0;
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
