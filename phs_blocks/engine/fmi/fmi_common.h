/* What the FMI 2.0 and 3.0 wrappers share: exporting a function, the resource location, the
 * wrapper's own handle (a magic number checked on every call and cleared when freed, so that a
 * freed or foreign handle is refused, not followed). */
#ifndef PHS_FMI_COMMON_H
#define PHS_FMI_COMMON_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

#if defined(_WIN32)
#define FMI_EXPORT __declspec(dllexport)
#elif defined(__GNUC__)
#define FMI_EXPORT __attribute__((visibility("default")))
#else
#define FMI_EXPORT
#endif

#define WRAPPER_MAGIC 0x57534850u /* "PHSW" */

/* A path from a resource location: a file URI (file:///a/b, file:/a/b, file://host/a/b,
 * percent-encoded; file:///C:/x on Windows) or a plain path; malloc'ed, NULL when not a local
 * file. */
static char* fmi_resource_path(const char* location) {
    if (location == NULL) {
        return NULL;
    }
    const char* p = location;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "///", 3) == 0) {
            p += 2;
        } else if (strncmp(p, "//", 2) == 0) { /* file://host/path: only localhost */
            p += 2;
            if (strncmp(p, "localhost", 9) == 0) {
                p += 9;
            } else if (*p != '/') {
                return NULL;
            }
        }
#if defined(_WIN32)
        if (p[0] == '/' && p[1] != '\0' && p[2] == ':') {
            p += 1; /* /C:/x -> C:/x */
        }
#endif
    } else if (strstr(p, "://") != NULL) {
        return NULL;
    }
    size_t n = strlen(p);
    char* out = malloc(n + 1);
    if (out == NULL) {
        return NULL;
    }
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        if (p[i] == '%' && i + 2 < n + 0 + 1 && p[i + 1] && p[i + 2]) {
            char hex[3] = {p[i + 1], p[i + 2], 0};
            char* end = NULL;
            long v = strtol(hex, &end, 16);
            if (end == hex + 2) {
                out[k++] = (char)v;
                i += 2;
                continue;
            }
        }
        out[k++] = p[i];
    }
    out[k] = '\0';
    return out;
}

#endif
