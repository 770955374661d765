/* The model file's container: named arrays of float64 or int64, little-endian (layout in
 * model.c), read once into memory the reader owns. Shared by the model loader and by the
 * standalone FMU, which keeps its signals, outputs and parameters in the same file. */
#include <stdint.h>
#include <stdio.h>

#include "internal.h"

#define FORMAT_VERSION 1u
/* entries far larger than any model, refused before any allocation */
#define MAX_COUNT (INT32_MAX / 16)

uint32_t phs_read_u32(const unsigned char* p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

uint64_t phs_read_u64(const unsigned char* p) {
    return (uint64_t)phs_read_u32(p) | ((uint64_t)phs_read_u32(p + 4) << 32);
}

int phs_blob_parse(const unsigned char* data, size_t size, phs_blob* b) {
    if (size < 16 || memcmp(data, "PHSMODEL", 8) != 0) {
        phs_message(b->err, b->err_size, "not a phs_blocks model file (no PHSMODEL header)");
        return PHS_BADDATA;
    }
    uint32_t version = phs_read_u32(data + 8);
    if (version != FORMAT_VERSION) {
        phs_message(b->err, b->err_size, "model file format %u, this engine reads format %u", version,
                    FORMAT_VERSION);
        return PHS_BADDATA;
    }
    uint32_t count = phs_read_u32(data + 12);
    if (count > 1000000u) {
        phs_message(b->err, b->err_size, "model file with %u entries", count);
        return PHS_BADDATA;
    }
    if (!PHS_ALLOC(b->entries, count)) {
        return PHS_NOMEM;
    }
    size_t at = 16;
    for (uint32_t i = 0; i < count; i++) {
        if (size - at < 4) {
            phs_message(b->err, b->err_size, "model file truncated in entry %u", i);
            return PHS_BADDATA;
        }
        uint32_t len = phs_read_u32(data + at);
        at += 4;
        if (len == 0 || len >= sizeof(b->entries[i].name) || size - at < (size_t)len + 12) {
            phs_message(b->err, b->err_size, "model file: bad name in entry %u", i);
            return PHS_BADDATA;
        }
        memcpy(b->entries[i].name, data + at, len);
        b->entries[i].name[len] = '\0';
        at += len;
        b->entries[i].type = data[at];
        uint64_t n = phs_read_u64(data + at + 4);
        at += 12;
        if ((b->entries[i].type != PHS_BLOB_F64 && b->entries[i].type != PHS_BLOB_I64) || n > (uint64_t)MAX_COUNT ||
            (size - at) / 8 < n) {
            phs_message(b->err, b->err_size, "model file: bad entry %s", b->entries[i].name);
            return PHS_BADDATA;
        }
        b->entries[i].count = (int64_t)n;
        b->entries[i].data = data + at;
        at += (size_t)n * 8;
        b->n = (int)i + 1;
    }
    return PHS_OK;
}

const phs_entry* phs_blob_find(const phs_blob* b, const char* name) {
    for (int i = 0; i < b->n; i++) {
        if (strcmp(b->entries[i].name, name) == 0) {
            return &b->entries[i];
        }
    }
    return NULL;
}


double phs_blob_real(const phs_entry* e, int64_t i) {
    uint64_t bits = phs_read_u64(e->data + 8 * i);
    double v;
    memcpy(&v, &bits, 8);
    return v;
}

int64_t phs_blob_int(const phs_entry* e, int64_t i) {
    return (int64_t)phs_read_u64(e->data + 8 * i);
}

/* -- the public reader ----------------------------------------------------------------------- */
struct phs_file {
    unsigned char* data;
    phs_blob blob;
};

int phs_file_open(const void* data, size_t size, phs_file** out, char* err, size_t err_size) {
    if (out == NULL || (data == NULL && size)) {
        return PHS_BADARG;
    }
    *out = NULL;
    phs_file* f = phs_calloc(1, sizeof *f);
    if (f == NULL || (f->data = phs_calloc(size ? size : 1, 1)) == NULL) {
        free(f);
        return PHS_NOMEM;
    }
    if (size) {
        memcpy(f->data, data, size);
    }
    f->blob.err = err;
    f->blob.err_size = err_size;
    int status = phs_blob_parse(f->data, size, &f->blob);
    f->blob.err = NULL;
    f->blob.err_size = 0;
    if (status != PHS_OK) {
        phs_file_free(f);
        return status;
    }
    *out = f;
    return PHS_OK;
}

void phs_file_free(phs_file* f) {
    if (f == NULL) {
        return;
    }
    free(f->blob.entries);
    free(f->data);
    free(f);
}

int64_t phs_file_count(const phs_file* f, const char* name, int* type) {
    const phs_entry* e = f && name ? phs_blob_find(&f->blob, name) : NULL;
    if (e == NULL) {
        return -1;
    }
    if (type) {
        *type = e->type;
    }
    return e->count;
}

int phs_file_reals(const phs_file* f, const char* name, double* out, int64_t count) {
    const phs_entry* e = f && name ? phs_blob_find(&f->blob, name) : NULL;
    if (e == NULL || e->count != count || (count && out == NULL)) {
        return PHS_BADDATA;
    }
    for (int64_t i = 0; i < count; i++) {
        out[i] = e->type == PHS_BLOB_F64 ? phs_blob_real(e, i) : (double)phs_blob_int(e, i);
    }
    return PHS_OK;
}

int phs_file_ints(const phs_file* f, const char* name, int64_t* out, int64_t count) {
    const phs_entry* e = f && name ? phs_blob_find(&f->blob, name) : NULL;
    if (e == NULL || e->count != count || e->type != PHS_BLOB_I64 || (count && out == NULL)) {
        return PHS_BADDATA;
    }
    for (int64_t i = 0; i < count; i++) {
        out[i] = phs_blob_int(e, i);
    }
    return PHS_OK;
}
