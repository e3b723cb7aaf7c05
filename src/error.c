/* Per-thread error messages, and the growable-buffer helper. */
#include "internal.h"

#include <stdlib.h>
#include <string.h>

static _Thread_local char errbuf[2048];

const char *as_error_message(void)
{
    return errbuf;
}

const char *as_status_name(as_status s)
{
    switch (s) {
    case AS_OK: return "ok";
    case AS_ERR_PARSE: return "parse error";
    case AS_ERR_LIMIT: return "limit exceeded";
    case AS_ERR_IO: return "I/O error";
    case AS_ERR_NOMEM: return "out of memory";
    case AS_ERR_GL: return "GL error";
    case AS_ERR_ARG: return "invalid argument";
    case AS_ERR_NUMERIC: return "numerical failure";
    }
    return "unknown error";
}

as_status as__vfail(as_status s, const char *fmt, va_list ap)
{
    vsnprintf(errbuf, sizeof errbuf, fmt, ap);
    return s;
}

as_status as__fail(as_status s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    as__vfail(s, fmt, ap);
    va_end(ap);
    return s;
}

void as__verror_prefix(const char *fmt, va_list ap)
{
    char old[sizeof errbuf];
    memcpy(old, errbuf, sizeof old);
    int n = vsnprintf(errbuf, sizeof errbuf, fmt, ap);
    if (n < 0 || (size_t)n + 2 >= sizeof errbuf)
        return;
    size_t room = sizeof errbuf - (size_t)n;
    errbuf[n] = ':';
    errbuf[n + 1] = ' ';
    memcpy(errbuf + n + 2, old, room - 2);
    errbuf[sizeof errbuf - 1] = '\0';
}

void as__error_prefix(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    as__verror_prefix(fmt, ap);
    va_end(ap);
}

void as__error_clear(void)
{
    errbuf[0] = '\0';
}

void *as__grow(void **p, size_t *cap, size_t need)
{
    if (need <= *cap)
        return *p;
    /* at least double: appending one element at a time stays linear */
    size_t size = need < 2 * *cap ? 2 * *cap : need;
    void *n = realloc(*p, size);
    if (!n)
        return NULL;
    *p = n;
    *cap = size;
    return n;
}
