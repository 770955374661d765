/* Parametric models: the plan's values recomputed in C from the blocks' parameters.
 *
 * The model file of a parametric model has, besides the plan (model.c), the entries values.*
 * (written by phs_blocks/core/values.py):
 *   - the block instances: class, parameters (the *slots*, concatenated), geometry, where their
 *     outputs go in the *pool* (instance outputs, then constants: the contributions of blocks
 *     without C formulas), their first state and the inputs driving their ports;
 *   - sum programs for K, R and the mass (each stored value the sum, left to right, of pool
 *     entries: the order of phs_blocks.core.plan.summed_csr), scatter maps for the rest state and
 *     the kernels' parameter rows, and the pool entries that were 0 in the build (an entry that
 *     entries() dropped: it must stay 0);
 *   - the programs of the derived arrays: J - R (J is constant), E (the mass and ones),
 *     de_const = K + I_kin, df_const = (J - R)(K + I_kin) as product triplets in scipy's order of
 *     summation, jrh_coef (values of J - R);
 *   - the natural scales of states without a C block and the rate pairs;
 *   - the named parameters: name, start, flags, priority, targets (slots), why fixed.
 * Every index is checked against what it indexes when the file is read. */
#include <stdint.h>
#include <stdio.h>

#include "internal.h"

#define MAX_COUNT (INT32_MAX / 16)

typedef struct {
    int cls;
    int par_at, npar, geom_at, ngeom, out_at, nout, state_at, nstates, mag_at, nmag;
    char* name;
} phs_inst;

typedef struct {
    int* at;  /* (count + 1) */
    int* src; /* pool indices */
} phs_sum;

typedef struct {
    int n_groups[3]; /* energy, port and dissipation groups of the model */
    int n_inst;
    phs_inst* inst;
    int n_slots, n_geom, n_mag;
    double* slot_base;
    double* geom;
    int* mag;
    int n_pool, n_out;
    double* pool_const; /* (n_pool - n_out) */
    phs_sum K, R, mass;
    int n_x;
    int *x_src, *x_dst;
    int** energy_src; /* per group (nb * npar): pool index or -1 (keep) */
    int** ports_src;
    int** diss_src;
    int n_drop;
    int* drop;
    double* jr_j;
    int* jr_r;
    int n_jmiss;
    int* jmiss_r;
    double* jmiss_j;
    int* e_src;
    int n_emiss;
    int* emiss;
    int *de_k, *de_i;
    int n_dfp;
    int *dfp_a, *dfp_b, *dfp_c;
    int* jrh_src;
    double* scale_const;
    int* scale_kind; /* 0 the constant, 1 an instance's, 2 none (a block whose scales need Python) */
    int n_rate;
    int *rate_kin, *rate_disp, *rate_k, *rate_m;
    int n_par, max_prio;
    char** par_name;
    char** par_why;
    double* par_start;
    int *par_flags, *par_prio, *par_tat, *par_target;
    char* zero_fixed; /* per slot: 0 in the build, and nonzero values have no place in the structure */
} phs_vprog;

struct phs_values {
    phs_vprog* prog;
    int owns;      /* the root model's: frees the program */
    double* value; /* the named parameters' values */
    double* slots; /* the blocks' parameters they resolve to (as of the last rebuild) */
    double* pool;  /* the instances' outputs, then the constants (as of the last rebuild) */
    double *slots_new, *pool_new; /* a rebuild's trial: committed when nothing is refused */
};

/* -- reading ---------------------------------------------------------------------------------- */
static int missing(const phs_blob* b, const char* name) {
    phs_message(b->err, b->err_size, "model file: no entry %s", name);
    return PHS_BADDATA;
}

/* count (-1: any, written to *got) integers within [lo, hi]. */
static int ints(const phs_blob* b, const char* name, int64_t count, int lo, int hi, int** out, int* got) {
    const phs_entry* e = phs_blob_find(b, name);
    if (e == NULL) {
        return missing(b, name);
    }
    if (e->type != PHS_BLOB_I64 || (count >= 0 && e->count != count) || e->count > MAX_COUNT) {
        phs_message(b->err, b->err_size, "model file: %s must be %lld integers, has %lld", name, (long long)count,
                    (long long)e->count);
        return PHS_BADDATA;
    }
    if (!PHS_ALLOC(*out, e->count)) {
        return PHS_NOMEM;
    }
    for (int64_t i = 0; i < e->count; i++) {
        int64_t v = phs_blob_int(e, i);
        if (v < lo || v > hi) {
            phs_message(b->err, b->err_size, "model file: %s[%lld] = %lld outside [%d, %d]", name, (long long)i,
                        (long long)v, lo, hi);
            return PHS_BADDATA;
        }
        (*out)[i] = (int)v;
    }
    if (got != NULL) {
        *got = (int)e->count;
    }
    return PHS_OK;
}

static int one_int(const phs_blob* b, const char* name, int lo, int hi, int* out) {
    int* v = NULL;
    int status = ints(b, name, 1, lo, hi, &v, NULL);
    if (status == PHS_OK) {
        *out = v[0];
    }
    free(v);
    return status;
}

static int reals(const phs_blob* b, const char* name, int64_t count, double** out, int* got) {
    const phs_entry* e = phs_blob_find(b, name);
    if (e == NULL) {
        return missing(b, name);
    }
    if (e->type != PHS_BLOB_F64 || (count >= 0 && e->count != count) || e->count > MAX_COUNT) {
        phs_message(b->err, b->err_size, "model file: %s must be %lld numbers, has %lld", name, (long long)count,
                    (long long)e->count);
        return PHS_BADDATA;
    }
    if (!PHS_ALLOC(*out, e->count)) {
        return PHS_NOMEM;
    }
    for (int64_t i = 0; i < e->count; i++) {
        double v = phs_blob_real(e, i);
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

/* count strings stored as characters (chars) and offsets (at, count + 1). */
static int strings(const phs_blob* b, const char* chars, const char* at, int count, char*** out) {
    int *c = NULL, *a = NULL, nc = 0;
    int status = ints(b, chars, -1, 1, 126, &c, &nc);
    if (status == PHS_OK) {
        status = ints(b, at, (int64_t)count + 1, 0, nc, &a, NULL);
    }
    if (status == PHS_OK && !PHS_ALLOC(*out, count)) {
        status = PHS_NOMEM;
    }
    for (int i = 0; status == PHS_OK && i < count; i++) {
        if (a[i + 1] < a[i]) {
            phs_message(b->err, b->err_size, "model file: %s decreases at %d", at, i);
            status = PHS_BADDATA;
            break;
        }
        if (!PHS_ALLOC((*out)[i], a[i + 1] - a[i] + 1)) {
            status = PHS_NOMEM;
            break;
        }
        for (int k = a[i]; k < a[i + 1]; k++) {
            (*out)[i][k - a[i]] = (char)c[k];
        }
    }
    free(c);
    free(a);
    return status;
}

static int sum_program(const phs_blob* b, const char* name, int nnz, int n_pool, phs_sum* S) {
    char key[96];
    int n = 0;
    snprintf(key, sizeof key, "values.%s.src", name);
    PHS_CHECK(ints(b, key, -1, 0, n_pool - 1, &S->src, &n));
    snprintf(key, sizeof key, "values.%s.at", name);
    PHS_CHECK(ints(b, key, (int64_t)nnz + 1, 0, n, &S->at, NULL));
    for (int p = 0; p < nnz; p++) {
        if (S->at[p + 1] < S->at[p]) {
            phs_message(b->err, b->err_size, "model file: %s decreases at %d", key, p);
            return PHS_BADDATA;
        }
    }
    if (S->at[0] != 0 || S->at[nnz] != n) {
        phs_message(b->err, b->err_size, "model file: %s does not span its sources", key);
        return PHS_BADDATA;
    }
    return PHS_OK;
}

static int group_sources(const phs_blob* b, const char* kind, int groups, int n_pool, const int* counts,
                         int*** out) {
    char key[96];
    if (!PHS_ALLOC(*out, groups)) {
        return PHS_NOMEM;
    }
    for (int g = 0; g < groups; g++) {
        snprintf(key, sizeof key, "values.%s.%d.src", kind, g);
        PHS_CHECK(ints(b, key, counts[g], -1, n_pool - 1, &(*out)[g], NULL));
    }
    return PHS_OK;
}

static void free_prog(phs_vprog* P) {
    if (P == NULL) {
        return;
    }
    for (int i = 0; P->inst && i < P->n_inst; i++) {
        free(P->inst[i].name);
    }
    free(P->inst);
    free(P->slot_base);
    free(P->geom);
    free(P->mag);
    free(P->pool_const);
    phs_sum* sums[3] = {&P->K, &P->R, &P->mass};
    for (int k = 0; k < 3; k++) {
        free(sums[k]->at);
        free(sums[k]->src);
    }
    free(P->x_src);
    free(P->x_dst);
    for (int g = 0; P->energy_src && g < P->n_groups[0]; g++) {
        free(P->energy_src[g]);
    }
    for (int g = 0; P->ports_src && g < P->n_groups[1]; g++) {
        free(P->ports_src[g]);
    }
    for (int g = 0; P->diss_src && g < P->n_groups[2]; g++) {
        free(P->diss_src[g]);
    }
    free(P->energy_src);
    free(P->ports_src);
    free(P->diss_src);
    free(P->drop);
    free(P->jr_j);
    free(P->jr_r);
    free(P->jmiss_r);
    free(P->jmiss_j);
    free(P->e_src);
    free(P->emiss);
    free(P->de_k);
    free(P->de_i);
    free(P->dfp_a);
    free(P->dfp_b);
    free(P->dfp_c);
    free(P->jrh_src);
    free(P->scale_const);
    free(P->scale_kind);
    free(P->rate_kin);
    free(P->rate_disp);
    free(P->rate_k);
    free(P->rate_m);
    for (int i = 0; i < P->n_par; i++) {
        free(P->par_name ? P->par_name[i] : NULL);
        free(P->par_why ? P->par_why[i] : NULL);
    }
    free(P->par_name);
    free(P->par_why);
    free(P->par_start);
    free(P->par_flags);
    free(P->par_prio);
    free(P->par_tat);
    free(P->par_target);
    free(P->zero_fixed);
    free(P);
}

static int load_instances(const phs_blob* b, const phs_model* M, phs_vprog* P) {
    int I = P->n_inst;
    int *cls = NULL, *par_at = NULL, *geom_at = NULL, *out_at = NULL, *state_at = NULL, *mag_at = NULL;
    char** names = NULL;
    int status = ints(b, "values.inst_class", I, 1, 1000, &cls, NULL);
    if (status == PHS_OK) {
        status = reals(b, "values.inst_par", -1, &P->slot_base, &P->n_slots);
    }
    if (status == PHS_OK) {
        status = ints(b, "values.inst_par_at", (int64_t)I + 1, 0, P->n_slots, &par_at, NULL);
    }
    if (status == PHS_OK) {
        status = reals(b, "values.inst_geom", -1, &P->geom, &P->n_geom);
    }
    if (status == PHS_OK) {
        status = ints(b, "values.inst_geom_at", (int64_t)I + 1, 0, P->n_geom, &geom_at, NULL);
    }
    if (status == PHS_OK) {
        status = ints(b, "values.inst_out_at", (int64_t)I + 1, 0, MAX_COUNT, &out_at, NULL);
    }
    if (status == PHS_OK) {
        status = ints(b, "values.inst_state_at", I, 0, M->n, &state_at, NULL);
    }
    if (status == PHS_OK) {
        status = ints(b, "values.inst_mag", -1, -1, M->m - 1, &P->mag, &P->n_mag);
    }
    if (status == PHS_OK) {
        status = ints(b, "values.inst_mag_at", (int64_t)I + 1, 0, P->n_mag, &mag_at, NULL);
    }
    if (status == PHS_OK) {
        status = strings(b, "values.inst_names", "values.inst_name_at", I, &names);
    }
    if (status == PHS_OK && !PHS_ALLOC(P->inst, I)) {
        status = PHS_NOMEM;
    }
    for (int i = 0; status == PHS_OK && i < I; i++) {
        phs_inst* T = &P->inst[i];
        phs_block_sizes_t s;
        T->cls = cls[i];
        T->name = names[i];
        names[i] = NULL;
        T->par_at = par_at[i];
        T->npar = par_at[i + 1] - par_at[i];
        T->geom_at = geom_at[i];
        T->ngeom = geom_at[i + 1] - geom_at[i];
        T->out_at = out_at[i];
        T->nout = out_at[i + 1] - out_at[i];
        T->state_at = state_at[i];
        T->mag_at = mag_at[i];
        T->nmag = mag_at[i + 1] - mag_at[i];
        status = T->ngeom < 0 ? PHS_BADDATA : phs_block_sizes(T->cls, P->geom + T->geom_at, T->ngeom, &s, b->err,
                                                               b->err_size);
        if (status != PHS_OK) {
            break;
        }
        T->nstates = s.nstates;
        if (s.npar != T->npar || s.nout != T->nout || s.nmag != T->nmag || T->state_at + s.nstates > M->n) {
            phs_message(b->err, b->err_size, "model file: block %s (%s) has %d parameters, %d outputs, %d inputs "
                        "and %d states from %d, which its class does not", T->name, phs_block_class_name(T->cls),
                        T->npar, T->nout, T->nmag, s.nstates, T->state_at);
            status = PHS_BADDATA;
        }
    }
    if (status == PHS_OK) {
        P->n_out = out_at[I];
        if (out_at[0] != 0) {
            phs_message(b->err, b->err_size, "model file: values.inst_out_at does not start at 0");
            status = PHS_BADDATA;
        }
    }
    if (names != NULL) {
        for (int i = 0; i < I; i++) {
            free(names[i]);
        }
    }
    free(names);
    free(cls);
    free(par_at);
    free(geom_at);
    free(out_at);
    free(state_at);
    free(mag_at);
    return status;
}

static int load_parameters(const phs_blob* b, phs_vprog* P) {
    int np = 0, nt = 0;
    PHS_CHECK(one_int(b, "values.param_count", 0, MAX_COUNT, &np));
    P->n_par = np; /* the name and reason arrays are freed by free_prog, entry by entry */
    PHS_CHECK(strings(b, "values.param_names", "values.param_name_at", np, &P->par_name));
    PHS_CHECK(strings(b, "values.param_why", "values.param_why_at", np, &P->par_why));
    PHS_CHECK(reals(b, "values.param_start", np, &P->par_start, NULL));
    PHS_CHECK(ints(b, "values.param_flags", np, 0, 15, &P->par_flags, NULL));
    PHS_CHECK(ints(b, "values.param_priority", np, 0, 100, &P->par_prio, NULL));
    PHS_CHECK(ints(b, "values.param_target", -1, 0, P->n_slots - 1, &P->par_target, &nt));
    PHS_CHECK(ints(b, "values.param_target_at", (int64_t)np + 1, 0, nt, &P->par_tat, NULL));
    for (int i = 0; i < np; i++) {
        if (P->par_tat[i + 1] < P->par_tat[i]) {
            phs_message(b->err, b->err_size, "model file: values.param_target_at decreases at %d", i);
            return PHS_BADDATA;
        }
        P->max_prio = P->par_prio[i] > P->max_prio ? P->par_prio[i] : P->max_prio;
    }
    return PHS_OK;
}

/* The instance whose outputs hold pool entry k (-1 for a constant). */
static int owner(const phs_vprog* P, int k) {
    for (int i = 0; i < P->n_inst; i++) {
        if (k >= P->inst[i].out_at && k < P->inst[i].out_at + P->inst[i].nout) {
            return i;
        }
    }
    return -1;
}

/* Which slots are 0 in the build where a nonzero value would need an entry the structure lacks:
 * each such slot is tried at 1 and the instance's dropped entries looked at. */
static int probe_zero_slots(phs_vprog* P) {
    if (!PHS_ALLOC(P->zero_fixed, P->n_slots)) {
        return PHS_NOMEM;
    }
    int status = PHS_OK;
    for (int i = 0; i < P->n_inst && status == PHS_OK; i++) {
        const phs_inst* T = &P->inst[i];
        int first = -1;
        for (int d = 0; d < P->n_drop; d++) {
            if (P->drop[d] >= T->out_at && P->drop[d] < T->out_at + T->nout) {
                first = d;
                break;
            }
        }
        if (first < 0) {
            continue;
        }
        double *par = NULL, *out = NULL;
        if (!PHS_ALLOC(par, T->npar) || !PHS_ALLOC(out, T->nout)) {
            free(par);
            return PHS_NOMEM;
        }
        for (int k = 0; k < T->npar && status == PHS_OK; k++) {
            if (P->slot_base[T->par_at + k] != 0.0) {
                continue;
            }
            memcpy(par, P->slot_base + T->par_at, (size_t)T->npar * sizeof(double));
            par[k] = 1.0;
            status = phs_block_compute(T->cls, par, P->geom + T->geom_at, out);
            for (int d = first; status == PHS_OK && d < P->n_drop; d++) {
                int at = P->drop[d] - T->out_at;
                if (at >= 0 && at < T->nout && out[at] != 0.0) {
                    P->zero_fixed[T->par_at + k] = 1;
                }
            }
        }
        free(par);
        free(out);
    }
    return status;
}

static int load_prog(const phs_blob* b, const phs_model* M, phs_vprog* P) {
    int version = 0, n = M->n;
    P->n_groups[0] = M->n_energy;
    P->n_groups[1] = M->n_portg;
    P->n_groups[2] = M->n_diss;
    PHS_CHECK(one_int(b, "values.version", 1, 1, &version));
    PHS_CHECK(one_int(b, "values.n_inst", 0, MAX_COUNT, &P->n_inst));
    PHS_CHECK(load_instances(b, M, P));
    int n_const = 0;
    PHS_CHECK(reals(b, "values.pool_const", -1, &P->pool_const, &n_const));
    P->n_pool = P->n_out + n_const;
    PHS_CHECK(sum_program(b, "K", M->K.nnz, P->n_pool, &P->K));
    PHS_CHECK(sum_program(b, "R", M->R.nnz, P->n_pool, &P->R));
    PHS_CHECK(sum_program(b, "mass", M->mass.nnz, P->n_pool, &P->mass));
    PHS_CHECK(ints(b, "values.x_src", -1, 0, P->n_pool - 1, &P->x_src, &P->n_x));
    PHS_CHECK(ints(b, "values.x_dst", P->n_x, 0, n - 1, &P->x_dst, NULL));
    int *counts = NULL, groups = M->n_energy > M->n_portg ? M->n_energy : M->n_portg;
    groups = groups > M->n_diss ? groups : M->n_diss;
    if (!PHS_ALLOC(counts, groups)) {
        return PHS_NOMEM;
    }
    for (int g = 0; g < M->n_energy; g++) {
        counts[g] = M->energy[g].nb * M->energy[g].npar;
    }
    int status = group_sources(b, "energy", M->n_energy, P->n_pool, counts, &P->energy_src);
    for (int g = 0; status == PHS_OK && g < M->n_portg; g++) {
        counts[g] = M->portg[g].nb * M->portg[g].npar;
    }
    if (status == PHS_OK) {
        status = group_sources(b, "ports", M->n_portg, P->n_pool, counts, &P->ports_src);
    }
    for (int g = 0; status == PHS_OK && g < M->n_diss; g++) {
        counts[g] = M->diss[g].nb * M->diss[g].npar;
    }
    if (status == PHS_OK) {
        status = group_sources(b, "dissipation", M->n_diss, P->n_pool, counts, &P->diss_src);
    }
    free(counts);
    PHS_CHECK(status);
    PHS_CHECK(ints(b, "values.dropped", -1, 0, P->n_out - 1, &P->drop, &P->n_drop));
    PHS_CHECK(reals(b, "values.JR_j", M->JR.nnz, &P->jr_j, NULL));
    PHS_CHECK(ints(b, "values.JR_r", M->JR.nnz, -1, M->R.nnz - 1, &P->jr_r, NULL));
    PHS_CHECK(ints(b, "values.JR_miss_r", -1, 0, M->R.nnz - 1, &P->jmiss_r, &P->n_jmiss));
    PHS_CHECK(reals(b, "values.JR_miss_j", P->n_jmiss, &P->jmiss_j, NULL));
    PHS_CHECK(ints(b, "values.E_src", M->n_E, -1, M->mass.nnz - 1, &P->e_src, NULL));
    PHS_CHECK(ints(b, "values.E_miss", -1, 0, M->mass.nnz - 1, &P->emiss, &P->n_emiss));
    PHS_CHECK(ints(b, "values.de_k", M->n_de, -1, M->K.nnz - 1, &P->de_k, NULL));
    PHS_CHECK(ints(b, "values.de_i", M->n_de, 0, 1, &P->de_i, NULL));
    PHS_CHECK(ints(b, "values.df_a", -1, 0, M->JR.nnz - 1, &P->dfp_a, &P->n_dfp));
    PHS_CHECK(ints(b, "values.df_b", P->n_dfp, 0, M->n_de - 1, &P->dfp_b, NULL));
    PHS_CHECK(ints(b, "values.df_c", P->n_dfp, 0, M->n_df - 1, &P->dfp_c, NULL));
    PHS_CHECK(ints(b, "values.jrh_src", M->n_jrh, 0, M->JR.nnz - 1, &P->jrh_src, NULL));
    PHS_CHECK(reals(b, "values.scale_const", n, &P->scale_const, NULL));
    PHS_CHECK(ints(b, "values.scale_kind", n, 0, 2, &P->scale_kind, NULL));
    PHS_CHECK(ints(b, "values.rate_kin", -1, 0, n - 1, &P->rate_kin, &P->n_rate));
    PHS_CHECK(ints(b, "values.rate_disp", P->n_rate, 0, n - 1, &P->rate_disp, NULL));
    PHS_CHECK(ints(b, "values.rate_k", P->n_rate, -1, M->K.nnz - 1, &P->rate_k, NULL));
    PHS_CHECK(ints(b, "values.rate_m", P->n_rate, -1, M->mass.nnz - 1, &P->rate_m, NULL));
    PHS_CHECK(load_parameters(b, P));
    return probe_zero_slots(P);
}

void phs_values_free(phs_values* V) {
    if (V == NULL) {
        return;
    }
    if (V->owns) {
        free_prog(V->prog);
    }
    free(V->value);
    free(V->slots);
    free(V->pool);
    free(V->slots_new);
    free(V->pool_new);
    free(V);
}

static int new_state(phs_vprog* P, phs_values** out) {
    phs_values* V = phs_calloc(1, sizeof *V);
    if (V == NULL) {
        return PHS_NOMEM;
    }
    V->prog = P;
    if (!PHS_ALLOC(V->value, P->n_par) || !PHS_ALLOC(V->slots, P->n_slots) || !PHS_ALLOC(V->pool, P->n_pool) ||
        !PHS_ALLOC(V->slots_new, P->n_slots) || !PHS_ALLOC(V->pool_new, P->n_pool)) {
        phs_values_free(V);
        return PHS_NOMEM;
    }
    *out = V;
    return PHS_OK;
}

/* The instances' outputs into pool from the blocks' parameters slots (checked); no model array is
 * written. */
static int compute_pool(const phs_vprog* P, const double* slots, double* pool, int* failed, char* err,
                        size_t err_size) {
    memcpy(pool + P->n_out, P->pool_const, (size_t)(P->n_pool - P->n_out) * sizeof(double));
    for (int i = 0; i < P->n_inst; i++) {
        const phs_inst* T = &P->inst[i];
        const double* par = slots + T->par_at;
        const double* geom = P->geom + T->geom_at;
        *failed = i;
        PHS_CHECK(phs_block_check(T->cls, par, geom, T->name, err, err_size));
        PHS_CHECK(phs_block_compute(T->cls, par, geom, pool + T->out_at));
        for (int k = 0; k < T->nout; k++) {
            if (!isfinite(pool[T->out_at + k])) {
                phs_message(err, err_size, "%s: its parameters give a value that is not finite", T->name);
                return PHS_BADARG;
            }
        }
    }
    *failed = -1;
    return PHS_OK;
}

/* Append to err the names of the set parameters that reach instance i. */
static void name_the_set(const phs_values* V, int i, char* err, size_t err_size) {
    const phs_vprog* P = V->prog;
    if (err == NULL || err_size == 0 || i < 0) {
        return;
    }
    const phs_inst* T = &P->inst[i];
    size_t at = strlen(err);
    int listed = 0;
    for (int p = 0; p < P->n_par && listed < 6; p++) {
        if (V->value[p] == P->par_start[p]) {
            continue;
        }
        for (int t = P->par_tat[p]; t < P->par_tat[p + 1]; t++) {
            int slot = P->par_target[t];
            if (slot >= T->par_at && slot < T->par_at + T->npar) {
                if (at + 1 < err_size) {
                    at += (size_t)snprintf(err + at, err_size - at, "%s%s", listed ? ", " : " (set: ", P->par_name[p]);
                    at = at < err_size ? at : err_size - 1;
                }
                listed++;
                break;
            }
        }
    }
    if (listed && at + 1 < err_size) {
        snprintf(err + at, err_size - at, ")");
    }
}

int phs_values_load(const phs_blob* b, phs_model* M) {
    phs_vprog* P = phs_calloc(1, sizeof *P);
    if (P == NULL) {
        return PHS_NOMEM;
    }
    int status = load_prog(b, M, P);
    phs_values* V = NULL;
    if (status == PHS_OK) {
        status = new_state(P, &V);
    }
    if (status != PHS_OK) {
        free_prog(P);
        return status;
    }
    V->owns = 1;
    M->values = V;
    for (int i = 0; i < P->n_par; i++) {
        V->value[i] = P->par_start[i];
    }
    memcpy(V->slots, P->slot_base, (size_t)P->n_slots * sizeof(double));
    char why[256] = "";
    int failed = -1;
    if (compute_pool(P, V->slots, V->pool, &failed, why, sizeof why) != PHS_OK) {
        phs_message(b->err, b->err_size, "model file: the blocks' parameters of the build are refused (%s)", why);
        return PHS_BADDATA;
    }
    return PHS_OK;
}

int phs_values_scales(const phs_model* M, const double* magnitudes, double* scales, char* err, size_t err_size) {
    const phs_values* V = M->values;
    const phs_vprog* P = V->prog;
    int n = M->n;
    memcpy(scales, P->scale_const, (size_t)n * sizeof(double));
    for (int i = 0; i < n; i++) {
        if (P->scale_kind[i] == 2) {
            phs_message(err, err_size, "the natural scale of state %d is computed by a block written in Python "
                        "(it depends on the inputs' magnitudes)", i);
            return PHS_BADARG;
        }
    }
    double mag[8];
    for (int i = 0; i < P->n_inst; i++) {
        const phs_inst* T = &P->inst[i];
        if (T->nstates == 0) {
            continue;
        }
        for (int k = 0; k < T->nmag && k < 8; k++) {
            int j = P->mag[T->mag_at + k];
            mag[k] = j >= 0 ? magnitudes[j] : 0.0;
        }
        PHS_CHECK(phs_block_natural_scales(T->cls, V->slots + T->par_at, P->geom + T->geom_at, V->pool + T->out_at,
                                           mag, scales + T->state_at));
    }
    /* the rate rule: a velocity's scale from its displacement's and the local frequency */
    for (int r = 0; r < P->n_rate; r++) {
        double k = P->rate_k[r] >= 0 ? M->K.data[P->rate_k[r]] : 0.0;
        double m = P->rate_m[r] >= 0 ? M->mass.data[P->rate_m[r]] : 0.0;
        if (k > 0 && m > 0) {
            scales[P->rate_kin[r]] = scales[P->rate_disp[r]] * sqrt(k / m);
        }
    }
    return PHS_OK;
}

/* -- named parameters ---------------------------------------------------------------------------- */
static int fixed_by_zero(const phs_vprog* P, int i) {
    for (int t = P->par_tat[i]; t < P->par_tat[i + 1]; t++) {
        if (P->zero_fixed[P->par_target[t]]) {
            return 1;
        }
    }
    return 0;
}

int phs_model_parameter_count(const phs_model* M) {
    return M && M->values ? M->values->prog->n_par : 0;
}

int phs_model_parameter_index(const phs_model* M, const char* name) {
    if (M == NULL || M->values == NULL || name == NULL) {
        return -1;
    }
    const phs_vprog* P = M->values->prog;
    for (int i = 0; i < P->n_par; i++) {
        if (strcmp(P->par_name[i], name) == 0) {
            return i;
        }
    }
    return -1;
}

static const char ZERO_WHY[] = "it is 0 in the build, and the entries a nonzero value makes are not in the model's "
                               "structure (build with a nonzero value to vary it)";

int phs_model_parameter(const phs_model* M, int i, const char** name, double* value, double* start, int* flags,
                        const char** why) {
    if (M == NULL || M->values == NULL || i < 0 || i >= M->values->prog->n_par) {
        return PHS_BADARG;
    }
    const phs_vprog* P = M->values->prog;
    int zero = fixed_by_zero(P, i);
    if (name) {
        *name = P->par_name[i];
    }
    if (value) {
        *value = M->values->value[i];
    }
    if (start) {
        *start = P->par_start[i];
    }
    if (flags) {
        *flags = P->par_flags[i] | (zero ? PHS_PARAM_FIXED : 0);
    }
    if (why) {
        *why = (P->par_flags[i] & PHS_PARAM_FIXED) ? P->par_why[i] : zero ? ZERO_WHY : "";
    }
    return PHS_OK;
}

int phs_model_set_parameter(phs_model* M, int i, double value, char* err, size_t err_size) {
    if (M == NULL || M->values == NULL) {
        phs_message(err, err_size, "the model has no parameters (it was not written as a parametric model)");
        return PHS_BADARG;
    }
    const phs_vprog* P = M->values->prog;
    if (i < 0 || i >= P->n_par) {
        phs_message(err, err_size, "no parameter %d (the model has %d)", i, P->n_par);
        return PHS_BADARG;
    }
    const char* name = P->par_name[i];
    if (!isfinite(value)) {
        phs_message(err, err_size, "%s = %g: not finite", name, value);
        return PHS_BADARG;
    }
    if (value != P->par_start[i]) {
        if (P->par_flags[i] & PHS_PARAM_FIXED) {
            phs_message(err, err_size, "%s is fixed: %s", name, P->par_why[i]);
            return PHS_BADARG;
        }
        if (fixed_by_zero(P, i)) {
            phs_message(err, err_size, "%s is fixed: %s", name, ZERO_WHY);
            return PHS_BADARG;
        }
    }
    if ((P->par_flags[i] & PHS_PARAM_POSITIVE) && !(value > 0)) {
        phs_message(err, err_size, "%s = %.10g must be positive", name, value);
        return PHS_BADARG;
    }
    if ((P->par_flags[i] & PHS_PARAM_NONNEGATIVE) && !(value >= 0)) {
        phs_message(err, err_size, "%s = %.10g must not be negative", name, value);
        return PHS_BADARG;
    }
    M->values->value[i] = value;
    return PHS_OK;
}

/* -- the rebuild -------------------------------------------------------------------------------- */
static void resolve(const phs_values* V, double* slots) {
    const phs_vprog* P = V->prog;
    memcpy(slots, P->slot_base, (size_t)P->n_slots * sizeof(double));
    for (int level = 0; level <= P->max_prio; level++) {
        for (int i = 0; i < P->n_par; i++) {
            if (P->par_prio[i] != level || V->value[i] == P->par_start[i]) {
                continue;
            }
            for (int t = P->par_tat[i]; t < P->par_tat[i + 1]; t++) {
                slots[P->par_target[t]] = V->value[i];
            }
        }
    }
}

/* Stored value p of a sum program: ((0 + pool[a]) + pool[b]) + ... */
static double sum_at(const phs_sum* S, int p, const double* pool) {
    double acc = 0.0;
    for (int k = S->at[p]; k < S->at[p + 1]; k++) {
        acc = acc + pool[S->src[k]];
    }
    return acc;
}

static void sum(const phs_sum* S, int nnz, const double* pool, double* out) {
    for (int p = 0; p < nnz; p++) {
        out[p] = sum_at(S, p, pool);
    }
}

static void scatter_rows(int count, const int* src, const double* pool, double* par) {
    for (int e = 0; e < count; e++) {
        if (src[e] >= 0) {
            par[e] = pool[src[e]];
        }
    }
}

static int structure_error(const phs_model* M, const double* slots, int k, char* err, size_t err_size) {
    const phs_vprog* P = M->values->prog;
    int i = owner(P, k);
    char changed[256] = "";
    size_t at = 0;
    if (i >= 0) {
        const phs_inst* T = &P->inst[i];
        for (int s = 0; s < T->npar && at + 48 < sizeof changed; s++) {
            if (slots[T->par_at + s] != P->slot_base[T->par_at + s]) {
                char field[40];
                phs_block_parameter_name(T->cls, P->geom + T->geom_at, s, field, sizeof field);
                at += (size_t)snprintf(changed + at, sizeof changed - at, "%s%s", at ? ", " : "", field);
            }
        }
    }
    phs_message(err, err_size, "%s: the values (%s changed) make an entry nonzero that was 0 when the model was "
                "built, and the model's structure has no place for it: build with a nonzero value",
                i >= 0 ? P->inst[i].name : "a block", at ? changed : "none");
    return PHS_BADARG;
}

/* Whether the values of pool can be written into the model's structure: entries that were 0 in
 * the build stay 0, entries of J - R or of the mass that cancelled in the build cancel again. */
static int fits(const phs_model* M, const double* slots, const double* pool, char* err, size_t err_size) {
    const phs_vprog* P = M->values->prog;
    for (int d = 0; d < P->n_drop; d++) {
        if (pool[P->drop[d]] != 0.0) {
            return structure_error(M, slots, P->drop[d], err, err_size);
        }
    }
    for (int k = 0; k < P->n_jmiss; k++) {
        if (P->jmiss_j[k] - sum_at(&P->R, P->jmiss_r[k], pool) != 0.0) {
            phs_message(err, err_size, "the damping makes an entry of J - R nonzero that cancelled when the model "
                        "was built: build with these values");
            return PHS_BADARG;
        }
    }
    for (int k = 0; k < P->n_emiss; k++) {
        if (sum_at(&P->mass, P->emiss[k], pool) != 0.0) {
            phs_message(err, err_size, "the values make a mass entry nonzero that was 0 when the model was built: "
                        "build with these values");
            return PHS_BADARG;
        }
    }
    return PHS_OK;
}

/* The model's arrays from the pool (which fits). */
static void assemble(phs_model* M, const double* pool) {
    const phs_vprog* P = M->values->prog;
    sum(&P->K, M->K.nnz, pool, M->K.data);
    sum(&P->R, M->R.nnz, pool, M->R.data);
    sum(&P->mass, M->mass.nnz, pool, M->mass.data);
    for (int k = 0; k < P->n_x; k++) {
        M->x_rest[P->x_dst[k]] = pool[P->x_src[k]];
    }
    for (int g = 0; g < M->n_energy; g++) {
        scatter_rows(M->energy[g].nb * M->energy[g].npar, P->energy_src[g], pool, M->energy[g].par);
    }
    for (int g = 0; g < M->n_portg; g++) {
        scatter_rows(M->portg[g].nb * M->portg[g].npar, P->ports_src[g], pool, M->portg[g].par);
    }
    for (int g = 0; g < M->n_diss; g++) {
        scatter_rows(M->diss[g].nb * M->diss[g].npar, P->diss_src[g], pool, M->diss[g].par);
    }
    /* J - R, J constant (scipy's J - R: J - R where both are stored, J or 0 - R where one is) */
    for (int p = 0; p < M->JR.nnz; p++) {
        M->JR.data[p] = P->jr_j[p] - (P->jr_r[p] >= 0 ? M->R.data[P->jr_r[p]] : 0.0);
    }
    /* E = blockdiag(M, I) */
    for (int p = 0; p < M->n_E; p++) {
        M->E_vals[p] = P->e_src[p] >= 0 ? M->mass.data[P->e_src[p]] : 1.0;
    }
    /* the Jacobian program's constant parts: K + I_kin on de, (J - R)(K + I_kin) on df */
    for (int p = 0; p < M->n_de; p++) {
        M->de_const[p] = (P->de_k[p] >= 0 ? M->K.data[P->de_k[p]] : 0.0) + (P->de_i[p] ? 1.0 : 0.0);
    }
    memset(M->df_const, 0, (size_t)M->n_df * sizeof(double));
    for (int t = 0; t < P->n_dfp; t++) {
        M->df_const[P->dfp_c[t]] += M->JR.data[P->dfp_a[t]] * M->de_const[P->dfp_b[t]];
    }
    for (int t = 0; t < M->n_jrh; t++) {
        M->jrh_coef[t] = M->JR.data[P->jrh_src[t]];
    }
}

int phs_model_rebuild(phs_model* M, char* err, size_t err_size) {
    if (M == NULL || M->values == NULL) {
        phs_message(err, err_size, "the model has no parameters (it was not written as a parametric model)");
        return PHS_BADARG;
    }
    phs_values* V = M->values;
    resolve(V, V->slots_new);
    int failed = -1, status = compute_pool(V->prog, V->slots_new, V->pool_new, &failed, err, err_size);
    if (status != PHS_OK) {
        name_the_set(V, failed, err, err_size);
        return status;
    }
    PHS_CHECK(fits(M, V->slots_new, V->pool_new, err, err_size));
    double* t = V->slots;
    V->slots = V->slots_new;
    V->slots_new = t;
    t = V->pool;
    V->pool = V->pool_new;
    V->pool_new = t;
    assemble(M, V->pool);
    return PHS_OK;
}

/* -- variants ---------------------------------------------------------------------------------- */
static double* copy_reals(const double* src, int count) {
    double* out = NULL;
    if (PHS_ALLOC(out, count) && count) {
        memcpy(out, src, (size_t)count * sizeof(double));
    }
    return out;
}

void phs_variant_free(phs_model* M) {
    if (M == NULL) {
        return;
    }
    free(M->x_rest);
    free(M->K.data);
    free(M->JR.data);
    free(M->R.data);
    free(M->mass.data);
    free(M->de_const);
    free(M->df_const);
    free(M->jrh_coef);
    free(M->E_vals);
    for (int g = 0; M->energy && g < M->n_energy; g++) {
        free(M->energy[g].par);
    }
    for (int g = 0; M->portg && g < M->n_portg; g++) {
        free(M->portg[g].par);
    }
    for (int g = 0; M->diss && g < M->n_diss; g++) {
        free(M->diss[g].par);
    }
    free(M->energy);
    free(M->portg);
    free(M->diss);
    phs_values_free(M->values);
    free(M);
}

int phs_model_variant(const phs_model* src, int count, const int* index, const double* values, phs_model** out,
                      char* err, size_t err_size) {
    if (out == NULL || src == NULL || src->values == NULL || count < 0 || (count && (!index || !values))) {
        phs_message(err, err_size, "a variant needs a parametric model");
        return PHS_BADARG;
    }
    *out = NULL;
    const phs_model* root = src->base ? src->base : src;
    phs_model* V = phs_calloc(1, sizeof *V);
    if (V == NULL) {
        return PHS_NOMEM;
    }
    *V = *root; /* the structure, shared */
    V->base = root;
    V->x_rest = NULL;
    V->K.data = V->JR.data = V->R.data = V->mass.data = NULL;
    V->de_const = V->df_const = V->jrh_coef = V->E_vals = NULL;
    V->energy = NULL;
    V->portg = NULL;
    V->diss = NULL;
    V->values = NULL;
    int ok = (V->x_rest = copy_reals(src->x_rest, src->n)) != NULL;
    ok &= (V->K.data = copy_reals(src->K.data, src->K.nnz)) != NULL;
    ok &= (V->JR.data = copy_reals(src->JR.data, src->JR.nnz)) != NULL;
    ok &= (V->R.data = copy_reals(src->R.data, src->R.nnz)) != NULL;
    ok &= (V->mass.data = copy_reals(src->mass.data, src->mass.nnz)) != NULL;
    ok &= (V->de_const = copy_reals(src->de_const, src->n_de)) != NULL;
    ok &= (V->df_const = copy_reals(src->df_const, src->n_df)) != NULL;
    ok &= (V->jrh_coef = copy_reals(src->jrh_coef, src->n_jrh)) != NULL;
    ok &= (V->E_vals = copy_reals(src->E_vals, src->n_E)) != NULL;
    ok &= PHS_ALLOC(V->energy, src->n_energy) && PHS_ALLOC(V->portg, src->n_portg) &&
          PHS_ALLOC(V->diss, src->n_diss) != NULL;
    for (int g = 0; ok && g < src->n_energy; g++) {
        V->energy[g] = src->energy[g];
        ok &= (V->energy[g].par = copy_reals(src->energy[g].par, src->energy[g].nb * src->energy[g].npar)) != NULL;
    }
    for (int g = 0; ok && g < src->n_portg; g++) {
        V->portg[g] = src->portg[g];
        ok &= (V->portg[g].par = copy_reals(src->portg[g].par, src->portg[g].nb * src->portg[g].npar)) != NULL;
    }
    for (int g = 0; ok && g < src->n_diss; g++) {
        V->diss[g] = src->diss[g];
        ok &= (V->diss[g].par = copy_reals(src->diss[g].par, src->diss[g].nb * src->diss[g].npar)) != NULL;
    }
    if (ok) {
        ok = new_state(src->values->prog, &V->values) == PHS_OK;
    }
    if (!ok) { /* every par pointer of the group arrays is a copy or NULL */
        phs_variant_free(V);
        phs_message(err, err_size, "out of memory making a variant");
        return PHS_NOMEM;
    }
    const phs_vprog* P = src->values->prog;
    memcpy(V->values->value, src->values->value, (size_t)P->n_par * sizeof(double));
    memcpy(V->values->pool, src->values->pool, (size_t)P->n_pool * sizeof(double));
    memcpy(V->values->slots, src->values->slots, (size_t)P->n_slots * sizeof(double));
    int status = PHS_OK;
    for (int k = 0; k < count && status == PHS_OK; k++) {
        status = phs_model_set_parameter(V, index[k], values[k], err, err_size);
    }
    if (status == PHS_OK) {
        status = phs_model_rebuild(V, err, err_size);
    }
    if (status != PHS_OK) {
        phs_variant_free(V);
        return status;
    }
    *out = V;
    return PHS_OK;
}

/* -- reading the values back ---------------------------------------------------------------------- */
int64_t phs_model_values(const phs_model* M, const char* name, double* out, int64_t cap) {
    if (M == NULL || name == NULL || cap < 0 || (cap && out == NULL)) {
        return -1;
    }
    const double* src = NULL;
    int64_t count = -1;
    int g = -1;
    char kind[16] = "";
    if (strcmp(name, "K.data") == 0) {
        src = M->K.data, count = M->K.nnz;
    } else if (strcmp(name, "R.data") == 0) {
        src = M->R.data, count = M->R.nnz;
    } else if (strcmp(name, "JR.data") == 0) {
        src = M->JR.data, count = M->JR.nnz;
    } else if (strcmp(name, "mass.data") == 0) {
        src = M->mass.data, count = M->mass.nnz;
    } else if (strcmp(name, "C.data") == 0) {
        src = M->C.data, count = M->C.nnz;
    } else if (strcmp(name, "B.data") == 0) {
        src = M->B.data, count = M->B.nnz;
    } else if (strcmp(name, "x_rest") == 0) {
        src = M->x_rest, count = M->n;
    } else if (strcmp(name, "p_const") == 0) {
        src = M->p_const, count = M->np;
    } else if (strcmp(name, "de_const") == 0) {
        src = M->de_const, count = M->n_de;
    } else if (strcmp(name, "df_const") == 0) {
        src = M->df_const, count = M->n_df;
    } else if (strcmp(name, "jrh_coef") == 0) {
        src = M->jrh_coef, count = M->n_jrh;
    } else if (strcmp(name, "cdy_coef") == 0) {
        src = M->cdy_coef, count = M->n_cdyt;
    } else if (strcmp(name, "E_vals") == 0) {
        src = M->E_vals, count = M->n_E;
    } else if (strcmp(name, "slots") == 0 && M->values != NULL) { /* the blocks' parameters now */
        src = M->values->slots, count = M->values->prog->n_slots;
    } else if (strcmp(name, "pool") == 0 && M->values != NULL) { /* their outputs */
        src = M->values->pool, count = M->values->prog->n_pool;
    } else if (sscanf(name, "%15[a-z].%d.par", kind, &g) == 2 && g >= 0) {
        char check[64];
        snprintf(check, sizeof check, "%s.%d.par", kind, g);
        if (strcmp(check, name) != 0) {
            return -1;
        }
        if (strcmp(kind, "energy") == 0 && g < M->n_energy) {
            src = M->energy[g].par, count = (int64_t)M->energy[g].nb * M->energy[g].npar;
        } else if (strcmp(kind, "ports") == 0 && g < M->n_portg) {
            src = M->portg[g].par, count = (int64_t)M->portg[g].nb * M->portg[g].npar;
        } else if (strcmp(kind, "dissipation") == 0 && g < M->n_diss) {
            src = M->diss[g].par, count = (int64_t)M->diss[g].nb * M->diss[g].npar;
        }
    }
    if (count < 0) {
        return -1;
    }
    for (int64_t i = 0; i < count && i < cap; i++) {
        out[i] = src[i];
    }
    return count;
}
