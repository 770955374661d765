/* The absolute tolerances of a run, in C (phs_blocks/simulate/tolerances.py, operation for
 * operation): every state's from its natural scale (the blocks' natural_scales, then the rate
 * rule sqrt(K_qq / M_pp) for a velocity whose displacement has stiffness and mass), the two
 * energy integrals' from the energy the inputs put in, from the linearisation at rest.
 *
 * The energy: for each input at its largest magnitude, the static response dx of
 * df/dx dx = -df/du u in the states' natural units, rows scaled to 1, by Tikhonov-regularised
 * normal equations (A^T A + delta I) dx = -A^T b with delta = 1e-14 max diag(A^T A), solved by
 * the band LU in the model's ordering, and the energy of that response evaluated close to rest
 * (H(x_rest + eps dx) - H(x_rest)) / eps^2. The sums are formed in the order of scipy's sparse
 * products; the solve is not SuperLU's, and the normal equations' condition is about 1e14, so
 * the energy of a poorly conditioned response (a force on the beam's tip) differs from a
 * factorisation of another ordering by up to ~1e-8 relative: Python calls this function too,
 * so that in-process and standalone runs take the same tolerances. */
#include <float.h>

#include "internal.h"

int phs_model_scales(const phs_model* M, const double* magnitudes, double* scales, char* err, size_t err_size) {
    if (M == NULL || scales == NULL || (M->m && magnitudes == NULL)) {
        return PHS_BADARG;
    }
    if (M->values == NULL) {
        phs_message(err, err_size, "the natural scales need a parametric model (phs_blocks.core.values)");
        return PHS_BADARG;
    }
    return phs_values_scales(M, magnitudes, scales, err, err_size);
}

/* numpy's pairwise summation of n numbers (np.sum of a contiguous float64 array) */
static double pairwise_sum(const double* a, int n) {
    if (n < 8) {
        double res = 0.0;
        for (int i = 0; i < n; i++) {
            res += a[i];
        }
        return res;
    }
    if (n <= 128) {
        double r[8], res;
        int i;
        for (int j = 0; j < 8; j++) {
            r[j] = a[j];
        }
        for (i = 8; i < n - (n % 8); i += 8) {
            for (int j = 0; j < 8; j++) {
                r[j] += a[i + j];
            }
        }
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) {
            res += a[i];
        }
        return res;
    }
    int n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

typedef struct {
    phs_eval* ev;
    double *f0, *df, *A, *b, *rows, *ab, *inv, *rhs, *tmp, *dx, *x, *f, *u, *energies, *eps, *reach;
    int* piv;
    int* row_at; /* CSR of df by rows: df entries sorted by row are the model's order already */
} energy_work;

static void free_work(energy_work* w) {
    phs_eval_free(w->ev);
    free(w->f0);
    free(w->df);
    free(w->A);
    free(w->b);
    free(w->rows);
    free(w->ab);
    free(w->inv);
    free(w->rhs);
    free(w->tmp);
    free(w->dx);
    free(w->x);
    free(w->f);
    free(w->u);
    free(w->energies);
    free(w->eps);
    free(w->reach);
    free(w->piv);
    free(w->row_at);
}

/* 0 and PHS_OK for "cannot be formed" (Python's RuntimeError, FloatingPointError, ValueError);
 * another status for a callback that asked to stop or no memory. */
static int energy_of(const phs_model* M, const double* mag, const double* s, double* energy, energy_work* w) {
    int n = M->n, m = M->m, nnz = M->n_df;
    const int* perm_of = M->band.iperm;
    double H0, ps, pd, H;
    *energy = 0.0;
    int ok = PHS_ALLOC(w->f0, n) && PHS_ALLOC(w->df, nnz) && PHS_ALLOC(w->A, nnz) && PHS_ALLOC(w->b, (size_t)n * m);
    ok = ok && PHS_ALLOC(w->rows, n) && PHS_ALLOC(w->rhs, (size_t)n * m) && PHS_ALLOC(w->tmp, n);
    ok = ok && PHS_ALLOC(w->dx, (size_t)n * m) && PHS_ALLOC(w->x, n) && PHS_ALLOC(w->f, n) && PHS_ALLOC(w->u, m);
    ok = ok && PHS_ALLOC(w->energies, m) && PHS_ALLOC(w->eps, m) && PHS_ALLOC(w->reach, m);
    ok = ok && PHS_ALLOC(w->row_at, n + 1) && PHS_ALLOC(w->inv, n) && PHS_ALLOC(w->piv, n);
    if (!ok) {
        return PHS_NOMEM;
    }
    PHS_CHECK(phs_eval_new(M, &w->ev));
    /* the Jacobian at rest and the inputs' effects b = f(x_rest, u_k) - f(x_rest, 0) */
    int rc = phs_point(w->ev, M->x_rest, w->u, w->f0, &H0, &ps, &pd, 1);
    if (rc != PHS_OK) {
        return rc == PHS_FAILED ? PHS_OK : rc;
    }
    memcpy(w->df, w->ev->jval, (size_t)nnz * sizeof(double));
    for (int k = 0; k < m; k++) {
        memset(w->u, 0, (size_t)m * sizeof(double));
        w->u[k] = mag[k];
        rc = phs_point(w->ev, M->x_rest, w->u, w->f, &H, &ps, &pd, 0);
        if (rc != PHS_OK) {
            return rc == PHS_FAILED ? PHS_OK : rc;
        }
        for (int i = 0; i < n; i++) {
            w->b[(size_t)i * m + k] = w->f[i] - w->f0[i];
        }
    }
    /* df's entries are sorted by row (the plan's pattern): rows by offsets */
    for (int p = 0; p < nnz; p++) {
        w->row_at[M->df_rows[p] + 1]++;
    }
    for (int i = 0; i < n; i++) {
        w->row_at[i + 1] += w->row_at[i];
    }
    /* A = df diag(s) (zeros dropped as scipy does: they add nothing below), rows scaled to 1 */
    for (int p = 0; p < nnz; p++) {
        w->A[p] = w->df[p] * s[M->df_cols[p]];
    }
    for (int i = 0; i < n; i++) {
        double top = 0.0;
        for (int p = w->row_at[i]; p < w->row_at[i + 1]; p++) {
            double v = fabs(w->A[p]);
            top = v > top ? v : top;
        }
        w->rows[i] = top == 0.0 ? 1.0 : top;
        double inv = 1.0 / w->rows[i];
        for (int p = w->row_at[i]; p < w->row_at[i + 1]; p++) {
            w->A[p] = inv * w->A[p];
        }
        for (int k = 0; k < m; k++) {
            w->b[(size_t)i * m + k] = w->b[(size_t)i * m + k] / w->rows[i];
        }
    }
    /* the normal matrix in the band of the model's ordering: N_ij = sum_k A_ki A_kj, k increasing */
    int kb = 0;
    for (int i = 0; i < n; i++) {
        int lo = n, hi = -1;
        for (int p = w->row_at[i]; p < w->row_at[i + 1]; p++) {
            int j = perm_of[M->df_cols[p]];
            lo = j < lo ? j : lo;
            hi = j > hi ? j : hi;
        }
        kb = hi - lo > kb ? hi - lo : kb;
    }
    int ldab = 3 * kb + 1;
    if ((int64_t)ldab * n > INT32_MAX / 2 || !PHS_ALLOC(w->ab, (size_t)ldab * n)) {
        return PHS_NOMEM;
    }
#define AB(i, j) w->ab[kb + kb + (i) - (j) + (size_t)(j) * ldab]
    for (int k = 0; k < n; k++) {
        for (int p = w->row_at[k]; p < w->row_at[k + 1]; p++) {
            int i = perm_of[M->df_cols[p]];
            for (int q = w->row_at[k]; q < w->row_at[k + 1]; q++) {
                int j = perm_of[M->df_cols[q]];
                AB(i, j) += w->A[p] * w->A[q];
            }
        }
    }
    double top = 0.0;
    for (int i = 0; i < n; i++) {
        top = AB(i, i) > top ? AB(i, i) : top;
    }
    double delta = 1e-14 * (top > DBL_MIN ? top : DBL_MIN);
    for (int i = 0; i < n; i++) {
        AB(i, i) = AB(i, i) + delta;
    }
#undef AB
    if (phs_band_factor(w->ab, n, kb, kb, ldab, w->piv, w->inv) != 0) {
        return PHS_OK; /* singular: splu's RuntimeError */
    }
    /* rhs = -(A^T b): for each row k of A in order */
    for (int k = 0; k < n; k++) {
        for (int p = w->row_at[k]; p < w->row_at[k + 1]; p++) {
            int i = M->df_cols[p];
            for (int c = 0; c < m; c++) {
                w->rhs[(size_t)i * m + c] += w->A[p] * w->b[(size_t)k * m + c];
            }
        }
    }
    for (int c = 0; c < m; c++) {
        for (int i = 0; i < n; i++) {
            w->tmp[perm_of[i]] = -w->rhs[(size_t)i * m + c];
        }
        phs_band_solve(w->ab, n, kb, kb, ldab, w->piv, w->inv, w->tmp);
        double reach = 0.0; /* np.max(|dx| / s, initial=0): NaN propagates */
        for (int i = 0; i < n; i++) {
            double d = w->tmp[perm_of[i]] * s[i];
            w->dx[(size_t)i * m + c] = d;
            double r = fabs(d) / s[i];
            reach = (r > reach || isnan(r)) && !isnan(reach) ? r : reach;
        }
        w->reach[c] = reach;
    }
    /* the quadratic energy of each response, evaluated close to rest */
    memset(w->u, 0, (size_t)m * sizeof(double));
    for (int c = 0; c < m; c++) {
        w->energies[c] = 0.0;
        if (!(w->reach[c] > 0)) {
            continue;
        }
        double e = 1e-3 / w->reach[c];
        e = e < 1.0 ? e : 1.0; /* np.minimum(1.0, 1e-3 / reach) */
        for (int i = 0; i < n; i++) {
            w->x[i] = M->x_rest[i] + e * w->dx[(size_t)i * m + c];
        }
        rc = phs_point(w->ev, w->x, w->u, w->f, &H, &ps, &pd, 0);
        if (rc != PHS_OK) {
            return rc == PHS_FAILED ? PHS_OK : rc;
        }
        w->energies[c] = (H - H0) / (e * e);
    }
    for (int c = 0; c < m; c++) {
        w->energies[c] = fabs(w->energies[c]);
    }
    double total = pairwise_sum(w->energies, m);
    *energy = isfinite(total) ? total : 0.0;
    return PHS_OK;
}

int phs_model_input_energy(const phs_model* M, const double* magnitudes, const double* scales, double* energy) {
    if (M == NULL || energy == NULL || scales == NULL || (M->m && magnitudes == NULL)) {
        return PHS_BADARG;
    }
    *energy = 0.0;
    if (M->m == 0) {
        return PHS_OK;
    }
    int any = 0;
    for (int k = 0; k < M->m; k++) {
        if (!isfinite(magnitudes[k])) {
            return PHS_OK;
        }
        any |= magnitudes[k] > 0;
    }
    if (!any) {
        return PHS_OK;
    }
    for (int g = 0; g < M->n_energy; g++) {
        if (M->energy[g].fn == NULL) {
            return PHS_BADARG;
        }
    }
    for (int g = 0; g < M->n_portg; g++) {
        if (M->portg[g].fn == NULL) {
            return PHS_BADARG;
        }
    }
    for (int g = 0; g < M->n_diss; g++) {
        if (M->diss[g].fn == NULL) {
            return PHS_BADARG;
        }
    }
    energy_work w;
    memset(&w, 0, sizeof w);
    int status = energy_of(M, magnitudes, scales, energy, &w);
    free_work(&w);
    if (status != PHS_OK) {
        *energy = 0.0;
    }
    return status;
}

int phs_model_tolerances(const phs_model* M, const double* magnitudes, double rtol, double atol_factor, double* atol,
                         char* err, size_t err_size) {
    if (M == NULL || atol == NULL || (M->m && magnitudes == NULL)) {
        return PHS_BADARG;
    }
    int n = M->n;
    PHS_CHECK(phs_model_scales(M, magnitudes, atol, err, err_size));
    double energy = 0.0;
    int status = phs_model_input_energy(M, magnitudes, atol, &energy);
    if (status != PHS_OK) {
        phs_message(err, err_size, "the input energy: %s", phs_status_text(status));
        return status;
    }
    if (!(energy > 0)) { /* the energy at the natural scales */
        phs_eval* ev = NULL;
        double *x = NULL, *u = NULL, *f = NULL, H = 0.0, ps, pd;
        status = phs_eval_new(M, &ev);
        if (status == PHS_OK && (!PHS_ALLOC(x, n) || !PHS_ALLOC(u, M->m) || !PHS_ALLOC(f, n))) {
            status = PHS_NOMEM;
        }
        for (int i = 0; status == PHS_OK && i < n; i++) {
            x[i] = M->x_rest[i] + atol[i];
        }
        if (status == PHS_OK) {
            status = phs_point(ev, x, u, f, &H, &ps, &pd, 0);
        }
        phs_eval_free(ev);
        free(x);
        free(u);
        free(f);
        if (status != PHS_OK) {
            phs_message(err, err_size, "the energy at the natural scales: %s", phs_status_text(status));
            return status;
        }
        energy = isfinite(H) ? fabs(H) : 1.0;
    }
    energy = DBL_MIN > energy ? DBL_MIN : energy; /* max(energy, tiny) */
    double factor = atol_factor * rtol;
    for (int i = 0; i < n; i++) {
        atol[i] = factor * atol[i];
    }
    atol[n] = factor * energy;
    atol[n + 1] = factor * energy;
    return PHS_OK;
}
