/*
 * algsurf: ray casting of algebraic surfaces f(x, y, z) = 0 with the view
 * frustum form (Reimers & Seland) and the Moerken-Reimers knot-insertion
 * root finder.
 *
 * This is the public header: surfaces, scenes, the CPU reference renderer,
 * image files and the GL renderer. The numeric toolkit under them
 * (Bernstein polynomials, root finding, the view frustum form) and the
 * renderer's measurement knobs are in algsurf_advanced.h, for tests,
 * benchmarks and those who build on the method itself. Everything is
 * prefixed as_ / AS_.
 *
 * Conventions
 * - Functions that can fail return an as_status; on failure a message is
 *   kept per thread and as_error_message() returns it.
 * - Objects come in create/destroy pairs; destroy accepts NULL.
 * - Structs that describe something (camera, clip, render desc, options)
 *   are plain data where zero means "the default" wherever zero is not a
 *   valid value (a field of view, a radius); where zero is valid it is
 *   honoured: a style's defaults are real values (as_style_default, set by
 *   as_scene_init), and a camera's eye and target count as given, even at
 *   the origin, once their bit is set in as_camera.given.
 * - Math kernels (as_bern_*, as_vff_*, as_root_*) allocate nothing and take
 *   their outputs last.
 */
#ifndef ALGSURF_H
#define ALGSURF_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define AS_VERSION "0.1.0"

/* Largest total degree the parser expands. */
#define AS_MAX_DEGREE 32
/* Largest number of named parameters (a, b, ...) in one scene. */
#define AS_MAX_PARAMS 16
/* Longest parameter or binding name. */
#define AS_MAX_NAME 32
/* Largest number of lights (surf has 9, jsurf 8). */
#define AS_MAX_LIGHTS 9
/* Largest equation or surface file accepted, in bytes. */
#define AS_MAX_SOURCE (1 << 20)
/* Deepest nesting of parentheses / unary operators accepted. */
#define AS_MAX_NESTING 256
/* Largest image side. */
#define AS_MAX_IMAGE_SIDE 16384
/* Most pixels in one image of the GL renderer (64 Mpixel). */
#define AS_MAX_IMAGE_PIXELS (64 * 1024 * 1024)
/* Most CPU threads of a frame (as_render_opts.threads; more count as
 * this many). */
#define AS_MAX_THREADS 64

/* ------------------------------------------------------------------ */
/* Errors                                                             */
/* ------------------------------------------------------------------ */

typedef enum as_status {
    AS_OK = 0,
    AS_ERR_PARSE,   /* syntax or meaning of an equation or surface file  */
    AS_ERR_LIMIT,   /* a degree, size or count limit was exceeded        */
    AS_ERR_IO,      /* a file could not be read or written               */
    AS_ERR_NOMEM,   /* out of memory                                     */
    AS_ERR_GL,      /* no GL back end, or a GL or shader failure         */
    AS_ERR_ARG,     /* an argument out of its range                      */
    AS_ERR_NUMERIC  /* a numerical failure (singular matrix, overflow)   */
} as_status;

/* The message of the last failure in this thread ("" if none). */
const char *as_error_message(void);
/* A short name for a status ("parse error", ...). */
const char *as_status_name(as_status s);

/* ------------------------------------------------------------------ */
/* Equations: parsing and expansion                                   */
/* ------------------------------------------------------------------ */

typedef struct as_param {
    char name[AS_MAX_NAME];
    double value;
} as_param;

/* The range a surface file gives a parameter (`param: NAME VALUE MIN
 * MAX`), meant for sliders; min == max (both 0 when zero-initialised)
 * means none was given. The equation reads only the value, which may lie
 * outside the range (a --param on the command line may put it there). */
typedef struct as_param_range {
    double min, max;
} as_param_range;

/* A parsed equation: its expansion into monomials and a compiled
 * evaluation program that follows the expression as written. */
typedef struct as_equation as_equation;

/*
 * Parse `text` (statements separated by newlines or ';': bindings
 * `name = expr` and one equation `expr` or `lhs = rhs`) with the given
 * parameter values. `source` names the text in messages ("file.surf",
 * "<equation>"); `first_line` is the line number of the text's first line.
 * Messages read "source:line:col: message", then the line and a caret.
 */
as_status as_equation_parse(const char *text, const char *source,
                            int first_line, const as_param *params,
                            int nparams, as_equation **out);
void as_equation_destroy(as_equation *eq);

/* Total degree (0 for a constant). */
int as_equation_degree(const as_equation *eq);
/* Nonzero if the equation is identically zero (every point is on it): no
 * renderer draws such an equation. */
int as_equation_is_zero(const as_equation *eq);
/* Nonzero if the text (the equation or a binding) reads params[i] of the
 * parameters it was parsed with. */
int as_equation_uses_param(const as_equation *eq, int i);
/* Coefficient of x^i y^j z^k in the expansion (0 outside the degree). */
double as_equation_coef(const as_equation *eq, int i, int j, int k);
/* f(p) from the expanded polynomial (Horner). */
double as_equation_eval(const as_equation *eq, const double p[3]);
/* f(p) from the compiled expression program (as written). */
double as_equation_eval_program(const as_equation *eq, const double p[3]);
/* f(p) and its gradient from the expansion. */
double as_equation_gradient(const as_equation *eq, const double p[3],
                            double grad[3]);

/* ------------------------------------------------------------------ */
/* Scenes: an equation with camera, clip region and colours           */
/* ------------------------------------------------------------------ */

/* Bits of as_camera.given: the eye or target is the value in the struct,
 * even (0, 0, 0). Without the bit an all-zero eye or target means the
 * default. The surface file reader sets them for `eye:` and `target:`;
 * as_camera_resolve sets both in its result. */
enum { AS_CAMERA_EYE = 1u, AS_CAMERA_TARGET = 2u };

typedef struct as_camera {
    double eye[3];      /* default: fitted to the clip region (oblique view) */
    double target[3];   /* point looked at; default the clip centre          */
    double up[3];       /* default (all zero, not a direction): (0, 0, 1)    */
    double fov_deg;     /* vertical field of view; 0 = 30 degrees            */
    int orthographic;   /* nonzero: parallel projection                      */
    double ortho_height;/* visible height (orthographic); 0 = fit clip       */
    int span_centres;   /* nonzero: height and fov span the centres of the
                           outermost pixels (jsurf), not the image edges   */
    unsigned given;     /* AS_CAMERA_EYE | AS_CAMERA_TARGET: as given        */
} as_camera;

typedef enum as_clip_kind {
    AS_CLIP_SPHERE = 0, /* center, radius (0 = 2)                            */
    AS_CLIP_BOX,        /* lo .. hi                                          */
    AS_CLIP_NONE        /* no clipping: rays span the sphere's depth range   */
} as_clip_kind;

typedef struct as_clip {
    as_clip_kind kind;
    double center[3];
    double radius;
    double lo[3], hi[3];
} as_clip;

typedef struct as_light {
    float dir[3];   /* towards the light, in camera space (x right, y up,
                       z towards the viewer) */
    float color[3];
} as_light;

/* Colours and lighting. Every value is taken as it is, zero included
 * (black, no ambient, no highlight), except shininess (0 = 40) and nlights
 * (0 = the default three lights), where zero is not a valid value; start
 * from as_style_default (as_scene_init does) for the default look. */
typedef struct as_style {
    float front[3];      /* side the gradient points to the viewer from   */
    float back[3];       /* the other side                               */
    float background[4]; /* RGBA                                          */
    float ambient;       /* 0..1                                          */
    float specular;      /* 0..1                                          */
    float shininess;     /* 1..1000; 0 = 40                               */
    int nlights;         /* 0 = the default three lights                  */
    as_light light[AS_MAX_LIGHTS];
} as_style;

/* The default style: orange front, blue back, white background, ambient
 * 0.2, specular 0.35, shininess 40, three lights. */
void as_style_default(as_style *out);

/* A scene owns its three strings and its equation: as_scene_free frees
 * them (with free() and as_equation_destroy) and re-initialises the scene.
 * The as_scene_* functions replace them; a caller that sets one of these
 * pointers itself gives the scene a malloc'ed string (or an equation from
 * as_equation_parse) and frees the old one. Copy a scene by assignment only
 * to read it: two copies must not both be freed. The other fields are
 * plain values the caller may set at any time. */
typedef struct as_scene {
    char *title;          /* owned; may be NULL                            */
    char *description;    /* free text, owned; may be NULL; several
                             `description:` lines are joined by '\n'     */
    char *source;         /* equation text, owned                          */
    char *source_name;    /* for messages, owned                           */
    int source_line;      /* line of the equation text in its file         */
    as_camera camera;
    as_clip clip;
    as_style style;
    int width, height;    /* image size from the file; 0 = not given       */
    char *output;         /* PNG the file asks for (a surf script's
                             save_color_image), owned; NULL = none         */
    int antialias;        /* from the file: 0 = not said, 1 = off, >1 on  */
    int nparams;
    as_param params[AS_MAX_PARAMS];
    as_param_range param_range[AS_MAX_PARAMS]; /* of params[i]            */
    as_equation *eq;      /* compiled by as_scene_compile, owned           */
} as_scene;

/* Fill every field with its default (sphere of radius 2, default camera,
 * the as_style_default colours and lights, no equation). */
void as_scene_init(as_scene *s);
void as_scene_free(as_scene *s);
/* Read a surface file (docs/FORMAT.md) or a file holding only an equation;
 * a name ending in .jsurf (or text starting "#jSurfer") is read as a
 * SURFER/jsurf file, one ending in .pic as a surf script. The settings of
 * a surface file apply on top of the scene's current ones (an imported
 * file replaces the whole scene), and its text becomes the equation
 * (compile it next). All or nothing: on failure the scene is left exactly
 * as it was. */
as_status as_scene_load_file(as_scene *s, const char *path);
/* The same from text in memory; `name` is used in messages and chooses
 * the format as for a path. */
as_status as_scene_load_text(as_scene *s, const char *text, const char *name);
/* Replace the equation text (settings stay). */
as_status as_scene_set_equation(as_scene *s, const char *text,
                                const char *name);
/* Set (or add) a parameter value; takes effect at the next compile. The
 * range of an existing parameter stays as it is (the value may lie outside
 * it); a new one has none. */
as_status as_scene_set_param(as_scene *s, const char *name, double value);
/* Set (or add) a parameter with its slider range: min < max and
 * min <= value <= max, else AS_ERR_ARG. */
as_status as_scene_set_param_range(as_scene *s, const char *name,
                                   double value, double min, double max);
/* Write the scene as a surface file (docs/FORMAT.md) that loads back to
 * the same scene: every setting explicit, then the equation text. */
as_status as_scene_write_surf(const as_scene *s, const char *path);
/* Parse and expand the equation with the current parameters. */
as_status as_scene_compile(as_scene *s);

/* Resolve defaults: the camera with every defaulted field filled in (an
 * eye or target without its as_camera.given bit and all zero, a zero up,
 * fov or ortho_height); the result has both given bits set. */
void as_camera_resolve(const as_camera *in, const as_clip *clip,
                       as_camera *out);
/* Resolve defaults of a clip region (radius 0 -> 2, empty box -> sphere). */
void as_clip_resolve(const as_clip *in, as_clip *out);
/* Resolve the defaults of a style where zero is not valid: shininess
 * (0 -> 40) and the lights (0 or too many -> the default three). */
void as_style_resolve(const as_style *in, as_style *out);

/* ------------------------------------------------------------------ */
/* Root finders (the root finding itself: algsurf_advanced.h)        */
/* ------------------------------------------------------------------ */

typedef enum as_root_method {
    AS_ROOT_BEZIER = 0, /* Bezier subdivision at the control polygon's first
                           zero (d knots at once); the default, fastest    */
    AS_ROOT_KNOT        /* Moerken-Reimers: insert that zero as a single
                           knot, repeat                                    */
} as_root_method;

/* ------------------------------------------------------------------ */
/* Views: camera, frustum, clip intervals                             */
/* ------------------------------------------------------------------ */

/* The frustum of an image: the ray of pixel (p, q) is
 * r(w) = (1-w) n + w f, with n, f bilinear in (p/(W-1), q/(H-1)) between
 * the corners, in the order (0,0), (W-1,0), (0,H-1), (W-1,H-1); pixel
 * (0,0) is the bottom-left one. near/far are fitted to the clip region. */
typedef struct as_frustum {
    int width, height;
    double near[4][3], far[4][3];
    double eye[3];        /* camera position (perspective)               */
    double forward[3];    /* unit view direction                         */
    double right[3], up[3];
    double extent_x, extent_y; /* half-extents of the image at depth 1
                                  (perspective: tan of the half angles) or
                                  half sizes (orthographic)               */
    int orthographic;
    double depth_near, depth_far; /* along forward, from the eye          */
    int empty;            /* nonzero: the clip region is not in view      */
} as_frustum;

/* Fit the image frustum of a scene's camera and clip region. */
as_status as_frustum_fit(const as_camera *cam, const as_clip *clip,
                         int width, int height, as_frustum *out);
/* Near and far points of the ray through pixel position (px, py), where
 * px, py may be fractional (pixel centres are integers). */
void as_frustum_ray(const as_frustum *fr, double px, double py,
                    double n[3], double f[3]);
/* Parameter interval [w0, w1] of the ray n->f inside the clip region,
 * clamped to [0,1]. Returns 0 if the ray misses it. */
int as_clip_interval(const as_clip *clip, const double n[3],
                     const double f[3], double *w0, double *w1);

/* ------------------------------------------------------------------ */
/* CPU reference renderer (double precision, no GL needed)            */
/* ------------------------------------------------------------------ */

typedef struct as_ref_desc {
    as_root_method method;
    int use_vff;        /* nonzero: ray polynomials from one VFF per tile
                           instead of direct interpolation along each ray */
    int tiles;          /* with use_vff: tiles per side (0 = 1)            */
} as_ref_desc;

/* For every pixel (row-major, row 0 at the bottom): w in [0,1] of the
 * first hit along the frustum ray, or AS_DEPTH_MISS (-1) for a miss; and the unit normal
 * (gradient direction, world coordinates; zero for a miss). `normal` may
 * be NULL. `status` (may be NULL) receives an as_root_result per pixel. */
as_status as_reference_render(const as_scene *scene, int width, int height,
                              const as_ref_desc *desc, float *depth,
                              float *normal, uint8_t *status);

/* Singular points seen in a frame (docs/DESIGN.md, "Singularities"):
 * mask[i] = 255 where pixel i's ray passes close to a point where f and
 * its gradient vanish together, else 0; depth is as_reference_render's
 * (or as_renderer_read's) w per pixel, negative for a miss. flagged (may
 * be NULL) receives the number of flagged pixels. */
as_status as_reference_singular(const as_scene *scene, int width, int height,
                                const float *depth, uint8_t *mask,
                                int *flagged);

/* Paint the flagged pixels of mask (n pixels) in rgba in the highlight
 * colour the GL renderer marks them with. */
void as_mark_singular(size_t n, const uint8_t *mask, uint8_t *rgba);

/* Shade reference results into RGBA8 with the scene's style. */
void as_shade_reference(const as_scene *scene, const as_frustum *fr,
                        const float *depth, const float *normal,
                        uint8_t *rgba);

/* ------------------------------------------------------------------ */
/* Certified renderer (FLINT/Arb ball arithmetic, no GL needed)       */
/* ------------------------------------------------------------------ */

/* What is proved about a pixel's ray (docs/DESIGN.md, "The certified
 * renderer"). */
typedef enum as_exact_result {
    AS_EXACT_MISS = 0,  /* no root of f in the ray's clip interval         */
    AS_EXACT_HIT,       /* the first root lies within err of w             */
    AS_EXACT_AMBIGUOUS  /* undecided within the tolerance: a tangency, a
                           node, or roots closer together than it; w is
                           the candidate                                   */
} as_exact_result;

typedef struct as_exact_desc {
    double tol;         /* width of the isolating interval in w; 0 = 1e-12 */
    int threads;        /* 0 = one per online CPU                          */
} as_exact_desc;

typedef struct as_exact_stats {
    int isolated, missed, ambiguous; /* pixels by as_exact_result           */
    int retried;        /* pixels solved again at twice the precision      */
    int exact_coefficients; /* 1: every coefficient an exact rational      */
    int degree;         /* degree of the exact expansion                   */
    int precision_bits; /* working precision of the first pass             */
    int threads;
    double t_setup_ms;  /* the substitution into f, once per frame         */
    double t_total_ms;  /* expansion, set-up and every ray                 */
} as_exact_stats;

/* For every pixel (row-major, row 0 at the bottom), what the frame's ray
 * holds: status (as_exact_result), w of the first root (-1 for a miss)
 * and its error bound err, and the unit normal from the double gradient
 * (shading only; zero for a miss). err, normal and stats may be NULL. The
 * equation is expanded again from the scene's text, exactly (docs). */
as_status as_exact_render(const as_scene *scene, int width, int height,
                          const as_exact_desc *desc, double *w, double *err,
                          float *normal, uint8_t *status,
                          as_exact_stats *stats);

/* How another renderer's depth agrees with the certified one. */
typedef struct as_agreement {
    int pixels;        /* compared: every pixel that is not ambiguous      */
    int ambiguous;     /* left out                                         */
    int hitmiss_agree; /* of pixels: both hit or both miss                 */
    int common_hits;   /* of pixels: both hit                              */
    int depth_close;   /* of common hits: |w - w_exact| <= tol             */
    int behind;        /* of common hits: w > w_exact + tol, a sheet behind
                          the first one                                    */
    double hitmiss;    /* hitmiss_agree / pixels (1 if no pixels)          */
    double depth;      /* depth_close / common_hits (1 if none)            */
} as_agreement;

/* Compare depth (w per pixel, negative for a miss: as_renderer_read's or
 * as_reference_render's) against as_exact_render's status and w, over n
 * pixels. */
void as_exact_compare(int n, const uint8_t *status, const double *w,
                      const float *depth, double tol, as_agreement *out);

/* ------------------------------------------------------------------ */
/* Image files                                                        */
/* ------------------------------------------------------------------ */

typedef struct as_text_chunk {
    const char *key, *text;
} as_text_chunk;

/* 8-bit RGBA (channels 4) or RGB (3), rows bottom to top as GL reads them;
 * the file gets them top to bottom. Written to a temporary file and renamed. */
as_status as_write_png(const char *path, int width, int height, int channels,
                       const uint8_t *pixels, const as_text_chunk *text,
                       int ntext);
/* Read an 8-bit PNG as RGBA, rows bottom to top; *pixels is malloc'ed. */
as_status as_read_png(const char *path, int *width, int *height,
                      uint8_t **pixels);
/* Single-channel little-endian PFM ("Pf", scale -1), rows bottom to top. */
as_status as_write_pfm(const char *path, int width, int height,
                       const float *data);
/* 8-bit greyscale binary PGM ("P5", maxval 255), rows bottom to top as
 * GL reads them; written to a temporary file and renamed. */
as_status as_write_pgm(const char *path, int width, int height,
                       const uint8_t *gray);
/* Read a single-channel PFM; *data is malloc'ed, rows bottom to top. */
as_status as_read_pfm(const char *path, int *width, int *height,
                      float **data);
/* The camera JSON contract of docs/FORMAT.md. */
as_status as_write_camera_json(const char *path, const as_frustum *fr,
                               const as_clip *clip);

/* ------------------------------------------------------------------ */
/* GL renderer                                                        */
/* ------------------------------------------------------------------ */

typedef enum as_backend {
    AS_BACKEND_AUTO = 0,      /* EGL device, EGL surfaceless, then OSMesa  */
    AS_BACKEND_EGL,           /* EGL device platform, then surfaceless     */
    AS_BACKEND_EGL_DEVICE,    /* EGL_EXT_platform_device only              */
    AS_BACKEND_EGL_SURFACELESS,
    AS_BACKEND_OSMESA,
    AS_BACKEND_CURRENT        /* use the context current on this thread    */
} as_backend;

typedef enum as_precision {
    AS_PRECISION_AUTO = 0, /* float, and the pixels whose float answer is
                              within its rounding bound of wrong traced
                              again in double on the CPU                   */
    AS_PRECISION_FLOAT,    /* float alone: uncertain pixels only counted    */
    AS_PRECISION_DOUBLE    /* double, and the pixels whose double answer is
                              within its error bound (rounding and the
                              slabs' interpolation error) of wrong traced
                              again on the CPU, as in AUTO                 */
} as_precision;

typedef struct as_renderer_desc {
    as_backend backend;
    const char *glsl_dir;   /* NULL: shaders embedded at build time        */
    int debug;              /* nonzero: KHR_debug on; medium/high messages
                               become errors                              */
    /* For AS_BACKEND_CURRENT: the context's GetProcAddress. */
    void *(*get_proc)(const char *name);
    /* Linked shader programs are kept across runs in this directory;
       NULL: $ALGSURF_CACHE_DIR, else $XDG_CACHE_HOME/algsurf, else
       ~/.cache/algsurf. */
    const char *cache_dir;
    int no_cache;           /* nonzero (or $ALGSURF_NO_CACHE=1): never read
                               or write that cache                         */
    /* For AS_BACKEND_CURRENT: GL contexts the application lends the
       threads that compile programs while a frame is planned
       (docs/DESIGN.md, "Programs compiled on worker threads"); NULL
       build_context_create: none, the calling thread compiles
       everything. The first time a frame must compile programs and the
       renderer starts such threads (at most 4), it calls
       build_context_create(build_user) once per thread, on the drawing
       thread inside as_renderer_draw: a new context sharing the current
       one's objects, current nowhere, the current one left current; NULL
       if none can be made. Each thread binds one with
       make_current(build_user, context), which returns 0 on success, and
       releases it with make_current(build_user, NULL). as_renderer_destroy
       ends the threads, then calls build_context_destroy(build_user,
       context) for each context on the calling thread. */
    void *(*build_context_create)(void *user);
    void (*build_context_destroy)(void *user, void *context);
    int (*make_current)(void *user, void *context);
    void *build_user;
    /* Optional: the scene of the first frame and that frame's size
       (first_width x first_height; 0: the scene's width and height). Its
       object-space bounds (the octree, the largest part of a first
       frame's plan) are then built on a thread of their own while the GL
       context starts, and the first frame uses them if its equation,
       clip region, view and size still give the same ones (the picture
       is the same either way). The scene is copied: it may change or be
       freed as soon as as_renderer_create returns. NULL: none.
       first_threads: that frame's as_render_opts.threads (0: one per
       online CPU), the threads that build it from degree 7 up (below, one
       thread builds it). */
    const as_scene *first_scene;
    int first_width, first_height;
    int first_threads;
} as_renderer_desc;

/* Singularity detection (docs/DESIGN.md, "Singularities"). */
typedef enum as_singularities {
    AS_SING_OFF = 0,   /* not computed (the default, no cost)             */
    AS_SING_DETECT,    /* flag pixels: as_renderer_read_singular           */
    AS_SING_MARK       /* flag them and draw them in the highlight colour  */
} as_singularities;

/* Preconditioning of the ray pass (docs/DESIGN.md, "Root finder"): a
 * coarse pass traces every 4th pixel each way first, and each ray then
 * starts its root finder next to its neighbours' roots (never skipping an
 * earlier one). */
typedef enum as_precondition {
    AS_PRECOND_AUTO = 0, /* the default of the root finder: on for knot,
                            off for bezier (where it measured a loss)     */
    AS_PRECOND_ON,
    AS_PRECOND_OFF
} as_precondition;

typedef struct as_render_opts {
    as_precision precision;
    as_root_method method;
    int tiles;              /* tiles per side; 0 = chosen by degree        */
    int slabs;              /* depth slabs per tile; 0 = chosen by degree  */
    int no_antialias;       /* nonzero: skip the silhouette pass           */
    /* Measurement knobs (algsurf_advanced.h); 0 = the defaults. */
    int coeffs;             /* an as_coeff_path: where c_k is computed     */
    int profile;            /* nonzero: wait for each pass to time it and
                               count root-finder iterations              */
    as_singularities singularities;
    int kernels;            /* an as_kernel_style: how the kernels are
                               written                                     */
    as_precondition precondition;
    int threads;            /* CPU threads of the frame plan and the double
                               re-trace: 0 = one per online CPU (at most
                               32), 1 = the calling thread alone; the
                               picture is the same for any count          */
    int draft;              /* nonzero: a frame of a moving slider or view.
                               Where the frame needs a new octree (a new
                               equation, parameter or clip region), from
                               degree 5 it gets 3 levels instead of 5 or
                               6: at degree 8-12
                               its set-up takes about a tenth (under half at
                               16), for more pixels traced again in double;
                               an octree kept from an earlier frame of the
                               equation serves as it is                   */
} as_render_opts;

typedef struct as_render_stats {
    double t_setup_ms;      /* frustum, tiles, VFF interpolation (CPU)     */
    double t_upload_ms;     /* buffer uploads                               */
    double t_gpu_ms;        /* draw calls until glFinish                    */
    double t_compile_ms;    /* this thread's time on programs: cache loads,
                               compiling, waiting for the compiling threads
                               (0 if the frame needed no program)          */
    int programs_built;     /* programs compiled from source this frame     */
    int programs_loaded;    /* programs read from the program cache         */
    size_t gpu_bytes;       /* the frame's buffers and targets on the GPU   */
    double t_pass_ms[3];    /* with opts.profile: column table, ray casting,
                               antialiasing                                 */
    int tiles_total, tiles_active, slabs;
    int slabs_empty;        /* slabs skipped: f has one sign throughout    */
    double vff_max_coef;    /* largest |g_ijk| over tiles, before scaling  */
    double vff_max_err;     /* largest interpolation error estimate of a
                               live slab, relative to its largest |g_ijk| */
    int aa_pixels;          /* pixels the silhouette pass supersampled     */
    int aa_retraced;        /* of their samples, those traced again from f
                               (the CPU ray caster's, where its uncertain
                               test could not vouch for them)             */
    int nonfinite_pixels;   /* pixels whose result was NaN/inf (flagged)   */
    int octree_cells;       /* cells of the clip region that may hold f = 0*/
    int slabs_split;        /* slabs halved for precision                  */
    int uncertain_pixels;   /* answers within their error bound of wrong   */
    int retraced_pixels;    /* of those, traced again (AUTO, DOUBLE)       */
    double t_retrace_ms;    /* that tracing, on the CPU (part of t_gpu_ms) */
    int ball_pixels;        /* of those, traced in ball arithmetic where
                               double could not vouch for its answer      */
    as_precision precision; /* the precision the frame was drawn in        */
    int singular_pixels;    /* with singularities on: pixels flagged       */
    double iterations_per_pixel; /* with opts.profile: root-finder
                               iterations per pixel in the ray pass        */
} as_render_stats;

/* Depth values that are no ray parameter (as_renderer_read,
 * as_reference_render, the PFM of docs/FORMAT.md). */
#define AS_DEPTH_MISS (-1)
#define AS_DEPTH_NONFINITE (-2)

typedef struct as_renderer as_renderer;

/* Create a GL context with the desc's back end and the renderer on it.
 * Several renderers may live in one thread: each makes its own context
 * current in as_renderer_draw, as_renderer_read and as_renderer_destroy
 * (and leaves it current), so they can be used interleaved. With
 * AS_BACKEND_CURRENT the renderer uses whatever context is current when it
 * is called; make the right one current first (after drawing with another
 * renderer, that one's context is current). */
as_status as_renderer_create(const as_renderer_desc *desc, as_renderer **out);
void as_renderer_destroy(as_renderer *r);
/* Which back end and GL renderer string are in use. */
const char *as_renderer_backend_name(const as_renderer *r);
const char *as_renderer_gl_string(const as_renderer *r);
/* Largest image side this context supports. */
int as_renderer_max_size(const as_renderer *r);

/* Render a compiled scene into the renderer's offscreen target. */
as_status as_renderer_draw(as_renderer *r, const as_scene *scene,
                           int width, int height, const as_render_opts *opts,
                           as_render_stats *stats);
/* The last frame: RGBA8 (rows bottom to top), and per pixel the ray
 * parameter w in [0, 1] of the first hit, AS_DEPTH_MISS (-1) where the ray
 * misses, or AS_DEPTH_NONFINITE (-2) where the hit's depth or normal was
 * not a finite number (such a pixel is magenta and counted in
 * as_render_stats.nonfinite_pixels). Either may be NULL. */
as_status as_renderer_read(as_renderer *r, uint8_t *rgba, float *depth);
/* The last frame's singularity mask: 255 where flagged, else 0 (rows
 * bottom to top). AS_ERR_ARG unless it was drawn with singularities on. */
as_status as_renderer_read_singular(as_renderer *r, uint8_t *mask);
/* The frustum of the last frame. */
const as_frustum *as_renderer_frustum(const as_renderer *r);
/* The GL name of the last frame's colour texture (for a viewer to blit). */
unsigned as_renderer_color_texture(const as_renderer *r);

/* ------------------------------------------------------------------ */
/* CPU ray caster (the GL renderer's method on the CPU, in double)    */
/* ------------------------------------------------------------------ */

/* The GL renderer's frame plan and ray casting run on the CPU's cores
 * in double, without GL: where no GPU is present it is quicker than
 * llvmpipe at low and middle degrees (docs/DESIGN.md, "The CPU ray
 * caster"). Each pixel's answer is checked against its error bound as
 * with AS_PRECISION_DOUBLE and the pixels in doubt are traced again from
 * f; silhouettes get 2x2 samples as in the GL renderer. A renderer keeps
 * the last equation's octree and its threads between frames. */
typedef struct as_cpu_renderer as_cpu_renderer;

as_status as_cpu_renderer_create(as_cpu_renderer **out);
void as_cpu_renderer_destroy(as_cpu_renderer *r);
/* Draw a frame of scene into rgba (width * height * 4 bytes, 8-bit RGBA,
 * row 0 at the bottom) and depth (may be NULL; w per pixel as
 * as_renderer_read's). opts (may be NULL): method, tiles, slabs,
 * no_antialias, threads and draft as for as_renderer_draw; precision is
 * always double; singularities must be off (AS_ERR_ARG). stats (may be
 * NULL): t_setup_ms is the plan, t_gpu_ms the tracing on the CPU. */
as_status as_cpu_renderer_draw(as_cpu_renderer *r, const as_scene *scene,
                               int width, int height,
                               const as_render_opts *opts,
                               uint8_t *rgba, float *depth,
                               as_render_stats *stats);

#ifdef __cplusplus
}
#endif
#endif /* ALGSURF_H */
