/*
 * The GL renderer. Per frame:
 *   CPU   fit the frustum, tile the image, fit each tile's depth range,
 *         interpolate each active tile's VFF in double, scale it, upload;
 *   pass 1 (compute)  H[col][j][k] = sum_i g_ijk B_i(u_col) per tile column;
 *   pass 2 (fragment) per pixel: ray polynomial from H, clip, root, shade;
 *   pass 3 (compute)  list the pixels on silhouettes, supersample them.
 * docs/DESIGN.md gives the measurements behind each choice.
 */
#include "gl_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Mirror of the Frame uniform block in glsl/common.glsl (std140: only
 * vec4 and ivec4 members, so no padding) */
typedef struct as_gl_frame {
    float near_c[4][4], far_c[4][4];
    float clip_a[4], clip_b[4];
    float cam_eye[4], cam_right[4], cam_up[4], cam_fwd[4];
    float col_front[4], col_back[4], col_bg[4];
    float light_dir[AS_MAX_LIGHTS][4], light_col[AS_MAX_LIGHTS][4];
    float shading[4];
    int32_t dims[4], grid[4];
} as_gl_frame;

typedef struct program_set {
    int deg, precision, method, full_pixel, rolled, sing;
    int coeff_bound; /* the rounding bound per coefficient (COEFF_BOUND) */
    GLuint coeffs, raycast, edges, aa, blend, patch;
} program_set;

#define MAX_PROGRAMS 12

struct as_renderer {
    as_ctx *ctx;            /* NULL for AS_BACKEND_CURRENT */
    as_ctx *lent;           /* AS_BACKEND_CURRENT: the application's
                               build contexts (ctx_lent.c), or NULL    */
    as_gl gl;
    char *glsl_dir;
    int debug;
    char gl_string[256];
    const char *backend;
    int max_size;
    program_set progs[MAX_PROGRAMS];
    int nprogs;
    GLuint buf[AS_NBIND], vao, fbo, tex_color, tex_depth, tex_sing;
    GLuint tex_h[4];    /* buffer textures over H, HU, G and HA (float) */
    GLint max_texels;   /* GL_MAX_TEXTURE_BUFFER_SIZE                   */
    GLuint fbo_coarse, tex_coarse; /* preconditioning: the coarse depths   */
    int coarse_w, coarse_h;
    GLuint vbo;             /* the ray pass's pixel blocks (live_blocks)   */
    unsigned char *blocks;  /* per pixel block: may the surface be seen    */
    float *points;          /* the marked ones as points, 2 floats each    */
    size_t blocks_cap, points_cap;
    float bg[4];            /* the background the targets are cleared to   */
    int nverts;             /* the ray pass's vertices in vbo              */
    as_singularities sing;  /* the last frame's singularity detection     */
    int fb_w, fb_h;
    as_frustum fr;
    as_plan plan;           /* the CPU side of the frame (plan.c)          */
    as__pool *pool;         /* its threads (pool.c; NULL: this one alone)  */
    int pool_threads;       /* the count it was made for (0: not yet)      */
    uint32_t *retrace;      /* uncertain pixels, then their patches        */
    size_t retrace_cap;
    void *aa_host;          /* silhouette samples traced on the CPU        */
    size_t aa_host_cap;
    size_t scratch_size[AS_NBIND]; /* sizes of the GPU-only buffers        */
    char debug_msg[1024];
    int debug_failed;
    as_pcache pcache;
    as_builder *builder;    /* programs built on worker threads          */
    int warmup;             /* programs used once where they are built   */
    as__plan_ahead *ahead;  /* the first frame's octree, being built     */
};

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* ---- debug output ---- */

static void APIENTRY debug_cb(GLenum source, GLenum type, GLuint id,
                                GLenum severity, GLsizei length,
                                const GLchar *msg, const void *user)
{
    (void)source;
    (void)id;
    (void)length;
    as_renderer *r = (as_renderer *)user;
    if (severity != GL_DEBUG_SEVERITY_HIGH &&
        severity != GL_DEBUG_SEVERITY_MEDIUM && type != GL_DEBUG_TYPE_ERROR)
        return;
    /* Mesa's note that a program built in a worker's context gets its
     * state for this context at first use ("Compiling ... shader
     * variant"): expected, and no fault */
    if (type == GL_DEBUG_TYPE_PERFORMANCE && severity != GL_DEBUG_SEVERITY_HIGH)
        return;
    if (!r->debug_failed)
        snprintf(r->debug_msg, sizeof r->debug_msg, "%s", msg);
    r->debug_failed = 1;
}

static as_status check_gl(as_renderer *r, const char *what)
{
    GLenum e = r->gl.GetError();
    if (e != GL_NO_ERROR)
        return as__fail(AS_ERR_GL, "GL error 0x%04x during %s", e, what);
    if (r->debug_failed) {
        r->debug_failed = 0;
        return as__fail(AS_ERR_GL, "GL debug message during %s: %s", what,
                        r->debug_msg);
    }
    return AS_OK;
}

/* Make the renderer's own context current on this thread (with
 * AS_BACKEND_CURRENT the caller's context is used as it is). */
static as_status make_current(as_renderer *r)
{
    return r->ctx ? r->ctx->make_current(r->ctx) : AS_OK;
}

/* ---- creation ---- */

static as_status open_context(const as_renderer_desc *d, as_ctx **out)
{
    char tried[1536] = "";
    size_t n = 0;
    as_status st = AS_ERR_GL;
    switch (d->backend) {
    case AS_BACKEND_EGL_DEVICE:
        return as__ctx_egl_device(d->debug, 1, out);
    case AS_BACKEND_EGL_SURFACELESS:
        return as__ctx_egl_surfaceless(d->debug, out);
    case AS_BACKEND_OSMESA:
        return as__ctx_osmesa(d->debug, out);
    default:
        break;
    }
    /* AUTO and EGL: a hardware EGL device first, then surfaceless; AUTO
     * then OSMesa. */
    for (int k = 0; k < 3; k++) {
        if (k == 0)
            st = as__ctx_egl_device(d->debug, 0, out);
        else if (k == 1)
            st = as__ctx_egl_surfaceless(d->debug, out);
        else if (d->backend == AS_BACKEND_AUTO)
            st = as__ctx_osmesa(d->debug, out);
        else
            break;
        if (st == AS_OK)
            return AS_OK;
        n += (size_t)snprintf(tried + n, sizeof tried - n, "\n  %s",
                              as_error_message());
        if (n >= sizeof tried)
            n = sizeof tried - 1;
    }
    return as__fail(AS_ERR_GL, "no GL back end could be started; tried:%s",
                    tried);
}

static as_status setup_gl(as_renderer *r)
{
    as_gl *gl = &r->gl;
    const char *ver = (const char *)gl->GetString(GL_VERSION);
    const char *ren = (const char *)gl->GetString(GL_RENDERER);
    snprintf(r->gl_string, sizeof r->gl_string, "%s; %s", ren ? ren : "?",
             ver ? ver : "?");
    GLint major = 0, minor = 0;
    gl->GetIntegerv(GL_MAJOR_VERSION, &major);
    gl->GetIntegerv(GL_MINOR_VERSION, &minor);
    if (major * 10 + minor < 43)
        return as__fail(AS_ERR_GL, "OpenGL %d.%d; 4.3 or later is needed "
                        "(%s)", major, minor, r->gl_string);
    GLint tex = 0, rb = 0, vp[2] = {0, 0};
    gl->GetIntegerv(GL_MAX_TEXTURE_SIZE, &tex);
    gl->GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &rb);
    gl->GetIntegerv(GL_MAX_VIEWPORT_DIMS, vp);
    r->max_size = AS_MIN(AS_MIN(tex, rb), AS_MIN(vp[0], vp[1]));
    r->max_size = AS_MIN(r->max_size, AS_MAX_IMAGE_SIDE);
    if (r->debug) {
        gl->Enable(GL_DEBUG_OUTPUT);
        gl->Enable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
        gl->DebugMessageCallback(debug_cb, r);
        gl->DebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0,
                                NULL, GL_TRUE);
    }
    gl->GenBuffers(AS_NBIND, r->buf);
    gl->GenTextures(4, r->tex_h);
    gl->GetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &r->max_texels);
    gl->GenBuffers(1, &r->vbo);
    gl->GenVertexArrays(1, &r->vao);
    gl->GenFramebuffers(1, &r->fbo);
    gl->GenFramebuffers(1, &r->fbo_coarse);
    gl->BindVertexArray(r->vao);
    gl->BindBuffer(GL_ARRAY_BUFFER, r->vbo);
    gl->VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, NULL);
    gl->EnableVertexAttribArray(0);
    gl->BindVertexArray(0);
    return check_gl(r, "set-up");
}

/* Whether programs are warmed up where they are built (gl_warm.c):
 * $ALGSURF_WARMUP 0 or 1, else on llvmpipe while Mesa's disk shader cache
 * is on, which is when Mesa offers program binaries (docs/FORMAT.md):
 * without it a worker's warm-up compiles code no other context uses. */
static int want_warmup(const as_gl *gl)
{
    const char *env = getenv("ALGSURF_WARMUP");
    if (env && (strcmp(env, "0") == 0 || strcmp(env, "1") == 0))
        return env[0] == '1';
    const char *ren = (const char *)gl->GetString(GL_RENDERER);
    GLint formats = 0;
    gl->GetIntegerv(GL_NUM_PROGRAM_BINARY_FORMATS, &formats);
    return ren && strncmp(ren, "llvmpipe", 8) == 0 && formats > 0;
}

as_status as_renderer_create(const as_renderer_desc *desc, as_renderer **out)
{
    as_renderer_desc d = desc ? *desc : (as_renderer_desc){0};
    *out = NULL;
    as_renderer *r = calloc(1, sizeof *r);
    if (!r)
        return as__fail(AS_ERR_NOMEM, "out of memory");
    r->debug = d.debug;
    if (d.glsl_dir) {
        size_t n = strlen(d.glsl_dir) + 1;
        r->glsl_dir = malloc(n);
        if (!r->glsl_dir) {
            free(r);
            return as__fail(AS_ERR_NOMEM, "out of memory");
        }
        memcpy(r->glsl_dir, d.glsl_dir, n);
    }
    /* the first frame's octree, beside the context's start */
    if (d.first_scene)
        as__plan_ahead_start(d.first_scene,
                             d.first_width ? d.first_width
                                           : d.first_scene->width,
                             d.first_height ? d.first_height
                                            : d.first_scene->height,
                             d.first_threads, &r->ahead);
    as_status st;
    void *(*get_proc)(const char *) = d.get_proc;
    if (d.backend == AS_BACKEND_CURRENT) {
        if (!get_proc) {
            as_renderer_destroy(r);
            return as__fail(AS_ERR_ARG, "AS_BACKEND_CURRENT needs get_proc");
        }
        r->backend = "current";
        if (d.build_context_create &&
            (st = as__ctx_lent(&d, &r->lent)) != AS_OK) {
            as_renderer_destroy(r);
            return st;
        }
    } else if (d.build_context_create) {
        as_renderer_destroy(r);
        return as__fail(AS_ERR_ARG, "build_context_create is for "
                        "AS_BACKEND_CURRENT");
    } else {
        if ((st = open_context(&d, &r->ctx)) != AS_OK) {
            as_renderer_destroy(r);
            return st;
        }
        r->backend = r->ctx->name;
        get_proc = r->ctx->get_proc;
    }
    if ((st = as__gl_load(&r->gl, get_proc)) != AS_OK ||
        (st = setup_gl(r)) != AS_OK) {
        as_renderer_destroy(r);
        return st;
    }
    as__pcache_init(&r->pcache, &r->gl, d.cache_dir, d.no_cache);
    r->warmup = want_warmup(&r->gl);
    if ((st = as__builder_create(r->ctx ? r->ctx : r->lent, &r->gl,
                                 &r->pcache, r->glsl_dir, r->debug,
                                 &r->builder)) != AS_OK) {
        as_renderer_destroy(r);
        return st;
    }
    *out = r;
    return AS_OK;
}

static void free_targets(as_renderer *r)
{
    GLuint tex[3] = {r->tex_color, r->tex_depth, r->tex_sing};
    if (tex[0])
        r->gl.DeleteTextures(3, tex);
    r->tex_color = r->tex_depth = r->tex_sing = 0;
    r->fb_w = r->fb_h = 0;
    if (r->tex_coarse)
        r->gl.DeleteTextures(1, &r->tex_coarse);
    r->tex_coarse = 0;
    r->coarse_w = r->coarse_h = 0;
}

static void delete_programs(as_gl *gl, program_set *p)
{
    GLuint all[6] = {p->coeffs, p->raycast, p->edges, p->aa, p->blend,
                     p->patch};
    for (int i = 0; i < 6; i++)
        if (all[i])
            gl->DeleteProgram(all[i]);
}

void as_renderer_destroy(as_renderer *r)
{
    if (!r)
        return;
    as__plan_ahead_finish(r->ahead, NULL);
    as__builder_destroy(r->builder); /* the workers' contexts first */
    /* The application's build contexts, released by the workers, go
     * before the programs they linked are deleted: the other way round,
     * Mesa 22.3's llvmpipe crashed in the next draw of the share group
     * (tests/test_lend.c draws again after this). */
    if (r->lent)
        r->lent->destroy(r->lent);
    /* The GL objects belong to this renderer's context. */
    if (r->gl.DeleteProgram && make_current(r) == AS_OK) {
        for (int i = 0; i < r->nprogs; i++)
            delete_programs(&r->gl, &r->progs[i]);
        free_targets(r);
        if (r->buf[0])
            r->gl.DeleteBuffers(AS_NBIND, r->buf);
        if (r->tex_h[0])
            r->gl.DeleteTextures(4, r->tex_h);
        if (r->vbo)
            r->gl.DeleteBuffers(1, &r->vbo);
        if (r->vao)
            r->gl.DeleteVertexArrays(1, &r->vao);
        if (r->fbo)
            r->gl.DeleteFramebuffers(1, &r->fbo);
        if (r->fbo_coarse)
            r->gl.DeleteFramebuffers(1, &r->fbo_coarse);
    }
    if (r->ctx)
        r->ctx->destroy(r->ctx);
    free(r->glsl_dir);
    as__plan_free(&r->plan);
    as__pool_destroy(r->pool);
    free(r->retrace);
    free(r->aa_host);
    free(r->blocks);
    free(r->points);
    free(r);
}

const char *as_renderer_backend_name(const as_renderer *r)
{
    return r->backend;
}

const char *as_renderer_gl_string(const as_renderer *r)
{
    return r->gl_string;
}

int as_renderer_max_size(const as_renderer *r)
{
    return r->max_size;
}

const as_frustum *as_renderer_frustum(const as_renderer *r)
{
    return &r->fr;
}

unsigned as_renderer_color_texture(const as_renderer *r)
{
    return r->tex_color;
}

/* ---- programs ---- */

/* The programs of a set, built when a frame first needs them: a frame
 * without antialiasing never compiles the antialiasing programs, and one
 * in double (or float without the double re-trace) never the patch one.
 * With cold shader caches each costs GLSL compilation now and LLVM code
 * generation at its first draw or dispatch, which the warm-up moves to
 * where the program is built (gl_warm.c; docs/DESIGN.md, "Cold
 * compiles"). */
enum {
    PROG_COEFFS, PROG_RAYCAST, PROG_EDGES, PROG_AA, PROG_BLEND, PROG_PATCH,
    NPROGS
};
#define PROG_BIT(i) (1u << (i))

static GLuint *program_slot(program_set *p, int i)
{
    GLuint *slots[NPROGS] = {&p->coeffs, &p->raycast, &p->edges, &p->aa,
                             &p->blend, &p->patch};
    return slots[i];
}

/* The set with this key, a new empty one if there is none. */
static program_set *find_set(as_renderer *r, const program_set *key)
{
    for (int i = 0; i < r->nprogs; i++) {
        program_set *p = &r->progs[i];
        if (p->deg == key->deg && p->precision == key->precision &&
            p->method == key->method && p->full_pixel == key->full_pixel &&
            p->rolled == key->rolled && p->sing == key->sing &&
            p->coeff_bound == key->coeff_bound)
            return p;
    }
    if (r->nprogs == MAX_PROGRAMS) { /* drop the oldest */
        delete_programs(&r->gl, &r->progs[0]);
        memmove(r->progs, r->progs + 1, (MAX_PROGRAMS - 1) * sizeof *r->progs);
        r->nprogs--;
    }
    program_set *p = &r->progs[r->nprogs++];
    *p = *key;
    return p;
}

/* The defines every program of set p starts with: the values shared with
 * C first, then the set's own. */
static void set_defines(const program_set *p, char *defs, size_t size)
{
    int n = as__glsl_shared_defines(defs, size);
    snprintf(defs + n, size - (size_t)n,
             "#define DEG %d\n#define KMAX %d\n#define ROOT_METHOD %d\n"
             "#define FULL_PIXEL %d\n#define SING %d\n"
             "#define SING_BRACKET %d\n#define SING_REFINE %d\n"
             "#define SING_KAPPA %.9g\n#define SING_COLOR vec4(%.3f, %.3f, "
             "%.3f, 1.0)\n#define COEFF_BOUND %d\n%s",
             p->deg, AS_MIN(4 * p->deg + 24, 96), p->method, p->full_pixel,
             p->sing, AS_SING_BRACKET, AS_SING_REFINE, AS_SING_KAPPA,
             AS_SING_COLOR_R, AS_SING_COLOR_G, AS_SING_COLOR_B,
             p->coeff_bound,
             p->precision == AS_PRECISION_DOUBLE
                 ? "#define REAL double\n#define REAL_IS_DOUBLE 1\n"
                 : "#define REAL float\n");
}

/* The programs of a frame being built: started before the frame's plan,
 * on worker threads (gl_build.c), and joined after it. */
typedef struct program_build {
    program_set *set;
    char *kern;                    /* the degree's kernels (generated)  */
    char defs[NPROGS][1600];       /* each job's defines                */
    as_build_job jobs[NPROGS];
    as_warm warm[2];               /* the passes' state: dispatch, draw */
    int njobs, loaded;             /* queued; taken from the cache here */
    double t_ms;                   /* this thread's time on programs    */
} program_build;

/* Look up (or add) the set for key and start building the programs of
 * `need` that it lacks: those the program cache has are loaded here, the
 * rest queued on the builder. programs_finish must follow, also when
 * this fails. */
static as_status programs_start(as_renderer *r, const program_set *key,
                                unsigned need, program_build *b)
{
    static const char *const comp[] = {"common.glsl", AS_KERNELS,
                                       "coeffs.comp.glsl", 0};
    static const char *const vert[] = {"blocks.vert.glsl", 0};
    static const char *const cast[] = {"common.glsl", AS_KERNELS,
                                       "roots.glsl",  "shade.glsl",
                                       "trace.glsl",  "raycast.frag.glsl", 0};
    static const char *const edges[] = {"common.glsl", "silhouette.glsl",
                                        "edges.comp.glsl", 0};
    static const char *const aa[] = {"common.glsl", AS_KERNELS, "roots.glsl",
                                     "shade.glsl", "trace.glsl",
                                     "silhouette.glsl", "aa.comp.glsl", 0};
    static const char *const blend[] = {"common.glsl", "silhouette.glsl",
                                        "blend.comp.glsl", 0};
    static const char *const patch[] = {"common.glsl", "patch.comp.glsl", 0};
    /* Each program: the set's defines, then the buffers it writes (the
     * rest are read-only). */
    static const struct {
        const char *extra;
        const char *const *vert, *const *frag, *const *comp;
    } build[NPROGS] = {{"#define H_ACCESS\n", NULL, NULL, comp},
                       {"", vert, cast, NULL},
                       {"#define EDGES_ACCESS\n", NULL, NULL, edges},
                       {"#define SAMPLES_ACCESS\n", NULL, NULL, aa},
                       {"", NULL, NULL, blend},
                       {"", NULL, NULL, patch}};
    double t0 = now_ms();
    int nomem = 0;
    b->kern = NULL;
    b->njobs = b->loaded = 0;
    program_set *p = b->set = find_set(r, key);
    for (int d = 0; d < 2; d++)
        b->warm[d] = (as_warm){r->fr.width, r->fr.height,
                               p->precision != AS_PRECISION_DOUBLE, d};
    char defs[1536];
    set_defines(p, defs, sizeof defs);
    for (int i = 0; i < NPROGS; i++) {
        GLuint *slot = program_slot(p, i);
        if (!(need & PROG_BIT(i)) || *slot)
            continue;
        if (!b->kern && !(b->kern = as__glsl_kernels(p->deg, p->rolled))) {
            nomem = 1;
            break;
        }
        snprintf(b->defs[i], sizeof b->defs[i], "%s%s", defs, build[i].extra);
        if (as__gl_program_load(&r->gl, &r->pcache, r->glsl_dir, b->defs[i],
                                b->kern, build[i].vert, build[i].frag,
                                build[i].comp, r->debug, slot)) {
            b->loaded++;
            continue;
        }
        b->jobs[b->njobs++] = (as_build_job){
            .defines = b->defs[i], .kernels = b->kern,
            .vert = build[i].vert, .frag = build[i].frag,
            .comp = build[i].comp, .out = slot,
            .warm = r->warmup ? &b->warm[i == PROG_RAYCAST] : NULL,
            .weight = as__gl_program_weight(b->kern, build[i].vert,
                                            build[i].frag, build[i].comp)};
    }
    as__builder_start(r->builder, b->jobs, b->njobs);
    b->t_ms = now_ms() - t0;
    return nomem ? as__fail(AS_ERR_NOMEM, "out of memory") : AS_OK;
}

/* Wait for the programs programs_start began (building those no worker
 * took on this thread) and count them in stats. */
static as_status programs_finish(as_renderer *r, program_build *b,
                                 as_render_stats *stats)
{
    double t0 = now_ms();
    as_status st = as__builder_wait(r->builder);
    free(b->kern);
    b->kern = NULL;
    stats->programs_loaded += b->loaded;
    for (int i = 0; i < b->njobs; i++)
        stats->programs_built += b->jobs[i].status == AS_OK;
    /* zero when every program was there already: the viewer adapts its
     * moving resolution only on frames that compiled nothing */
    if (b->loaded + b->njobs > 0 || st != AS_OK)
        stats->t_compile_ms = b->t_ms + now_ms() - t0;
    if (st != AS_OK) /* the programs built are kept, the rest retried */
        return st;
    return check_gl(r, "shader compilation");
}

int as__renderer_worker_jobs(const as_renderer *r)
{
    return as__builder_worker_jobs(r->builder);
}

/* ---- per-frame data ---- */

static void set4(float *d, double a, double b, double c, double e)
{
    d[0] = (float)a;
    d[1] = (float)b;
    d[2] = (float)c;
    d[3] = (float)e;
}

static void fill_frame(const as_frustum *fr, const as_clip *clip,
                       const as_style *st, const as_plan *fd,
                       as_gl_frame *f)
{
    memset(f, 0, sizeof *f);
    for (int c = 0; c < 4; c++) {
        set4(f->near_c[c], fr->near[c][0], fr->near[c][1], fr->near[c][2], 1);
        set4(f->far_c[c], fr->far[c][0], fr->far[c][1], fr->far[c][2], 1);
    }
    if (clip->kind == AS_CLIP_BOX) {
        set4(f->clip_a, clip->lo[0], clip->lo[1], clip->lo[2], 0);
        set4(f->clip_b, clip->hi[0], clip->hi[1], clip->hi[2], clip->kind);
    } else {
        set4(f->clip_a, clip->center[0], clip->center[1], clip->center[2],
             clip->radius);
        f->clip_b[3] = (float)clip->kind;
    }
    set4(f->cam_eye, fr->eye[0], fr->eye[1], fr->eye[2], fr->orthographic);
    set4(f->cam_right, fr->right[0], fr->right[1], fr->right[2], 0);
    set4(f->cam_up, fr->up[0], fr->up[1], fr->up[2], 0);
    set4(f->cam_fwd, fr->forward[0], fr->forward[1], fr->forward[2], 0);
    set4(f->col_front, st->front[0], st->front[1], st->front[2], 1);
    set4(f->col_back, st->back[0], st->back[1], st->back[2], 1);
    memcpy(f->col_bg, st->background, sizeof f->col_bg);
    for (int l = 0; l < st->nlights; l++) {
        double L[3];
        as__light_world(fr, st->light[l].dir, L);
        set4(f->light_dir[l], L[0], L[1], L[2], 0);
        set4(f->light_col[l], st->light[l].color[0], st->light[l].color[1],
             st->light[l].color[2], 0);
    }
    set4(f->shading, st->ambient, st->specular, st->shininess, st->nlights);
    f->dims[0] = fr->width;
    f->dims[1] = fr->height;
    f->dims[2] = fd->tw;
    f->dims[3] = fd->th;
    f->grid[0] = fd->tx;
    f->grid[1] = fd->ty;
    f->grid[2] = fd->nslots;
    f->grid[3] = fd->slabs;
}

static as_status ensure_targets(as_renderer *r, int w, int h)
{
    if (r->fb_w == w && r->fb_h == h)
        return AS_OK;
    as_gl *gl = &r->gl;
    free_targets(r);
    GLuint tex[3];
    gl->GenTextures(3, tex);
    GLenum fmt[3] = {GL_RGBA8, GL_R32F, GL_R32F};
    for (int i = 0; i < 3; i++) {
        gl->BindTexture(GL_TEXTURE_2D, tex[i]);
        gl->TexStorage2D(GL_TEXTURE_2D, 1, fmt[i], w, h);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    }
    gl->BindTexture(GL_TEXTURE_2D, 0);
    r->tex_color = tex[0];
    r->tex_depth = tex[1];
    r->tex_sing = tex[2]; /* the singularity measure */
    gl->BindFramebuffer(GL_FRAMEBUFFER, r->fbo);
    gl->FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0,
                             GL_TEXTURE_2D, r->tex_color, 0);
    gl->FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1,
                             GL_TEXTURE_2D, r->tex_depth, 0);
    gl->FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT2,
                             GL_TEXTURE_2D, r->tex_sing, 0);
    GLenum bufs[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1,
                      GL_COLOR_ATTACHMENT2};
    gl->DrawBuffers(3, bufs);
    GLenum status = gl->CheckFramebufferStatus(GL_FRAMEBUFFER);
    gl->BindFramebuffer(GL_FRAMEBUFFER, 0);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
        free_targets(r);
        return as__fail(AS_ERR_GL, "%dx%d framebuffer incomplete (0x%x)", w,
                        h, status);
    }
    r->fb_w = w;
    r->fb_h = h;
    return check_gl(r, "framebuffer set-up");
}

/* Side of the ray pass's pixel blocks. */
#define PIXEL_BLOCK 8

/* Blocks of side `side` that cover n pixels. */
static int nblocks(int n, int side)
{
    return (n + side - 1) / side;
}

/* Block (i, j) of a grid of bx x by as a point at its centre, in
 * normalised device coordinates of a viewport of the grid's size, into
 * v[2]. */
static void block_point(float *v, int i, int j, int bx, int by)
{
    v[0] = (2.0f * i + 1) / bx - 1;
    v[1] = (2.0f * j + 1) / by - 1;
}

/* Draw n blocks of side `side` of vao's points (block_point) over a
 * viewport of bx x by blocks from the origin. A point is one primitive
 * that covers its block exactly: two triangles per rectangle made llvmpipe
 * shade the 4x4 pixel groups along their shared edge twice, once for each
 * (docs/DESIGN.md, "The ray pass on llvmpipe"). */
static void draw_blocks(as_renderer *r, GLuint vao, int n, int side, int bx,
                        int by)
{
    as_gl *gl = &r->gl;
    gl->Viewport(0, 0, bx * side, by * side);
    gl->PointSize((float)side);
    gl->BindVertexArray(vao);
    gl->DrawArrays(GL_POINTS, 0, n);
}

/* Preconditioning: every PRECOND_STRIDE-th pixel each way is traced
 * first, into one R32F target of depths (the ray pass's output 1). */
#define PRECOND_STRIDE 4

static as_status ensure_coarse(as_renderer *r)
{
    int w = (r->fr.width - 1) / PRECOND_STRIDE + 1,
        h = (r->fr.height - 1) / PRECOND_STRIDE + 1;
    if (r->coarse_w == w && r->coarse_h == h)
        return AS_OK;
    as_gl *gl = &r->gl;
    if (r->tex_coarse)
        gl->DeleteTextures(1, &r->tex_coarse);
    gl->GenTextures(1, &r->tex_coarse);
    gl->BindTexture(GL_TEXTURE_2D, r->tex_coarse);
    gl->TexStorage2D(GL_TEXTURE_2D, 1, GL_R32F, w, h);
    gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->BindFramebuffer(GL_FRAMEBUFFER, r->fbo_coarse);
    gl->FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1,
                             GL_TEXTURE_2D, r->tex_coarse, 0);
    GLenum bufs[2] = {GL_NONE, GL_COLOR_ATTACHMENT1}; /* colour dropped */
    gl->DrawBuffers(2, bufs);
    GLenum status = gl->CheckFramebufferStatus(GL_FRAMEBUFFER);
    gl->BindFramebuffer(GL_FRAMEBUFFER, 0);
    if (status != GL_FRAMEBUFFER_COMPLETE)
        return as__fail(AS_ERR_GL, "%dx%d coarse target incomplete (0x%x)",
                        w, h, status);
    r->coarse_w = w;
    r->coarse_h = h;
    return check_gl(r, "coarse target set-up");
}

/* The coarse pass of preconditioning: the ray pass at every
 * PRECOND_STRIDE-th pixel, its depths kept for the full pass (bound to
 * AS_UNIT_COARSE_TEX). Its iterations count with the full pass's. */
static void coarse_pass(as_renderer *r, int profile)
{
    as_gl *gl = &r->gl;
    gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_COARSE_TEX);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->BindFramebuffer(GL_FRAMEBUFFER, r->fbo_coarse);
    gl->Viewport(0, 0, r->coarse_w, r->coarse_h);
    gl->Uniform1i(0, profile);
    gl->Uniform1i(1, 0);
    gl->Uniform1i(3, PRECOND_STRIDE);
    gl->Uniform1i(4, 0);
    /* the ray pass's blocks, scaled with the viewport; elsewhere misses */
    static const float miss[4] = {AS_DEPTH_MISS, 0, 0, 0};
    gl->ClearBufferfv(GL_COLOR, 1, miss);
    draw_blocks(r, r->vao, r->nverts, PIXEL_BLOCK / PRECOND_STRIDE,
                nblocks(r->fr.width, PIXEL_BLOCK),
                nblocks(r->fr.height, PIXEL_BLOCK));
    gl->BindTexture(GL_TEXTURE_2D, r->tex_coarse);
    gl->ActiveTexture(GL_TEXTURE0);
    gl->Viewport(0, 0, r->fr.width, r->fr.height);
    gl->BindFramebuffer(GL_FRAMEBUFFER, r->fbo);
    gl->Uniform1i(3, 0);
    gl->Uniform1i(4, PRECOND_STRIDE);
}

/* A buffer only the GPU writes: (re)allocated when it must grow. */
static void scratch(as_renderer *r, int b, size_t size)
{
    if (size <= r->scratch_size[b])
        return;
    r->gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[b]);
    r->gl.BufferData(GL_SHADER_STORAGE_BUFFER, (GLsizeiptr)size, NULL,
                     GL_DYNAMIC_COPY);
    r->scratch_size[b] = size;
}

/* New contents for a buffer the CPU fills (never empty: GL refuses
 * binding a zero-sized buffer). */
static void upload_alloc(as_gl *gl, GLenum target, GLuint buf,
                         const void *data, size_t size, size_t alloc)
{
    gl->BindBuffer(target, buf);
    gl->BufferData(target, (GLsizeiptr)alloc, NULL, GL_STREAM_DRAW);
    if (size > 0)
        gl->BufferSubData(target, 0, (GLsizeiptr)size, data);
}

static void upload(as_gl *gl, GLenum target, GLuint buf, const void *data,
                   size_t size)
{
    upload_alloc(gl, target, buf, data, size, AS_MAX(size, 16));
}

/* A table the later passes read through a buffer texture (G, H, HU, HA): its
 * storage sized so that llvmpipe compiles the same variants whatever the
 * plan's sizes, the ones the warm-up made (as__gl_table_bytes). */
static void upload_table(as_gl *gl, GLuint buf, const void *data,
                         size_t size)
{
    upload_alloc(gl, GL_SHADER_STORAGE_BUFFER, buf, data, size,
                 as__gl_table_bytes(size));
}


/* With profiling, wait for the GPU and time the pass that just ended. */
static void pass_done(as_renderer *r, int profile, double *t, double *out)
{
    if (!profile)
        return;
    r->gl.Finish();
    double now = now_ms();
    *out = now - *t;
    *t = now;
}

static void dispatch_2d(as_gl *gl, size_t total)
{
    size_t groups = (total + 63) / 64;
    GLuint gx = (GLuint)AS_MIN(groups, 65535);
    gl->DispatchCompute(gx, (GLuint)((groups + gx - 1) / gx), 1);
}

/* Pass 3b: the ns samples of the listed pixels, slab by slab. Slab 0
 * traces them all; each later slab only the samples its predecessor
 * appended to that slab's list (missed so far, and the ray goes on into a
 * later slab), by an indirect dispatch sized on the GPU: llvmpipe runs the
 * whole shader for every invocation launched, even those that would return
 * at once (docs/DESIGN.md, "Silhouette antialiasing"). */
static void trace_samples(as_renderer *r, const program_set *p, int slabs,
                          size_t ns)
{
    as_gl *gl = &r->gl;
    GLuint head[AS_PLAN_MAX_SLABS][4];
    for (int k = 0; k < AS_PLAN_MAX_SLABS; k++) {
        head[k][0] = head[k][3] = 0; /* work groups, samples listed */
        head[k][1] = head[k][2] = 1;
    }
    scratch(r, AS_BIND_SAMPLES, ns * 4 * sizeof(float));
    scratch(r, AS_BIND_LIVE, sizeof head + 2 * ns * sizeof(GLuint));
    gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_LIVE]);
    gl->BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof head, head);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_SAMPLES,
                       r->buf[AS_BIND_SAMPLES]);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_LIVE,
                       r->buf[AS_BIND_LIVE]);
    gl->BindBuffer(GL_DISPATCH_INDIRECT_BUFFER, r->buf[AS_BIND_LIVE]);
    gl->UseProgram(p->aa);
    gl->Uniform1i(1, (GLint)ns);
    for (int k = 0; k < slabs; k++) {
        gl->Uniform1i(0, k);
        /* a list too long for one row of work groups: all ns again */
        if (k == 0 || ns > (size_t)65535 * 64)
            dispatch_2d(gl, ns);
        else
            gl->DispatchComputeIndirect((GLintptr)(k * sizeof head[0]));
        gl->MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT |
                          GL_COMMAND_BARRIER_BIT);
    }
    gl->BindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
}

/* Pass 3: count the flagged pixels and list the silhouette ones; with
 * antialiasing supersample them, slab by slab, and blend the samples over
 * the colour image. Returns the counts (listed, flagged). */
/* The silhouette samples' column tables (pass 1 with sample_cols: two
 * columns a pixel column, cols invocations for the pixels' own), made
 * only once some pixel is listed for antialiasing. */
static void sample_columns(as_gl *gl, const program_set *p, size_t cols)
{
    gl->UseProgram(p->coeffs);
    gl->Uniform1i(2, 1);
    dispatch_2d(gl, 2 * cols);
    gl->Uniform1i(2, 0);
    gl->MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT |
                      GL_TEXTURE_FETCH_BARRIER_BIT);
}

/* What listing and tracing uncertain pixels again needs besides the
 * plan. */
typedef struct retrace_in {
    const as_equation *eq;
    const as_clip *clip;
    const as_style *style;
    int retrace; /* trace the listed ones again (see retraces)    */
} retrace_in;

/* From this degree the silhouette samples are traced from f on the CPU,
 * in double and checked (as the CPU ray caster's samples in doubt are),
 * not by aa.comp.glsl: a sample's ray there gets no uncertain test, and
 * from degree 24 its answers were visibly wrong. Against the supersampled
 * reference (--backend cpu at twice the size without antialiasing,
 * box-averaged), mean error per channel at 128^2 through the GPU pass:
 * Chmutov 16 0.18, Chmutov 20 0.17, Chmutov 24 4.4, T_28 12.6, T_32 23.1
 * (without antialiasing 5.7-7.1), and on the CPU 0.22 at Chmutov 24. The
 * antialiasing program is then not built at all (docs/DESIGN.md,
 * "Silhouette antialiasing"). */
#define AA_CPU_DEGREE 21

static int aa_samples_on_cpu(int deg)
{
    return deg >= AA_CPU_DEGREE;
}

/* The silhouette samples of the np listed pixels traced from f on the
 * CPU (as__retrace_samples) instead of on the GPU, and uploaded for the
 * blend: the listed pixels, colour and depth read back, the samples
 * written. */
static as_status samples_on_cpu(as_renderer *r, const as_plan *pl,
                                const retrace_in *in, size_t np)
{
    as_gl *gl = &r->gl;
    int W = r->fr.width, H = r->fr.height;
    size_t n = (size_t)W * H, list = np * sizeof(uint32_t);
    size_t rgba = 4 * n, depth = n * sizeof(float);
    size_t samples = 16 * np * sizeof(float);
    if (!as__grow(&r->aa_host, &r->aa_host_cap,
                  list + rgba + depth + samples))
        return as__fail(AS_ERR_NOMEM, "out of memory for %zu samples",
                        4 * np);
    char *at = r->aa_host;
    as__sample_list l = {.pixels = (uint32_t *)at, .npixels = np,
                         .rgba = (uint8_t *)(at + list),
                         .depth = (float *)(at + list + rgba), .width = W,
                         .samples = (float *)(at + list + rgba + depth)};
    gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_EDGES]);
    gl->GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 16, (GLsizeiptr)list,
                         (void *)l.pixels);
    gl->PixelStorei(GL_PACK_ALIGNMENT, 1);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, r->fbo);
    gl->ReadBuffer(GL_COLOR_ATTACHMENT0);
    gl->ReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, (void *)l.rgba);
    gl->ReadBuffer(GL_COLOR_ATTACHMENT1);
    gl->ReadPixels(0, 0, W, H, GL_RED, GL_FLOAT, (void *)l.depth);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    as_status st = as__retrace_samples(pl, in->eq, &r->fr, in->clip,
                                       in->style, r->pool, &l);
    if (st != AS_OK)
        return st;
    scratch(r, AS_BIND_SAMPLES, samples);
    gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_SAMPLES]);
    gl->BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)samples,
                      l.samples);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_SAMPLES,
                       r->buf[AS_BIND_SAMPLES]);
    return AS_OK;
}

static as_status finish_pixels(as_renderer *r, const program_set *p,
                               const as_plan *pl, const retrace_in *in,
                               int aa, GLuint counts[3])
{
    as_gl *gl = &r->gl;
    static const GLuint zero[4];
    gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_EDGES]);
    gl->BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof zero, zero);
    gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_SING_TEX);
    gl->BindTexture(GL_TEXTURE_2D, r->tex_sing);
    gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_COLOR_TEX);
    gl->BindTexture(GL_TEXTURE_2D, r->tex_color);
    gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_DEPTH_TEX);
    gl->BindTexture(GL_TEXTURE_2D, r->tex_depth);
    gl->UseProgram(p->edges);
    gl->Uniform1i(0, aa);
    gl->DispatchCompute((GLuint)(r->fr.width + 7) / 8,
                        (GLuint)(r->fr.height + 7) / 8, 1);
    gl->MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT |
                      GL_BUFFER_UPDATE_BARRIER_BIT);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_COLOR_TEX);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->ActiveTexture(GL_TEXTURE0);
    gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_EDGES]);
    gl->GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, 3 * sizeof(GLuint),
                         counts);
    if (!aa || counts[0] == 0)
        return AS_OK;
    if (aa_samples_on_cpu(p->deg)) {
        as_status st = samples_on_cpu(r, pl, in, counts[0]);
        if (st != AS_OK)
            return st;
    } else {
        sample_columns(gl, p, (size_t)pl->nslots * pl->tw *
                                  (as__plan_row_len(pl->deg) / 4));
        trace_samples(r, p, pl->slabs, (size_t)counts[0] * 4);
    }
    gl->BindImageTexture(AS_UNIT_COLOR_IMAGE, r->tex_color, 0, GL_FALSE, 0, GL_WRITE_ONLY,
                         GL_RGBA8);
    gl->UseProgram(p->blend);
    dispatch_2d(gl, counts[0]);
    gl->MemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT |
                      GL_TEXTURE_FETCH_BARRIER_BIT |
                      GL_FRAMEBUFFER_BARRIER_BIT);
    return AS_OK;
}

/* The pixels the ray pass listed as uncertain, traced again in double
 * on the CPU and drawn over the colour and depth images. */
static as_status retrace_uncertain(as_renderer *r, const program_set *p,
                                   const as_plan *pl, const retrace_in *in,
                                   as_render_stats *stats)
{
    as_gl *gl = &r->gl;
    const GLenum ssbo = GL_SHADER_STORAGE_BUFFER;
    GLuint count = 0;
    gl->MemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    gl->BindBuffer(ssbo, r->buf[AS_BIND_UNCERTAIN]);
    gl->GetBufferSubData(ssbo, 0, sizeof count, &count);
    stats->uncertain_pixels = (int)count;
    if (count == 0 || !in->retrace)
        return AS_OK;
    if (!as__grow((void **)&r->retrace, &r->retrace_cap,
                  (size_t)count * 5 * sizeof(uint32_t)))
        return as__fail(AS_ERR_NOMEM, "out of memory for %u pixels", count);
    uint32_t *list = r->retrace, *patches = list + count;
    gl->GetBufferSubData(ssbo, 16, (GLsizeiptr)count * sizeof *list, list);
    double t0 = now_ms();
    size_t balled = 0;
    as_status st = as__retrace_pixels(pl, in->eq, &r->fr, in->clip,
                                      in->style, r->pool, count, list,
                                      patches, &balled);
    stats->ball_pixels = (int)balled;
    stats->t_retrace_ms = now_ms() - t0;
    if (st != AS_OK)
        return st;
    stats->retraced_pixels = (int)count;
    upload(gl, ssbo, r->buf[AS_BIND_UNCERTAIN], patches,
           (size_t)count * 4 * sizeof *patches);
    r->scratch_size[AS_BIND_UNCERTAIN] = 0; /* reallocated next frame */
    gl->BindBufferBase(ssbo, AS_BIND_UNCERTAIN, r->buf[AS_BIND_UNCERTAIN]);
    gl->BindImageTexture(AS_UNIT_COLOR_IMAGE, r->tex_color, 0, GL_FALSE, 0,
                         GL_WRITE_ONLY, GL_RGBA8);
    gl->BindImageTexture(AS_UNIT_DEPTH_IMAGE, r->tex_depth, 0, GL_FALSE, 0,
                         GL_WRITE_ONLY, GL_R32F);
    gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_SING_TEX); /* marks kept */
    gl->BindTexture(GL_TEXTURE_2D, r->tex_sing);
    gl->UseProgram(p->patch);
    gl->Uniform1i(0, (GLint)count);
    dispatch_2d(gl, count);
    gl->BindTexture(GL_TEXTURE_2D, 0);
    gl->ActiveTexture(GL_TEXTURE0);
    gl->MemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT |
                      GL_TEXTURE_FETCH_BARRIER_BIT |
                      GL_SHADER_IMAGE_ACCESS_BARRIER_BIT |
                      GL_FRAMEBUFFER_BARRIER_BIT);
    return check_gl(r, "tracing uncertain pixels again");
}

/* The ray pass's points into r->vbo: one per marked block (block_point).
 * o: the frame's octree, NULL for none; pl: the frame's plan. Returns the
 * vertex count (0 on running out of memory: *st). */
static int live_blocks(as_renderer *r, const as_plan *pl,
                       const as_octree *o, as_status *st)
{
    int w = r->fr.width, h = r->fr.height;
    int bx = nblocks(w, PIXEL_BLOCK), by = nblocks(h, PIXEL_BLOCK);
    size_t nb = (size_t)bx * by;
    *st = AS_OK;
    if (!as__grow((void **)&r->blocks, &r->blocks_cap, nb) ||
        !as__grow((void **)&r->points, &r->points_cap,
                  nb * 2 * sizeof *r->points)) {
        *st = as__fail(AS_ERR_NOMEM, "out of memory for %zu pixel blocks",
                       nb);
        return 0;
    }
    as__plan_blocks(pl, o, PIXEL_BLOCK, bx, by, r->blocks, NULL);
    int nv = 0;
    for (int j = 0; j < by; j++)
        for (int i = 0; i < bx; i++)
            if (r->blocks[(size_t)j * bx + i])
                block_point(r->points + 2 * nv++, i, j, bx, by);
    upload(&r->gl, GL_ARRAY_BUFFER, r->vbo, r->points,
           (size_t)nv * 2 * sizeof *r->points);
    return nv;
}

/* Bind (or unbind) the buffer textures over H, HU, G and HA on their
 * units. */
static void bind_tables(as_renderer *r, int on)
{
    static const int units[4] = {AS_UNIT_H_TEX, AS_UNIT_HU_TEX,
                                 AS_UNIT_G_TEX, AS_UNIT_HA_TEX};
    for (int i = 0; i < 4; i++) {
        r->gl.ActiveTexture(GL_TEXTURE0 + (GLenum)units[i]);
        r->gl.BindTexture(GL_TEXTURE_BUFFER, on ? r->tex_h[i] : 0);
    }
    r->gl.ActiveTexture(GL_TEXTURE0);
}

static as_status run_passes(as_renderer *r, const program_set *p,
                            const as_plan *fd, const retrace_in *rin,
                            int aa, int precond, as_render_stats *stats,
                            int profile)
{
    as_gl *gl = &r->gl;
    double t = now_ms();
    gl->BindBufferBase(GL_UNIFORM_BUFFER, AS_BIND_FRAME,
                       r->buf[AS_BIND_FRAME]);
    for (int b = AS_BIND_FRAME + 1; b < AS_BIND_SAMPLES; b++)
        gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, (GLuint)b, r->buf[b]);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_GMAG, r->buf[AS_BIND_GMAG]);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_HMAG, r->buf[AS_BIND_HMAG]);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_HA, r->buf[AS_BIND_HA]);
    bind_tables(r, 1);
    if (fd->nslots > 0) { /* column tables (CPU ones uploaded: sizes only) */
        gl->UseProgram(p->coeffs);
        gl->Uniform1i(0, fd->coeffs == AS_COEFFS_COLUMNS_CPU);
        gl->Uniform1i(1, p->coeff_bound); /* the HA tables */
        gl->Uniform1i(2, 0);
        dispatch_2d(gl, (size_t)fd->nslots * fd->tw *
                            (as__plan_row_len(fd->deg) / 4));
        /* later passes read the tables as buffer textures */
        gl->MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT |
                          GL_TEXTURE_FETCH_BARRIER_BIT);
    }
    pass_done(r, profile, &t, &stats->t_pass_ms[0]);
    gl->BindVertexArray(r->vao);
    gl->Viewport(0, 0, r->fr.width, r->fr.height);
    gl->BindFramebuffer(GL_FRAMEBUFFER, r->fbo);
    static const GLuint zeros[4];
    scratch(r, AS_BIND_UNCERTAIN, 16 + 4 * (size_t)r->fr.width * r->fr.height);
    gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_UNCERTAIN]);
    gl->BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof zeros, zeros);
    gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_UNCERTAIN,
                       r->buf[AS_BIND_UNCERTAIN]);
    gl->UseProgram(p->raycast);
    static const GLuint zero = 0;
    if (profile) { /* count the root finder's iterations */
        scratch(r, AS_BIND_ITERS, sizeof zero);
        gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_ITERS]);
        gl->BufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof zero, &zero);
        gl->BindBufferBase(GL_SHADER_STORAGE_BUFFER, AS_BIND_ITERS,
                           r->buf[AS_BIND_ITERS]);
    }
    gl->Uniform1i(3, 0);
    gl->Uniform1i(4, 0);
    if (precond)
        coarse_pass(r, profile);
    gl->Uniform1i(0, profile);
    gl->Uniform1i(1, 1); /* list the uncertain pixels */
    /* pixels outside the drawn blocks are misses */
    static const float miss[4] = {AS_DEPTH_MISS, 0, 0, 0}, far[4] = {3.0e38f};
    gl->ClearBufferfv(GL_COLOR, 0, r->bg);
    gl->ClearBufferfv(GL_COLOR, 1, miss);
    gl->ClearBufferfv(GL_COLOR, 2, far);
    draw_blocks(r, r->vao, r->nverts, PIXEL_BLOCK,
                nblocks(r->fr.width, PIXEL_BLOCK),
                nblocks(r->fr.height, PIXEL_BLOCK));
    gl->Viewport(0, 0, r->fr.width, r->fr.height);
    gl->BindFramebuffer(GL_FRAMEBUFFER, 0);
    if (precond) {
        gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_COARSE_TEX);
        gl->BindTexture(GL_TEXTURE_2D, 0);
        gl->ActiveTexture(GL_TEXTURE0);
    }
    pass_done(r, profile, &t, &stats->t_pass_ms[1]);
    if (profile) {
        GLuint total = 0;
        gl->MemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
        gl->BindBuffer(GL_SHADER_STORAGE_BUFFER, r->buf[AS_BIND_ITERS]);
        gl->GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof total,
                             &total);
        stats->iterations_per_pixel =
            (double)total / ((double)r->fr.width * r->fr.height);
    }
    as_status st;
    if (fd->nslots > 0 &&
        (st = retrace_uncertain(r, p, fd, rin, stats)) != AS_OK)
        return st;
    if (profile)
        t = now_ms();
    if (fd->nslots > 0) {
        GLuint counts[3] = {0, 0, 0};
        if ((st = finish_pixels(r, p, fd, rin, aa, counts)) != AS_OK)
            return st;
        stats->aa_pixels = aa ? (int)counts[0] : 0;
        if (aa && aa_samples_on_cpu(p->deg))
            stats->aa_retraced = 4 * (int)counts[0];
        stats->nonfinite_pixels = (int)counts[1];
        stats->singular_pixels = p->sing ? (int)counts[2] : 0;
        gl->ActiveTexture(GL_TEXTURE0 + AS_UNIT_SING_TEX); /* for pass 3 */
        gl->BindTexture(GL_TEXTURE_2D, 0);
        gl->ActiveTexture(GL_TEXTURE0);
        pass_done(r, profile, &t, &stats->t_pass_ms[2]);
    }
    bind_tables(r, 0);
    gl->UseProgram(0);
    gl->Finish();
    return check_gl(r, "drawing");
}

/* Point the buffer textures that the passes read G, H and HU through (in
 * float; glsl/common.glsl) at their buffers, whose storage may have been
 * made anew for this frame. */
static as_status attach_tables(as_renderer *r, const as_plan *pl,
                               size_t hsize)
{
    size_t gsize = pl->g_bytes;
    if (hsize == 0 || pl->precision == AS_PRECISION_DOUBLE)
        return AS_OK; /* double reads the buffers themselves */
    if (as__gl_table_bytes(AS_MAX(hsize, gsize)) / 16 >
        (size_t)r->max_texels)
        return as__fail(AS_ERR_LIMIT, "coefficient tables of %zu MiB exceed "
                        "this GL's buffer texture limit of %d texels (use "
                        "fewer tiles or slabs, or a smaller image)",
                        AS_MAX(hsize, gsize) >> 20, r->max_texels);
    static const int bufs[4] = {AS_BIND_H, AS_BIND_HU, AS_BIND_G, AS_BIND_HA};
    for (int i = 0; i < 4; i++) {
        r->gl.BindTexture(GL_TEXTURE_BUFFER, r->tex_h[i]);
        r->gl.TexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, r->buf[bufs[i]]);
    }
    r->gl.BindTexture(GL_TEXTURE_BUFFER, 0);
    return AS_OK;
}

/* The size tables' column sums of pass 1 (hmag in glsl/common.glsl). */
static size_t hmag_bytes(const as_plan *pl)
{
    return AS_MAX((size_t)pl->nslots * pl->tw * (pl->deg + 1), 1) *
           sizeof(float);
}

/* What the frame keeps in GPU memory: its buffers and the two targets. */
static size_t gpu_bytes(const as_renderer *r, const as_plan *pl,
                        size_t hsize, size_t hasize, int aa_pixels)
{
    size_t pixels = (size_t)r->fr.width * r->fr.height;
    return sizeof(as_gl_frame) +
           (size_t)pl->nslots * AS_PLAN_SLOT_FLOATS * sizeof(float) +
           pl->g_bytes + 2 * hsize + hasize + hmag_bytes(pl) +
           (size_t)pl->tx * pl->ty * 4 +
           (16 + 4 * pixels) + (size_t)aa_pixels * 4 * 4 * sizeof(float) +
           AS_PLAN_MAX_SLABS * 16 + /* the samples' lists, two of them */
           (size_t)aa_pixels * 4 * 2 * sizeof(GLuint) +
           pixels * (4 + 4);
}

static as_status check_size(const as_renderer *r, int w, int h)
{
    if (w < 1 || h < 1 || w > r->max_size || h > r->max_size)
        return as__fail(AS_ERR_LIMIT, "image size %dx%d out of range: each "
                        "side must be 1..%d (this GL's limit)", w, h,
                        r->max_size);
    if ((double)w * h > AS_MAX_IMAGE_PIXELS)
        return as__fail(AS_ERR_LIMIT, "image size %dx%d: more than %d "
                        "pixels", w, h, AS_MAX_IMAGE_PIXELS);
    return AS_OK;
}

/* The pool for `threads` (as_render_opts), kept while the count stays:
 * frames do not start threads. */
static void ensure_pool(as_renderer *r, int threads)
{
    int n = as__threads_resolve(threads);
    if (n == r->pool_threads)
        return;
    as__pool_destroy(r->pool);
    r->pool = as__pool_create(n);
    r->pool_threads = n;
}

/* Whether a frame's uncertain pixels are traced again on the CPU: in
 * AUTO (drawn in float) and in DOUBLE, whose slabs' interpolation error
 * can exceed its rounding (docs/DESIGN.md, "Double that vouches for
 * itself"); FLOAT only counts them. */
static int retraces(const as_render_opts *o)
{
    return o->precision != AS_PRECISION_FLOAT;
}

/* The program set a frame with these options draws with, and the
 * programs of it that run_passes will use; known before the plan, so
 * that the programs build while it runs. */
static void frame_programs(const as_render_opts *o, int deg,
                           as_precision precision, program_set *key,
                           unsigned *need)
{
    int rolled = o->kernels == AS_KERNELS_AUTO
                     ? as__kernels_rolled(deg)
                     : o->kernels == AS_KERNELS_ROLLED;
    /* the bound per coefficient pays where uncertain pixels are traced
     * again (AUTO, DOUBLE); float alone only counts them, with the
     * cheaper bound (docs/DESIGN.md, "The bound per coefficient only
     * where it pays") */
    int coeff_bound = retraces(o);
    *key = (program_set){deg, precision, o->method,
                         o->coeffs == AS_COEFFS_FULL_PIXEL, rolled,
                         (int)o->singularities, coeff_bound,
                         0, 0, 0, 0, 0, 0};
    /* the re-trace patches only in AUTO and DOUBLE */
    *need = PROG_BIT(PROG_COEFFS) | PROG_BIT(PROG_RAYCAST) |
            PROG_BIT(PROG_EDGES);
    if (!o->no_antialias)
        *need |= PROG_BIT(PROG_BLEND) |
                 (aa_samples_on_cpu(deg) ? 0 : PROG_BIT(PROG_AA));
    if (coeff_bound)
        *need |= PROG_BIT(PROG_PATCH);
}

/* The first failure among steps that all run, with its message (a
 * later step may set the thread's message again, or clear it). */
typedef struct first_error {
    as_status st;
    char msg[2048];
} first_error;

static void keep_error(first_error *e, as_status st)
{
    if (st != AS_OK && e->st == AS_OK) {
        e->st = st;
        snprintf(e->msg, sizeof e->msg, "%s", as_error_message());
    }
}

static as_status first_error_status(const first_error *e)
{
    return e->st == AS_OK ? AS_OK : as__fail(e->st, "%s", e->msg);
}

/* Plan the frame (CPU) while its programs build; *out: the program set. */
static as_status plan_and_build(as_renderer *r, const as_scene *scene,
                                const as_render_opts *o, const as_clip *clip,
                                program_set **out, as_render_stats *stats)
{
    as_plan *pl = &r->plan;
    /* what as__plan_frame will choose: the degree (a constant draws as
     * degree 1) and float unless double is asked for */
    int deg = AS_MAX(as_equation_degree(scene->eq), 1);
    as_precision prec = o->precision == AS_PRECISION_DOUBLE
                            ? AS_PRECISION_DOUBLE
                            : AS_PRECISION_FLOAT;
    program_set key;
    unsigned need;
    program_build b;
    first_error e = {AS_OK, ""};
    frame_programs(o, deg, prec, &key, &need);
    keep_error(&e, programs_start(r, &key, need, &b));
    ensure_pool(r, o->threads);
    double t0 = now_ms();
    /* the octree built ahead (while the programs load) */
    as__plan_ahead_finish(r->ahead, pl);
    r->ahead = NULL;
    as_plan_opts po = {.tiles = o->tiles, .slabs = o->slabs,
                       .precision = o->precision, .coeffs = o->coeffs,
                       .whole_depth = o->singularities != AS_SING_OFF,
                       .pool = r->pool, .draft = o->draft};
    as_status st = as__plan_frame(pl, scene->eq, &r->fr, clip, &po);
    keep_error(&e, st);
    if (st == AS_OK)
        *stats = pl->stats;
    stats->t_setup_ms = now_ms() - t0;
    keep_error(&e, programs_finish(r, &b, stats));
    if (e.st == AS_OK && (pl->deg != deg || pl->precision != prec)) {
        /* the plan chose otherwise: build for what it chose */
        frame_programs(o, pl->deg, pl->precision, &key, &need);
        keep_error(&e, programs_start(r, &key, need, &b));
        keep_error(&e, programs_finish(r, &b, stats));
    }
    *out = b.set;
    return first_error_status(&e);
}

static as_status draw_frame(as_renderer *r, const as_scene *scene,
                            const as_render_opts *o, as_render_stats *stats)
{
    as_clip clip;
    as_style style;
    as_clip_resolve(&scene->clip, &clip);
    as_style_resolve(&scene->style, &style);
    as_plan *pl = &r->plan;
    program_set *p;
    int precond = o->precondition == AS_PRECOND_AUTO
                      ? o->method == AS_ROOT_KNOT
                      : o->precondition == AS_PRECOND_ON;
    as_status st;
    if ((st = plan_and_build(r, scene, o, &clip, &p, stats)) != AS_OK ||
        (st = ensure_targets(r, r->fr.width, r->fr.height)) != AS_OK ||
        (precond && (st = ensure_coarse(r)) != AS_OK))
        return st;
    double t2 = now_ms();
    as_gl_frame frame;
    fill_frame(&r->fr, &clip, &style, pl, &frame);
    const GLenum ssbo = GL_SHADER_STORAGE_BUFFER;
    /* H and HU: the pixels' columns, then with antialiasing on the GPU
     * the samples' (twice as many: glsl/common.glsl, sample_column_base) */
    int sample_cols = !o->no_antialias && !aa_samples_on_cpu(pl->deg);
    size_t hsize = pl->h_bytes, hall = hsize * (sample_cols ? 3 : 1);
    upload(&r->gl, GL_UNIFORM_BUFFER, r->buf[AS_BIND_FRAME], &frame,
           sizeof frame);
    upload(&r->gl, ssbo, r->buf[AS_BIND_SLOTS], pl->slots,
           (size_t)pl->nslots * AS_PLAN_SLOT_FLOATS * sizeof(float));
    upload_table(&r->gl, r->buf[AS_BIND_G], pl->g, pl->g_bytes);
    upload(&r->gl, ssbo, r->buf[AS_BIND_GMAG], pl->gmag,
           (size_t)pl->nslots * (pl->deg + 1) * (pl->deg + 1) * sizeof(float));
    if (o->coeffs == AS_COEFFS_COLUMNS_CPU) {
        upload_alloc(&r->gl, ssbo, r->buf[AS_BIND_H], pl->h, hsize,
                     as__gl_table_bytes(hall));
        upload_alloc(&r->gl, ssbo, r->buf[AS_BIND_HU], (char *)pl->h + hsize,
                     hsize, as__gl_table_bytes(hall));
        r->scratch_size[AS_BIND_H] = r->scratch_size[AS_BIND_HU] = 0;
    } else {
        scratch(r, AS_BIND_H, as__gl_table_bytes(hall));
        scratch(r, AS_BIND_HU, as__gl_table_bytes(hall));
    }
    /* HA only where the programs read it (COEFF_BOUND); else a stub */
    size_t hasize = p->coeff_bound ? hsize : 0;
    scratch(r, AS_BIND_HA, as__gl_table_bytes(hasize));
    if ((st = attach_tables(r, pl, hall)) != AS_OK)
        return st;
    scratch(r, AS_BIND_HMAG, hmag_bytes(pl));
    upload(&r->gl, ssbo, r->buf[AS_BIND_TILESLOT], pl->tile_slot,
           (size_t)pl->tx * pl->ty * sizeof(int32_t));
    scratch(r, AS_BIND_EDGES, 16 + 4 * (size_t)r->fr.width * r->fr.height);
    memcpy(r->bg, frame.col_bg, sizeof r->bg);
    int octree = o->singularities == AS_SING_OFF && pl->oct_built &&
                 pl->oct.valid;
    r->nverts = live_blocks(r, pl, octree ? &pl->oct : NULL, &st);
    if (st != AS_OK || (st = check_gl(r, "upload")) != AS_OK)
        return st;
    double t3 = now_ms();
    stats->t_upload_ms = t3 - t2;
    retrace_in rin = {scene->eq, &clip, &style, retraces(o)};
    st = run_passes(r, p, pl, &rin, !o->no_antialias, precond, stats,
                    o->profile);
    stats->t_gpu_ms = now_ms() - t3;
    stats->gpu_bytes = gpu_bytes(r, pl, hall, hasize, stats->aa_pixels);
    return st;
}

as_status as_renderer_draw(as_renderer *r, const as_scene *scene, int width,
                           int height, const as_render_opts *opts,
                           as_render_stats *stats_out)
{
    as_render_opts o = opts ? *opts : (as_render_opts){0};
    as_render_stats stats = {0};
    if (!scene->eq)
        return as__fail(AS_ERR_ARG, "the scene has no compiled equation");
    as_status st = check_size(r, width, height);
    if (st != AS_OK || (st = make_current(r)) != AS_OK)
        return st;
    if ((st = as_frustum_fit(&scene->camera, &scene->clip, width, height,
                             &r->fr)) != AS_OK)
        return st;
    if (as_equation_degree(scene->eq) == 0) /* a constant: nothing to hit */
        r->fr.empty = 1;
    if ((unsigned)o.singularities > AS_SING_MARK)
        return as__fail(AS_ERR_ARG, "singularities %d: not off, detect or "
                        "mark", (int)o.singularities);
    if ((unsigned)o.precondition > AS_PRECOND_OFF)
        return as__fail(AS_ERR_ARG, "precondition %d: not auto, on or off",
                        (int)o.precondition);
    if (o.threads < 0)
        return as__fail(AS_ERR_ARG, "threads %d: not 0 (one per CPU) or "
                        "a count", o.threads);
    r->sing = AS_SING_OFF;
    st = draw_frame(r, scene, &o, &stats);
    if (st == AS_OK)
        r->sing = o.singularities;
    if (stats_out)
        *stats_out = stats;
    return st;
}

as_status as_renderer_read(as_renderer *r, uint8_t *rgba, float *depth)
{
    if (!r->fb_w)
        return as__fail(AS_ERR_ARG, "nothing has been drawn yet");
    as_status st = make_current(r);
    if (st != AS_OK)
        return st;
    as_gl *gl = &r->gl;
    gl->PixelStorei(GL_PACK_ALIGNMENT, 1);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, r->fbo);
    if (rgba) {
        gl->ReadBuffer(GL_COLOR_ATTACHMENT0);
        gl->ReadPixels(0, 0, r->fb_w, r->fb_h, GL_RGBA, GL_UNSIGNED_BYTE,
                       rgba);
    }
    if (depth) {
        gl->ReadBuffer(GL_COLOR_ATTACHMENT1);
        gl->ReadPixels(0, 0, r->fb_w, r->fb_h, GL_RED, GL_FLOAT, depth);
    }
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    return check_gl(r, "read-back");
}

as_status as_renderer_read_singular(as_renderer *r, uint8_t *mask)
{
    if (!r->fb_w || r->sing == AS_SING_OFF)
        return as__fail(AS_ERR_ARG, "the last frame was not drawn with "
                        "singularity detection on");
    size_t n = (size_t)r->fb_w * r->fb_h;
    float *m = malloc(n * sizeof *m);
    if (!m)
        return as__fail(AS_ERR_NOMEM, "out of memory");
    as_gl *gl = &r->gl;
    gl->PixelStorei(GL_PACK_ALIGNMENT, 1);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, r->fbo);
    gl->ReadBuffer(GL_COLOR_ATTACHMENT2);
    gl->ReadPixels(0, 0, r->fb_w, r->fb_h, GL_RED, GL_FLOAT, m);
    gl->BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    as__sing_mask(n, m, mask);
    free(m);
    return check_gl(r, "read-back");
}
