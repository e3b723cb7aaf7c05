/* algsurf-view: what is drawn over the picture. Top left: the title and a
 * slider for each parameter; top right: the back end, the precision and
 * (F) the frame time; bottom: the equation field, with errors and notes
 * above it; in kiosk mode, arrows at the sides step through the gallery.
 * The layout is a function of the window size and the scene, so that the
 * mouse code finds the widgets where they were drawn. */
#include "view.h"

#include <ctype.h>
#include <stdio.h>
#include <string.h>

#define PAD 8.0f

static const ui_color panel = {0, 0, 0, 0.55f};
static const ui_color white = {1, 1, 1, 1};
static const ui_color grey = {0.8f, 0.8f, 0.8f, 1};
static const ui_color red = {1, 0.45f, 0.4f, 1};

static float line_height(const viewer *v)
{
    return (float)ui_face(&v->ui, TEXT_SANS)->line + 4;
}

/* The widest of the parameter names. */
static float names_width(const viewer *v)
{
    float wmax = 0;
    for (int i = 0; i < v->scene.nparams; i++) {
        const char *n = v->scene.params[i].name;
        float tw = text_width(ui_face(&v->ui, TEXT_SANS), n, strlen(n));
        wmax = tw > wmax ? tw : wmax;
    }
    return wmax;
}

/* Parameter rows: name, slider track, value. */
void overlay_layout_get(const viewer *v, int w, int h, overlay_layout *l)
{
    memset(l, 0, sizeof *l);
    float lh = line_height(v);
    l->line_h = lh;
    float fw = (float)w - 2 * PAD;
    l->equation = (ui_rect){PAD, (float)h - PAD - lh - 6, fw, lh + 6};
    float label = names_width(v) + lh * 0.8f;
    float value = text_width(ui_face(&v->ui, TEXT_SANS), "-0.0000", 7) +
                  lh * 0.8f;
    float track = (float)w * 0.3f;
    track = track > 14 * lh ? 14 * lh : track < 4 * lh ? 4 * lh : track;
    for (int i = 0; i < v->scene.nparams; i++)
        l->slider[i] = (ui_rect){PAD + label, PAD + lh * (float)(i + 1) + 6,
                                 track, lh - 4};
    l->value_w = value;
    float aw = 2 * lh, ah = 4 * lh;
    l->prev = (ui_rect){0, ((float)h - ah) / 2, aw, ah};
    l->next = (ui_rect){(float)w - aw, ((float)h - ah) / 2, aw, ah};
}

/* Baseline of text vertically centred in r. */
static float baseline(const viewer *v, ui_rect r, int face)
{
    const text_face *f = ui_face(&v->ui, face);
    return r.y + (r.h + (float)(f->ascent - f->descent)) / 2;
}

static void draw_params(viewer *v, const overlay_layout *l)
{
    ui *u = &v->ui;
    const as_scene *s = &v->scene;
    float lh = l->line_h;
    float right = s->nparams ? l->slider[0].x + l->slider[0].w + l->value_w
                             : 0;
    const char *title = s->title ? s->title : v->path ? v->path : "";
    float tw = text_width(ui_face(u, TEXT_SANS), title, strlen(title));
    if (right < PAD + tw + PAD)
        right = 2 * PAD + tw;
    v->params_panel = (ui_rect){0, 0, right,
                                PAD + lh * (float)(s->nparams + 1) + 8};
    ui_fill(u, v->params_panel, panel);
    ui_text(u, TEXT_SANS, PAD, PAD + lh - 5, title, strlen(title), white);
    for (int i = 0; i < s->nparams; i++) {
        ui_rect r = l->slider[i];
        float y = baseline(v, r, TEXT_SANS);
        ui_color c = i == v->slider ? white : grey;
        ui_text(u, TEXT_SANS, PAD, y, s->params[i].name,
                strlen(s->params[i].name), c);
        ui_slider(u, r, s->params[i].value, v->lo[i], v->hi[i],
                  v->drag == DRAG_SLIDER && i == v->slider);
        char val[32];
        snprintf(val, sizeof val, "%.4g", s->params[i].value);
        ui_text(u, TEXT_SANS, r.x + r.w + lh * 0.8f, y, val, strlen(val), c);
    }
}

static void draw_info(viewer *v, int w)
{
    ui *u = &v->ui;
    char line[2][160];
    int n = 0;
    /* "renderer (details); version": the renderer's name */
    const char *gl =
        v->drawn_cpu ? "CPU ray caster" : as_renderer_gl_string(v->r);
    int glen = (int)strcspn(gl, "(;");
    while (glen > 0 && gl[glen - 1] == ' ')
        glen--;
    snprintf(line[n++], sizeof line[0], "%.*s, %s", glen, gl,
             v->stats.precision == AS_PRECISION_DOUBLE ? "double" : "float");
    if (v->show_fps)
        snprintf(line[n++], sizeof line[0], "%.1f ms, %.1f fps, %dx%d%s",
                 v->frame_ms, v->fps, v->drawn_w, v->drawn_h,
                 v->refined ? "" : " (moving)");
    const text_face *f = ui_face(u, TEXT_SANS);
    float lh = line_height(v), wmax = 0;
    for (int i = 0; i < n; i++) {
        float tw = text_width(f, line[i], strlen(line[i]));
        wmax = tw > wmax ? tw : wmax;
    }
    float x = (float)w - wmax - 2 * PAD, y = 0;
    ui_rect p = v->params_panel;
    if (x < p.x + p.w) /* no room beside the parameters: below them */
        y = p.y + p.h;
    ui_fill(u, (ui_rect){x, y, wmax + 2 * PAD, lh * (float)n + PAD}, panel);
    for (int i = 0; i < n; i++)
        ui_text(u, TEXT_SANS, x + PAD, y + PAD + lh * (float)(i + 1) - 5,
                line[i], strlen(line[i]), grey);
}

/* The part of `s` shown in a field `width` wide with the byte `cursor`
 * in view: its start; *n receives its length. */
static const char *visible(const text_face *f, const char *s, int cursor,
                           float width, size_t *n)
{
    const char *start = s;
    while (text_width(f, start, (size_t)(s + cursor - start)) > width)
        text_next(f, &start);
    const char *end = start;
    float x = 0;
    while (*end) {
        const char *q = end;
        x += text_next(f, &q)->advance;
        if (x > width)
            break;
        end = q;
    }
    *n = (size_t)(end - start);
    return start;
}

static void draw_equation(viewer *v, const overlay_layout *l)
{
    ui *u = &v->ui;
    const text_face *f = ui_face(u, TEXT_MONO);
    ui_rect r = l->equation;
    ui_fill(u, r, v->editing ? (ui_color){0.1f, 0.1f, 0.15f, 0.85f} : panel);
    const char *s = v->editing ? v->edit : v->line;
    int cursor = v->editing ? v->cursor : 0;
    size_t n;
    const char *start = visible(f, s, cursor, r.w - 12, &n);
    float y = baseline(v, r, TEXT_MONO), x0 = r.x + 6;
    ui_text(u, TEXT_MONO, x0, y, start, n, white);
    if (v->editing) {
        float cx = x0 + text_width(f, start, (size_t)(s + cursor - start));
        ui_fill(u, (ui_rect){cx, r.y + 3, 2, r.h - 6}, white);
    }
    int col = v->error_col - 1;
    if (v->editing && col >= 0 && (size_t)col <= strlen(s) &&
        s + col >= start) {
        float ex = x0 + text_width(f, start, (size_t)(s + col - start));
        ui_fill(u, (ui_rect){ex, r.y + r.h - 4, 9, 3}, red);
    }
}

/* Where lines 2 and 3 of a parse message (the source line and a caret
 * under it) start so that the caret is in view: their first `skip`
 * bytes are left out. */
static size_t caret_skip(const text_face *f, const char *msg, float width)
{
    const char *l2 = strchr(msg, '\n'), *l3 = l2 ? strchr(l2 + 1, '\n') : 0;
    if (!l3)
        return 0;
    size_t c = strspn(l3 + 1, " ");
    if (l3[1 + c] != '^')
        return 0;
    float adv = f->glyph[' ' - TEXT_FIRST].advance;
    size_t fit = adv > 0 ? (size_t)(0.6f * width / adv) : c;
    return c > fit ? c - fit : 0;
}

/* The lines of `msg` (an error, or a note) above the equation field. */
static void draw_message(viewer *v, const overlay_layout *l, const char *msg,
                         int face, ui_color c, float *bottom)
{
    ui *u = &v->ui;
    const text_face *f = ui_face(u, face);
    size_t skip = face == TEXT_MONO ? caret_skip(f, msg, l->equation.w) : 0;
    int nlines = 1;
    for (const char *p = msg; *p; p++)
        nlines += *p == '\n';
    const char *line[64];
    size_t len[64];
    float wmax = 0;
    nlines = nlines < 64 ? nlines : 64;
    const char *p = msg;
    for (int i = 0; i < nlines; i++) {
        len[i] = strcspn(p, "\n");
        line[i] = p;
        p += len[i] + (p[len[i]] != '\0');
        size_t k = (i == 1 || i == 2) && skip < len[i] ? skip : 0;
        line[i] += k;
        len[i] -= k;
        float tw = text_width(f, line[i], len[i]);
        wmax = tw > wmax ? tw : wmax;
    }
    if (wmax > l->equation.w - 2 * PAD)
        wmax = l->equation.w - 2 * PAD;
    float lh = (float)f->line, h = lh * (float)nlines + PAD;
    *bottom -= h + 4;
    ui_fill(u, (ui_rect){l->equation.x, *bottom, wmax + 2 * PAD, h}, panel);
    for (int i = 0; i < nlines; i++)
        ui_text(u, face, l->equation.x + PAD,
                *bottom + PAD / 2 + lh * (float)i + (float)f->ascent,
                line[i], len[i], c);
}

static void draw_arrows(viewer *v, const overlay_layout *l)
{
    ui *u = &v->ui;
    static const char *const glyph[2] = {"\xE2\x97\x80", "\xE2\x96\xB6"};
    const ui_rect r[2] = {l->prev, l->next};
    for (int i = 0; i < 2; i++) {
        ui_fill(u, r[i], panel);
        float gw = text_width(ui_face(u, TEXT_SANS), glyph[i], 3);
        ui_text(u, TEXT_SANS, r[i].x + (r[i].w - gw) / 2,
                baseline(v, r[i], TEXT_SANS), glyph[i], 3, white);
    }
}

void overlay_draw(viewer *v, int w, int h)
{
    overlay_layout l;
    overlay_layout_get(v, w, h, &l);
    ui_begin(&v->ui, w, h);
    draw_params(v, &l);
    draw_info(v, w);
    draw_equation(v, &l);
    float bottom = l.equation.y;
    if (v->error[0])
        draw_message(v, &l, v->error, TEXT_MONO, red, &bottom);
    if (v->note[0])
        draw_message(v, &l, v->note, TEXT_SANS, white, &bottom);
    if (v->o->kiosk)
        draw_arrows(v, &l);
    ui_end(&v->ui);
}

/* ---- the equation on one line ---- */

/* Is the statement s (up to its end) a binding "name = ..."? */
static int is_binding(const char *s)
{
    while (*s == ' ')
        s++;
    if (!isalpha((unsigned char)*s) && *s != '_')
        return 0;
    while (isalnum((unsigned char)*s) || *s == '_')
        s++;
    while (*s == ' ')
        s++;
    return *s == '=';
}

/* Append line p..p+n (trimmed, no comment) to out, joined as the parser
 * would read the newline before it: a binding's end becomes "; ". */
static void append_line(char *out, size_t size, const char *p, size_t n)
{
    size_t len = strlen(out);
    if (len > 0) {
        const char *stmt = strrchr(out, ';');
        stmt = stmt ? stmt + 1 : out;
        int depth = 0;
        for (const char *q = stmt; *q; q++)
            depth += (*q == '(') - (*q == ')');
        int cont = depth > 0 || strchr("+-*/^=(", out[len - 1]) ||
                   strchr("+*/^", *p);
        snprintf(out + len, size - len, "%s",
                 is_binding(stmt) && !cont ? "; " : " ");
        len = strlen(out);
    }
    snprintf(out + len, size - len, "%.*s", (int)n, p);
}

void overlay_one_line(const char *source, char *out, size_t size)
{
    out[0] = '\0';
    const char *p = source ? source : "";
    while (*p) {
        size_t n = strcspn(p, "\n");
        size_t m = strcspn(p, "#");
        size_t k = m < n ? m : n;
        const char *a = p;
        while (k > 0 && isspace((unsigned char)*a))
            a++, k--;
        while (k > 0 && isspace((unsigned char)a[k - 1]))
            k--;
        if (k > 0)
            append_line(out, size, a, k);
        p += n + (p[n] != '\0');
    }
}
