/* Radau IIA (3, 5 or 7 stages; orders 5, 9, 13) for E y' = f(t, y) with constant E.
 *
 * Hairer & Wanner (Solving ODEs II, IV.8, and their RADAU code): simplified Newton on the
 * eigen-decomposed collocation system (one real and (s-1)/2 complex linear systems), RADAU5's
 * Newton acceptance (its rate the geometric mean of two ratios, over the states only) and the
 * embedded error estimate filtered by (gamma E/h - J)^-1 (refined once after a rejection or a
 * restart), and the step-size controller of scipy's Radau with two limits of RADAU5 and of
 * Gustafsson & Soderlind: no growth right after a rejection, none past where the Newton rate
 * is predicted to exceed NEWTON_RATE_TARGET. The
 * Newton matrices (mu/h) E - J are stored in band form after the problem's bandwidth-reducing
 * ordering; the quadrature components q (the energy audit: rows q' = p(x), which nothing reads
 * back) are kept out of the LU and solved by substitution, and their stage increments are the
 * Radau quadrature of the powers at the converged stages. All of the integrator's memory is
 * plain arrays, captured and restored bit for bit by the state functions. */
#include "internal.h"
#include "detmath.h"

#define NEWTON_MAXITER 7
#define NEWTON_RATE_TARGET 0.1  /* the Newton rate the step-size control aims below */
#define FIRST_RATIO_DIVERGES 2.0 /* a first ratio of successive Newton corrections this large */
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define EPS 2.220446049250313e-16

struct phs_radau {
    phs_problem* pb;
    phs_tableau tab;
    int s, N, n, nq, npairs;
    double gamma;
    phs_complex mu[3];
    double rtol, max_step, newton_tol, faccon;
    double* atol;
    long nlu, nstep, nreject;
    /* state */
    double t, h_abs, h_abs_old, error_norm_old, t_old, t_q;
    int have_f, have_Q, current_jac, restarted, have_J;
    double *y, *f, *y_old, *Jv, *Q, *Jq;
    /* band LU */
    int kl, ku, ldab;
    double lu_h;
    double *lu_real, *mass_lu, *inv_real, *inv_mass;
    int *piv_real, *mass_piv, *piv_c;
    phs_complex *lu_c, *inv_c;
    int have_mass_lu;
    /* work */
    double *Z, *W, *F, *G, *dW, *MW, *Ys, *times, *scale, *tmp, *err, *ZE, *ynew, *zsum, *yp;
    phs_complex *zb, *zt;
};

static double rms(const double* x, const double* scale, int size, int period) {
    double acc = 0.0;
    for (int i = 0; i < size; i++) {
        double v = x[i] / scale[i % period];
        acc += v * v;
    }
    return sqrt(acc / size);
}

/* The rms of the state rows of s stages (x: s blocks of N, the last N - n of each the quadratures). */
static double stage_norm(const double* x, const double* scale, int s, int N, int n) {
    double acc = 0.0;
    for (int i = 0; i < s; i++) {
        for (int k = 0; k < n; k++) {
            double v = x[i * N + k] / scale[k];
            acc += v * v;
        }
    }
    return sqrt(acc / ((double)s * n));
}

static double dmin(double a, double b) {
    return a < b ? a : b;
}
static double dmax(double a, double b) {
    return a > b ? a : b;
}

/* -- linear algebra ------------------------------------------------------------------------- */
static void factor_mass(phs_radau* r) {
    const phs_band_layout* L = r->pb->band;
    memset(r->mass_lu, 0, (size_t)r->ldab * r->n * sizeof(double));
    for (int p = 0; p < r->pb->nmass; p++) {
        r->mass_lu[L->epos[p]] += r->pb->mass_vals[p];
    }
    phs_band_factor(r->mass_lu, r->n, r->kl, r->ku, r->ldab, r->mass_piv, r->inv_mass);
    r->nlu += 1;
    r->have_mass_lu = 1;
}

/* b <- E^-1 b (quadratures: identity) */
static void solve_mass(phs_radau* r, double* b) {
    const int* iperm = r->pb->band->iperm;
    for (int i = 0; i < r->n; i++) {
        r->tmp[iperm[i]] = b[i];
    }
    phs_band_solve(r->mass_lu, r->n, r->kl, r->ku, r->ldab, r->mass_piv, r->inv_mass, r->tmp);
    for (int i = 0; i < r->n; i++) {
        b[i] = r->tmp[iperm[i]];
    }
}

static void factorise(phs_radau* r, double h) {
    const phs_band_layout* L = r->pb->band;
    int n = r->n, size = r->ldab * n;
    double g = r->gamma / h;
    memset(r->lu_real, 0, (size_t)size * sizeof(double));
    for (int p = 0; p < r->pb->njac; p++) {
        r->lu_real[L->jpos[p]] -= r->Jv[p];
    }
    for (int p = 0; p < r->pb->nmass; p++) {
        r->lu_real[L->epos[p]] += g * r->pb->mass_vals[p];
    }
    phs_band_factor(r->lu_real, n, r->kl, r->ku, r->ldab, r->piv_real, r->inv_real);
    r->nlu += 1;
    for (int j = 0; j < r->npairs; j++) {
        phs_complex m = cx_div(r->mu[j], cx(h, 0.0)); /* mu / h as a complex quotient */
        phs_complex* lu = r->lu_c + (size_t)j * size;
        memset(lu, 0, (size_t)size * sizeof(phs_complex));
        for (int p = 0; p < r->pb->njac; p++) {
            lu[L->jpos[p]].re -= r->Jv[p];
        }
        for (int p = 0; p < r->pb->nmass; p++) {
            phs_complex v = cx(m.re * r->pb->mass_vals[p], m.im * r->pb->mass_vals[p]);
            lu[L->epos[p]].re += v.re;
            lu[L->epos[p]].im += v.im;
        }
        phs_band_factor_c(lu, n, r->kl, r->ku, r->ldab, r->piv_c + (size_t)j * n, r->inv_c + (size_t)j * n);
        r->nlu += 1;
    }
    r->lu_h = h;
}

/* b <- (gamma/h E - J)^-1 b, the quadratures by substitution */
static void solve_real(phs_radau* r, double* b, double h) {
    const int* iperm = r->pb->band->iperm;
    int n = r->n;
    for (int i = 0; i < n; i++) {
        r->tmp[iperm[i]] = b[i];
    }
    phs_band_solve(r->lu_real, n, r->kl, r->ku, r->ldab, r->piv_real, r->inv_real, r->tmp);
    for (int i = 0; i < n; i++) {
        b[i] = r->tmp[iperm[i]];
    }
    for (int k = 0; k < r->nq; k++) {
        double acc = b[n + k];
        for (int i = 0; i < n; i++) {
            acc += r->Jq[k * n + i] * b[i];
        }
        b[n + k] = acc * h / r->gamma;
    }
}

static void solve_pair(phs_radau* r, int j, phs_complex* b, double h) {
    const int* iperm = r->pb->band->iperm;
    int n = r->n, size = r->ldab * n;
    for (int i = 0; i < n; i++) {
        r->zt[iperm[i]] = b[i];
    }
    phs_band_solve_c(r->lu_c + (size_t)j * size, n, r->kl, r->ku, r->ldab, r->piv_c + (size_t)j * n,
                     r->inv_c + (size_t)j * n, r->zt);
    for (int i = 0; i < n; i++) {
        b[i] = r->zt[iperm[i]];
    }
    for (int k = 0; k < r->nq; k++) {
        phs_complex acc = b[n + k];
        for (int i = 0; i < n; i++) {
            acc.re += r->Jq[k * n + i] * b[i].re;
            acc.im += r->Jq[k * n + i] * b[i].im;
        }
        b[n + k] = cx_div(cx(acc.re * h, acc.im * h), r->mu[j]);
    }
}

/* out = E_aug x */
static void mass_mult(const phs_radau* r, const double* x, double* out) {
    const phs_problem* pb = r->pb;
    memset(out, 0, (size_t)r->n * sizeof(double));
    for (int p = 0; p < pb->nmass; p++) {
        out[pb->mass_rows[p]] += pb->mass_vals[p] * x[pb->mass_cols[p]];
    }
    for (int p = 0; p < r->nq; p++) {
        out[r->n + p] = x[r->n + p];
    }
}

static int evaluate_jacobian(phs_radau* r, double t, const double* y) {
    r->pb->njev += 1;
    int status = r->pb->jac(r->pb->ctx, t, y, r->Jv, r->Jq);
    if (status != PHS_OK) {
        r->pb->aborted |= status == PHS_CALLBACK;
        return status;
    }
    r->lu_h = NAN;
    r->have_J = 1;
    return PHS_OK;
}

static int fun(phs_radau* r, int k, const double* t, const double* Y, double* F) {
    r->pb->nfev += k;
    int status = r->pb->fun(r->pb->ctx, k, t, Y, F);
    r->pb->aborted |= status == PHS_CALLBACK;
    return status;
}

/* a failure a callback asked to stop on, or the given status */
#define FAILURE(r, status) ((r)->pb->aborted ? PHS_CALLBACK : (status))

/* -- steps ---------------------------------------------------------------------------------- */
/* Hairer, Norsett & Wanner's starting step for y' = E^-1 f at the current state. */
static double initial_step(phs_radau* r, double t0) {
    int N = r->N;
    double d0, d1, d2, h0, h1;
    int order = 2 * r->s - 1;
    if (!r->have_mass_lu) {
        factor_mass(r);
    }
    for (int i = 0; i < N; i++) {
        r->scale[i] = r->atol[i] + fabs(r->y[i]) * r->rtol;
    }
    memcpy(r->yp, r->f, (size_t)N * sizeof(double));
    solve_mass(r, r->yp);
    d0 = rms(r->y, r->scale, N, N);
    d1 = rms(r->yp, r->scale, N, N);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = dmin(h0, r->max_step);
    for (int i = 0; i < N; i++) {
        r->Ys[i] = r->y[i] + h0 * r->yp[i];
    }
    r->times[0] = t0 + h0;
    if (fun(r, 1, r->times, r->Ys, r->F) != PHS_OK) {
        d2 = INFINITY;
    } else {
        solve_mass(r, r->F);
        for (int i = 0; i < N; i++) {
            r->tmp[i] = r->F[i] - r->yp[i];
        }
        d2 = rms(r->tmp, r->scale, N, N) / h0;
    }
    if (d1 <= 1e-15 && d2 <= 1e-15) {
        h1 = dmax(1e-6, h0 * 1e-3);
    } else if (isfinite(d2)) {
        h1 = phs_pow(0.01 / dmax(d1, d2), 1.0 / (order + 1));
    } else {
        h1 = h0;
    }
    double h = dmin(100 * h0, dmin(h1, r->max_step));
    /* a non-finite trial (NaN d1) must not become the step: the error control then shrinks it */
    return isfinite(h) && h > 0 ? h : 1e-6;
}

static void dense_at(const phs_radau* r, double t, double* out) {
    double x = (t - r->t_old) / (r->t_q - r->t_old);
    for (int i = 0; i < r->N; i++) {
        double acc = 0.0, p = 1.0;
        for (int k = 0; k < r->s; k++) {
            p *= x;
            acc += r->Q[i * r->s + k] * p;
        }
        out[i] = acc + r->y_old[i];
    }
}

/* Simplified Newton on the transformed collocation system; 1 when converged. */
static int newton(phs_radau* r, double t, double h, int* n_iter, double* rate_out) {
    int s = r->s, N = r->N, npairs = r->npairs;
    const double *TI = r->tab.TI, *T = r->tab.T;
    double dW_norm, dW_norm_old = -1.0, rate = -1.0, faccon, acc, ratio_old = -1.0;
    /* W = TI Z0 (Z holds Z0) */
    for (int i = 0; i < s; i++) {
        for (int k = 0; k < N; k++) {
            acc = 0.0;
            for (int j = 0; j < s; j++) {
                acc += TI[i * s + j] * r->Z[j * N + k];
            }
            r->W[i * N + k] = acc;
        }
    }
    for (int i = 0; i < s; i++) {
        r->times[i + 1] = t + h * r->tab.c[i];
    }
    faccon = phs_pow(dmax(r->faccon, EPS), 0.8);
    for (int it = 0; it < NEWTON_MAXITER; it++) {
        *n_iter = it + 1;
        *rate_out = rate;
        for (int i = 0; i < s; i++) {
            for (int k = 0; k < N; k++) {
                r->Ys[(i + 1) * N + k] = r->y[k] + r->Z[i * N + k];
            }
        }
        if (!r->have_f) {
            r->times[0] = t;
            memcpy(r->Ys, r->y, (size_t)N * sizeof(double));
            if (fun(r, s + 1, r->times, r->Ys, r->F) != PHS_OK) {
                return 0;
            }
            memcpy(r->f, r->F, (size_t)N * sizeof(double));
            r->have_f = 1;
        } else if (fun(r, s, r->times + 1, r->Ys + N, r->F + N) != PHS_OK) {
            return 0;
        }
        /* G = TI F (stages in F[1:]) */
        for (int i = 0; i < s; i++) {
            for (int k = 0; k < N; k++) {
                acc = 0.0;
                for (int j = 0; j < s; j++) {
                    acc += TI[i * s + j] * r->F[(j + 1) * N + k];
                }
                r->G[i * N + k] = acc;
            }
        }
        for (int i = 0; i < s; i++) {
            mass_mult(r, r->W + i * N, r->MW + i * N);
        }
        for (int k = 0; k < N; k++) {
            r->dW[k] = r->G[k] - r->gamma / h * r->MW[k];
        }
        solve_real(r, r->dW, h);
        for (int j = 0; j < npairs; j++) {
            int a = 1 + 2 * j, b = 2 + 2 * j;
            phs_complex m = cx_div(r->mu[j], cx(h, 0.0)); /* mu / h as a complex quotient */
            for (int k = 0; k < N; k++) {
                phs_complex g = cx(r->G[a * N + k], r->G[b * N + k]);
                phs_complex mw = cx_mul(m, cx(r->MW[a * N + k], r->MW[b * N + k]));
                r->zb[k] = cx(g.re - mw.re, g.im - mw.im);
            }
            solve_pair(r, j, r->zb, h);
            for (int k = 0; k < N; k++) {
                r->dW[a * N + k] = r->zb[k].re;
                r->dW[b * N + k] = r->zb[k].im;
            }
        }
        /* the quadratures' iterates are not part of the solution (their stages are the quadrature
         * of the powers at the converged states): they must not decide convergence */
        dW_norm = stage_norm(r->dW, r->scale, s, N, r->n);
        if (dW_norm_old >= 0) {
            /* The rate is RADAU5's: the geometric mean of the last two ratios of successive
             * corrections. A single ratio misjudges an iteration whose error alternates between
             * two groups of components: a stiff spring that turns within the step (an element's
             * axial bar as its chord rotates) maps transverse errors to small axial ones and
             * these back to large transverse ones, so the ratios alternate (1.0, 0.09, 0.53,
             * 0.09, ...) while the error contracts at their geometric mean (0.2). So the first
             * ratio decides nothing but a plain divergence; from the second on the mean decides. */
            double ratio = dW_norm / dW_norm_old;
            int first = ratio_old < 0;
            rate = first ? ratio : sqrt(ratio * ratio_old);
            ratio_old = ratio;
            *rate_out = rate;
            if (first ? ratio >= FIRST_RATIO_DIVERGES : rate >= 0.99) {
                return 0;
            }
            if (rate >= 0.99) {
                faccon = INFINITY; /* a first ratio near 1: no convergence yet, the next one decides */
            } else {
                faccon = rate / (1 - rate);
                if (!first && faccon * dW_norm * phs_pow(rate, NEWTON_MAXITER - 1 - it) > r->newton_tol) {
                    return 0;
                }
            }
        }
        for (int i = 0; i < s * N; i++) {
            r->W[i] += r->dW[i];
        }
        for (int i = 0; i < s; i++) {
            for (int k = 0; k < N; k++) {
                acc = 0.0;
                for (int j = 0; j < s; j++) {
                    acc += T[i * s + j] * r->W[j * N + k];
                }
                r->Z[i * N + k] = acc;
            }
        }
        if (faccon * dW_norm <= r->newton_tol) {
            r->faccon = faccon;
            return 1;
        }
        dW_norm_old = dmax(dW_norm, EPS);
    }
    return 0;
}

/* The quadratures' stage increments from the converged stages: Z_q = h A p(y + Z_x) (the Newton
 * iterates lag one evaluation behind; nothing else reads q). 1 when the powers are finite. */
static int quadrature(phs_radau* r, double h) {
    int s = r->s, N = r->N, n = r->n;
    for (int i = 0; i < s; i++) {
        for (int k = 0; k < N; k++) {
            r->Ys[(i + 1) * N + k] = r->y[k] + r->Z[i * N + k];
        }
    }
    if (fun(r, s, r->times + 1, r->Ys + N, r->F + N) != PHS_OK) {
        return 0;
    }
    for (int i = 0; i < s; i++) {
        for (int k = n; k < N; k++) {
            double acc = 0.0;
            for (int j = 0; j < s; j++) {
                acc += r->tab.A[i * s + j] * r->F[(j + 1) * N + k];
            }
            r->Z[i * N + k] = h * acc;
        }
    }
    return 1;
}

static double predict_factor(const phs_radau* r, double h_abs, double h_abs_old, double error_norm,
                             double error_norm_old) {
    double k, multiplier;
    if (error_norm == 0) {
        return MAX_FACTOR;
    }
    k = 1.0 / (r->s + 1);
    if (isnan(error_norm_old) || isnan(h_abs_old)) {
        multiplier = 1.0;
    } else {
        multiplier = h_abs / h_abs_old * phs_pow(error_norm_old / error_norm, k);
    }
    return dmin(1.0, multiplier) * phs_pow(error_norm, -k);
}

static void predictor(phs_radau* r, double t, double h) {
    int s = r->s, N = r->N;
    if (r->have_Q) {
        for (int i = 0; i < s; i++) {
            dense_at(r, t + h * r->tab.c[i], r->Z + i * N);
            for (int k = 0; k < N; k++) {
                r->Z[i * N + k] -= r->y[k];
            }
        }
    } else {
        memset(r->Z, 0, (size_t)s * N * sizeof(double));
    }
}

int phs_radau_step(phs_radau* r, double t_bound) {
    int s = r->s, N = r->N, n_iter = 0, converged;
    double t = r->t, t_new, h, h_abs, h_abs_old, error_norm_old, error_norm, safety, rate = -1.0;
    double factor, acc;
    double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
    int rejected = 0, newton_failed = 0, recompute_jac;
    h_abs = r->h_abs;
    h_abs_old = r->h_abs_old;
    error_norm_old = r->error_norm_old;
    if (!(h_abs > 0 && isfinite(h_abs)) || isnan(t_bound)) {
        return PHS_NONFINITE;
    }
    if (h_abs > r->max_step) {
        h_abs = r->max_step;
        h_abs_old = error_norm_old = NAN;
    } else if (h_abs < min_step) {
        h_abs = min_step;
        h_abs_old = error_norm_old = NAN;
    }
    if (!r->have_J) {
        if (evaluate_jacobian(r, t, r->y) != PHS_OK) {
            return FAILURE(r, PHS_FAILED);
        }
        r->current_jac = 1;
    }
    for (;;) {
        if (h_abs < min_step) {
            return PHS_UNDERFLOW;
        }
        t_new = dmin(t + h_abs, t_bound);
        h = t_new - t;
        h_abs = h;
        predictor(r, t, h);
        for (int k = 0; k < N; k++) {
            r->scale[k] = r->atol[k] + fabs(r->y[k]) * r->rtol;
        }
        for (;;) {
            if (r->lu_h != h) {
                factorise(r, h);
            }
            converged = newton(r, t, h, &n_iter, &rate);
            if (converged || r->current_jac) {
                break;
            }
            if (r->pb->aborted) {
                return PHS_CALLBACK;
            }
            if (evaluate_jacobian(r, t, r->y) != PHS_OK) {
                return FAILURE(r, PHS_FAILED);
            }
            r->current_jac = 1;
            predictor(r, t, h);
        }
        if (converged && r->nq && !quadrature(r, h)) {
            converged = 0;
        }
        if (r->pb->aborted) {
            return PHS_CALLBACK;
        }
        if (!converged) {
            h_abs *= 0.5;
            r->nreject += 1;
            newton_failed = 1;
            continue;
        }
        for (int k = 0; k < N; k++) {
            r->ynew[k] = r->y[k] + r->Z[(s - 1) * N + k];
            acc = 0.0;
            for (int j = 0; j < s; j++) {
                acc += r->Z[j * N + k] * r->tab.err[j];
            }
            r->zsum[k] = acc;
        }
        mass_mult(r, r->zsum, r->ZE);
        for (int k = 0; k < N; k++) {
            r->ZE[k] /= h;
            r->err[k] = r->f[k] + r->ZE[k];
        }
        solve_real(r, r->err, h);
        for (int k = 0; k < N; k++) {
            r->scale[k] = r->atol[k] + dmax(fabs(r->y[k]), fabs(r->ynew[k])) * r->rtol;
        }
        error_norm = rms(r->err, r->scale, N, N);
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter);
        if ((rejected || !r->have_Q || r->restarted) && error_norm > 1) {
            for (int k = 0; k < N; k++) {
                r->Ys[k] = r->y[k] + r->err[k];
            }
            r->times[0] = t;
            if (fun(r, 1, r->times, r->Ys, r->tmp) != PHS_OK) {
                error_norm = INFINITY;
            } else {
                for (int k = 0; k < N; k++) {
                    r->err[k] = r->tmp[k] + r->ZE[k];
                }
                solve_real(r, r->err, h);
                error_norm = rms(r->err, r->scale, N, N);
            }
        }
        if (r->pb->aborted) {
            return PHS_CALLBACK;
        }
        if (error_norm > 1 || !isfinite(error_norm)) {
            factor = predict_factor(r, h_abs, h_abs_old, error_norm, error_norm_old);
            h_abs *= isfinite(factor) ? dmax(MIN_FACTOR, safety * factor) : MIN_FACTOR;
            rejected = 1;
            r->nreject += 1;
            continue;
        }
        break;
    }
    recompute_jac = n_iter > 2 && rate >= 0 && rate > 1e-3;
    factor = dmin(MAX_FACTOR, safety * predict_factor(r, h_abs, h_abs_old, error_norm, error_norm_old));
    if (rejected || newton_failed) {
        factor = dmin(factor, 1.0); /* RADAU5: no step after a rejected one is longer than it */
    }
    if (n_iter >= 2 && rate > 0) {
        /* nor one whose Newton iteration would converge too slowly (Gustafsson & Soderlind 1997:
         * keep the predicted rate below a target). Past NEWTON_RATE_TARGET the iterations no
         * longer reach the tolerance from a typical predictor (1e2-1e3 tolerances off) within
         * NEWTON_MAXITER, and growing there only buys a rejection and a halving. The rate is
         * predicted to grow as the square of the step: that of a stiff spring turning by
         * d(beta) within the step grows like h d(beta) ~ h^2 (the strip's axial bars: measured
         * 0.02-0.05 at h and 0.3-0.5 at 2 h); for a rate proportional to h it is conservative */
        factor = dmin(factor, dmax(1.0, sqrt(NEWTON_RATE_TARGET / rate)));
    }
    if (!recompute_jac && factor < 1.2) {
        factor = 1.0;
    }
    /* the step is accepted: the dense output, then the new state */
    for (int k = 0; k < N; k++) {
        for (int i = 0; i < s; i++) {
            acc = 0.0;
            for (int j = 0; j < s; j++) {
                acc += r->Z[j * N + k] * r->tab.dense[j * s + i];
            }
            r->Q[k * s + i] = acc;
        }
    }
    memcpy(r->y_old, r->y, (size_t)N * sizeof(double));
    memcpy(r->y, r->ynew, (size_t)N * sizeof(double));
    r->have_f = 0;
    r->t_old = t;
    r->t = t_new;
    r->t_q = t_new;
    r->h_abs = h_abs * factor;
    r->h_abs_old = h_abs;
    r->error_norm_old = error_norm;
    r->have_Q = 1;
    r->restarted = 0;
    r->nstep += 1;
    if (recompute_jac) {
        if (evaluate_jacobian(r, t_new, r->y) != PHS_OK) {
            r->have_J = 0; /* evaluated again before the next step (which then fails) */
            if (r->pb->aborted) {
                return PHS_CALLBACK;
            }
        }
        r->current_jac = 1;
    } else {
        r->current_jac = 0;
    }
    return PHS_OK;
}

/* -- life cycle ----------------------------------------------------------------------------- */
int phs_radau_new(phs_problem* pb, int stages, double rtol, const double* atol, double max_step, double t0,
                  const double* y0, double first_step, phs_radau** out) {
    *out = NULL;
    if (pb == NULL || atol == NULL || y0 == NULL || !(rtol > 0) || !isfinite(rtol) || isnan(max_step) ||
        !(max_step > 0) || !isfinite(t0)) {
        return PHS_BADARG;
    }
    phs_radau* r = phs_calloc(1, sizeof *r);
    if (r == NULL) {
        return PHS_NOMEM;
    }
    if (phs_tableau_get(stages, &r->tab) != PHS_OK) {
        free(r);
        return PHS_BADARG;
    }
    r->pb = pb;
    r->N = pb->N;
    r->n = pb->n;
    r->nq = pb->nq;
    int s = r->s = stages, N = r->N, n = r->n;
    r->npairs = (s - 1) / 2;
    r->gamma = r->tab.gamma;
    for (int j = 0; j < r->npairs; j++) {
        r->mu[j] = cx(r->tab.mu_re[j], r->tab.mu_im[j]);
    }
    r->rtol = rtol;
    r->max_step = max_step;
    r->newton_tol = dmax(10 * EPS / rtol, dmin(0.03, sqrt(rtol)));
    r->faccon = 1.0;
    r->kl = pb->band->kl;
    r->ku = pb->band->ku;
    r->ldab = pb->band->ldab;
    int size = r->ldab * n, pairs = r->npairs > 0 ? r->npairs : 1, ok = 1;
    ok &= PHS_ALLOC(r->atol, N) && PHS_ALLOC(r->y, N) && PHS_ALLOC(r->f, N) && PHS_ALLOC(r->y_old, N) != NULL;
    ok &= PHS_ALLOC(r->Jv, pb->njac) && PHS_ALLOC(r->Q, N * s) && PHS_ALLOC(r->Jq, r->nq * n) != NULL;
    ok &= PHS_ALLOC(r->lu_real, size) && PHS_ALLOC(r->mass_lu, size) && PHS_ALLOC(r->inv_real, n) != NULL;
    ok &= PHS_ALLOC(r->inv_mass, n) && PHS_ALLOC(r->piv_real, n) && PHS_ALLOC(r->mass_piv, n) != NULL;
    ok &= PHS_ALLOC(r->piv_c, pairs * n) && PHS_ALLOC(r->lu_c, (size_t)pairs * size) != NULL;
    ok &= PHS_ALLOC(r->inv_c, pairs * n) != NULL;
    ok &= PHS_ALLOC(r->Z, s * N) && PHS_ALLOC(r->W, s * N) && PHS_ALLOC(r->F, (s + 1) * N) != NULL;
    ok &= PHS_ALLOC(r->G, s * N) && PHS_ALLOC(r->dW, s * N) && PHS_ALLOC(r->MW, s * N) != NULL;
    ok &= PHS_ALLOC(r->Ys, (s + 1) * N) && PHS_ALLOC(r->times, s + 1) && PHS_ALLOC(r->scale, N) != NULL;
    ok &= PHS_ALLOC(r->tmp, N) && PHS_ALLOC(r->err, N) && PHS_ALLOC(r->ZE, N) && PHS_ALLOC(r->ynew, N) != NULL;
    ok &= PHS_ALLOC(r->zsum, N) && PHS_ALLOC(r->yp, N) && PHS_ALLOC(r->zb, N) && PHS_ALLOC(r->zt, N) != NULL;
    if (!ok) {
        phs_radau_free(r);
        return PHS_NOMEM;
    }
    for (int i = 0; i < N; i++) {
        r->atol[i] = atol[i];
        r->y[i] = y0[i];
    }
    r->lu_h = NAN;
    r->t = t0;
    r->h_abs_old = r->error_norm_old = NAN;
    r->t_old = r->t_q = NAN;
    r->times[0] = t0;
    if (fun(r, 1, r->times, r->y, r->f) != PHS_OK) {
        int status = FAILURE(r, PHS_FAILED); /* the right-hand side is not finite at the initial state */
        phs_radau_free(r);
        return status;
    }
    r->have_f = 1;
    r->h_abs = isnan(first_step) ? initial_step(r, t0) : first_step;
    if (r->pb->aborted) {
        phs_radau_free(r);
        return PHS_CALLBACK;
    }
    *out = r;
    return PHS_OK;
}

void phs_radau_free(phs_radau* r) {
    if (r == NULL) {
        return;
    }
    double* arrays[] = {r->atol, r->y, r->f, r->y_old, r->Jv, r->Q, r->Jq, r->lu_real, r->mass_lu, r->inv_real,
                        r->inv_mass, r->Z, r->W, r->F, r->G, r->dW, r->MW, r->Ys, r->times, r->scale, r->tmp,
                        r->err, r->ZE, r->ynew, r->zsum, r->yp};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++) {
        free(arrays[i]);
    }
    free(r->piv_real);
    free(r->mass_piv);
    free(r->piv_c);
    free(r->lu_c);
    free(r->inv_c);
    free(r->zb);
    free(r->zt);
    free(r);
}

/* Entry i of the dense output at t: dense_at's arithmetic for one component (the same bits). */
double phs_radau_dense_entry(const phs_radau* r, double t, int i) {
    if (!r->have_Q) {
        return r->y[i];
    }
    double x = (t - r->t_old) / (r->t_q - r->t_old);
    double acc = 0.0, p = 1.0;
    for (int k = 0; k < r->s; k++) {
        p *= x;
        acc += r->Q[i * r->s + k] * p;
    }
    return acc + r->y_old[i];
}

void phs_radau_dense(const phs_radau* r, double t, double* out) {
    if (!r->have_Q) {
        memcpy(out, r->y, (size_t)r->N * sizeof(double));
    } else {
        dense_at(r, t, out);
    }
}

/* Continue from (t, y) inside the last step after the right-hand side changed (an input jump):
 * the Jacobian (marked stale) and the last polynomial (the Newton predictor) are kept; the first
 * step is the starting-step estimate, at most the step before. */
int phs_radau_restart(phs_radau* r, double t, const double* y) {
    memcpy(r->y, y, (size_t)r->N * sizeof(double));
    r->t = t;
    r->times[0] = t;
    if (fun(r, 1, r->times, r->y, r->f) != PHS_OK) {
        return FAILURE(r, PHS_FAILED);
    }
    r->have_f = 1;
    r->h_abs = dmin(initial_step(r, t), r->h_abs);
    if (r->pb->aborted) {
        return PHS_CALLBACK;
    }
    r->current_jac = 0;
    r->error_norm_old = r->h_abs_old = NAN;
    r->restarted = 1;
    return PHS_OK;
}

/* -- state ---------------------------------------------------------------------------------- */
#define RADAU_MAGIC 0x52414441 /* "RADA" */

int64_t phs_radau_state_size(const phs_radau* r) {
    int64_t N = r->N, nd = 7 + 3 * N + N * r->s + r->pb->njac + (int64_t)r->nq * r->n;
    return 4 * 16 + 8 * nd; /* head and flags (16 int32), then the doubles */
}

static void put_state(const phs_radau* r, phs_bytes* b) {
    int32_t head[8] = {RADAU_MAGIC, r->N, r->s, r->pb->njac, r->have_f, r->have_Q, r->have_J, 0};
    int32_t flags[8] = {r->current_jac, r->restarted, 0, 0, 0, 0, 0, 0};
    double scalars[7] = {r->t, r->h_abs, r->h_abs_old, r->error_norm_old, r->t_old, r->t_q, r->faccon};
    phs_put(b, head, sizeof head);
    phs_put(b, flags, sizeof flags);
    phs_put(b, scalars, sizeof scalars);
    phs_put(b, r->y, 8 * r->N);
    phs_put(b, r->y_old, 8 * r->N);
    phs_put(b, r->f, 8 * r->N);
    phs_put(b, r->Q, 8 * (int64_t)r->N * r->s);
    phs_put(b, r->Jv, 8 * (int64_t)r->pb->njac);
    phs_put(b, r->Jq, 8 * (int64_t)r->nq * r->n);
}

int phs_radau_get_state(const phs_radau* r, unsigned char* buffer, int64_t size) {
    if (size != phs_radau_state_size(r)) {
        return PHS_BADARG;
    }
    phs_bytes b = {buffer, size, 0, 0};
    put_state(r, &b);
    return b.failed ? PHS_BADARG : PHS_OK;
}

int phs_radau_set_state(phs_radau* r, const unsigned char* buffer, int64_t size) {
    if (size != phs_radau_state_size(r)) {
        return PHS_BADARG;
    }
    phs_bytes b = {(unsigned char*)buffer, size, 0, 0};
    int32_t head[8], flags[8];
    double scalars[7];
    phs_get(&b, head, sizeof head);
    phs_get(&b, flags, sizeof flags);
    phs_get(&b, scalars, sizeof scalars);
    if (b.failed || head[0] != RADAU_MAGIC || head[1] != r->N || head[2] != r->s || head[3] != r->pb->njac) {
        return PHS_BADARG;
    }
    if (!isfinite(scalars[0])) {
        return PHS_BADARG;
    }
    phs_get(&b, r->y, 8 * r->N);
    phs_get(&b, r->y_old, 8 * r->N);
    phs_get(&b, r->f, 8 * r->N);
    phs_get(&b, r->Q, 8 * (int64_t)r->N * r->s);
    phs_get(&b, r->Jv, 8 * (int64_t)r->pb->njac);
    phs_get(&b, r->Jq, 8 * (int64_t)r->nq * r->n);
    if (b.failed) {
        return PHS_BADARG;
    }
    r->have_f = head[4] != 0;
    r->have_Q = head[5] != 0;
    r->have_J = head[6] != 0;
    r->current_jac = flags[0] != 0;
    r->restarted = flags[1] != 0;
    r->t = scalars[0];
    r->h_abs = scalars[1];
    r->h_abs_old = scalars[2];
    r->error_norm_old = scalars[3];
    r->t_old = scalars[4];
    r->t_q = scalars[5];
    r->faccon = scalars[6];
    r->lu_h = NAN; /* the factors are rebuilt on demand */
    return PHS_OK;
}

double phs_radau_t(const phs_radau* r) {
    return r->t;
}
double phs_radau_h(const phs_radau* r) {
    return r->h_abs;
}
const double* phs_radau_y(const phs_radau* r) {
    return r->y;
}

void phs_radau_stats(const phs_radau* r, int64_t out[5]) {
    out[0] = r->nstep;
    out[1] = r->nreject;
    out[2] = r->pb->nfev;
    out[3] = r->pb->njev;
    out[4] = r->nlu;
}

int phs_radau_last_step(const phs_radau* r, double* t_old, double* y_old) {
    if (!r->have_Q) {
        return PHS_BADARG;
    }
    *t_old = r->t_old;
    memcpy(y_old, r->y_old, (size_t)r->N * sizeof(double));
    return PHS_OK;
}

int phs_radau_tableau(int s, double* c, double* gamma, double* mu_re, double* mu_im, double* T, double* TI,
                      double* err, double* dense, double* A) {
    phs_tableau tab;
    PHS_CHECK(phs_tableau_get(s, &tab));
    memcpy(c, tab.c, (size_t)s * sizeof(double));
    *gamma = tab.gamma;
    memcpy(mu_re, tab.mu_re, (size_t)((s - 1) / 2) * sizeof(double));
    memcpy(mu_im, tab.mu_im, (size_t)((s - 1) / 2) * sizeof(double));
    memcpy(T, tab.T, (size_t)(s * s) * sizeof(double));
    memcpy(TI, tab.TI, (size_t)(s * s) * sizeof(double));
    memcpy(err, tab.err, (size_t)s * sizeof(double));
    memcpy(dense, tab.dense, (size_t)(s * s) * sizeof(double));
    memcpy(A, tab.A, (size_t)(s * s) * sizeof(double));
    return PHS_OK;
}
