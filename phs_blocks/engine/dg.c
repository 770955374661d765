/* The midpoint discrete-gradient method. One step from x0 to x1 over h solves
 *
 *     E (x1 - x0) = h [(J - R(xm)) e_dg + P(xm) (C P(xm)^T e_dg + B u(t + h/2))],
 *
 * xm = (x0 + x1) / 2, with the discrete gradient e_dg of Gonzalez (evaluate.c). Since J and C
 * are skew at every state, H(x1) - H(x0) = h y . u - h e_dg . R(xm) e_dg holds up to the Newton
 * residual at any step size: the two quadratures are those two terms. Second order, A-stable.
 * Steps are controlled by step doubling (one step of h against two of h / 2, the halves kept;
 * their difference / 3 estimates the local error), and end on the output instants. Newton:
 * simplified, on E - (h/2) df/dx at the step's start, in band LU after the model's ordering,
 * until the update reaches the rounding level. */
#include "internal.h"
#include "detmath.h"

#define NEWTON_TOL 1e-12
#define NEWTON_MAXITER 12
#define MIN_FACTOR 0.2
#define MAX_FACTOR 4.0
#define SAFETY 0.9

struct phs_dg {
    phs_plan_problem* pp;
    phs_problem* pb;
    const phs_band_layout* L;
    int n, N, ldab;
    double rtol, max_step;
    double *atol, *natural;
    long nstep, nreject, nfev, njev, nlu;
    /* state: the last step t_old -> t with its midpoint */
    double t, h_abs, t_old;
    int has_old;
    double *y, *y_old, *y_mid;
    /* work */
    double *Jv, *lu, *inv, *r, *tmp, *f, *x1, *full, *a, *b, *velocity, *guess, *mid, *scale;
    int* piv;
    double lu_h[3]; /* slots 0 and 1: a step and its halves; 2: E */
};

static double dmin(double a, double b) {
    return a < b ? a : b;
}
static double dmax(double a, double b) {
    return a > b ? a : b;
}

static double rms(const double* x, int n) {
    double acc = 0.0;
    for (int i = 0; i < n; i++) {
        acc += x[i] * x[i];
    }
    return n ? sqrt(acc / n) : 0.0;
}

static int aborted(const phs_dg* d) {
    return d->pp->aborted || d->pp->ev->aborted;
}

static int jacobian(phs_dg* d, double t, const double* x) {
    phs_plan_problem* pp = d->pp;
    d->njev += 1;
    double H, ps, pd;
    if (phs_plan_inputs(pp, t, pp->u) != PHS_OK || phs_point(pp->ev, x, pp->u, pp->f, &H, &ps, &pd, 1) != PHS_OK) {
        return 0;
    }
    for (int p = 0; p < d->pb->njac; p++) {
        if (!isfinite(pp->ev->jval[p])) {
            return 0;
        }
        d->Jv[p] = pp->ev->jval[p];
    }
    d->lu_h[0] = d->lu_h[1] = NAN;
    return 1;
}

/* Band LU of E - (h/2) J into slot (h = 0: E alone); 0 when singular. */
static int factor(phs_dg* d, int slot, double h) {
    if (d->lu_h[slot] == h) {
        return 1;
    }
    double* lu = d->lu + (size_t)slot * d->ldab * d->n;
    memset(lu, 0, (size_t)d->ldab * d->n * sizeof(double));
    if (h != 0) {
        for (int p = 0; p < d->pb->njac; p++) {
            lu[d->L->jpos[p]] -= 0.5 * h * d->Jv[p];
        }
    }
    for (int p = 0; p < d->pb->nmass; p++) {
        lu[d->L->epos[p]] += d->pb->mass_vals[p];
    }
    int info = phs_band_factor(lu, d->n, d->L->kl, d->L->ku, d->ldab, d->piv + (size_t)slot * d->n,
                               d->inv + (size_t)slot * d->n);
    d->nlu += 1;
    d->lu_h[slot] = info == 0 ? h : NAN;
    return info == 0;
}

static void band_solve(phs_dg* d, int slot, double* b) {
    for (int i = 0; i < d->n; i++) {
        d->tmp[d->L->iperm[i]] = b[i];
    }
    phs_band_solve(d->lu + (size_t)slot * d->ldab * d->n, d->n, d->L->kl, d->L->ku, d->ldab,
                   d->piv + (size_t)slot * d->n, d->inv + (size_t)slot * d->n, d->tmp);
    for (int i = 0; i < d->n; i++) {
        b[i] = d->tmp[d->L->iperm[i]];
    }
}

static int rhs(phs_dg* d, double tm, const double* x0, const double* x1, double* ps, double* pd) {
    phs_plan_problem* pp = d->pp;
    double H;
    if (phs_dg_effort(pp->ev, x0, x1) != PHS_OK) {
        return PHS_FAILED;
    }
    if (phs_plan_inputs(pp, tm, pp->u) != PHS_OK) {
        return PHS_CALLBACK;
    }
    pp->ev->override = 1;
    int status = phs_point(pp->ev, pp->ev->xm, pp->u, d->f, &H, ps, pd, 0);
    pp->ev->override = 0;
    d->nfev += 1;
    return status;
}

/* Newton from the guess x1 (updated in place) with the factorisation in slot; 1 when converged,
 * with the step's h y.u and h e.R e at the discrete efforts of the final iterate. */
static int solve(phs_dg* d, int slot, double t, double h, const double* x0, double* x1, double* supplied,
                 double* dissipated) {
    const phs_problem* pb = d->pb;
    int n = d->n, done = 0;
    double tm = t + 0.5 * h, ps = 0.0, pd = 0.0, norm = INFINITY, norm_old = -1.0;
    for (int it = 0; it < NEWTON_MAXITER; it++) {
        if (rhs(d, tm, x0, x1, &ps, &pd) != PHS_OK) {
            return 0;
        }
        for (int i = 0; i < n; i++) {
            d->tmp[i] = x1[i] - x0[i];
        }
        for (int i = 0; i < n; i++) {
            d->r[i] = -h * d->f[i];
        }
        for (int p = 0; p < pb->nmass; p++) {
            d->r[pb->mass_rows[p]] += pb->mass_vals[p] * d->tmp[pb->mass_cols[p]];
        }
        band_solve(d, slot, d->r);
        norm = 0.0;
        for (int i = 0; i < n; i++) {
            double v = d->r[i];
            x1[i] -= v;
            v = v / (d->natural[i] + fabs(x0[i]));
            norm += v * v;
        }
        norm = sqrt(norm / n);
        if (!isfinite(norm)) {
            return 0;
        }
        if (norm <= NEWTON_TOL) {
            done = 1;
            break;
        }
        if (norm_old >= 0 && norm >= norm_old) {
            if (norm <= 1e3 * NEWTON_TOL) { /* stagnating at the rounding level */
                done = 1;
                break;
            }
            return 0;
        }
        norm_old = norm;
    }
    if (!done && norm > 1e3 * NEWTON_TOL) {
        return 0;
    }
    if (rhs(d, tm, x0, x1, &ps, &pd) != PHS_OK || !(isfinite(ps) && isfinite(pd))) {
        return 0;
    }
    *supplied = h * ps;
    *dissipated = h * pd;
    return 1;
}

static int all_finite(const double* x, int n) {
    for (int i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* f at (t, x) into d->f; 0 outside the model's domain */
static int rate(phs_dg* d, double t, const double* x) {
    phs_plan_problem* pp = d->pp;
    double H, ps, pd;
    return phs_plan_inputs(pp, t, pp->u) == PHS_OK && phs_point(pp->ev, x, pp->u, d->f, &H, &ps, &pd, 0) == PHS_OK &&
           all_finite(d->f, d->n);
}

/* Hairer, Norsett & Wanner's starting step for a second-order method. */
static double initial_step(phs_dg* d, double t0, const double* x) {
    int n = d->n;
    double* xp = d->velocity;
    if (!rate(d, t0, x) || !factor(d, 2, 0.0)) {
        return 1e-6;
    }
    memcpy(xp, d->f, (size_t)n * sizeof(double));
    band_solve(d, 2, xp);
    for (int i = 0; i < n; i++) {
        d->scale[i] = d->atol[i] + fabs(x[i]) * d->rtol;
        d->tmp[i] = x[i] / d->scale[i];
    }
    double d0 = rms(d->tmp, n);
    for (int i = 0; i < n; i++) {
        d->tmp[i] = xp[i] / d->scale[i];
    }
    double d1 = rms(d->tmp, n), d2, h1;
    if (!isfinite(d1)) {
        return 1e-6;
    }
    double h0 = d0 < 1e-5 || d1 < 1e-5 ? 1e-6 : 0.01 * d0 / d1;
    h0 = dmin(h0, d->max_step);
    for (int i = 0; i < n; i++) {
        d->guess[i] = x[i] + h0 * xp[i];
    }
    if (!rate(d, t0 + h0, d->guess)) {
        d2 = INFINITY;
    } else {
        band_solve(d, 2, d->f);
        for (int i = 0; i < n; i++) {
            d->tmp[i] = (d->f[i] - xp[i]) / d->scale[i];
        }
        d2 = rms(d->tmp, n) / h0;
    }
    if (dmax(d1, d2) <= 1e-15) {
        h1 = dmax(1e-6, h0 * 1e-3);
    } else if (isfinite(d2)) {
        h1 = phs_pow(0.01 / dmax(d1, d2), 1.0 / 3.0);
    } else {
        h1 = h0;
    }
    double h = dmin(100 * h0, dmin(h1, d->max_step));
    return isfinite(h) && h > 0 ? h : 1e-6;
}

int phs_dg_step(phs_dg* d, double t_bound) {
    int n = d->n, N = d->N;
    double t = d->t;
    const double* x0 = d->y;
    double h_abs = dmin(d->h_abs, d->max_step), h, t_new, error_norm;
    double sup_full, dis_full, sup_a, dis_a, sup_b, dis_b;
    if (!(isfinite(h_abs) && h_abs > 0) || isnan(t_bound)) {
        return PHS_NONFINITE;
    }
    if (!jacobian(d, t, x0)) {
        return aborted(d) ? PHS_CALLBACK : PHS_FAILED;
    }
    int have_velocity = d->has_old && d->t > d->t_old;
    if (have_velocity) {
        for (int i = 0; i < n; i++) {
            d->velocity[i] = (d->y[i] - d->y_old[i]) / (d->t - d->t_old);
        }
    }
    double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
    int clipped;
    for (;;) {
        if (h_abs < min_step) {
            return PHS_UNDERFLOW;
        }
        t_new = dmin(t + h_abs, t_bound);
        h = t_new - t;
        clipped = h < h_abs;
        for (int i = 0; i < n; i++) {
            d->full[i] = have_velocity ? x0[i] + h * d->velocity[i] : x0[i];
        }
        int ok = factor(d, 0, h) && factor(d, 1, 0.5 * h) && solve(d, 0, t, h, x0, d->full, &sup_full, &dis_full);
        if (ok) {
            for (int i = 0; i < n; i++) {
                d->mid[i] = 0.5 * (x0[i] + d->full[i]);
                d->a[i] = d->mid[i];
            }
            ok = solve(d, 1, t, 0.5 * h, x0, d->a, &sup_a, &dis_a);
        }
        if (ok) {
            for (int i = 0; i < n; i++) {
                d->b[i] = d->full[i] + (d->a[i] - d->mid[i]);
            }
            ok = solve(d, 1, t + 0.5 * h, 0.5 * h, d->a, d->b, &sup_b, &dis_b);
        }
        if (aborted(d)) {
            return PHS_CALLBACK;
        }
        if (!ok) {
            h_abs = 0.25 * h;
            d->nreject += 1;
            continue;
        }
        for (int i = 0; i < n; i++) {
            double scale = d->atol[i] + d->rtol * dmax(fabs(x0[i]), fabs(d->b[i]));
            d->tmp[i] = (d->b[i] - d->full[i]) / (3.0 * scale);
        }
        error_norm = rms(d->tmp, n);
        if (!isfinite(error_norm)) {
            h_abs = 0.25 * h;
            d->nreject += 1;
            continue;
        }
        if (error_norm > 1.0) {
            h_abs = h * dmax(MIN_FACTOR, SAFETY * phs_pow(error_norm, -1.0 / 3.0));
            d->nreject += 1;
            continue;
        }
        break;
    }
    double factor_ = error_norm == 0 ? MAX_FACTOR : dmin(MAX_FACTOR, SAFETY * phs_pow(error_norm, -1.0 / 3.0));
    double h_next = h * factor_;
    if (clipped) { /* a step cut short (an output instant, a breakpoint) says little about the next */
        h_next = dmax(h_next, d->h_abs);
    }
    /* y_mid = [a, q + (sup_a, dis_a)], y_new = [b, y_mid_q + (sup_b, dis_b)] */
    memcpy(d->y_mid, d->a, (size_t)n * sizeof(double));
    d->y_mid[n] = d->y[n] + sup_a;
    d->y_mid[n + 1] = d->y[n + 1] + dis_a;
    memcpy(d->tmp, d->b, (size_t)n * sizeof(double));
    double q0 = d->y_mid[n] + sup_b, q1 = d->y_mid[n + 1] + dis_b;
    if (!all_finite(d->tmp, n) || !isfinite(q0) || !isfinite(q1) || !all_finite(d->y_mid, N)) {
        return PHS_NONFINITE;
    }
    memcpy(d->y_old, d->y, (size_t)N * sizeof(double));
    memcpy(d->y, d->b, (size_t)n * sizeof(double));
    d->y[n] = q0;
    d->y[n + 1] = q1;
    d->nstep += 1;
    d->t_old = t;
    d->t = t_new;
    d->h_abs = h_next;
    d->has_old = 1;
    return PHS_OK;
}

void phs_dg_dense(const phs_dg* d, double t, double* out) {
    int N = d->N;
    if (!d->has_old) {
        memcpy(out, d->y, (size_t)N * sizeof(double));
        return;
    }
    double tm = 0.5 * (d->t_old + d->t);
    if (t >= d->t) {
        memcpy(out, d->y, (size_t)N * sizeof(double));
    } else if (t >= tm) {
        double w = (t - tm) / (d->t - tm);
        for (int i = 0; i < N; i++) {
            out[i] = d->y_mid[i] + w * (d->y[i] - d->y_mid[i]);
        }
    } else {
        double w = (t - d->t_old) / (tm - d->t_old);
        for (int i = 0; i < N; i++) {
            out[i] = d->y_old[i] + w * (d->y_mid[i] - d->y_old[i]);
        }
    }
}

/* Entry i of phs_dg_dense at t (the same arithmetic). */
double phs_dg_dense_entry(const phs_dg* d, double t, int i) {
    if (!d->has_old) {
        return d->y[i];
    }
    double tm = 0.5 * (d->t_old + d->t);
    if (t >= d->t) {
        return d->y[i];
    }
    if (t >= tm) {
        double w = (t - tm) / (d->t - tm);
        return d->y_mid[i] + w * (d->y[i] - d->y_mid[i]);
    }
    double w = (t - d->t_old) / (tm - d->t_old);
    return d->y_old[i] + w * (d->y_mid[i] - d->y_old[i]);
}

int phs_dg_restart(phs_dg* d, double t, const double* y) {
    if (!all_finite(y, d->N) || !isfinite(t)) {
        return PHS_NONFINITE;
    }
    memcpy(d->y, y, (size_t)d->N * sizeof(double));
    d->t = t;
    d->h_abs = dmin(initial_step(d, t, d->y), d->h_abs);
    d->has_old = 0;
    return aborted(d) ? PHS_CALLBACK : PHS_OK;
}

int phs_dg_new(phs_plan_problem* pp, phs_problem* pb, double rtol, const double* atol, double max_step, double t0,
               const double* y0, double first_step, phs_dg** out) {
    *out = NULL;
    if (!(rtol > 0) || !isfinite(rtol) || isnan(max_step) || !(max_step > 0) || !isfinite(t0)) {
        return PHS_BADARG;
    }
    phs_dg* d = phs_calloc(1, sizeof *d);
    if (d == NULL) {
        return PHS_NOMEM;
    }
    d->pp = pp;
    d->pb = pb;
    d->L = pb->band;
    int n = d->n = pb->n, N = d->N = pb->N, ok = 1;
    d->ldab = d->L->ldab;
    d->rtol = rtol;
    d->max_step = max_step;
    ok &= PHS_ALLOC(d->atol, N) && PHS_ALLOC(d->natural, n) && PHS_ALLOC(d->y, N) && PHS_ALLOC(d->y_old, N) != NULL;
    ok &= PHS_ALLOC(d->y_mid, N) && PHS_ALLOC(d->Jv, pb->njac) && PHS_ALLOC(d->lu, (size_t)3 * d->ldab * n) != NULL;
    ok &= PHS_ALLOC(d->inv, 3 * n) && PHS_ALLOC(d->piv, 3 * n) && PHS_ALLOC(d->r, n) && PHS_ALLOC(d->tmp, N) != NULL;
    ok &= PHS_ALLOC(d->f, n) && PHS_ALLOC(d->x1, n) && PHS_ALLOC(d->full, n) && PHS_ALLOC(d->a, n) != NULL;
    ok &= PHS_ALLOC(d->b, n) && PHS_ALLOC(d->velocity, n) && PHS_ALLOC(d->guess, n) && PHS_ALLOC(d->mid, n) != NULL;
    ok &= PHS_ALLOC(d->scale, n) != NULL;
    if (!ok) {
        phs_dg_free(d);
        return PHS_NOMEM;
    }
    memcpy(d->atol, atol, (size_t)N * sizeof(double));
    /* the natural magnitude of every state: the metric of the discrete gradient's correction
     * and the scale of the Newton tolerance */
    for (int i = 0; i < n; i++) {
        d->natural[i] = atol[i] / rtol;
        pp->ev->dg_weight[i] = 1.0 / (d->natural[i] * d->natural[i]);
    }
    d->lu_h[0] = d->lu_h[1] = d->lu_h[2] = NAN;
    if (!all_finite(y0, N)) {
        phs_dg_free(d);
        return PHS_NONFINITE;
    }
    memcpy(d->y, y0, (size_t)N * sizeof(double));
    d->t = t0;
    d->h_abs = isfinite(first_step) ? first_step : initial_step(d, t0, d->y);
    if (aborted(d)) {
        phs_dg_free(d);
        return PHS_CALLBACK;
    }
    *out = d;
    return PHS_OK;
}

void phs_dg_free(phs_dg* d) {
    if (d == NULL) {
        return;
    }
    double* arrays[] = {d->atol, d->natural, d->y, d->y_old, d->y_mid, d->Jv, d->lu, d->inv, d->r, d->tmp,
                        d->f, d->x1, d->full, d->a, d->b, d->velocity, d->guess, d->mid, d->scale};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++) {
        free(arrays[i]);
    }
    free(d->piv);
    free(d);
}

#define DG_MAGIC 0x44475354 /* "DGST" */

int64_t phs_dg_state_size(const phs_dg* d) {
    return 16 + 8 * (3 + 3 * (int64_t)d->N);
}

int phs_dg_get_state(const phs_dg* d, unsigned char* buffer, int64_t size) {
    if (size != phs_dg_state_size(d)) {
        return PHS_BADARG;
    }
    phs_bytes b = {buffer, size, 0, 0};
    int32_t head[4] = {DG_MAGIC, d->N, d->has_old, 0};
    double scalars[3] = {d->t, d->h_abs, d->t_old};
    phs_put(&b, head, sizeof head);
    phs_put(&b, scalars, sizeof scalars);
    phs_put(&b, d->y, 8 * (int64_t)d->N);
    phs_put(&b, d->y_old, 8 * (int64_t)d->N);
    phs_put(&b, d->y_mid, 8 * (int64_t)d->N);
    return b.failed ? PHS_BADARG : PHS_OK;
}

int phs_dg_set_state(phs_dg* d, const unsigned char* buffer, int64_t size) {
    if (size != phs_dg_state_size(d)) {
        return PHS_BADARG;
    }
    phs_bytes b = {(unsigned char*)buffer, size, 0, 0};
    int32_t head[4];
    double scalars[3];
    phs_get(&b, head, sizeof head);
    phs_get(&b, scalars, sizeof scalars);
    if (b.failed || head[0] != DG_MAGIC || head[1] != d->N || !isfinite(scalars[0])) {
        return PHS_BADARG;
    }
    phs_get(&b, d->y, 8 * (int64_t)d->N);
    phs_get(&b, d->y_old, 8 * (int64_t)d->N);
    phs_get(&b, d->y_mid, 8 * (int64_t)d->N);
    d->has_old = head[2] != 0;
    d->t = scalars[0];
    d->h_abs = scalars[1];
    d->t_old = scalars[2];
    d->lu_h[0] = d->lu_h[1] = NAN;
    return b.failed ? PHS_BADARG : PHS_OK;
}

double phs_dg_t(const phs_dg* d) {
    return d->t;
}
double phs_dg_h(const phs_dg* d) {
    return d->h_abs;
}
const double* phs_dg_y(const phs_dg* d) {
    return d->y;
}

void phs_dg_stats(const phs_dg* d, int64_t out[5]) {
    out[0] = d->nstep;
    out[1] = d->nreject;
    out[2] = d->nfev;
    out[3] = d->njev;
    out[4] = d->nlu;
}

int phs_dg_last_step(const phs_dg* d, double* t_old, double* y_old) {
    if (!d->has_old) {
        return PHS_BADARG;
    }
    *t_old = d->t_old;
    memcpy(y_old, d->y_old, (size_t)d->N * sizeof(double));
    return PHS_OK;
}
