/* Small helpers: allocation, status texts, messages, snapshot buffers. */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>

#include "internal.h"

void* phs_calloc(size_t count, size_t size) {
    if (count == 0 || size == 0) {
        return calloc(1, size ? size : 1);  /* a valid pointer to one (unused) element */
    }
    if (count > SIZE_MAX / size) {
        return NULL;
    }
    return calloc(count, size);
}

const char* phs_status_text(int status) {
    switch (status) {
    case PHS_OK:
        return "ok";
    case PHS_FAILED:
        return "an evaluation outside the model's domain or not finite";
    case PHS_UNDERFLOW:
        return "step size underflow";
    case PHS_NONFINITE:
        return "a non-finite step size, bound or state";
    case PHS_NOMEM:
        return "out of memory";
    case PHS_BADARG:
        return "an argument out of range";
    case PHS_BADDATA:
        return "a malformed model file";
    case PHS_CALLBACK:
        return "stopped by a callback";
    case PHS_MAXSTEPS:
        return "too many steps";
    case PHS_SINGULAR:
        return "a singular matrix";
    default:
        return "unknown status";
    }
}

int phs_engine_version(void) {
    return PHS_ENGINE_VERSION;
}

void phs_message(char* err, size_t err_size, const char* format, ...) {
    if (err == NULL || err_size == 0) {
        return;
    }
    va_list args;
    va_start(args, format);
    vsnprintf(err, err_size, format, args);
    va_end(args);
}

void phs_put(phs_bytes* b, const void* src, int64_t size) {
    if (b->failed || size < 0 || b->at + size > b->size) {
        b->failed = 1;
        return;
    }
    if (size) {
        memcpy(b->data + b->at, src, (size_t)size);
    }
    b->at += size;
}

void phs_get(phs_bytes* b, void* dst, int64_t size) {
    if (b->failed || size < 0 || b->at + size > b->size) {
        b->failed = 1;
        return;
    }
    if (size) {
        memcpy(dst, b->data + b->at, (size_t)size);
    }
    b->at += size;
}
