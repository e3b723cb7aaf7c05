/* Shader programs from the embedded glsl/ files (or a directory, for
 * development), with compile logs mapped back to file:line. */
#include "gl_internal.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#define MAX_FILES 8

typedef struct source_set {
    const char *names[MAX_FILES];
    char *owned[MAX_FILES];       /* texts read from disk             */
    const char *text[MAX_FILES + 1];
    char lines[MAX_FILES + 1][48]; /* "#line 1 N" prefixes             */
    int n;
} source_set;

static const char *embedded(const char *name)
{
    for (int i = 0; i < as__shader_nfiles; i++)
        if (strcmp(as__shader_files[i].name, name) == 0)
            return as__shader_files[i].text;
    return NULL;
}

static void sources_free(source_set *s)
{
    for (int i = 0; i < s->n; i++)
        free(s->owned[i]);
}

static as_status sources_load(source_set *s, const char *dir,
                              const char *kernels, const char *const *names)
{
    memset(s, 0, sizeof *s);
    for (; names[s->n]; s->n++) {
        if (s->n == MAX_FILES)
            return as__fail(AS_ERR_GL, "too many shader files");
        const char *name = names[s->n];
        s->names[s->n] = name;
        if (strcmp(name, AS_KERNELS) == 0) {
            s->text[s->n] = kernels ? kernels : "";
        } else if (dir) {
            char path[4096];
            snprintf(path, sizeof path, "%s/%s", dir, name);
            as_status st = as__read_file(path, AS_MAX_SOURCE,
                                         &s->owned[s->n], NULL);
            if (st != AS_OK) {
                sources_free(s);
                return st;
            }
            s->text[s->n] = s->owned[s->n];
        } else if (!(s->text[s->n] = embedded(name))) {
            sources_free(s);
            return as__fail(AS_ERR_GL, "shader file %s is not embedded",
                            name);
        }
    }
    return AS_OK;
}

/* Rewrite "N:L(C): ..." log lines as "file:L(C): ...". */
static void map_log(const char *log, const source_set *s, char *out,
                    size_t size)
{
    size_t o = 0;
    const char *p = log;
    while (*p && o + 1 < size) {
        const char *q = p;
        int num = 0, digits = 0;
        while (isdigit((unsigned char)*q)) {
            num = num * 10 + (*q++ - '0');
            digits++;
        }
        if (digits && *q == ':' && num >= 1 && num <= s->n) {
            o += (size_t)snprintf(out + o, size - o, "%s", s->names[num - 1]);
            p = q;
        }
        while (*p && *p != '\n' && o + 1 < size)
            out[o++] = *p++;
        if (*p == '\n' && o + 1 < size)
            out[o++] = *p++;
    }
    out[o < size ? o : size - 1] = '\0';
}

static as_status compile(const as_gl *gl, GLenum type, const char *head,
                         source_set *s, int strict, GLuint *out)
{
    const GLchar *strs[MAX_FILES * 2 + 1];
    int k = 0;
    strs[k++] = head;
    for (int i = 0; i < s->n; i++) {
        snprintf(s->lines[i], sizeof s->lines[i], "\n#line 1 %d\n", i + 1);
        strs[k++] = s->lines[i];
        strs[k++] = s->text[i];
    }
    GLuint sh = gl->CreateShader(type);
    gl->ShaderSource(sh, k, strs, NULL);
    gl->CompileShader(sh);
    GLint ok = 0, len = 0;
    gl->GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    gl->GetShaderiv(sh, GL_INFO_LOG_LENGTH, &len);
    char *log = NULL;
    if (len > 1 && (log = malloc((size_t)len + 1)))
        gl->GetShaderInfoLog(sh, len, NULL, log);
    int warned = log && strstr(log, "warning");
    if (!ok || (strict && warned)) {
        char mapped[8192];
        map_log(log ? log : "(no log)", s, mapped, sizeof mapped);
        free(log);
        gl->DeleteShader(sh);
        return as__fail(AS_ERR_GL, "shader %s %s:\n%s", s->names[s->n - 1],
                        ok ? "compiled with warnings" : "failed to compile",
                        mapped);
    }
    free(log);
    *out = sh;
    return AS_OK;
}

/* The sources of the three stages (any may be absent). */
typedef struct program_src {
    source_set set[3];
    int have[3];
} program_src;

static const GLenum stage_type[3] = {GL_VERTEX_SHADER, GL_FRAGMENT_SHADER,
                                     GL_COMPUTE_SHADER};

static void program_src_free(program_src *p)
{
    for (int i = 0; i < 3; i++)
        if (p->have[i])
            sources_free(&p->set[i]);
}

static as_status program_src_load(program_src *p, const char *dir,
                                  const char *kernels,
                                  const char *const *names[3])
{
    memset(p, 0, sizeof *p);
    for (int i = 0; i < 3; i++) {
        if (!names[i])
            continue;
        as_status st = sources_load(&p->set[i], dir, kernels, names[i]);
        if (st != AS_OK) {
            program_src_free(p);
            return st;
        }
        p->have[i] = 1;
    }
    return AS_OK;
}

/* What the program is made of, for the program cache: every text in
 * order, the stage it belongs to and whether warnings were allowed. */
static uint64_t program_hash(const program_src *p, const char *head,
                             int strict)
{
    uint64_t h = as__hash_str(0xcbf29ce484222325ull, head);
    h = as__hash(h, &strict, sizeof strict);
    for (int i = 0; i < 3; i++) {
        if (!p->have[i])
            continue;
        h = as__hash(h, &stage_type[i], sizeof stage_type[i]);
        for (int k = 0; k < p->set[i].n; k++)
            h = as__hash_str(as__hash_str(h, p->set[i].names[k]),
                             p->set[i].text[k]);
    }
    return h;
}

static as_status link_program(const as_gl *gl, const char *head,
                              program_src *src, int strict, GLuint *out)
{
    GLuint prog = gl->CreateProgram();
    gl->ProgramParameteri(prog, GL_PROGRAM_BINARY_RETRIEVABLE_HINT, GL_TRUE);
    for (int i = 0; i < 3; i++) {
        if (!src->have[i])
            continue;
        GLuint sh = 0;
        as_status st = compile(gl, stage_type[i], head, &src->set[i], strict,
                               &sh);
        if (st != AS_OK) {
            gl->DeleteProgram(prog);
            return st;
        }
        gl->AttachShader(prog, sh);
        gl->DeleteShader(sh); /* freed with the program */
    }
    gl->LinkProgram(prog);
    GLint ok = 0;
    gl->GetProgramiv(prog, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[4096] = "";
        gl->GetProgramInfoLog(prog, sizeof log, NULL, log);
        gl->DeleteProgram(prog);
        return as__fail(AS_ERR_GL, "shader program failed to link:\n%s", log);
    }
    *out = prog;
    return AS_OK;
}

int as__glsl_shared_defines(char *buf, size_t size)
{
    size_t n = 0;
#define AS_DEFINE_LINE(name)                                                  \
    n += (size_t)snprintf(buf + AS_MIN(n, size), size - AS_MIN(n, size),     \
                          "#define " #name " %d\n", (int)(name));
    AS_GLSL_SHARED(AS_DEFINE_LINE)
#undef AS_DEFINE_LINE
    return (int)n;
}

/* The program's sources, loaded, and the text that precedes each stage's
 * ("#version" and the defines); free both with prepared_free. */
typedef struct prepared {
    char *head;
    program_src src;
} prepared;

static as_status prepare(const char *glsl_dir, const char *defines,
                         const char *kernels, const char *const *vert,
                         const char *const *frag, const char *const *comp,
                         prepared *p)
{
    size_t hl = strlen(defines) + 64;
    if (!(p->head = malloc(hl)))
        return as__fail(AS_ERR_NOMEM, "out of memory");
    snprintf(p->head, hl, "#version 450 core\n%s", defines);
    const char *const *names[3] = {vert, frag, comp};
    as_status st = program_src_load(&p->src, glsl_dir, kernels, names);
    if (st != AS_OK)
        free(p->head);
    return st;
}

static void prepared_free(prepared *p)
{
    program_src_free(&p->src);
    free(p->head);
}

as_status as__gl_program_build(const as_gl *gl, const as_pcache *cache,
                               const char *glsl_dir, const char *defines,
                               const char *kernels, const char *const *vert,
                               const char *const *frag,
                               const char *const *comp, int strict,
                               GLuint *out, int *from_cache)
{
    prepared p;
    as_status st = prepare(glsl_dir, defines, kernels, vert, frag, comp, &p);
    if (st != AS_OK)
        return st;
    uint64_t h = program_hash(&p.src, p.head, strict);
    *from_cache = as__pcache_load(cache, gl, h, out);
    if (!*from_cache &&
        (st = link_program(gl, p.head, &p.src, strict, out)) == AS_OK)
        as__pcache_store(cache, gl, h, *out);
    prepared_free(&p);
    return st;
}

int as__gl_program_load(const as_gl *gl, const as_pcache *cache,
                        const char *glsl_dir, const char *defines,
                        const char *kernels, const char *const *vert,
                        const char *const *frag, const char *const *comp,
                        int strict, GLuint *out)
{
    prepared p;
    if (!cache || !cache->enabled)
        return 0;
    if (prepare(glsl_dir, defines, kernels, vert, frag, comp, &p) != AS_OK) {
        as__error_clear(); /* the build that follows reports it */
        return 0;
    }
    int hit = as__pcache_load(cache, gl, program_hash(&p.src, p.head, strict),
                              out);
    prepared_free(&p);
    return hit;
}

size_t as__gl_program_weight(const char *kernels, const char *const *vert,
                             const char *const *frag,
                             const char *const *comp)
{
    const char *const *lists[3] = {vert, frag, comp};
    size_t w = 0;
    for (int i = 0; i < 3; i++)
        for (int k = 0; lists[i] && lists[i][k]; k++) {
            const char *t = strcmp(lists[i][k], AS_KERNELS) == 0
                                ? kernels
                                : embedded(lists[i][k]);
            w += t ? strlen(t) : 0;
        }
    return w;
}
