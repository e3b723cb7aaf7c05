/* Files: whole-file reads with a size limit, atomic writes, PNG, PFM and
 * the camera JSON. */
#include "internal.h"

#include <errno.h>
#include <math.h>
#include <png.h>
#include <pthread.h>
#include <zlib.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

as_status as__read_file(const char *path, size_t limit, char **out,
                        size_t *len)
{
    *out = NULL;
    struct stat sb;
    if (stat(path, &sb) != 0)
        return as__fail(AS_ERR_IO, "%s: %s", path, strerror(errno));
    if (S_ISDIR(sb.st_mode))
        return as__fail(AS_ERR_IO, "%s: is a directory, not a file", path);
    if (S_ISREG(sb.st_mode) && (size_t)sb.st_size > limit)
        return as__fail(AS_ERR_LIMIT, "%s: file too large (%lld bytes; the "
                        "limit is %zu)", path, (long long)sb.st_size, limit);
    FILE *f = fopen(path, "rb");
    if (!f)
        return as__fail(AS_ERR_IO, "%s: %s", path, strerror(errno));
    size_t cap = S_ISREG(sb.st_mode) ? (size_t)sb.st_size + 1 : 4096, n = 0;
    char *buf = malloc(cap + 1);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n > limit) {
            free(buf);
            fclose(f);
            return as__fail(AS_ERR_LIMIT, "%s: file too large (the limit is "
                            "%zu bytes)", path, limit);
        }
        if (got == 0)
            break;
        if (n == cap) {
            char *nb = realloc(buf, 2 * cap + 1);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    int err = ferror(f);
    fclose(f);
    if (!buf)
        return as__fail(AS_ERR_NOMEM, "%s: out of memory", path);
    if (err) {
        free(buf);
        return as__fail(AS_ERR_IO, "%s: read error", path);
    }
    buf[n] = '\0';
    *out = buf;
    if (len)
        *len = n;
    return AS_OK;
}

/* The file is written under a temporary name and renamed over `path`: an
 * existing directory, device or FIFO there is refused, not replaced. */
FILE *as__atomic_open(const char *path, char *tmp, size_t tmpsize)
{
    struct stat sb;
    if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
        as__fail(AS_ERR_IO, "%s: %s", path, S_ISDIR(sb.st_mode)
                 ? "is a directory, not a file" : "not a regular file");
        return NULL;
    }
    if ((size_t)snprintf(tmp, tmpsize, "%s.tmp.XXXXXX", path) >= tmpsize) {
        as__fail(AS_ERR_IO, "%s: path too long", path);
        return NULL;
    }
    int fd = mkstemp(tmp);
    if (fd < 0) {
        as__fail(AS_ERR_IO, "%s: cannot write: %s", path, strerror(errno));
        return NULL;
    }
    FILE *f = fdopen(fd, "wb");
    if (!f) {
        as__fail(AS_ERR_IO, "%s: %s", path, strerror(errno));
        close(fd);
        unlink(tmp);
    }
    return f;
}

as_status as__atomic_commit(FILE *f, const char *tmp, const char *path)
{
    int bad = ferror(f);
    if (fflush(f) != 0)
        bad = 1;
    if (fchmod(fileno(f), 0644) != 0)
        bad = 1;
    if (fclose(f) != 0 || bad) {
        unlink(tmp);
        return as__fail(AS_ERR_IO, "%s: write failed: %s", path,
                        strerror(errno ? errno : EIO));
    }
    if (rename(tmp, path) != 0) {
        int e = errno;
        unlink(tmp);
        return as__fail(AS_ERR_IO, "%s: %s", path, strerror(e));
    }
    return AS_OK;
}

void as__atomic_abort(FILE *f, const char *tmp)
{
    if (f)
        fclose(f);
    unlink(tmp);
}

/* ---- PNG ---- */

/* The PNG writer is the project's own (libpng reads): the filtered rows
 * are cut into parts, each deflated on a thread of its own with zlib at
 * its fastest level and ended with a sync flush, and the parts' raw
 * deflate data joined make one zlib stream (their Adler-32s combined).
 * libpng deflates on one thread: at level 1 with the Up filter it took
 * 3.4, 8.1 and 24.8 ms at 300^2, 512^2 and 1024^2 against 1.9, 4.1 and
 * 10.8 ms here, on 2 cores, for bytes within 0.6% (docs/DESIGN.md, "PNG
 * on several threads"). The parts depend on the image's size alone, so
 * a file's bytes do not depend on the machine. */

/* Filtered bytes a part holds at most (unless the cap of parts makes
 * them longer), and parts at most. */
#define PNG_PART_BYTES (96 * 1024)
#define PNG_PARTS_MAX 8

typedef struct png_part {
    const uint8_t *px;  /* the image, rows bottom to top                 */
    size_t rb;          /* bytes of a row                                */
    int h, r0, r1;      /* the file's rows r0..r1-1 (0: the top one)     */
    int last;           /* the stream's last part: Z_FINISH             */
    uint8_t *out;       /* its raw deflate data, nout bytes (malloc'ed) */
    size_t nout, cap;
    uLong adler;        /* Adler-32 of its filtered bytes                */
    int ok;
} png_part;

/* More room in the part's output for z (twice as much). */
static int part_grow(png_part *p, z_stream *z)
{
    size_t used = p->cap - z->avail_out, cap = 2 * p->cap;
    uint8_t *o = realloc(p->out, cap);
    if (!o)
        return 0;
    p->out = o;
    p->cap = cap;
    z->next_out = o + used;
    z->avail_out = (uInt)(cap - used);
    return 1;
}

/* Deflate the filter byte and row in `line` (rb + 1 bytes) with flush. */
static int part_row(png_part *p, z_stream *z, uint8_t *line, int flush)
{
    z->next_in = line;
    z->avail_in = (uInt)(p->rb + 1);
    for (;;) {
        int rc = deflate(z, flush);
        if (rc == Z_STREAM_ERROR)
            return 0;
        if (flush == Z_FINISH ? rc == Z_STREAM_END
                              : z->avail_in == 0 && z->avail_out > 0)
            return 1;
        if (z->avail_out == 0 && !part_grow(p, z))
            return 0;
    }
}

/* One part: its rows with the Up filter (the row above from the image,
 * zeros above the top), deflated. */
static void *part_run(void *arg)
{
    png_part *p = arg;
    z_stream z;
    memset(&z, 0, sizeof z);
    uint8_t *line = malloc(p->rb + 1);
    if (!line || deflateInit2(&z, 1, Z_DEFLATED, -15, 8,
                              Z_DEFAULT_STRATEGY) != Z_OK) {
        free(line);
        return NULL;
    }
    p->cap = deflateBound(&z, (uLong)((p->rb + 1) * (p->r1 - p->r0))) + 64;
    p->out = malloc(p->cap);
    z.next_out = p->out;
    z.avail_out = (uInt)p->cap;
    p->adler = adler32(0, Z_NULL, 0);
    int ok = p->out != NULL;
    for (int r = p->r0; ok && r < p->r1; r++) {
        const uint8_t *cur = p->px + (size_t)(p->h - 1 - r) * p->rb;
        const uint8_t *up = r > 0 ? cur + p->rb : NULL;
        line[0] = 2; /* Up */
        for (size_t i = 0; i < p->rb; i++)
            line[1 + i] = (uint8_t)(cur[i] - (up ? up[i] : 0));
        p->adler = adler32(p->adler, line, (uInt)(p->rb + 1));
        int flush = r + 1 < p->r1 ? Z_NO_FLUSH
                    : p->last     ? Z_FINISH
                                  : Z_SYNC_FLUSH;
        ok = part_row(p, &z, line, flush);
    }
    p->nout = p->cap - z.avail_out;
    p->ok = ok;
    deflateEnd(&z);
    free(line);
    return NULL;
}

static void be32(uint8_t *b, uint32_t v)
{
    b[0] = (uint8_t)(v >> 24);
    b[1] = (uint8_t)(v >> 16);
    b[2] = (uint8_t)(v >> 8);
    b[3] = (uint8_t)v;
}

/* A chunk whose data is the n pieces d[i] of len[i] bytes. */
static int put_chunk(FILE *f, const char *type, int n, const void *const *d,
                     const size_t *len)
{
    uint8_t b[4];
    size_t total = 0;
    for (int i = 0; i < n; i++)
        total += len[i];
    if (total > 0x7fffffffu)
        return 0;
    be32(b, (uint32_t)total);
    uLong crc = crc32(0, (const Bytef *)type, 4);
    int ok = fwrite(b, 1, 4, f) == 4 && fwrite(type, 1, 4, f) == 4;
    for (int i = 0; ok && i < n; i++) {
        crc = crc32(crc, d[i], (uInt)len[i]);
        ok = fwrite(d[i], 1, len[i], f) == len[i];
    }
    be32(b, (uint32_t)crc);
    return ok && fwrite(b, 1, 4, f) == 4;
}

/* The chunks before the image data: IHDR and a tEXt per text chunk
 * (keywords of 1 to 79 bytes, checked by the caller). */
static int put_header(FILE *f, int w, int h, int channels,
                      const as_text_chunk *text, int ntext)
{
    static const uint8_t sig[8] = {137, 'P', 'N', 'G', '\r', '\n', 26, '\n'};
    uint8_t ihdr[13] = {0};
    be32(ihdr, (uint32_t)w);
    be32(ihdr + 4, (uint32_t)h);
    ihdr[8] = 8;                       /* bits per channel      */
    ihdr[9] = channels == 4 ? 6 : 2;   /* RGBA or RGB           */
    const void *d[3] = {ihdr};
    size_t len[3] = {sizeof ihdr};
    int ok = fwrite(sig, 1, 8, f) == 8 && put_chunk(f, "IHDR", 1, d, len);
    for (int i = 0; ok && i < ntext; i++) {
        d[0] = text[i].key;
        len[0] = strlen(text[i].key) + 1; /* with its NUL */
        d[1] = text[i].text;
        len[1] = strlen(text[i].text);
        ok = put_chunk(f, "tEXt", 2, d, len);
    }
    return ok;
}

/* The parts deflated, parts 1.. on threads of their own (inline where a
 * thread does not start). 0 if one failed (out of memory). */
static int run_parts(png_part *pt, int np)
{
    pthread_t th[PNG_PARTS_MAX];
    int started[PNG_PARTS_MAX] = {0};
    for (int i = 1; i < np; i++)
        started[i] = pthread_create(&th[i], NULL, part_run, &pt[i]) == 0;
    part_run(&pt[0]);
    int ok = 1;
    for (int i = 0; i < np; i++) {
        if (i > 0 && started[i])
            pthread_join(th[i], NULL);
        else if (i > 0)
            part_run(&pt[i]);
        ok &= pt[i].ok;
    }
    return ok;
}

/* The image data: the zlib header, the parts' deflate data, the combined
 * Adler-32, as one IDAT chunk per part. */
static int put_data(FILE *f, const png_part *pt, int np)
{
    static const uint8_t zhdr[2] = {0x78, 0x01}; /* deflate, fastest */
    uLong adler = pt[0].adler;
    for (int i = 1; i < np; i++)
        adler = adler32_combine(adler, pt[i].adler,
                                (z_off_t)((pt[i].rb + 1) *
                                          (size_t)(pt[i].r1 - pt[i].r0)));
    uint8_t tail[4];
    be32(tail, (uint32_t)adler);
    int ok = 1;
    for (int i = 0; ok && i < np; i++) {
        const void *d[3];
        size_t len[3];
        int n = 0;
        if (i == 0)
            d[n] = zhdr, len[n++] = 2;
        d[n] = pt[i].out, len[n++] = pt[i].nout;
        if (i == np - 1)
            d[n] = tail, len[n++] = 4;
        ok = put_chunk(f, "IDAT", n, d, len);
    }
    return ok && put_chunk(f, "IEND", 0, NULL, NULL);
}

static as_status write_png_rows(FILE *f, int w, int h, int channels,
                                const uint8_t *px, const as_text_chunk *text,
                                int ntext, char *msg, size_t msize)
{
    size_t rb = (size_t)w * channels;
    size_t per = AS_MAX(1, PNG_PART_BYTES / (rb + 1));
    int np = (int)AS_MIN((size_t)PNG_PARTS_MAX,
                         AS_MIN((size_t)h, ((size_t)h + per - 1) / per));
    png_part pt[PNG_PARTS_MAX];
    memset(pt, 0, sizeof pt);
    for (int i = 0; i < np; i++)
        pt[i] = (png_part){.px = px, .rb = rb, .h = h,
                           .r0 = (int)((long long)h * i / np),
                           .r1 = (int)((long long)h * (i + 1) / np),
                           .last = i == np - 1};
    as_status st = AS_OK;
    if (!run_parts(pt, np)) {
        st = AS_ERR_NOMEM;
        snprintf(msg, msize, "out of memory");
    } else if (!put_header(f, w, h, channels, text, ntext) ||
               !put_data(f, pt, np)) {
        st = AS_ERR_IO;
        snprintf(msg, msize, "write failed");
    }
    for (int i = 0; i < np; i++)
        free(pt[i].out);
    return st;
}

as_status as_write_png(const char *path, int width, int height, int channels,
                       const uint8_t *pixels, const as_text_chunk *text,
                       int ntext)
{
    if (channels != 3 && channels != 4)
        return as__fail(AS_ERR_ARG, "PNG: %d channels (3 or 4 allowed)",
                        channels);
    if (width < 1 || height < 1)
        return as__fail(AS_ERR_ARG, "PNG: image size %dx%d", width, height);
    for (int i = 0; i < ntext; i++) {
        size_t k = strlen(text[i].key);
        if (k < 1 || k > 79)
            return as__fail(AS_ERR_ARG, "PNG: text keyword '%s': 1 to 79 "
                            "bytes", text[i].key);
    }
    char tmp[4096], msg[64];
    FILE *f = as__atomic_open(path, tmp, sizeof tmp);
    if (!f)
        return AS_ERR_IO;
    as_status st = write_png_rows(f, width, height, channels, pixels, text,
                                  ntext, msg, sizeof msg);
    if (st != AS_OK) {
        as__atomic_abort(f, tmp);
        return as__fail(st, "%s: PNG: %s", path, msg);
    }
    return as__atomic_commit(f, tmp, path);
}

as_status as_read_png(const char *path, int *width, int *height,
                      uint8_t **pixels)
{
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    *pixels = NULL;
    if (!png_image_begin_read_from_file(&img, path))
        return as__fail(AS_ERR_IO, "%s: %s", path, img.message);
    img.format = PNG_FORMAT_RGBA;
    size_t stride = (size_t)img.width * 4;
    uint8_t *buf = malloc(stride * img.height);
    if (!buf) {
        png_image_free(&img);
        return as__fail(AS_ERR_NOMEM, "%s: out of memory", path);
    }
    /* A negative stride stores the rows bottom to top. */
    if (!png_image_finish_read(&img, NULL, buf, -(png_int_32)stride, NULL)) {
        free(buf);
        return as__fail(AS_ERR_IO, "%s: %s", path, img.message);
    }
    *width = (int)img.width;
    *height = (int)img.height;
    *pixels = buf;
    return AS_OK;
}

/* ---- PFM ---- */

as_status as_write_pfm(const char *path, int width, int height,
                       const float *data)
{
    char tmp[4096];
    FILE *f = as__atomic_open(path, tmp, sizeof tmp);
    if (!f)
        return AS_ERR_IO;
    fprintf(f, "Pf\n%d %d\n-1.0\n", width, height);
    size_t n = (size_t)width * height;
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        uint8_t b[4];
        memcpy(&u, &data[i], 4);
        for (int k = 0; k < 4; k++)
            b[k] = (uint8_t)(u >> (8 * k)); /* little-endian */
        if (fwrite(b, 1, 4, f) != 4)
            break;
    }
    return as__atomic_commit(f, tmp, path);
}

as_status as_write_pgm(const char *path, int width, int height,
                       const uint8_t *gray)
{
    char tmp[4096];
    FILE *f = as__atomic_open(path, tmp, sizeof tmp);
    if (!f)
        return AS_ERR_IO;
    fprintf(f, "P5\n%d %d\n255\n", width, height);
    for (int q = height - 1; q >= 0; q--) /* the file's first row is the top */
        if (fwrite(gray + (size_t)q * width, 1, (size_t)width, f) !=
            (size_t)width)
            break;
    return as__atomic_commit(f, tmp, path);
}

as_status as_read_pfm(const char *path, int *width, int *height,
                      float **data)
{
    *data = NULL;
    FILE *f = fopen(path, "rb");
    if (!f)
        return as__fail(AS_ERR_IO, "%s: %s", path, strerror(errno));
    char magic[3] = {0};
    double scale;
    int w, h;
    if (fscanf(f, "%2s %d %d %lf", magic, &w, &h, &scale) != 4 ||
        strcmp(magic, "Pf") != 0 || w < 1 || h < 1 ||
        w > AS_MAX_IMAGE_SIDE || h > AS_MAX_IMAGE_SIDE || fgetc(f) != '\n') {
        fclose(f);
        return as__fail(AS_ERR_IO, "%s: not a single-channel PFM file", path);
    }
    size_t n = (size_t)w * h;
    float *buf = malloc(n * sizeof *buf);
    int little = scale < 0;
    for (size_t i = 0; buf && i < n; i++) {
        uint8_t b[4];
        if (fread(b, 1, 4, f) != 4) {
            free(buf);
            fclose(f);
            return as__fail(AS_ERR_IO, "%s: truncated PFM data", path);
        }
        uint32_t u = little ? (uint32_t)b[0] | (uint32_t)b[1] << 8 |
                                  (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24
                            : (uint32_t)b[3] | (uint32_t)b[2] << 8 |
                                  (uint32_t)b[1] << 16 | (uint32_t)b[0] << 24;
        memcpy(&buf[i], &u, 4);
    }
    fclose(f);
    if (!buf)
        return as__fail(AS_ERR_NOMEM, "%s: out of memory", path);
    *width = w;
    *height = h;
    *data = buf;
    return AS_OK;
}

/* ---- camera JSON ---- */

static void json_vec(FILE *f, const double v[3])
{
    fprintf(f, "[%.17g,%.17g,%.17g]", v[0], v[1], v[2]);
}

static void json_corners(FILE *f, const double c[4][3])
{
    fputc('[', f);
    for (int i = 0; i < 4; i++) {
        if (i)
            fputc(',', f);
        json_vec(f, c[i]);
    }
    fputc(']', f);
}

/* JSON has no NaN or infinity. */
static int json_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static int json_corners_finite(const double c[4][3])
{
    for (int i = 0; i < 4; i++)
        if (!json_finite(c[i], 3))
            return 0;
    return 1;
}

as_status as_write_camera_json(const char *path, const as_frustum *fr,
                               const as_clip *clip_in)
{
    as_clip clip;
    as_clip_resolve(clip_in, &clip);
    if (!json_corners_finite(fr->near) || !json_corners_finite(fr->far) ||
        !json_finite(fr->eye, 3) || !json_finite(fr->forward, 3) ||
        !json_finite(clip.center, 3) || !json_finite(&clip.radius, 1) ||
        !json_finite(clip.lo, 3) || !json_finite(clip.hi, 3))
        return as__fail(AS_ERR_NUMERIC, "%s: the camera is not finite",
                        path);
    char tmp[4096];
    FILE *f = as__atomic_open(path, tmp, sizeof tmp);
    if (!f)
        return AS_ERR_IO;
    fprintf(f, "{\"width\":%d,\"height\":%d,\"near\":", fr->width,
            fr->height);
    json_corners(f, fr->near);
    fputs(",\"far\":", f);
    json_corners(f, fr->far);
    fputs(",\"clip\":", f);
    if (clip.kind == AS_CLIP_SPHERE) {
        fputs("{\"sphere\":{\"center\":", f);
        json_vec(f, clip.center);
        fprintf(f, ",\"radius\":%.17g}}", clip.radius);
    } else if (clip.kind == AS_CLIP_BOX) {
        fputs("{\"box\":{\"min\":", f);
        json_vec(f, clip.lo);
        fputs(",\"max\":", f);
        json_vec(f, clip.hi);
        fputs("}}", f);
    } else {
        fputs("null", f);
    }
    fprintf(f, ",\"projection\":\"%s\",\"eye\":",
            fr->orthographic ? "orthographic" : "perspective");
    json_vec(f, fr->eye);
    fputs(",\"forward\":", f);
    json_vec(f, fr->forward);
    fputs("}\n", f);
    return as__atomic_commit(f, tmp, path);
}
