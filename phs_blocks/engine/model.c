/* The model file: named arrays of the frozen plan, read and checked into a phs_model.
 *
 * Layout (little-endian): "PHSMODEL", uint32 format version, uint32 number of entries, then per
 * entry uint32 name length, the name (no terminator), uint8 type (1 float64, 2 int64), three
 * padding bytes, uint64 element count and the elements. Names are those of
 * phs_blocks.engine.model_file; entries the engine does not know are ignored (an FMU's file
 * carries its signals and outputs too). Every index is checked against the size it indexes, so
 * that a damaged file is refused with a message instead of read out of bounds.
 */
#include <stdint.h>
#include <stdio.h>

#include "internal.h"

/* sizes far beyond any model, so that products of counts stay far from overflow */
#define MAX_COUNT (INT32_MAX / 16)

static int missing(const phs_blob* b, const char* name) {
    phs_message(b->err, b->err_size, "model file: no entry %s", name);
    return PHS_BADDATA;
}

/* An integer scalar within [lo, hi]. */
static int get_int(const phs_blob* b, const char* name, int lo, int hi, int* out) {
    const phs_entry* e = phs_blob_find(b, name);
    if (e == NULL) {
        return missing(b, name);
    }
    if (e->type != PHS_BLOB_I64 || e->count != 1) {
        phs_message(b->err, b->err_size, "model file: %s must be one integer", name);
        return PHS_BADDATA;
    }
    int64_t v = (int64_t)phs_read_u64(e->data);
    if (v < lo || v > hi) {
        phs_message(b->err, b->err_size, "model file: %s = %lld outside [%d, %d]", name, (long long)v, lo, hi);
        return PHS_BADDATA;
    }
    *out = (int)v;
    return PHS_OK;
}

/* `count` integers each within [0, bound); count < 0: any count, written to *got. */
static int get_index(const phs_blob* b, const char* name, int64_t count, int bound, int** out, int* got) {
    const phs_entry* e = phs_blob_find(b, name);
    if (e == NULL) {
        return missing(b, name);
    }
    if (e->type != PHS_BLOB_I64 || (count >= 0 && e->count != count)) {
        phs_message(b->err, b->err_size, "model file: %s must be %lld integers, has %lld", name,
                    (long long)count, (long long)e->count);
        return PHS_BADDATA;
    }
    if (!PHS_ALLOC(*out, e->count)) {
        return PHS_NOMEM;
    }
    for (int64_t i = 0; i < e->count; i++) {
        int64_t v = (int64_t)phs_read_u64(e->data + 8 * i);
        if (v < 0 || v >= bound) {
            phs_message(b->err, b->err_size, "model file: %s[%lld] = %lld outside [0, %d)", name, (long long)i,
                        (long long)v, bound);
            return PHS_BADDATA;
        }
        (*out)[i] = (int)v;
    }
    if (got != NULL) {
        *got = (int)e->count;
    }
    return PHS_OK;
}

/* `count` finite doubles (count < 0: any count, written to *got). */
static int get_real(const phs_blob* b, const char* name, int64_t count, double** out, int* got) {
    const phs_entry* e = phs_blob_find(b, name);
    if (e == NULL) {
        return missing(b, name);
    }
    if (e->type != PHS_BLOB_F64 || (count >= 0 && e->count != count)) {
        phs_message(b->err, b->err_size, "model file: %s must be %lld numbers, has %lld", name, (long long)count,
                    (long long)e->count);
        return PHS_BADDATA;
    }
    if (!PHS_ALLOC(*out, e->count)) {
        return PHS_NOMEM;
    }
    for (int64_t i = 0; i < e->count; i++) {
        uint64_t bits = phs_read_u64(e->data + 8 * i);
        double v;
        memcpy(&v, &bits, 8);
        if (!isfinite(v)) {
            phs_message(b->err, b->err_size, "model file: %s[%lld] is not finite", name, (long long)i);
            return PHS_BADDATA;
        }
        (*out)[i] = v;
    }
    if (got != NULL) {
        *got = (int)e->count;
    }
    return PHS_OK;
}

static int get_csr(const phs_blob* b, const char* name, int rows, int cols, phs_csr* A) {
    char key[128];
    int nnz = 0, nd = 0;
    A->rows = rows;
    A->cols = cols;
    snprintf(key, sizeof key, "%s.indices", name);
    PHS_CHECK(get_index(b, key, -1, cols, &A->indices, &nnz));
    snprintf(key, sizeof key, "%s.data", name);
    PHS_CHECK(get_real(b, key, nnz, &A->data, &nd));
    snprintf(key, sizeof key, "%s.indptr", name);
    PHS_CHECK(get_index(b, key, (int64_t)rows + 1, nnz + 1, &A->indptr, NULL));
    if (A->indptr[0] != 0 || A->indptr[rows] != nnz) {
        phs_message(b->err, b->err_size, "model file: %s.indptr does not span its %d entries", name, nnz);
        return PHS_BADDATA;
    }
    for (int i = 0; i < rows; i++) {
        if (A->indptr[i + 1] < A->indptr[i]) {
            phs_message(b->err, b->err_size, "model file: %s.indptr decreases at row %d", name, i);
            return PHS_BADDATA;
        }
    }
    A->nnz = nnz;
    return PHS_OK;
}

static void free_csr(phs_csr* A) {
    free(A->indptr);
    free(A->indices);
    free(A->data);
}

/* What each builtin kernel reads: local variables (0: any), parameter columns (at least),
 * own variables / acted velocities, port slots. */
typedef struct {
    const char* name;
    int kind, nl, npar, n_own, nslots;
} kernel_spec;

static const kernel_spec KERNELS[] = {
    {"", 0, 0, 0, 0, 0},
    {"chamber_energy", PHS_ENERGY, 4, 7, 0, 0},
    {"chamber_ports", PHS_PORTS, 4, 7, 2, 1},
    {"hydraulic_ports", PHS_PORTS, 2, 2, 1, 1},
    {"chamber_energy_relative", PHS_ENERGY, 5, 7, 0, 0},
    {"chamber_ports_relative", PHS_PORTS, 5, 7, 2, 1},
    {"hydraulic_ports_relative", PHS_PORTS, 3, 2, 1, 2},
    {"corotational_energy", PHS_ENERGY, 0, 3, 0, 0},
    {"corotational_damping", PHS_DISSIPATION, 0, 5, 0, 0},
};
#define N_KERNELS ((int)(sizeof KERNELS / sizeof KERNELS[0]))

int phs_kernel_id(const char* name, int* kind) {
    for (int id = 1; id < N_KERNELS; id++) {
        if (strcmp(KERNELS[id].name, name) == 0) {
            if (kind != NULL) {
                *kind = KERNELS[id].kind;
            }
            return id;
        }
    }
    return 0;
}

static int check_kernel(const phs_blob* b, const char* group, int id, int kind, int nl, int npar, int n_own, int nslots) {
    if (id == 0) {
        return PHS_OK;  /* external: set by phs_model_set_kernel */
    }
    if (id < 0 || id >= N_KERNELS || KERNELS[id].kind != kind) {
        phs_message(b->err, b->err_size, "model file: %s names kernel %d, which is not one of its kind", group, id);
        return PHS_BADDATA;
    }
    const kernel_spec* k = &KERNELS[id];
    int nl_ok = k->nl ? nl == k->nl : (nl == 3 || nl == 6);
    if (!nl_ok || npar < k->npar || (k->n_own && n_own != k->n_own) || (k->nslots && nslots != k->nslots)) {
        phs_message(b->err, b->err_size,
                    "model file: %s (kernel %s) has %d local variables, %d parameters, %d own, %d slots", group,
                    k->name, nl, npar, n_own, nslots);
        return PHS_BADDATA;
    }
    return PHS_OK;
}

static int load_energy(const phs_blob* b, phs_model* M, int g) {
    char key[128];
    phs_energy_group* G = &M->energy[g];
    int* dims = NULL;
    snprintf(key, sizeof key, "energy.%d.dims", g);
    PHS_CHECK(get_index(b, key, 3, MAX_COUNT, &dims, NULL));
    G->nb = dims[0];
    G->nl = dims[1];
    G->npar = dims[2];
    free(dims);
    if (G->nb < 1 || G->nl < 1 || (int64_t)G->nb * G->nl * G->nl > MAX_COUNT) {
        phs_message(b->err, b->err_size, "model file: energy group %d is empty or too large", g);
        return PHS_BADDATA;
    }
    snprintf(key, sizeof key, "energy.%d.kernel", g);
    PHS_CHECK(get_int(b, key, 0, N_KERNELS - 1, &G->kernel));
    snprintf(key, sizeof key, "energy group %d", g);
    PHS_CHECK(check_kernel(b, key, G->kernel, PHS_ENERGY, G->nl, G->npar, 0, 0));
    G->fn = phs_builtin_energy(G->kernel);
    snprintf(key, sizeof key, "energy.%d.par", g);
    PHS_CHECK(get_real(b, key, (int64_t)G->nb * G->npar, &G->par, NULL));
    snprintf(key, sizeof key, "energy.%d.idx", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->nl, M->n, &G->idx, NULL));
    snprintf(key, sizeof key, "energy.%d.hess_at", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->nl * G->nl, M->n_de, &G->hess_at, NULL));
    return PHS_OK;
}

static int load_ports(const phs_blob* b, phs_model* M, int g) {
    char key[128];
    phs_port_group* G = &M->portg[g];
    int* dims = NULL;
    snprintf(key, sizeof key, "ports.%d.dims", g);
    PHS_CHECK(get_index(b, key, 6, MAX_COUNT, &dims, NULL));
    G->nb = dims[0];
    G->nl = dims[1];
    G->npar = dims[2];
    G->n_own = dims[3];
    G->nslots = dims[4];
    G->ndyn = dims[5];
    free(dims);
    if (G->nb < 1 || G->nl < 1 || G->n_own < 1 || G->n_own > G->nl || G->nslots < 1 || G->ndyn > G->nslots ||
        (int64_t)G->nb * G->nslots * G->n_own * G->nl > MAX_COUNT) {
        phs_message(b->err, b->err_size, "model file: port group %d has inconsistent sizes", g);
        return PHS_BADDATA;
    }
    snprintf(key, sizeof key, "ports.%d.kernel", g);
    PHS_CHECK(get_int(b, key, 0, N_KERNELS - 1, &G->kernel));
    snprintf(key, sizeof key, "port group %d", g);
    PHS_CHECK(check_kernel(b, key, G->kernel, PHS_PORTS, G->nl, G->npar, G->n_own, G->nslots));
    G->fn = phs_builtin_ports(G->kernel);
    snprintf(key, sizeof key, "ports.%d.par", g);
    PHS_CHECK(get_real(b, key, (int64_t)G->nb * G->npar, &G->par, NULL));
    snprintf(key, sizeof key, "ports.%d.idx", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->nl, M->n, &G->idx, NULL));
    if (!PHS_ALLOC(G->ports, G->ndyn)) {
        return PHS_NOMEM;
    }
    for (int d = 0; d < G->ndyn; d++) {
        phs_dynamic_port* P = &G->ports[d];
        snprintf(key, sizeof key, "ports.%d.%d.slot", g, d);
        PHS_CHECK(get_int(b, key, 0, G->nslots - 1, &P->slot));
        snprintf(key, sizeof key, "ports.%d.%d.used", g, d);
        PHS_CHECK(get_index(b, key, -1, G->nb, &P->used, &P->nu));
        snprintf(key, sizeof key, "ports.%d.%d.column", g, d);
        PHS_CHECK(get_index(b, key, P->nu, M->n_ports, &P->column, NULL));
        snprintf(key, sizeof key, "ports.%d.%d.own", g, d);
        PHS_CHECK(get_index(b, key, (int64_t)P->nu * G->n_own, M->n, &P->own, NULL));
        snprintf(key, sizeof key, "ports.%d.%d.g_at", g, d);
        PHS_CHECK(get_index(b, key, (int64_t)P->nu * G->n_own, M->np, &P->g_at, NULL));
        snprintf(key, sizeof key, "ports.%d.%d.dy_at", g, d);
        PHS_CHECK(get_index(b, key, (int64_t)P->nu * G->nl, M->n_dy, &P->dy_at, NULL));
        snprintf(key, sizeof key, "ports.%d.%d.ds_at", g, d);
        PHS_CHECK(get_index(b, key, (int64_t)P->nu * G->n_own * G->nl, M->n_df, &P->ds_at, NULL));
    }
    return PHS_OK;
}

static int load_dissipation(const phs_blob* b, phs_model* M, int g) {
    char key[128];
    phs_dissipation_group* G = &M->diss[g];
    int* dims = NULL;
    snprintf(key, sizeof key, "dissipation.%d.dims", g);
    PHS_CHECK(get_index(b, key, 4, MAX_COUNT, &dims, NULL));
    G->nb = dims[0];
    G->na = dims[1];
    G->nl = dims[2];
    G->npar = dims[3];
    free(dims);
    if (G->nb < 1 || G->na < 1 || G->nl < 1 || G->na > G->nl || (int64_t)G->nb * G->na * G->na * G->nl > MAX_COUNT) {
        phs_message(b->err, b->err_size, "model file: dissipation group %d has inconsistent sizes", g);
        return PHS_BADDATA;
    }
    snprintf(key, sizeof key, "dissipation.%d.kernel", g);
    PHS_CHECK(get_int(b, key, 0, N_KERNELS - 1, &G->kernel));
    snprintf(key, sizeof key, "dissipation group %d", g);
    PHS_CHECK(check_kernel(b, key, G->kernel, PHS_DISSIPATION, G->nl, G->npar, 0, 0));
    if (G->kernel && G->na != G->nl) {
        phs_message(b->err, b->err_size, "model file: dissipation group %d: the co-rotational damping acts on "
                    "all its local variables", g);
        return PHS_BADDATA;
    }
    G->fn = phs_builtin_dissipation(G->kernel);
    snprintf(key, sizeof key, "dissipation.%d.par", g);
    PHS_CHECK(get_real(b, key, (int64_t)G->nb * G->npar, &G->par, NULL));
    snprintf(key, sizeof key, "dissipation.%d.acted", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->na, M->n, &G->acted, NULL));
    snprintf(key, sizeof key, "dissipation.%d.idx", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->nl, M->n, &G->idx, NULL));
    snprintf(key, sizeof key, "dissipation.%d.R_at", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->na * G->na, M->n_df, &G->R_at, NULL));
    snprintf(key, sizeof key, "dissipation.%d.dR_at", g);
    PHS_CHECK(get_index(b, key, (int64_t)G->nb * G->na * G->nl, M->n_df, &G->dR_at, NULL));
    return PHS_OK;
}

static int load(const phs_blob* b, phs_model* M) {
    PHS_CHECK(get_int(b, "n", 1, MAX_COUNT, &M->n));
    PHS_CHECK(get_int(b, "m", 0, MAX_COUNT, &M->m));
    PHS_CHECK(get_int(b, "n_ports", 0, MAX_COUNT, &M->n_ports));
    int n = M->n;
    PHS_CHECK(get_real(b, "x_rest", n, &M->x_rest, NULL));
    PHS_CHECK(get_index(b, "kinetic", -1, n, &M->kin, &M->n_kin));
    PHS_CHECK(get_csr(b, "K", n, n, &M->K));
    PHS_CHECK(get_csr(b, "JR", n, n, &M->JR));
    PHS_CHECK(get_csr(b, "R", n, n, &M->R));
    PHS_CHECK(get_csr(b, "C", M->n_ports, M->n_ports, &M->C));
    PHS_CHECK(get_csr(b, "B", M->n_ports, M->m, &M->B));
    PHS_CHECK(get_csr(b, "mass", M->n_kin, M->n_kin, &M->mass));
    PHS_CHECK(get_index(b, "p_rows", -1, n, &M->p_rows, &M->np));
    PHS_CHECK(get_index(b, "p_cols", M->np, M->n_ports, &M->p_cols, NULL));
    PHS_CHECK(get_real(b, "p_const", M->np, &M->p_const, NULL));
    PHS_CHECK(get_index(b, "de_rows", -1, n, &M->de_rows, &M->n_de));
    PHS_CHECK(get_index(b, "de_cols", M->n_de, n, &M->de_cols, NULL));
    PHS_CHECK(get_real(b, "de_const", M->n_de, &M->de_const, NULL));
    PHS_CHECK(get_index(b, "dy_rows", -1, M->n_ports, &M->dy_rows, &M->n_dy));
    PHS_CHECK(get_index(b, "dy_cols", M->n_dy, n, &M->dy_cols, NULL));
    PHS_CHECK(get_index(b, "df_rows", -1, n, &M->df_rows, &M->n_df));
    PHS_CHECK(get_index(b, "df_cols", M->n_df, n, &M->df_cols, NULL));
    PHS_CHECK(get_real(b, "df_const", M->n_df, &M->df_const, NULL));
    PHS_CHECK(get_int(b, "n_cdy", 0, MAX_COUNT, &M->n_cdy));
    PHS_CHECK(get_index(b, "pde_a", -1, M->np, &M->pde_a, &M->n_pde));
    PHS_CHECK(get_index(b, "pde_b", M->n_pde, M->n_de, &M->pde_b, NULL));
    PHS_CHECK(get_index(b, "pde_c", M->n_pde, M->n_dy, &M->pde_c, NULL));
    PHS_CHECK(get_real(b, "cdy_coef", -1, &M->cdy_coef, &M->n_cdyt));
    PHS_CHECK(get_index(b, "cdy_b", M->n_cdyt, M->n_dy, &M->cdy_b, NULL));
    PHS_CHECK(get_index(b, "cdy_c", M->n_cdyt, M->n_cdy, &M->cdy_c, NULL));
    PHS_CHECK(get_real(b, "jrh_coef", -1, &M->jrh_coef, &M->n_jrh));
    PHS_CHECK(get_index(b, "jrh_b", M->n_jrh, M->n_de, &M->jrh_b, NULL));
    PHS_CHECK(get_index(b, "jrh_c", M->n_jrh, M->n_df, &M->jrh_c, NULL));
    PHS_CHECK(get_index(b, "pcdy_a", -1, M->np, &M->pcdy_a, &M->n_pcdy));
    PHS_CHECK(get_index(b, "pcdy_b", M->n_pcdy, M->n_cdy, &M->pcdy_b, NULL));
    PHS_CHECK(get_index(b, "pcdy_c", M->n_pcdy, M->n_df, &M->pcdy_c, NULL));
    PHS_CHECK(get_index(b, "E_rows", -1, n, &M->E_rows, &M->n_E));
    PHS_CHECK(get_index(b, "E_cols", M->n_E, n, &M->E_cols, NULL));
    PHS_CHECK(get_real(b, "E_vals", M->n_E, &M->E_vals, NULL));
    PHS_CHECK(get_int(b, "n_energy", 0, 10000, &M->n_energy));
    PHS_CHECK(get_int(b, "n_port_groups", 0, 10000, &M->n_portg));
    PHS_CHECK(get_int(b, "n_dissipation", 0, 10000, &M->n_diss));
    if (!PHS_ALLOC(M->energy, M->n_energy) || !PHS_ALLOC(M->portg, M->n_portg) || !PHS_ALLOC(M->diss, M->n_diss)) {
        return PHS_NOMEM;
    }
    for (int g = 0; g < M->n_energy; g++) {
        PHS_CHECK(load_energy(b, M, g));
    }
    for (int g = 0; g < M->n_portg; g++) {
        PHS_CHECK(load_ports(b, M, g));
    }
    for (int g = 0; g < M->n_diss; g++) {
        PHS_CHECK(load_dissipation(b, M, g));
    }
    int* order = NULL;
    int status = get_index(b, "order", n, n, &order, NULL);
    if (status == PHS_OK) {
        char* seen = NULL;
        if (!PHS_ALLOC(seen, n)) {
            free(order);
            return PHS_NOMEM;
        }
        for (int i = 0; i < n && status == PHS_OK; i++) {
            if (seen[order[i]]++) {
                phs_message(b->err, b->err_size, "model file: order is not a permutation (%d twice)", order[i]);
                status = PHS_BADDATA;
            }
        }
        free(seen);
        if (status == PHS_OK) {
            status = phs_band_layout_init(&M->band, n, M->n_df, M->df_rows, M->df_cols, M->n_E, M->E_rows,
                                          M->E_cols, order);
        }
    }
    free(order);
    if (status == PHS_OK && phs_blob_find(b, "values.version") != NULL) {
        status = phs_values_load(b, M); /* a parametric model (values.c) */
    }
    return status;
}

int phs_model_load(const void* data, size_t size, phs_model** out, char* err, size_t err_size) {
    if (out == NULL || (data == NULL && size)) {
        phs_message(err, err_size, "no model");
        return PHS_BADARG;
    }
    *out = NULL;
    phs_blob b = {0, NULL, err, err_size};
    int status = phs_blob_parse((const unsigned char*)data, size, &b);
    phs_model* M = NULL;
    if (status == PHS_OK) {
        M = phs_calloc(1, sizeof *M);
        status = M == NULL ? PHS_NOMEM : load(&b, M);
    }
    free(b.entries);
    if (status == PHS_NOMEM) {
        phs_message(err, err_size, "out of memory reading the model file");
    }
    if (status != PHS_OK) {
        phs_model_free(M);
        return status;
    }
    *out = M;
    return PHS_OK;
}

void phs_model_free(phs_model* M) {
    if (M == NULL) {
        return;
    }
    if (M->base != NULL) { /* a variant: it owns its values only (values.c) */
        phs_variant_free(M);
        return;
    }
    phs_values_free(M->values);
    free(M->x_rest);
    free(M->kin);
    free_csr(&M->K);
    free_csr(&M->JR);
    free_csr(&M->R);
    free_csr(&M->C);
    free_csr(&M->B);
    free_csr(&M->mass);
    free(M->p_rows);
    free(M->p_cols);
    free(M->p_const);
    free(M->de_rows);
    free(M->de_cols);
    free(M->de_const);
    free(M->dy_rows);
    free(M->dy_cols);
    free(M->pde_a);
    free(M->pde_b);
    free(M->pde_c);
    free(M->cdy_coef);
    free(M->cdy_b);
    free(M->cdy_c);
    free(M->df_rows);
    free(M->df_cols);
    free(M->df_const);
    free(M->jrh_coef);
    free(M->jrh_b);
    free(M->jrh_c);
    free(M->pcdy_a);
    free(M->pcdy_b);
    free(M->pcdy_c);
    free(M->E_rows);
    free(M->E_cols);
    free(M->E_vals);
    for (int g = 0; M->energy && g < M->n_energy; g++) {
        free(M->energy[g].par);
        free(M->energy[g].idx);
        free(M->energy[g].hess_at);
    }
    free(M->energy);
    for (int g = 0; M->portg && g < M->n_portg; g++) {
        phs_port_group* G = &M->portg[g];
        for (int d = 0; G->ports && d < G->ndyn; d++) {
            phs_dynamic_port* P = &G->ports[d];
            free(P->used);
            free(P->column);
            free(P->own);
            free(P->g_at);
            free(P->dy_at);
            free(P->ds_at);
        }
        free(G->ports);
        free(G->par);
        free(G->idx);
    }
    free(M->portg);
    for (int g = 0; M->diss && g < M->n_diss; g++) {
        phs_dissipation_group* G = &M->diss[g];
        free(G->par);
        free(G->acted);
        free(G->idx);
        free(G->R_at);
        free(G->dR_at);
    }
    free(M->diss);
    phs_band_layout_free(&M->band);
    free(M);
}

int phs_model_sizes(const phs_model* M, int64_t out[8]) {
    if (M == NULL || out == NULL) {
        return PHS_BADARG;
    }
    out[0] = M->n;
    out[1] = M->m;
    out[2] = M->n_ports;
    out[3] = M->n_kin;
    out[4] = M->n_df;
    out[5] = M->np;
    out[6] = M->n_de;
    out[7] = M->n_dy;
    return PHS_OK;
}

int phs_model_set_energy_kernel(phs_model* M, int group, phs_energy_fn fn, void* ctx) {
    if (M == NULL || fn == NULL || group < 0 || group >= M->n_energy || M->energy[group].kernel != 0) {
        return PHS_BADARG;
    }
    M->energy[group].fn = fn;
    M->energy[group].ctx = ctx;
    return PHS_OK;
}

int phs_model_set_ports_kernel(phs_model* M, int group, phs_ports_fn fn, void* ctx) {
    if (M == NULL || fn == NULL || group < 0 || group >= M->n_portg || M->portg[group].kernel != 0) {
        return PHS_BADARG;
    }
    M->portg[group].fn = fn;
    M->portg[group].ctx = ctx;
    return PHS_OK;
}

int phs_model_set_dissipation_kernel(phs_model* M, int group, phs_dissipation_fn fn, void* ctx) {
    if (M == NULL || fn == NULL || group < 0 || group >= M->n_diss || M->diss[group].kernel != 0) {
        return PHS_BADARG;
    }
    M->diss[group].fn = fn;
    M->diss[group].ctx = ctx;
    return PHS_OK;
}

int phs_model_groups(const phs_model* M, int kind) {
    if (M == NULL) {
        return -1;
    }
    return kind == PHS_ENERGY ? M->n_energy : kind == PHS_PORTS ? M->n_portg : kind == PHS_DISSIPATION ? M->n_diss : -1;
}

int phs_model_group_kernel(const phs_model* M, int kind, int group) {
    if (M == NULL || group < 0 || group >= phs_model_groups(M, kind)) {
        return -1;
    }
    return kind == PHS_ENERGY ? M->energy[group].kernel
           : kind == PHS_PORTS ? M->portg[group].kernel
                               : M->diss[group].kernel;
}

int phs_model_band(const phs_model* M, int* kl, int* ku) {
    if (M == NULL) {
        return PHS_BADARG;
    }
    *kl = M->band.kl;
    *ku = M->band.ku;
    return PHS_OK;
}

int phs_model_df_pattern(const phs_model* M, int64_t* rows, int64_t* cols) {
    if (M == NULL) {
        return PHS_BADARG;
    }
    for (int p = 0; p < M->n_df; p++) {
        rows[p] = M->df_rows[p];
        cols[p] = M->df_cols[p];
    }
    return PHS_OK;
}
