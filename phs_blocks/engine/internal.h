/* Internal structures of the engine, shared by its files (not part of the public API). */
#ifndef PHS_INTERNAL_H
#define PHS_INTERNAL_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "phs_engine.h"

#define PHS_CHECK(call)              \
    do {                             \
        int phs_status_ = (call);    \
        if (phs_status_ != PHS_OK) { \
            return phs_status_;      \
        }                            \
    } while (0)

/* -- memory -------------------------------------------------------------------------------- */
void* phs_calloc(size_t count, size_t size);  /* NULL on overflow or failure; count 0 gives 1 byte */
#define PHS_ALLOC(ptr, count) ((ptr) = phs_calloc((size_t)(count), sizeof(*(ptr))))

/* -- complex numbers (a struct, so that any C compiler builds the engine) -------------------- */
typedef struct {
    double re, im;
} phs_complex;

static inline phs_complex cx(double re, double im) {
    phs_complex z;
    z.re = re;
    z.im = im;
    return z;
}
static inline phs_complex cx_mul(phs_complex a, phs_complex b) {
    return cx(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
}
static inline phs_complex cx_div(phs_complex a, phs_complex b) {
    double d = b.re * b.re + b.im * b.im;
    return cx((a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d);
}

/* -- sparse matrices ------------------------------------------------------------------------ */
typedef struct {
    int rows, cols, nnz;
    int* indptr;
    int* indices;
    double* data;
} phs_csr;

static inline void phs_csr_matvec(const phs_csr* A, const double* x, double* out) {
    for (int i = 0; i < A->rows; i++) {
        double acc = 0.0;
        for (int p = A->indptr[i]; p < A->indptr[i + 1]; p++) {
            acc = acc + A->data[p] * x[A->indices[p]];
        }
        out[i] = acc;
    }
}

/* -- the model (the frozen plan) ------------------------------------------------------------ */
typedef struct {
    int kernel;  /* builtin id, or 0: external (phs_model_set_kernel) */
    phs_energy_fn fn;
    void* ctx;
    int nb, nl, npar;
    double* par;  /* (nb, npar) */
    int* idx;     /* (nb, nl) global indices of the local variables */
    int* hess_at; /* (nb, nl, nl) positions in de */
} phs_energy_group;

typedef struct {
    int slot, nu;
    int* used;   /* (nu) blocks of the group using the port */
    int* column; /* (nu) its port column */
    int* own;    /* (nu, n_own) */
    int* g_at;   /* (nu, n_own) positions in P */
    int* dy_at;  /* (nu, nl) positions in dy */
    int* ds_at;  /* (nu, n_own, nl) positions in df */
} phs_dynamic_port;

typedef struct {
    int kernel;
    phs_ports_fn fn;
    void* ctx;
    int nb, nl, npar, n_own, nslots, ndyn;
    double* par;
    int* idx;
    phs_dynamic_port* ports;
} phs_port_group;

typedef struct {
    int kernel;
    phs_dissipation_fn fn;
    void* ctx;
    int nb, na, nl, npar;
    double* par;
    int* acted;  /* (nb, na) */
    int* idx;    /* (nb, nl) */
    int* R_at;   /* (nb, na, na) positions in df */
    int* dR_at;  /* (nb, na, nl) positions in df */
} phs_dissipation_group;

/* Band storage of an n x n matrix after the ordering perm (perm[new] = old): entry (i, j) of
 * the reordered matrix at ab[kl + ku + i - j + j * ldab], column-major (ldab, n), LAPACK's. */
typedef struct {
    int n, kl, ku, ldab;
    int* perm;
    int* iperm;
    int njac, nmass;
    int* jpos;  /* band positions of the Jacobian's entries */
    int* epos;  /* band positions of the mass matrix' entries */
} phs_band_layout;

typedef struct phs_values phs_values;

struct phs_model {
    int n, m, n_ports, n_kin;
    double* x_rest;
    int* kin;
    phs_csr K, JR, R, C, B, mass;
    int np;
    int* p_rows;
    int* p_cols;
    double* p_const;
    /* the Jacobian program */
    int n_de, n_dy, n_cdy, n_df;
    int* de_rows;
    int* de_cols;
    double* de_const;
    int* dy_rows;
    int* dy_cols;
    int n_pde;
    int *pde_a, *pde_b, *pde_c;
    int n_cdyt;
    double* cdy_coef;
    int *cdy_b, *cdy_c;
    int* df_rows;
    int* df_cols;
    double* df_const;
    int n_jrh;
    double* jrh_coef;
    int *jrh_b, *jrh_c;
    int n_pcdy;
    int *pcdy_a, *pcdy_b, *pcdy_c;
    int n_E;
    int* E_rows;
    int* E_cols;
    double* E_vals;
    /* nonlinear groups */
    int n_energy, n_portg, n_diss;
    phs_energy_group* energy;
    phs_port_group* portg;
    phs_dissipation_group* diss;
    phs_band_layout band;
    /* a parametric model: its blocks' parameters and the programs recomputing its values
     * (values.c; NULL otherwise); a variant shares the structure of its base (NULL: owns all) */
    phs_values* values;
    const struct phs_model* base;
};

/* -- the evaluation workspace --------------------------------------------------------------- */
typedef struct {
    double *w, *h, *grad, *hess, *h0, *h1;
} phs_energy_work;
typedef struct {
    double *w, *g, *dg;
} phs_port_work;
typedef struct {
    double *w, *R, *dR;
} phs_dissipation_work;

struct phs_eval {
    const phs_model* model;
    double *e, *D, *Re, *yp, *s, *bu, *u, *hessv, *dev, *dyv, *cdyv, *vk, *mv, *p_val;
    double* jval; /* df values */
    double* jq;   /* (2, n): d(y.u)/dx, d(e.R e)/dx */
    phs_energy_work* ew;
    phs_port_work* pw;
    phs_dissipation_work* dw;
    /* the discrete gradient */
    int override;
    double *e_dg, *xm, *dg_weight, *dg_f;
    long nfev, njev;
    int aborted; /* a kernel returned < 0: a callback failed and asks to stop */
};

/* f, H, powers at x with inputs u; with jac the Jacobian program into ev->jval, ev->jq. */
int phs_point(phs_eval* ev, const double* x, const double* u, double* f, double* H, double* p_sup,
              double* p_diss, int jac);
/* The midpoint discrete gradient into ev->e_dg and the midpoint into ev->xm (weight: ev->dg_weight). */
int phs_dg_effort(phs_eval* ev, const double* x0, const double* x1);

/* A kernel's return: 0 ok, > 0 outside the model's domain (the trial is rejected), < 0 a
 * callback failed (the run stops). */
static inline int phs_kernel_status(phs_eval* ev, int rc) {
    if (rc < 0) {
        ev->aborted = 1;
        return PHS_CALLBACK;
    }
    return rc ? PHS_FAILED : PHS_OK;
}

/* -- builtin kernels ---------------------------------------------------------------------- */
phs_energy_fn phs_builtin_energy(int id);
phs_ports_fn phs_builtin_ports(int id);
phs_dissipation_fn phs_builtin_dissipation(int id);

/* -- band LU (real and complex) ------------------------------------------------------------ */
int phs_band_layout_init(phs_band_layout* L, int n, int njac, const int* jr, const int* jc, int nmass,
                         const int* mr, const int* mc, const int* perm);
void phs_band_layout_free(phs_band_layout* L);
int phs_band_factor(double* ab, int n, int kl, int ku, int ldab, int* ipiv, double* inv_diag);
void phs_band_solve(const double* ab, int n, int kl, int ku, int ldab, const int* ipiv, const double* inv_diag,
                    double* b);
int phs_band_factor_c(phs_complex* ab, int n, int kl, int ku, int ldab, int* ipiv, phs_complex* inv_diag);
void phs_band_solve_c(const phs_complex* ab, int n, int kl, int ku, int ldab, const int* ipiv,
                      const phs_complex* inv_diag, phs_complex* b);

/* -- Radau IIA constants ------------------------------------------------------------------- */
typedef struct {
    int s;
    const double* c;
    double gamma;
    const double* mu_re;
    const double* mu_im;
    const double *T, *TI, *err, *dense, *A;
} phs_tableau;
int phs_tableau_get(int s, phs_tableau* tab);

/* -- the problem an integrator sees --------------------------------------------------------- */
typedef struct {
    int n, nq, N;
    int njac;
    const int* jac_rows;
    const int* jac_cols;
    int nmass;
    const int* mass_rows;
    const int* mass_cols;
    const double* mass_vals;
    const phs_band_layout* band;
    void* ctx;
    int (*fun)(void* ctx, int k, const double* t, const double* Y, double* F);
    int (*jac)(void* ctx, double t, const double* y, double* jval, double* jq);
    long nfev, njev;
    int aborted; /* fun or jac returned PHS_CALLBACK: stop, do not retry */
} phs_problem;

/* The plan's problem: the descriptor form and the two quadratures, inputs from pieces. */
typedef struct {
    phs_eval* ev;
    int m;
    double* pieces; /* (m, 6) */
    double* u;
    double* f;      /* scratch (n) for jac */
    /* inputs given by a callback (NULL: its piece), evaluated as left limits from segment_end on */
    const phs_signal** callbacks;
    double segment_end;
    int aborted; /* an input's callback failed */
} phs_plan_problem;

int phs_plan_problem_init(phs_plan_problem* pp, phs_problem* pb, const phs_model* model);
void phs_plan_problem_free(phs_plan_problem* pp);
/* u(t); PHS_CALLBACK when an input's callback failed */
int phs_plan_inputs(phs_plan_problem* pp, double t, double* u);

/* -- the integrators ------------------------------------------------------------------------ */
typedef struct phs_radau phs_radau;
int phs_radau_new(phs_problem* pb, int stages, double rtol, const double* atol, double max_step, double t0,
                  const double* y0, double first_step, phs_radau** out);
void phs_radau_free(phs_radau* r);
int phs_radau_step(phs_radau* r, double t_bound);
void phs_radau_dense(const phs_radau* r, double t, double* out);
double phs_radau_dense_entry(const phs_radau* r, double t, int i);
int phs_radau_restart(phs_radau* r, double t, const double* y);
int64_t phs_radau_state_size(const phs_radau* r);
int phs_radau_get_state(const phs_radau* r, unsigned char* buffer, int64_t size);
int phs_radau_set_state(phs_radau* r, const unsigned char* buffer, int64_t size);
double phs_radau_t(const phs_radau* r);
double phs_radau_h(const phs_radau* r);
const double* phs_radau_y(const phs_radau* r);
void phs_radau_stats(const phs_radau* r, int64_t out[5]);
int phs_radau_last_step(const phs_radau* r, double* t_old, double* y_old);

typedef struct phs_dg phs_dg;
int phs_dg_new(phs_plan_problem* pp, phs_problem* pb, double rtol, const double* atol, double max_step, double t0,
               const double* y0, double first_step, phs_dg** out);
void phs_dg_free(phs_dg* d);
int phs_dg_step(phs_dg* d, double t_bound);
void phs_dg_dense(const phs_dg* d, double t, double* out);
double phs_dg_dense_entry(const phs_dg* d, double t, int i);
int phs_dg_restart(phs_dg* d, double t, const double* y);
int64_t phs_dg_state_size(const phs_dg* d);
int phs_dg_get_state(const phs_dg* d, unsigned char* buffer, int64_t size);
int phs_dg_set_state(phs_dg* d, const unsigned char* buffer, int64_t size);
double phs_dg_t(const phs_dg* d);
double phs_dg_h(const phs_dg* d);
const double* phs_dg_y(const phs_dg* d);
void phs_dg_stats(const phs_dg* d, int64_t out[5]);
int phs_dg_last_step(const phs_dg* d, double* t_old, double* y_old);

/* phs_integrator_new with inputs of a run's segment given by callbacks (m entries, NULL for the
 * pieces' inputs; callbacks NULL: none), evaluated as left limits from segment_end on. */
int phs_integrator_start(const phs_model* model, const phs_settings* settings, const double* atol, double t0,
                         const double* y0, const double* pieces, const phs_signal** callbacks, double segment_end,
                         double first_step, phs_integrator** out);


/* -- byte buffers for snapshots -------------------------------------------------------------- */
typedef struct {
    unsigned char* data;
    int64_t size, at;
    int failed;
} phs_bytes;
void phs_put(phs_bytes* b, const void* src, int64_t size);
void phs_get(phs_bytes* b, void* dst, int64_t size);

/* -- the model file's container (file.c) ------------------------------------------------------ */
#define PHS_BLOB_F64 1
#define PHS_BLOB_I64 2
typedef struct {
    char name[96];
    int type;
    int64_t count;
    const unsigned char* data; /* count elements of 8 bytes, little-endian, maybe unaligned */
} phs_entry;
typedef struct {
    int n;
    phs_entry* entries;
    char* err;
    size_t err_size;
} phs_blob;
int phs_blob_parse(const unsigned char* data, size_t size, phs_blob* b);
const phs_entry* phs_blob_find(const phs_blob* b, const char* name);
double phs_blob_real(const phs_entry* e, int64_t i);
int64_t phs_blob_int(const phs_entry* e, int64_t i);
uint32_t phs_read_u32(const unsigned char* p);
uint64_t phs_read_u64(const unsigned char* p);

/* -- the shipped blocks' values from their parameters (blocks_linear.c) ---------------------- */
typedef struct {
    int npar, nout, nstates, nmag;
} phs_block_sizes_t;
/* The sizes of an instance of class cls with geometry geom (checked: PHS_BADDATA otherwise). */
int phs_block_sizes(int cls, const double* geom, int ngeom, phs_block_sizes_t* sizes, char* err, size_t err_size);
/* Refuse parameters out of their physical range (PHS_BADARG), naming block.field. */
int phs_block_check(int cls, const double* par, const double* geom, const char* block, char* err, size_t err_size);
int phs_block_compute(int cls, const double* par, const double* geom, double* out);
int phs_block_natural_scales(int cls, const double* par, const double* geom, const double* out, const double* mag,
                             double* scales);
int phs_block_parameter_name(int cls, const double* geom, int k, char* buf, size_t size);
const char* phs_block_class_name(int cls);

/* -- parametric models (values.c) ------------------------------------------------------------- */
int phs_values_load(const phs_blob* b, phs_model* M);
void phs_values_free(phs_values* V);
void phs_variant_free(phs_model* M);
/* The natural scales of the model's states at the inputs' magnitudes (phs_model_scales). */
int phs_values_scales(const phs_model* M, const double* magnitudes, double* scales, char* err, size_t err_size);

/* -- messages ------------------------------------------------------------------------------- */
void phs_message(char* err, size_t err_size, const char* format, ...);

#endif
