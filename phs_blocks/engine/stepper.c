/* Communication steps for co-simulation: inputs held between steps, the integrator kept across
 * steps (it may run ahead of the communication time; states at communication points come from
 * its dense output), restarted from the interpolated state when the inputs change, and the
 * whole state capturable for rollback. */
#include "internal.h"

struct phs_stepper {
    const phs_model* model;
    phs_settings settings;
    double *atol, *y, *u, *solver_u, *y_out, *pieces;
    double t;
    int m, N, has_solver;
    phs_integrator* solver;
    phs_eval* ev; /* for observations, apart from the integrator's */
    double* f;
};

int phs_stepper_new(const phs_model* model, const phs_settings* settings, const double* atol, double t0,
                    const double* y0, phs_stepper** out) {
    if (out == NULL) {
        return PHS_BADARG;
    }
    *out = NULL;
    if (model == NULL || settings == NULL || atol == NULL || y0 == NULL || !isfinite(t0)) {
        return PHS_BADARG;
    }
    phs_stepper* st = phs_calloc(1, sizeof *st);
    if (st == NULL) {
        return PHS_NOMEM;
    }
    st->model = model;
    st->settings = *settings;
    st->m = model->m;
    st->N = model->n + 2;
    st->t = t0;
    int N = st->N, ok = 1;
    ok &= PHS_ALLOC(st->atol, N) && PHS_ALLOC(st->y, N) && PHS_ALLOC(st->u, st->m) != NULL;
    ok &= PHS_ALLOC(st->solver_u, st->m) && PHS_ALLOC(st->y_out, N) && PHS_ALLOC(st->pieces, 6 * st->m) != NULL;
    ok &= PHS_ALLOC(st->f, model->n) != NULL;
    if (!ok || phs_eval_new(model, &st->ev) != PHS_OK) {
        phs_stepper_free(st);
        return PHS_NOMEM;
    }
    memcpy(st->atol, atol, (size_t)N * sizeof(double));
    memcpy(st->y, y0, (size_t)N * sizeof(double));
    *out = st;
    return PHS_OK;
}

void phs_stepper_free(phs_stepper* st) {
    if (st == NULL) {
        return;
    }
    phs_integrator_free(st->solver);
    phs_eval_free(st->ev);
    free(st->atol);
    free(st->y);
    free(st->u);
    free(st->solver_u);
    free(st->y_out);
    free(st->pieces);
    free(st->f);
    free(st);
}

int phs_stepper_set_inputs(phs_stepper* st, const double* u) {
    if (st == NULL || (st->m && u == NULL)) {
        return PHS_BADARG;
    }
    for (int i = 0; i < st->m; i++) {
        if (!isfinite(u[i])) {
            return PHS_NONFINITE;
        }
    }
    memcpy(st->u, u, (size_t)st->m * sizeof(double));
    return PHS_OK;
}

/* held inputs: u_i(t) = c0 (the other coefficients zero) */
static void constant_pieces(phs_stepper* st, const double* u) {
    memset(st->pieces, 0, (size_t)(6 * st->m) * sizeof(double));
    for (int i = 0; i < st->m; i++) {
        st->pieces[6 * i] = u[i];
    }
}

static int restart(phs_stepper* st) {
    constant_pieces(st, st->u);
    if (st->solver == NULL) {
        PHS_CHECK(phs_integrator_new(st->model, &st->settings, st->atol, st->t, st->y, st->pieces, NAN, &st->solver));
    } else {
        PHS_CHECK(phs_integrator_set_pieces(st->solver, st->pieces));
        PHS_CHECK(phs_integrator_restart(st->solver, st->t, st->y));
    }
    memcpy(st->solver_u, st->u, (size_t)st->m * sizeof(double));
    st->has_solver = 1;
    return PHS_OK;
}

int phs_stepper_advance(phs_stepper* st, double t_new) {
    if (st == NULL) {
        return PHS_BADARG;
    }
    if (!isfinite(t_new)) {
        return PHS_NONFINITE;
    }
    if (t_new < st->t) {
        return PHS_BADARG;
    }
    if (t_new == st->t) {
        return PHS_OK;
    }
    int changed = st->solver == NULL;
    for (int i = 0; i < st->m && !changed; i++) {
        changed = st->solver_u[i] != st->u[i];
    }
    if (changed) {
        PHS_CHECK(restart(st));
    }
    phs_integrator* it = st->solver;
    if (phs_integrator_t(it) < t_new) { /* the integrator writes the state at t_new as it passes it */
        int64_t k = 0;
        PHS_CHECK(phs_integrator_run(it, t_new, INFINITY, 1, &t_new, st->y_out, &k, 0.0, NULL, NULL));
        if (phs_integrator_t(it) > t_new) {
            memcpy(st->y, st->y_out, (size_t)st->N * sizeof(double));
        } else {
            phs_integrator_y(it, st->y);
        }
        for (int i = 0; i < st->N; i++) {
            if (!isfinite(st->y[i])) {
                return PHS_NONFINITE;
            }
        }
    } else { /* it ran ahead in an earlier step */
        phs_integrator_dense(it, t_new, st->y);
    }
    st->t = t_new;
    return PHS_OK;
}

double phs_stepper_t(const phs_stepper* st) {
    return st->t;
}

int phs_stepper_y(const phs_stepper* st, double* y) {
    if (st == NULL || y == NULL) {
        return PHS_BADARG;
    }
    memcpy(y, st->y, (size_t)st->N * sizeof(double));
    return PHS_OK;
}

int phs_stepper_inputs(const phs_stepper* st, double* u) {
    if (st == NULL || (st->m && u == NULL)) {
        return PHS_BADARG;
    }
    memcpy(u, st->u, (size_t)st->m * sizeof(double));
    return PHS_OK;
}

int phs_stepper_observe(phs_stepper* st, double* e, double* H, double* y_ports) {
    if (st == NULL) {
        return PHS_BADARG;
    }
    double h;
    PHS_CHECK(phs_observe(st->ev, 1, st->y, e, &h, y_ports));
    if (H) {
        *H = h;
    }
    return PHS_OK;
}

phs_eval* phs_stepper_eval(phs_stepper* st) {
    return st ? st->ev : NULL;
}

int phs_stepper_stats(const phs_stepper* st, int64_t out[5]) {
    if (st == NULL || out == NULL) {
        return PHS_BADARG;
    }
    if (st->solver == NULL) {
        memset(out, 0, 5 * sizeof(int64_t));
        return PHS_OK;
    }
    return phs_integrator_stats(st->solver, out);
}

/* -- state: t, y, u, whether an integrator runs, its inputs and its state ---------------------- */
#define STEPPER_MAGIC 0x53544550 /* "STEP" */

static int64_t solver_size(const phs_stepper* st) {
    return st->solver ? phs_integrator_state_size(st->solver) : 0;
}

int64_t phs_stepper_state_size(const phs_stepper* st) {
    return 16 + 8 + 8 * (1 + (int64_t)st->N + 2 * st->m) + solver_size(st);
}

int phs_stepper_get_state(const phs_stepper* st, void* buffer, int64_t size) {
    if (st == NULL || buffer == NULL || size != phs_stepper_state_size(st)) {
        return PHS_BADARG;
    }
    phs_bytes b = {buffer, size, 0, 0};
    int32_t head[4] = {STEPPER_MAGIC, st->N, st->m, st->solver != NULL};
    int64_t inner = solver_size(st);
    phs_put(&b, head, sizeof head);
    phs_put(&b, &inner, 8);
    phs_put(&b, &st->t, 8);
    phs_put(&b, st->y, 8 * (int64_t)st->N);
    phs_put(&b, st->u, 8 * (int64_t)st->m);
    phs_put(&b, st->solver_u, 8 * (int64_t)st->m);
    if (b.failed) {
        return PHS_BADARG;
    }
    if (st->solver) {
        PHS_CHECK(phs_integrator_get_state(st->solver, b.data + b.at, inner));
    }
    return PHS_OK;
}

int phs_stepper_set_state(phs_stepper* st, const void* buffer, int64_t size) {
    if (st == NULL || buffer == NULL || size < 24) {
        return PHS_BADARG;
    }
    phs_bytes b = {(unsigned char*)buffer, size, 0, 0};
    int32_t head[4];
    int64_t inner;
    double t;
    phs_get(&b, head, sizeof head);
    phs_get(&b, &inner, 8);
    if (b.failed || head[0] != STEPPER_MAGIC || head[1] != st->N || head[2] != st->m || inner < 0 ||
        size != 24 + 8 * ((int64_t)st->N + 2 * st->m + 1) + inner || (head[3] != 0) != (inner > 0)) {
        return PHS_BADARG;
    }
    double* y = NULL;
    double* u = NULL;
    double* su = NULL;
    if (!PHS_ALLOC(y, st->N) || !PHS_ALLOC(u, st->m) || !PHS_ALLOC(su, st->m)) {
        free(y);
        free(u);
        free(su);
        return PHS_NOMEM;
    }
    phs_get(&b, &t, 8);
    phs_get(&b, y, 8 * (int64_t)st->N);
    phs_get(&b, u, 8 * (int64_t)st->m);
    phs_get(&b, su, 8 * (int64_t)st->m);
    int status = b.failed || !isfinite(t) ? PHS_BADARG : PHS_OK;
    phs_integrator* solver = st->solver;
    if (status == PHS_OK && inner > 0) {
        /* an integrator of this model and settings takes the saved memory bit for bit */
        constant_pieces(st, su);
        status = solver == NULL
                     ? phs_integrator_new(st->model, &st->settings, st->atol, t, y, st->pieces, 1.0, &solver)
                     : phs_integrator_set_pieces(solver, st->pieces);
        if (status == PHS_OK) {
            status = phs_integrator_set_state(solver, b.data + b.at, inner);
        }
        if (status != PHS_OK && solver == st->solver && solver != NULL) {
            constant_pieces(st, st->solver_u);
            phs_integrator_set_pieces(solver, st->pieces);
        }
    }
    if (status == PHS_OK) {
        if (inner == 0) {
            phs_integrator_free(st->solver);
            solver = NULL;
        }
        st->solver = solver;
        st->t = t;
        memcpy(st->y, y, (size_t)st->N * sizeof(double));
        memcpy(st->u, u, (size_t)st->m * sizeof(double));
        memcpy(st->solver_u, su, (size_t)st->m * sizeof(double));
        st->has_solver = solver != NULL;
    } else if (solver != st->solver) {
        phs_integrator_free(solver);
    }
    free(y);
    free(u);
    free(su);
    return status;
}
