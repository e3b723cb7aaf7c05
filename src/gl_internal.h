/* Internal declarations of the GL layer: the GL functions, the context
 * back ends, shader programs and the embedded shader files. Only the GL
 * renderer's files include it; the core (internal.h) needs no GL. */
#ifndef ALGSURF_GL_INTERNAL_H
#define ALGSURF_GL_INTERNAL_H

#include "internal.h"

/* ---- GL: the functions the renderer uses, loaded through the back end's
 * GetProcAddress so no GL library is linked directly (gl.c) ---- */

#include <GL/glcorearb.h>

#define AS_GL_FUNCS(X)                                                        \
    X(PFNGLGETSTRINGPROC, GetString)                                          \
    X(PFNGLGETSTRINGIPROC, GetStringi)                                        \
    X(PFNGLGETINTEGERVPROC, GetIntegerv)                                      \
    X(PFNGLGETERRORPROC, GetError)                                            \
    X(PFNGLENABLEPROC, Enable)                                                \
    X(PFNGLDISABLEPROC, Disable)                                              \
    X(PFNGLVIEWPORTPROC, Viewport)                                            \
    X(PFNGLPOINTSIZEPROC, PointSize)                                          \
    X(PFNGLFINISHPROC, Finish)                                                \
    X(PFNGLCREATESHADERPROC, CreateShader)                                    \
    X(PFNGLSHADERSOURCEPROC, ShaderSource)                                    \
    X(PFNGLCOMPILESHADERPROC, CompileShader)                                  \
    X(PFNGLGETSHADERIVPROC, GetShaderiv)                                      \
    X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                            \
    X(PFNGLDELETESHADERPROC, DeleteShader)                                    \
    X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                  \
    X(PFNGLATTACHSHADERPROC, AttachShader)                                    \
    X(PFNGLLINKPROGRAMPROC, LinkProgram)                                      \
    X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                    \
    X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                          \
    X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                  \
    X(PFNGLUSEPROGRAMPROC, UseProgram)                                        \
    X(PFNGLGENBUFFERSPROC, GenBuffers)                                        \
    X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                  \
    X(PFNGLBINDBUFFERPROC, BindBuffer)                                        \
    X(PFNGLBUFFERDATAPROC, BufferData)                                        \
    X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                                \
    X(PFNGLGENTEXTURESPROC, GenTextures)                                      \
    X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                \
    X(PFNGLBINDTEXTUREPROC, BindTexture)                                      \
    X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                  \
    X(PFNGLTEXSTORAGE2DPROC, TexStorage2D)                                    \
    X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                  \
    X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                              \
    X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                        \
    X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                              \
    X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                    \
    X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                \
    X(PFNGLDRAWBUFFERSPROC, DrawBuffers)                                      \
    X(PFNGLREADBUFFERPROC, ReadBuffer)                                        \
    X(PFNGLREADPIXELSPROC, ReadPixels)                                        \
    X(PFNGLPIXELSTOREIPROC, PixelStorei)                                      \
    X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                              \
    X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                        \
    X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                              \
    X(PFNGLDRAWARRAYSPROC, DrawArrays)                                        \
    X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                      \
    X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)              \
    X(PFNGLCLEARBUFFERFVPROC, ClearBufferfv)                                  \
    X(PFNGLDISPATCHCOMPUTEPROC, DispatchCompute)                              \
    X(PFNGLDISPATCHCOMPUTEINDIRECTPROC, DispatchComputeIndirect)              \
    X(PFNGLTEXBUFFERPROC, TexBuffer)                                          \
    X(PFNGLBINDIMAGETEXTUREPROC, BindImageTexture)                            \
    X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                                  \
    X(PFNGLGETBUFFERSUBDATAPROC, GetBufferSubData)                            \
    X(PFNGLMEMORYBARRIERPROC, MemoryBarrier)                                  \
    X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                        \
    X(PFNGLUNIFORM1IPROC, Uniform1i)                                          \
    X(PFNGLDEBUGMESSAGECALLBACKPROC, DebugMessageCallback)                    \
    X(PFNGLDEBUGMESSAGECONTROLPROC, DebugMessageControl)                      \
    X(PFNGLPROGRAMPARAMETERIPROC, ProgramParameteri)                          \
    X(PFNGLGETPROGRAMBINARYPROC, GetProgramBinary)                            \
    X(PFNGLPROGRAMBINARYPROC, ProgramBinary)

typedef struct as_gl {
#define AS_GL_MEMBER(type, name) type name;
    AS_GL_FUNCS(AS_GL_MEMBER)
#undef AS_GL_MEMBER
} as_gl;

/* Load every function; names the first one missing on failure. */
as_status as__gl_load(as_gl *gl, void *(*get_proc)(const char *));

/* ---- GL contexts: one file per back end (ctx_egl.c, ctx_osmesa.c) ---- */

typedef struct as_ctx as_ctx;
struct as_ctx {
    const char *name;                    /* "egl-device", ...          */
    void *(*get_proc)(const char *name);
    /* Make this context current on the calling thread (nothing to do if
     * it is already); AS_ERR_GL with a message if that fails. */
    as_status (*make_current)(as_ctx *ctx);
    /* Release the context (made current first, so its objects can still
     * be deleted before) and free ctx. */
    void (*destroy)(as_ctx *ctx);
    /* A new context of the same back end sharing ctx's objects (programs,
     * buffers, textures), made current on the calling thread, which may
     * be another thread than ctx's; destroy it on that thread. */
    as_status (*create_shared)(as_ctx *ctx, as_ctx **out);
    /* NULL, or: on the builder's calling thread, before its workers start,
     * make up to n contexts for create_shared; how many were made. */
    int (*prepare_shared)(as_ctx *ctx, int n);
    void *impl;
    int debug;                           /* created with the debug flag */
};

/* The context the back ends last made current on this thread (NULL: none
 * or not known). EGL and OSMesa both bind Mesa's one GL dispatch, and
 * neither sees the other do it, so each back end checks this as well as
 * its own record (gl.c). */
extern _Thread_local as_ctx *as__ctx_current;

/* Each tries to create a GL 4.5 (or 4.3) core context and make it current;
 * on failure the message says what was tried. Several contexts may live
 * in one thread: the renderer calls make_current before each use. */
as_status as__ctx_egl_device(int debug, int allow_software, as_ctx **out);
as_status as__ctx_egl_surfaceless(int debug, as_ctx **out);
as_status as__ctx_osmesa(int debug, as_ctx **out);
/* The application's build contexts of as_renderer_desc (ctx_lent.c): no
 * context itself; prepare_shared has the application make them (at most
 * AS_BUILD_MAX_WORKERS), create_shared binds a free one on the calling
 * thread, destroy has the application destroy them. AS_ERR_ARG for a
 * missing callback. */
as_status as__ctx_lent(const as_renderer_desc *d, as_ctx **out);

/* ---- what the shaders share with the C code ---- */

/* Binding points: the uniform block (0) and the shader storage buffers,
 * in the order of the renderer's buffers (AS_BIND_UNCERTAIN: the ray
 * pass's uncertain pixels, then their re-traced patches; AS_BIND_GMAG: the
 * slots' coefficient sizes for the rounding bound; AS_BIND_HMAG: their
 * column tables, written by pass 1; AS_BIND_HA: the column tables of
 * |g|, pass 1's too, for the rounding bound per coefficient); texture and image
 * units (image and texture units are separate name spaces). */
enum {
    AS_BIND_FRAME, AS_BIND_SLOTS, AS_BIND_G, AS_BIND_H, AS_BIND_HU,
    AS_BIND_TILESLOT, AS_BIND_EDGES, AS_BIND_SAMPLES, AS_BIND_ITERS,
    AS_BIND_UNCERTAIN, AS_BIND_GMAG, AS_BIND_HMAG, AS_BIND_LIVE, AS_BIND_HA,
    AS_NBIND
};
enum { AS_UNIT_COLOR_IMAGE = 0, AS_UNIT_DEPTH_TEX = 1, AS_UNIT_SING_TEX = 2,
       AS_UNIT_COARSE_TEX = 3, AS_UNIT_COLOR_TEX = 4, AS_UNIT_H_TEX = 5,
       AS_UNIT_HU_TEX = 6, AS_UNIT_G_TEX = 7, AS_UNIT_HA_TEX = 8,
       AS_UNIT_DEPTH_IMAGE = 1 };

/* Every value a shader shares with C, under the same name: each becomes a
 * line "#define NAME value" at the top of every shader
 * (as__glsl_shared_defines), so glsl/ has no number of its own for them. */
#define AS_GLSL_SHARED(X)                                                     \
    X(AS_ROOT_BEZIER) X(AS_ROOT_KNOT)                                         \
    X(AS_CLIP_SPHERE) X(AS_CLIP_BOX) X(AS_CLIP_NONE)                          \
    X(AS_SLAB_EMPTY_W0) X(AS_DEPTH_MISS) X(AS_DEPTH_NONFINITE)                \
    X(AS_MAX_LIGHTS)                                                          \
    X(AS_BIND_FRAME) X(AS_BIND_SLOTS) X(AS_BIND_G) X(AS_BIND_H)               \
    X(AS_BIND_HU) X(AS_BIND_TILESLOT) X(AS_BIND_EDGES) X(AS_BIND_SAMPLES)     \
    X(AS_BIND_ITERS) X(AS_BIND_UNCERTAIN) X(AS_BIND_GMAG) X(AS_BIND_HMAG)     \
    X(AS_BIND_LIVE) X(AS_BIND_HA) X(AS_PLAN_MAX_SLABS)                        \
    X(AS_UNIT_COLOR_IMAGE) X(AS_UNIT_DEPTH_TEX) X(AS_UNIT_SING_TEX)           \
    X(AS_UNIT_COARSE_TEX) X(AS_UNIT_COLOR_TEX) X(AS_UNIT_H_TEX)              \
    X(AS_UNIT_HU_TEX) X(AS_UNIT_G_TEX) X(AS_UNIT_HA_TEX) X(AS_UNIT_DEPTH_IMAGE)

/* The AS_GLSL_SHARED lines into buf; the length written (as snprintf). */
int as__glsl_shared_defines(char *buf, size_t size);

/* ---- the program cache: linked programs kept across runs (gl_cache.c) ---- */

/* FNV-1a over n bytes, and over a string with its NUL. */
uint64_t as__hash(uint64_t h, const void *data, size_t n);
uint64_t as__hash_str(uint64_t h, const char *s);

typedef struct as_pcache {
    int enabled;       /* the driver offers binaries and a directory is known */
    uint64_t driver;   /* hash of GL_VENDOR, RENDERER, VERSION, GLSL version */
    char dir[1024];
} as_pcache;

/* Decide where programs are kept (dir, else $ALGSURF_CACHE_DIR, else
 * $XDG_CACHE_HOME/algsurf, else ~/.cache/algsurf), or that they are not
 * ($ALGSURF_NO_CACHE set, `disabled`, or no binary formats). */
void as__pcache_init(as_pcache *c, const as_gl *gl, const char *dir,
                     int disabled);
/* A program from the entry for source hash `src`: 1 if found, intact and
 * accepted by the driver, else 0 (nothing made). */
int as__pcache_load(const as_pcache *c, const as_gl *gl, uint64_t src,
                    GLuint *out);
/* Write the entry for a linked program; failures are silent. */
void as__pcache_store(const as_pcache *c, const as_gl *gl, uint64_t src,
                      GLuint prog);

/* ---- shaders (gl_shader.c) ---- */

/* Build a program from the named files of glsl/ (embedded, or read from
 * glsl_dir; NULL-terminated lists), a vertex+fragment pair or one compute
 * shader, after a "#version 450 core" line and `defines`. The name
 * AS_KERNELS in a list stands for the generated text `kernels`. Compile
 * and link logs name the file and line. With `strict`, a warning is an
 * error. With a cache (may be NULL), an intact entry for the same sources
 * and driver is used instead (*from_cache = 1), and a new build is kept. */
#define AS_KERNELS "kernels.glsl (generated)"
as_status as__gl_program_build(const as_gl *gl, const as_pcache *cache,
                               const char *glsl_dir, const char *defines,
                               const char *kernels, const char *const *vert,
                               const char *const *frag,
                               const char *const *comp, int strict,
                               GLuint *out, int *from_cache);

/* Only the cache: 1 and *out if it has an intact entry for the program
 * as__gl_program_build would make from these arguments, else 0. */
int as__gl_program_load(const as_gl *gl, const as_pcache *cache,
                        const char *glsl_dir, const char *defines,
                        const char *kernels, const char *const *vert,
                        const char *const *frag, const char *const *comp,
                        int strict, GLuint *out);
/* A program's source size in bytes (the embedded texts and `kernels`):
 * what its compile and link cost grows with, to start the big ones
 * first. */
size_t as__gl_program_weight(const char *kernels, const char *const *vert,
                             const char *const *frag,
                             const char *const *comp);

/* ---- a program's first use on the thread that built it (gl_warm.c) ---- */

/* What a warm-up needs of the pass that will use the program: the image
 * size (only whether each side is a power of two counts), whether the
 * tables are read through buffer textures (float), and whether the pass
 * draws (the ray pass) or dispatches. */
typedef struct as_warm {
    int width, height, tables, draw;
} as_warm;

/* Draw or dispatch prog once, running nothing, with the state its pass
 * in renderer.c uses as far as llvmpipe keys its machine code on it, so
 * that the code lands in Mesa's disk shader cache (docs/DESIGN.md, "Cold
 * compiles"); every object and binding it makes is undone. */
void as__gl_warm(const as_gl *gl, GLuint prog, const as_warm *w);
/* The bytes to allocate for a table of n bytes read through a buffer
 * texture: a size llvmpipe keys the same way whatever n is. */
size_t as__gl_table_bytes(size_t n);

/* ---- programs built on worker threads (gl_build.c) ---- */

/* One program to build: the arguments of as__gl_program_build, where the
 * program goes, and what became of it. */
typedef struct as_build_job {
    const char *defines, *kernels;
    const char *const *vert, *const *frag, *const *comp;
    const as_warm *warm; /* non-NULL: warm the built program up (gl_warm.c) */
    GLuint *out;      /* written by whichever thread builds it */
    size_t weight;    /* as__gl_program_weight: the heaviest start first */
    as_status status;
    int from_cache;
    char message[2048]; /* as_error_message() of a failed build */
} as_build_job;

typedef struct as_builder as_builder;

/* A builder for the programs of contexts sharing objects with ctx (NULL:
 * the caller's context, jobs run on the calling thread). Worker threads
 * start at the first job, each with its own shared context: as many as
 * $ALGSURF_BUILD_THREADS says (0: the calling thread builds), else one
 * fewer than the cores unless the load average shows no idle core, at
 * most AS_BUILD_MAX_WORKERS; where a shared context cannot be made, the
 * calling thread builds alone. gl, cache and glsl_dir must outlive the
 * builder. */
#define AS_BUILD_MAX_WORKERS 4
as_status as__builder_create(as_ctx *ctx, const as_gl *gl,
                             const as_pcache *cache, const char *glsl_dir,
                             int strict, as_builder **out);
/* Stop the workers and release their contexts (no jobs may be queued). */
void as__builder_destroy(as_builder *b);
/* Queue jobs[0..n): the workers take them at once, the heaviest first;
 * the caller keeps the array until as__builder_wait. */
void as__builder_start(as_builder *b, as_build_job *jobs, int n);
/* Build on the calling thread (its context current) the lightest jobs,
 * as many as the idle workers will not take; wait for the rest. The
 * first failed job in the array's order comes back with its message. */
as_status as__builder_wait(as_builder *b);
/* How many jobs b's workers have run, failed ones included (tests). */
int as__builder_worker_jobs(const as_builder *b);
/* The same for renderer r's builder. */
int as__renderer_worker_jobs(const as_renderer *r);

/* The degree's Bernstein and contraction kernels in GLSL, unrolled or
 * rolled (gl_kernels.c); malloc'ed, NULL on failure. */
char *as__glsl_kernels(int degree, int rolled);
/* Whether AS_KERNELS_AUTO writes the degree's kernels rolled. */
int as__kernels_rolled(int degree);

/* ---- embedded shaders (generated: build/gen/shaders.c) ---- */

typedef struct as__shader_file {
    const char *name, *text;
} as__shader_file;

extern const as__shader_file as__shader_files[];
extern const int as__shader_nfiles;

#endif /* ALGSURF_GL_INTERNAL_H */
