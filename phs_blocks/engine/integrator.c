/* One face for both methods (Radau IIA, the discrete gradient) and the problems they integrate:
 * the plan's descriptor form with its energy quadratures, or a problem given by callbacks. */
#include "internal.h"
#include "detmath.h"

struct phs_integrator {
    int method;
    phs_problem pb;
    phs_plan_problem pp;  /* the plan's problem (model runs) */
    int owns_plan;
    /* a callback problem's pattern and mass (owned) */
    int *jr, *jc, *mr, *mc;
    double* mv;
    phs_band_layout band;
    phs_fun_fn user_fun;
    phs_jac_fn user_jac;
    void* user_ctx;
    phs_radau* radau;
    phs_dg* dg;
    int64_t max_steps;
};

/* -- the plan's problem --------------------------------------------------------------------- */
int phs_plan_inputs(phs_plan_problem* pp, double t, double* u) {
    for (int i = 0; i < pp->m; i++) {
        const double* p = pp->pieces + 6 * i;
        if (pp->callbacks != NULL && pp->callbacks[i] != NULL) {
            const phs_signal* s = pp->callbacks[i];
            int error = 0;
            u[i] = s->fn(s->ctx, t, t >= pp->segment_end, &error);
            if (error) {
                pp->aborted = 1;
                return PHS_CALLBACK;
            }
        } else {
            u[i] = p[0] + p[1] * (t - p[2]) + p[3] * phs_sin(p[4] * t + p[5]);
        }
    }
    return PHS_OK;
}

static int plan_fun(void* ctx, int k, const double* t, const double* Y, double* F) {
    phs_plan_problem* pp = ctx;
    const phs_model* M = pp->ev->model;
    int n = M->n, N = n + 2;
    double H;
    for (int j = 0; j < k; j++) {
        PHS_CHECK(phs_plan_inputs(pp, t[j], pp->u));
        PHS_CHECK(phs_point(pp->ev, Y + (size_t)j * N, pp->u, F + (size_t)j * N, &H, F + (size_t)j * N + n,
                            F + (size_t)j * N + n + 1, 0));
        for (int i = 0; i < N; i++) {
            if (!isfinite(F[(size_t)j * N + i])) {
                return PHS_FAILED;
            }
        }
    }
    return PHS_OK;
}

static int plan_jac(void* ctx, double t, const double* y, double* jval, double* jq) {
    phs_plan_problem* pp = ctx;
    const phs_model* M = pp->ev->model;
    double H, ps, pd;
    PHS_CHECK(phs_plan_inputs(pp, t, pp->u));
    PHS_CHECK(phs_point(pp->ev, y, pp->u, pp->f, &H, &ps, &pd, 1));
    memcpy(jval, pp->ev->jval, (size_t)M->n_df * sizeof(double));
    memcpy(jq, pp->ev->jq, (size_t)(2 * M->n) * sizeof(double));
    return PHS_OK;
}

int phs_plan_problem_init(phs_plan_problem* pp, phs_problem* pb, const phs_model* M) {
    memset(pp, 0, sizeof *pp);
    PHS_CHECK(phs_eval_new(M, &pp->ev));
    pp->m = M->m;
    if (!PHS_ALLOC(pp->pieces, 6 * M->m) || !PHS_ALLOC(pp->u, M->m) || !PHS_ALLOC(pp->f, M->n)) {
        return PHS_NOMEM;
    }
    memset(pb, 0, sizeof *pb);
    pb->n = M->n;
    pb->nq = 2;
    pb->N = M->n + 2;
    pb->njac = M->n_df;
    pb->jac_rows = M->df_rows;
    pb->jac_cols = M->df_cols;
    pb->nmass = M->n_E;
    pb->mass_rows = M->E_rows;
    pb->mass_cols = M->E_cols;
    pb->mass_vals = M->E_vals;
    pb->band = &M->band;
    pb->ctx = pp;
    pb->fun = plan_fun;
    pb->jac = plan_jac;
    return PHS_OK;
}

void phs_plan_problem_free(phs_plan_problem* pp) {
    phs_eval_free(pp->ev);
    free(pp->pieces);
    free(pp->u);
    free(pp->f);
    memset(pp, 0, sizeof *pp);
}

/* -- a callback problem --------------------------------------------------------------------- */
static int user_fun(void* ctx, int k, const double* t, const double* Y, double* F) {
    phs_integrator* it = ctx;
    int status = it->user_fun(it->user_ctx, k, t, Y, F);
    if (status != PHS_OK) {
        return status;
    }
    for (int i = 0; i < k * it->pb.N; i++) {
        if (!isfinite(F[i])) {
            return PHS_FAILED;
        }
    }
    return PHS_OK;
}

static int user_jac(void* ctx, double t, const double* y, double* jval, double* jq) {
    phs_integrator* it = ctx;
    return it->user_jac(it->user_ctx, t, y, jval, jq);
}

/* -- the face -------------------------------------------------------------------------------- */
static int check_settings(const phs_settings* s) {
    if (s == NULL || (s->method != PHS_RADAU && s->method != PHS_DISCRETE_GRADIENT) || !(s->rtol > 0) ||
        !isfinite(s->rtol) || !(s->max_step > 0)) {
        return PHS_BADARG;
    }
    if (s->method == PHS_RADAU && s->stages != 3 && s->stages != 5 && s->stages != 7) {
        return PHS_BADARG;
    }
    return PHS_OK;
}

static int kernels_set(const phs_model* M) {
    for (int g = 0; g < M->n_energy; g++) {
        if (M->energy[g].fn == NULL) {
            return 0;
        }
    }
    for (int g = 0; g < M->n_portg; g++) {
        if (M->portg[g].fn == NULL) {
            return 0;
        }
    }
    for (int g = 0; g < M->n_diss; g++) {
        if (M->diss[g].fn == NULL) {
            return 0;
        }
    }
    return 1;
}

int phs_integrator_new(const phs_model* model, const phs_settings* settings, const double* atol, double t0,
                       const double* y0, const double* pieces, double first_step, phs_integrator** out) {
    return phs_integrator_start(model, settings, atol, t0, y0, pieces, NULL, INFINITY, first_step, out);
}

int phs_integrator_start(const phs_model* model, const phs_settings* settings, const double* atol, double t0,
                         const double* y0, const double* pieces, const phs_signal** callbacks, double segment_end,
                         double first_step, phs_integrator** out) {
    if (out == NULL) {
        return PHS_BADARG;
    }
    *out = NULL;
    if (model == NULL || atol == NULL || y0 == NULL || !kernels_set(model)) {
        return PHS_BADARG;
    }
    PHS_CHECK(check_settings(settings));
    phs_integrator* it = phs_calloc(1, sizeof *it);
    if (it == NULL) {
        return PHS_NOMEM;
    }
    it->method = settings->method;
    it->max_steps = settings->max_steps;
    it->owns_plan = 1;
    int status = phs_plan_problem_init(&it->pp, &it->pb, model);
    if (status == PHS_OK && pieces != NULL) {
        memcpy(it->pp.pieces, pieces, (size_t)(6 * model->m) * sizeof(double));
    }
    it->pp.callbacks = callbacks; /* before the first evaluation */
    it->pp.segment_end = segment_end;
    if (status == PHS_OK) {
        status = settings->method == PHS_RADAU
                     ? phs_radau_new(&it->pb, settings->stages, settings->rtol, atol, settings->max_step, t0, y0,
                                     first_step, &it->radau)
                     : phs_dg_new(&it->pp, &it->pb, settings->rtol, atol, settings->max_step, t0, y0, first_step,
                                  &it->dg);
    }
    if (status != PHS_OK) {
        phs_integrator_free(it);
        return status;
    }
    *out = it;
    return PHS_OK;
}

int phs_integrator_new_problem(int n, int nq, phs_fun_fn fun, phs_jac_fn jac, void* ctx, int nnz_jac,
                               const int64_t* jac_rows, const int64_t* jac_cols, const double* mass,
                               const phs_settings* settings, const double* atol, double t0, const double* y0,
                               double first_step, phs_integrator** out) {
    if (out == NULL) {
        return PHS_BADARG;
    }
    *out = NULL;
    if (n < 1 || nq < 0 || fun == NULL || jac == NULL || mass == NULL || atol == NULL || y0 == NULL ||
        (int64_t)n * n > 100000000) {
        return PHS_BADARG;
    }
    PHS_CHECK(check_settings(settings));
    if (settings->method != PHS_RADAU) {
        return PHS_BADARG; /* the discrete gradient needs a model's energy */
    }
    phs_integrator* it = phs_calloc(1, sizeof *it);
    if (it == NULL) {
        return PHS_NOMEM;
    }
    it->method = PHS_RADAU;
    it->max_steps = settings->max_steps;
    it->user_fun = fun;
    it->user_jac = jac;
    it->user_ctx = ctx;
    int nj = jac_rows ? nnz_jac : n * n, nm = 0, status = PHS_OK;
    for (int i = 0; i < n * n; i++) {
        nm += mass[i] != 0.0;
    }
    int *order = NULL;
    if (!PHS_ALLOC(it->jr, nj) || !PHS_ALLOC(it->jc, nj) || !PHS_ALLOC(it->mr, nm) || !PHS_ALLOC(it->mc, nm) ||
        !PHS_ALLOC(it->mv, nm) || !PHS_ALLOC(order, n)) {
        status = PHS_NOMEM;
    }
    for (int p = 0; status == PHS_OK && p < nj; p++) {
        it->jr[p] = jac_rows ? (int)jac_rows[p] : p / n;
        it->jc[p] = jac_rows ? (int)jac_cols[p] : p % n;
        if (it->jr[p] < 0 || it->jr[p] >= n || it->jc[p] < 0 || it->jc[p] >= n) {
            status = PHS_BADARG;
        }
    }
    for (int i = 0, p = 0; status == PHS_OK && i < n * n; i++) {
        if (mass[i] != 0.0) {
            it->mr[p] = i / n;
            it->mc[p] = i % n;
            it->mv[p++] = mass[i];
        }
    }
    for (int i = 0; status == PHS_OK && i < n; i++) {
        order[i] = i;
    }
    if (status == PHS_OK) {
        status = phs_band_layout_init(&it->band, n, nj, it->jr, it->jc, nm, it->mr, it->mc, order);
    }
    free(order);
    if (status == PHS_OK) {
        phs_problem* pb = &it->pb;
        pb->n = n;
        pb->nq = nq;
        pb->N = n + nq;
        pb->njac = nj;
        pb->jac_rows = it->jr;
        pb->jac_cols = it->jc;
        pb->nmass = nm;
        pb->mass_rows = it->mr;
        pb->mass_cols = it->mc;
        pb->mass_vals = it->mv;
        pb->band = &it->band;
        pb->ctx = it;
        pb->fun = user_fun;
        pb->jac = user_jac;
        status = phs_radau_new(pb, settings->stages, settings->rtol, atol, settings->max_step, t0, y0, first_step,
                               &it->radau);
    }
    if (status != PHS_OK) {
        phs_integrator_free(it);
        return status;
    }
    *out = it;
    return PHS_OK;
}

void phs_integrator_free(phs_integrator* it) {
    if (it == NULL) {
        return;
    }
    phs_radau_free(it->radau);
    phs_dg_free(it->dg);
    if (it->owns_plan) {
        phs_plan_problem_free(&it->pp);
    }
    free(it->jr);
    free(it->jc);
    free(it->mr);
    free(it->mc);
    free(it->mv);
    phs_band_layout_free(&it->band);
    free(it);
}

int phs_integrator_size(const phs_integrator* it) {
    return it->pb.N;
}

double phs_integrator_t(const phs_integrator* it) {
    return it->radau ? phs_radau_t(it->radau) : phs_dg_t(it->dg);
}

double phs_integrator_h(const phs_integrator* it) {
    return it->radau ? phs_radau_h(it->radau) : phs_dg_h(it->dg);
}

int phs_integrator_y(const phs_integrator* it, double* y) {
    memcpy(y, it->radau ? phs_radau_y(it->radau) : phs_dg_y(it->dg), (size_t)it->pb.N * sizeof(double));
    return PHS_OK;
}

static void clear_aborts(phs_integrator* it) {
    it->pb.aborted = 0;
    if (it->owns_plan) {
        it->pp.aborted = 0;
        it->pp.ev->aborted = 0;
    }
}

int phs_integrator_step(phs_integrator* it, double t_bound) {
    if (it == NULL) {
        return PHS_BADARG;
    }
    clear_aborts(it);
    return it->radau ? phs_radau_step(it->radau, t_bound) : phs_dg_step(it->dg, t_bound);
}

int phs_integrator_dense(const phs_integrator* it, double t, double* out) {
    if (it == NULL || out == NULL) {
        return PHS_BADARG;
    }
    if (it->radau) {
        phs_radau_dense(it->radau, t, out);
    } else {
        phs_dg_dense(it->dg, t, out);
    }
    return PHS_OK;
}

double phs_integrator_dense_entry(const phs_integrator* it, double t, int i) {
    return it->radau ? phs_radau_dense_entry(it->radau, t, i) : phs_dg_dense_entry(it->dg, t, i);
}

int phs_integrator_run(phs_integrator* it, double t_stop, double t_bound, int64_t nt, const double* times,
                       double* out, int64_t* k, double tol, phs_progress_fn progress, void* ctx) {
    if (it == NULL || k == NULL || (nt > 0 && (times == NULL || out == NULL)) || *k < 0 || isnan(t_stop)) {
        return PHS_BADARG;
    }
    int N = it->pb.N;
    int64_t steps[5];
    while (phs_integrator_t(it) < t_stop) {
        double t = phs_integrator_t(it), bound = t_bound;
        if (it->dg) { /* the discrete gradient's steps end on the output instants */
            int64_t j = *k;
            while (j < nt && times[j] <= t + tol) {
                j++;
            }
            if (j < nt && times[j] < bound) {
                bound = times[j];
            }
        }
        PHS_CHECK(phs_integrator_step(it, bound));
        double t_new = phs_integrator_t(it);
        while (*k < nt && times[*k] <= t_new + tol) {
            phs_integrator_dense(it, times[*k] < t_new ? times[*k] : t_new, out + (size_t)(*k) * N);
            (*k)++;
        }
        if (progress != NULL && progress(ctx, t_new)) {
            return PHS_CALLBACK;
        }
        if (it->max_steps > 0) {
            phs_integrator_stats(it, steps);
            if (steps[0] + steps[1] > it->max_steps) {
                return PHS_MAXSTEPS;
            }
        }
    }
    return PHS_OK;
}

int phs_integrator_set_pieces(phs_integrator* it, const double* pieces) {
    if (it == NULL || !it->owns_plan || pieces == NULL) {
        return PHS_BADARG;
    }
    memcpy(it->pp.pieces, pieces, (size_t)(6 * it->pp.m) * sizeof(double));
    return PHS_OK;
}

int phs_integrator_restart(phs_integrator* it, double t, const double* y) {
    if (it == NULL || y == NULL || !isfinite(t)) {
        return PHS_BADARG;
    }
    clear_aborts(it);
    return it->radau ? phs_radau_restart(it->radau, t, y) : phs_dg_restart(it->dg, t, y);
}

int64_t phs_integrator_state_size(const phs_integrator* it) {
    return 8 + (it->radau ? phs_radau_state_size(it->radau) : phs_dg_state_size(it->dg));
}

int phs_integrator_get_state(const phs_integrator* it, void* buffer, int64_t size) {
    if (it == NULL || buffer == NULL || size != phs_integrator_state_size(it)) {
        return PHS_BADARG;
    }
    unsigned char* b = buffer;
    int32_t head[2] = {it->method, it->radau ? 0 : 1};
    memcpy(b, head, 8);
    return it->radau ? phs_radau_get_state(it->radau, b + 8, size - 8) : phs_dg_get_state(it->dg, b + 8, size - 8);
}

int phs_integrator_set_state(phs_integrator* it, const void* buffer, int64_t size) {
    if (it == NULL || buffer == NULL || size != phs_integrator_state_size(it)) {
        return PHS_BADARG;
    }
    const unsigned char* b = buffer;
    int32_t head[2];
    memcpy(head, b, 8);
    if (head[0] != it->method) {
        return PHS_BADARG;
    }
    return it->radau ? phs_radau_set_state(it->radau, b + 8, size - 8) : phs_dg_set_state(it->dg, b + 8, size - 8);
}

int phs_integrator_stats(const phs_integrator* it, int64_t out[5]) {
    if (it == NULL || out == NULL) {
        return PHS_BADARG;
    }
    if (it->radau) {
        phs_radau_stats(it->radau, out);
    } else {
        phs_dg_stats(it->dg, out);
    }
    return PHS_OK;
}

void phs_failure_message(int method, int status, double t, char* err, size_t err_size) {
    switch (status) {
    case PHS_UNDERFLOW:
        phs_message(err, err_size, "step size underflow at t = %.9g s (the model may be singular there)", t);
        break;
    case PHS_NONFINITE:
        phs_message(err, err_size, "the step size or the state at t = %.9g s is not finite (NaN or inf): a "
                    "parameter or an input at an extreme magnitude?", t);
        break;
    case PHS_FAILED:
        if (method == PHS_DISCRETE_GRADIENT) {
            phs_message(err, err_size, "the Jacobian is not finite or not defined at t = %.9g s: a parameter or an "
                        "input out of range?", t);
        } else {
            phs_message(err, err_size, "the model left its domain at t = %.9g s (the Jacobian could not be "
                        "evaluated at an accepted state)", t);
        }
        break;
    case PHS_MAXSTEPS:
        phs_message(err, err_size, "the run reached its limit of integration steps at t = %.9g s: a stiff mode "
                    "without damping, or a tolerance too tight for this model?", t);
        break;
    case PHS_CALLBACK:
        phs_message(err, err_size, "stopped at t = %.9g s", t);
        break;
    default:
        phs_message(err, err_size, "the integration failed at t = %.9g s: %s", t, phs_status_text(status));
        break;
    }
}

int phs_integrator_last_step(const phs_integrator* it, double* t_old, double* y_old) {
    if (it == NULL || t_old == NULL || y_old == NULL) {
        return PHS_BADARG;
    }
    return it->radau ? phs_radau_last_step(it->radau, t_old, y_old) : phs_dg_last_step(it->dg, t_old, y_old);
}

phs_eval* phs_integrator_eval(phs_integrator* it) {
    return it != NULL && it->owns_plan ? it->pp.ev : NULL;
}
