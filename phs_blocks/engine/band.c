/* Banded LU with partial pivoting, real and complex: the unblocked LAPACK xGBTF2 / xGBTRS
 * algorithm in plain loops (for the narrow bands of a strip, LAPACK's per-column BLAS-2 calls
 * cost more than the arithmetic). Storage as LAPACK's: column-major (ldab, n), A(i, j) at
 * ab[kl + ku + i - j + j * ldab]; the factorisation also keeps the reciprocals of U's diagonal
 * so that the solves only multiply. */
#include "internal.h"

int phs_band_layout_init(phs_band_layout* L, int n, int njac, const int* jr, const int* jc, int nmass,
                         const int* mr, const int* mc, const int* perm) {
    memset(L, 0, sizeof *L);
    L->n = n;
    if (!PHS_ALLOC(L->perm, n) || !PHS_ALLOC(L->iperm, n) || !PHS_ALLOC(L->jpos, njac) ||
        !PHS_ALLOC(L->epos, nmass)) {
        return PHS_NOMEM;
    }
    for (int i = 0; i < n; i++) {
        L->perm[i] = perm[i];
        L->iperm[perm[i]] = i;
    }
    int kl = 0, ku = 0;
    for (int p = 0; p < njac; p++) {
        int d = L->iperm[jr[p]] - L->iperm[jc[p]];
        kl = d > kl ? d : kl;
        ku = -d > ku ? -d : ku;
    }
    for (int p = 0; p < nmass; p++) {
        int d = L->iperm[mr[p]] - L->iperm[mc[p]];
        kl = d > kl ? d : kl;
        ku = -d > ku ? -d : ku;
    }
    L->kl = kl;
    L->ku = ku;
    L->ldab = 2 * kl + ku + 1;
    if ((int64_t)L->ldab * n > INT32_MAX / 2) {
        return PHS_NOMEM;
    }
    L->njac = njac;
    L->nmass = nmass;
    for (int p = 0; p < njac; p++) {
        int i = L->iperm[jr[p]], j = L->iperm[jc[p]];
        L->jpos[p] = kl + ku + i - j + j * L->ldab;
    }
    for (int p = 0; p < nmass; p++) {
        int i = L->iperm[mr[p]], j = L->iperm[mc[p]];
        L->epos[p] = kl + ku + i - j + j * L->ldab;
    }
    return PHS_OK;
}

void phs_band_layout_free(phs_band_layout* L) {
    free(L->perm);
    free(L->iperm);
    free(L->jpos);
    free(L->epos);
    memset(L, 0, sizeof *L);
}

/* In-place LU; 0, or 1 + the first zero pivot's column (the factorisation is completed anyway:
 * a singular matrix gives non-finite solutions, which the callers detect). */
int phs_band_factor(double* ab, int n, int kl, int ku, int ldab, int* ipiv, double* inv_diag) {
    int kv = kl + ku, ju = 0, info = 0;
    for (int j = 0; j < n; j++) {
        double* col = ab + j * ldab + kv; /* col[i] = A(j + i, j) */
        int km = kl < n - 1 - j ? kl : n - 1 - j;
        int jp = 0;
        double best = fabs(col[0]);
        for (int i = 1; i <= km; i++) {
            double v = fabs(col[i]);
            if (v > best) {
                best = v;
                jp = i;
            }
        }
        ipiv[j] = j + jp;
        if (best == 0.0) {
            inv_diag[j] = 1.0 / col[0];
            if (info == 0) {
                info = j + 1;
            }
            continue;
        }
        if (j + ku + jp > ju) {
            ju = j + ku + jp < n - 1 ? j + ku + jp : n - 1;
        }
        if (jp != 0) {
            for (int c = j; c <= ju; c++) {
                double t = ab[kv + j - c + c * ldab];
                ab[kv + j - c + c * ldab] = ab[kv + j + jp - c + c * ldab];
                ab[kv + j + jp - c + c * ldab] = t;
            }
        }
        double inv = 1.0 / col[0];
        inv_diag[j] = inv;
        for (int i = 1; i <= km; i++) {
            col[i] = col[i] * inv;
        }
        for (int c = j + 1; c <= ju; c++) {
            double a = ab[kv + j - c + c * ldab];
            if (a != 0) {
                double* target = ab + kv + j - c + c * ldab;
                for (int i = 1; i <= km; i++) {
                    target[i] -= col[i] * a;
                }
            }
        }
    }
    return info;
}

void phs_band_solve(const double* ab, int n, int kl, int ku, int ldab, const int* ipiv, const double* inv_diag,
                    double* b) {
    int kv = kl + ku;
    if (kl > 0) {
        for (int j = 0; j < n - 1; j++) {
            int lm = kl < n - 1 - j ? kl : n - 1 - j;
            int l = ipiv[j];
            if (l != j) {
                double t = b[l];
                b[l] = b[j];
                b[j] = t;
            }
            double t = b[j];
            if (t != 0) {
                const double* col = ab + kv + j * ldab;
                for (int i = 1; i <= lm; i++) {
                    b[j + i] -= col[i] * t;
                }
            }
        }
    }
    for (int j = n - 1; j >= 0; j--) {
        double t = b[j] * inv_diag[j];
        b[j] = t;
        if (t != 0) {
            int first = j - kv > 0 ? j - kv : 0;
            const double* col = ab + kv - j + j * ldab; /* col[i] = U(i, j) */
            for (int i = first; i < j; i++) {
                b[i] -= col[i] * t;
            }
        }
    }
}

static double magnitude(phs_complex z) {
    return fabs(z.re) + fabs(z.im);
}

int phs_band_factor_c(phs_complex* ab, int n, int kl, int ku, int ldab, int* ipiv, phs_complex* inv_diag) {
    int kv = kl + ku, ju = 0, info = 0;
    for (int j = 0; j < n; j++) {
        phs_complex* col = ab + j * ldab + kv;
        int km = kl < n - 1 - j ? kl : n - 1 - j;
        int jp = 0;
        double best = magnitude(col[0]);
        for (int i = 1; i <= km; i++) {
            double v = magnitude(col[i]);
            if (v > best) {
                best = v;
                jp = i;
            }
        }
        ipiv[j] = j + jp;
        if (best == 0.0) {
            inv_diag[j] = cx(INFINITY, 0.0);
            if (info == 0) {
                info = j + 1;
            }
            continue;
        }
        if (j + ku + jp > ju) {
            ju = j + ku + jp < n - 1 ? j + ku + jp : n - 1;
        }
        if (jp != 0) {
            for (int c = j; c <= ju; c++) {
                phs_complex t = ab[kv + j - c + c * ldab];
                ab[kv + j - c + c * ldab] = ab[kv + j + jp - c + c * ldab];
                ab[kv + j + jp - c + c * ldab] = t;
            }
        }
        phs_complex inv = cx_div(cx(1.0, 0.0), col[0]);
        inv_diag[j] = inv;
        for (int i = 1; i <= km; i++) {
            col[i] = cx_mul(col[i], inv);
        }
        for (int c = j + 1; c <= ju; c++) {
            phs_complex a = ab[kv + j - c + c * ldab];
            if (a.re != 0 || a.im != 0) {
                phs_complex* target = ab + kv + j - c + c * ldab;
                for (int i = 1; i <= km; i++) {
                    phs_complex p = cx_mul(col[i], a);
                    target[i].re -= p.re;
                    target[i].im -= p.im;
                }
            }
        }
    }
    return info;
}

void phs_band_solve_c(const phs_complex* ab, int n, int kl, int ku, int ldab, const int* ipiv,
                      const phs_complex* inv_diag, phs_complex* b) {
    int kv = kl + ku;
    if (kl > 0) {
        for (int j = 0; j < n - 1; j++) {
            int lm = kl < n - 1 - j ? kl : n - 1 - j;
            int l = ipiv[j];
            if (l != j) {
                phs_complex t = b[l];
                b[l] = b[j];
                b[j] = t;
            }
            phs_complex t = b[j];
            if (t.re != 0 || t.im != 0) {
                const phs_complex* col = ab + kv + j * ldab;
                for (int i = 1; i <= lm; i++) {
                    phs_complex p = cx_mul(col[i], t);
                    b[j + i].re -= p.re;
                    b[j + i].im -= p.im;
                }
            }
        }
    }
    for (int j = n - 1; j >= 0; j--) {
        phs_complex t = cx_mul(b[j], inv_diag[j]);
        b[j] = t;
        if (t.re != 0 || t.im != 0) {
            int first = j - kv > 0 ? j - kv : 0;
            const phs_complex* col = ab + kv - j + j * ldab;
            for (int i = first; i < j; i++) {
                phs_complex p = cx_mul(col[i], t);
                b[i].re -= p.re;
                b[i].im -= p.im;
            }
        }
    }
}
