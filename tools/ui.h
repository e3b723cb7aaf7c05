/* The viewer's on-screen widgets, drawn with GL on the window: a batch of
 * textured quads (glyphs from the text.h atlas, solid rectangles) through
 * one small shader (tools/glsl/ui.*.glsl, embedded at build time).
 * Coordinates are framebuffer pixels with y down from the top-left. */
#ifndef ALGSURF_UI_H
#define ALGSURF_UI_H

#include "text.h"

#include <GL/glcorearb.h>

/* The GL functions the viewer itself calls (besides the library's). */
#define UI_GL_FUNCS(X)                                                        \
    X(PFNGLGETERRORPROC, GetError)                                            \
    X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                              \
    X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                        \
    X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                              \
    X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                    \
    X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                              \
    X(PFNGLREADBUFFERPROC, ReadBuffer)                                        \
    X(PFNGLREADPIXELSPROC, ReadPixels)                                        \
    X(PFNGLPIXELSTOREIPROC, PixelStorei)                                      \
    X(PFNGLCLEARCOLORPROC, ClearColor)                                        \
    X(PFNGLCLEARPROC, Clear)                                                  \
    X(PFNGLVIEWPORTPROC, Viewport)                                            \
    X(PFNGLENABLEPROC, Enable)                                                \
    X(PFNGLDISABLEPROC, Disable)                                              \
    X(PFNGLBLENDFUNCPROC, BlendFunc)                                          \
    X(PFNGLFINISHPROC, Finish)                                                \
    X(PFNGLGENTEXTURESPROC, GenTextures)                                      \
    X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                \
    X(PFNGLBINDTEXTUREPROC, BindTexture)                                      \
    X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                  \
    X(PFNGLTEXIMAGE2DPROC, TexImage2D)                                        \
    X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                                  \
    X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                  \
    X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                              \
    X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                        \
    X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                              \
    X(PFNGLGENBUFFERSPROC, GenBuffers)                                        \
    X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                  \
    X(PFNGLBINDBUFFERPROC, BindBuffer)                                        \
    X(PFNGLBUFFERDATAPROC, BufferData)                                        \
    X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                      \
    X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)              \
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
    X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                        \
    X(PFNGLUNIFORM2FPROC, Uniform2f)                                          \
    X(PFNGLUNIFORM1IPROC, Uniform1i)                                          \
    X(PFNGLDRAWARRAYSPROC, DrawArrays)

typedef struct ui_gl {
#define UI_GL_MEMBER(type, name) type name;
    UI_GL_FUNCS(UI_GL_MEMBER)
#undef UI_GL_MEMBER
} ui_gl;

/* Load the table with get_proc; the name of the first missing function,
 * or NULL when all are there. */
const char *ui_gl_load(ui_gl *gl, void *(*get_proc)(const char *));

typedef struct ui_rect {
    float x, y, w, h;
} ui_rect;

int ui_rect_has(ui_rect r, double x, double y);

typedef struct ui_color {
    float r, g, b, a;
} ui_color;

typedef struct ui_vertex {
    float x, y, u, v;
    ui_color c;
} ui_vertex;

typedef struct ui {
    const ui_gl *gl;
    text_atlas atlas;
    GLuint prog, vao, vbo, tex;
    GLint u_screen;
    ui_vertex *verts;
    size_t nverts, cap;
    int w, h;   /* the framebuffer of this frame */
} ui;

/* Fonts at `px` pixels, shader, atlas texture, buffers. 0, or -1 with a
 * message in err. */
int ui_create(ui *u, const ui_gl *gl, int px, char *err, size_t errsize);
void ui_destroy(ui *u);

/* Start a frame of w x h pixels; the quads added until ui_end are drawn
 * by it over whatever the framebuffer holds, alpha-blended. */
void ui_begin(ui *u, int w, int h);
void ui_end(ui *u);

const text_face *ui_face(const ui *u, int face);
void ui_fill(ui *u, ui_rect r, ui_color c);
/* Text with its baseline at y; returns the pen's x after it. `n` bytes
 * of s (or up to its NUL). */
float ui_text(ui *u, int face, float x, float y, const char *s, size_t n,
              ui_color c);

/* A slider: the track r and a knob at value v of [lo, hi]. */
void ui_slider(ui *u, ui_rect r, double v, double lo, double hi,
               int active);
/* The value at x on the track of r. */
double ui_slider_value(ui_rect r, double x, double lo, double hi);

#endif
