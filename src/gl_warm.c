/*
 * A program's first draw or dispatch, made on the thread that built it
 * (the warm-up).
 *
 * Why: llvmpipe generates a program's machine code at its first draw or
 * dispatch, per variant (the program with the state it is used with),
 * and keeps variants per context, so a worker's draw compiles code the
 * renderer's context cannot use -- except through Mesa's on-disk shader
 * cache, where llvmpipe stores each variant's machine code under a hash
 * of its IR and variant key. A worker that uses a new program once with
 * the state of the renderer's pass therefore moves LLVM's code
 * generation off the drawing thread: the renderer's first draw builds the
 * IR again and finds the code (docs/DESIGN.md, "Cold compiles"). The
 * state must match what the renderer binds for the parts of it llvmpipe
 * keys on: the framebuffer's formats, the formats of the textures and
 * images the program reads, whether their sizes are powers of two, and
 * for buffer textures bits of their size (as__gl_table_bytes). Nothing
 * runs: the point is drawn outside the viewport and the dispatch is an
 * indirect one of no work groups.
 *
 * Ownership: every object is made and deleted here, in the calling
 * thread's context, and the bindings touched are reset to none.
 */
#include "gl_internal.h"

size_t as__gl_table_bytes(size_t n)
{
    /* 256 times an odd number >= 3: never a power of two, and bits 8-15
     * never all zero (llvmpipe's "level zero only" for a buffer view) */
    return (AS_MAX(n, 1) + 511) / 512 * 512 + 256;
}

/* A side of the warm-up's textures: a power of two (1) exactly when the
 * image's side is one, as llvmpipe keys on. */
static int side(int n)
{
    return n > 0 && (n & (n - 1)) == 0 ? 1 : 3;
}

/* The image targets' formats and the texture units they are read from by
 * the passes (renderer.c: ensure_targets, run_passes, finish_pixels). */
static const GLenum target_fmt[3] = {GL_RGBA8, GL_R32F, GL_R32F};
static const GLenum target_unit[3] = {AS_UNIT_COLOR_TEX, AS_UNIT_DEPTH_TEX,
                                      AS_UNIT_SING_TEX};
#define NTABLES 4
static const GLenum table_unit[NTABLES] = {AS_UNIT_H_TEX, AS_UNIT_HU_TEX,
                                           AS_UNIT_G_TEX, AS_UNIT_HA_TEX};

typedef struct warm_objects {
    GLuint tex[3];           /* colour, depth, singularity measure */
    GLuint table_tex, table_buf, vbo, vao, fbo, indirect;
} warm_objects;

/* The inputs of a pass: the targets as textures and images (not for
 * the ray pass, which draws into them) and the tables. */
static void bind_inputs(const as_gl *gl, const as_warm *w, warm_objects *o)
{
    gl->GenTextures(3, o->tex);
    for (int i = 0; i < 3; i++) {
        gl->ActiveTexture(GL_TEXTURE0 + target_unit[i]);
        gl->BindTexture(GL_TEXTURE_2D, o->tex[i]);
        gl->TexStorage2D(GL_TEXTURE_2D, 1, target_fmt[i], side(w->width),
                         side(w->height));
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        gl->TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        if (w->draw)
            gl->BindTexture(GL_TEXTURE_2D, 0);
    }
    if (!w->draw) {
        gl->BindImageTexture(AS_UNIT_COLOR_IMAGE, o->tex[0], 0, GL_FALSE, 0,
                             GL_WRITE_ONLY, GL_RGBA8);
        gl->BindImageTexture(AS_UNIT_DEPTH_IMAGE, o->tex[1], 0, GL_FALSE, 0,
                             GL_WRITE_ONLY, GL_R32F);
    }
    if (w->tables) { /* float: G, H, HU and HA through buffer textures */
        gl->GenBuffers(1, &o->table_buf);
        gl->BindBuffer(GL_TEXTURE_BUFFER, o->table_buf);
        gl->BufferData(GL_TEXTURE_BUFFER,
                       (GLsizeiptr)as__gl_table_bytes(0), NULL,
                       GL_STATIC_DRAW);
        gl->BindBuffer(GL_TEXTURE_BUFFER, 0);
        gl->GenTextures(1, &o->table_tex);
        for (int i = 0; i < NTABLES; i++) {
            gl->ActiveTexture(GL_TEXTURE0 + table_unit[i]);
            gl->BindTexture(GL_TEXTURE_BUFFER, o->table_tex);
            if (i == 0)
                gl->TexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, o->table_buf);
        }
    }
    gl->ActiveTexture(GL_TEXTURE0);
}

static void unbind_inputs(const as_gl *gl, warm_objects *o)
{
    for (int i = 0; i < 3; i++) {
        gl->ActiveTexture(GL_TEXTURE0 + target_unit[i]);
        gl->BindTexture(GL_TEXTURE_2D, 0);
    }
    for (int i = 0; i < NTABLES; i++) {
        gl->ActiveTexture(GL_TEXTURE0 + table_unit[i]);
        gl->BindTexture(GL_TEXTURE_BUFFER, 0);
    }
    gl->ActiveTexture(GL_TEXTURE0);
    gl->BindImageTexture(AS_UNIT_COLOR_IMAGE, 0, 0, GL_FALSE, 0,
                         GL_WRITE_ONLY, GL_RGBA8);
    gl->BindImageTexture(AS_UNIT_DEPTH_IMAGE, 0, 0, GL_FALSE, 0,
                         GL_WRITE_ONLY, GL_R32F);
    gl->DeleteTextures(3, o->tex);
    if (o->table_tex)
        gl->DeleteTextures(1, &o->table_tex);
    if (o->table_buf)
        gl->DeleteBuffers(1, &o->table_buf);
}

/* The ray pass: one point far outside the viewport, into the three
 * targets (renderer.c: draw_blocks). */
static void warm_draw(const as_gl *gl, const as_warm *w, warm_objects *o)
{
    static const float far_away[2] = {1e3f, 1e3f};
    gl->GenFramebuffers(1, &o->fbo);
    gl->BindFramebuffer(GL_FRAMEBUFFER, o->fbo);
    for (int i = 0; i < 3; i++)
        gl->FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0 + i,
                                 GL_TEXTURE_2D, o->tex[i], 0);
    GLenum bufs[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1,
                      GL_COLOR_ATTACHMENT2};
    gl->DrawBuffers(3, bufs);
    gl->GenBuffers(1, &o->vbo);
    gl->GenVertexArrays(1, &o->vao);
    gl->BindVertexArray(o->vao);
    gl->BindBuffer(GL_ARRAY_BUFFER, o->vbo);
    gl->BufferData(GL_ARRAY_BUFFER, sizeof far_away, far_away,
                   GL_STATIC_DRAW);
    gl->VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, NULL);
    gl->EnableVertexAttribArray(0);
    gl->BindBuffer(GL_ARRAY_BUFFER, 0);
    gl->Viewport(0, 0, side(w->width), side(w->height));
    gl->PointSize(8.0f);
    gl->DrawArrays(GL_POINTS, 0, 1);
    gl->BindVertexArray(0);
    gl->BindFramebuffer(GL_FRAMEBUFFER, 0);
    gl->DeleteVertexArrays(1, &o->vao);
    gl->DeleteBuffers(1, &o->vbo);
    gl->DeleteFramebuffers(1, &o->fbo);
}

/* A compute pass: an indirect dispatch of no work groups, which llvmpipe
 * validates (and so compiles) without running anything. */
static void warm_dispatch(const as_gl *gl, warm_objects *o)
{
    static const GLuint none[3] = {0, 1, 1};
    gl->GenBuffers(1, &o->indirect);
    gl->BindBuffer(GL_DISPATCH_INDIRECT_BUFFER, o->indirect);
    gl->BufferData(GL_DISPATCH_INDIRECT_BUFFER, sizeof none, none,
                   GL_STATIC_DRAW);
    gl->DispatchComputeIndirect(0);
    gl->BindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
    gl->DeleteBuffers(1, &o->indirect);
}

void as__gl_warm(const as_gl *gl, GLuint prog, const as_warm *w)
{
    warm_objects o = {{0, 0, 0}, 0, 0, 0, 0, 0, 0};
    bind_inputs(gl, w, &o);
    gl->UseProgram(prog);
    if (w->draw)
        warm_draw(gl, w, &o);
    else
        warm_dispatch(gl, &o);
    gl->UseProgram(0);
    unbind_inputs(gl, &o);
}
