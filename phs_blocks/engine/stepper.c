/* Communication steps for co-simulation. Inputs the master sets are held between steps; the
 * integrator is kept across steps (it may run ahead of the communication time; states at
 * communication points come from its dense output) and restarted from the interpolated state
 * when they change. Inputs that follow signals (the scenario's own, until the master sets them)
 * are evaluated as those signals, and their breakpoints split the run as phs_run splits it: a
 * step never crosses one (t_bound is the segment's end) and each segment starts a fresh
 * integrator, so that a co-simulation with every input following takes phs_run's steps. A
 * breakpoint within the snap tolerance of a communication point belongs to the step that starts
 * there (a master that adds up a constant step reaches 6.0 as 5.9999999999999165). The whole
 * state is capturable for rollback. */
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
    /* inputs following signals */
    phs_signal* signals;          /* (m) copies, NULL until phs_stepper_set_signals */
    double** tables;              /* (2 m) the copies' times and values (owned) */
    const phs_signal** callbacks; /* (m) followed callback signals (else NULL) of the integrator */
    int *follow, *solver_follow;  /* (m) */
    double horizon, time_tol, snap;
    double* points; /* the segments' ends: n_points (0: no input follows a signal) */
    int64_t n_points, seg;
    int fresh;           /* a fresh integrator starts at t_start from y_start */
    int y_owed;          /* y is the integrator's dense output at t, not formed yet (settle forms it) */
    double t_start;
    double* y_start;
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
    int N = st->N, m = st->m, ok = 1;
    ok &= PHS_ALLOC(st->atol, N) && PHS_ALLOC(st->y, N) && PHS_ALLOC(st->u, m) != NULL;
    ok &= PHS_ALLOC(st->solver_u, m) && PHS_ALLOC(st->y_out, N) && PHS_ALLOC(st->pieces, 6 * m) != NULL;
    ok &= PHS_ALLOC(st->f, model->n) && PHS_ALLOC(st->follow, m) && PHS_ALLOC(st->solver_follow, m) != NULL;
    ok &= PHS_ALLOC(st->callbacks, m) && PHS_ALLOC(st->y_start, N) && PHS_ALLOC(st->tables, 2 * m) != NULL;
    if (!ok || phs_eval_new(model, &st->ev) != PHS_OK) {
        phs_stepper_free(st);
        return PHS_NOMEM;
    }
    memcpy(st->atol, atol, (size_t)N * sizeof(double));
    memcpy(st->y, y0, (size_t)N * sizeof(double));
    st->horizon = 1.0;
    *out = st;
    return PHS_OK;
}

void phs_stepper_free(phs_stepper* st) {
    if (st == NULL) {
        return;
    }
    phs_integrator_free(st->solver);
    phs_eval_free(st->ev);
    for (int i = 0; st->tables != NULL && i < 2 * st->m; i++) {
        free(st->tables[i]);
    }
    free(st->tables);
    free(st->signals);
    free(st->callbacks);
    free(st->follow);
    free(st->solver_follow);
    free(st->points);
    free(st->y_start);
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
        if (!isfinite(u[i]) && !st->follow[i]) {
            return PHS_NONFINITE;
        }
    }
    for (int i = 0; i < st->m; i++) {
        if (!st->follow[i]) {
            st->u[i] = u[i];
        }
    }
    return PHS_OK;
}

/* -- segments ------------------------------------------------------------------------------ */
static double snap_at(const phs_stepper* st, double t) {
    return st->snap * (fabs(t) > 1.0 ? fabs(t) : 1.0);
}

static int any_follows(const phs_stepper* st) {
    for (int i = 0; i < st->m; i++) {
        if (st->follow[i]) {
            return 1;
        }
    }
    return 0;
}

/* The segments of the followed signals over [0, horizon], and the one the time t is in (a
 * breakpoint within the snap tolerance after t starts the segment). */
static int segment_points(phs_stepper* st, double t) {
    free(st->points);
    st->points = NULL;
    st->n_points = 0;
    st->seg = 0;
    if (!any_follows(st)) {
        return PHS_OK;
    }
    phs_signal* followed = NULL;
    if (!PHS_ALLOC(followed, st->m)) {
        return PHS_NOMEM;
    }
    int k = 0;
    for (int i = 0; i < st->m; i++) {
        if (st->follow[i]) {
            followed[k++] = st->signals[i];
        }
    }
    while (st->horizon <= t + snap_at(st, t)) { /* a master beyond the announced stop time */
        st->horizon *= 2.0;
    }
    double probe[2];
    int64_t count = phs_segments(followed, k, st->horizon, st->time_tol, probe, 2);
    int status = count < 2 ? PHS_BADARG : PHS_OK;
    if (status == PHS_OK && !PHS_ALLOC(st->points, count)) {
        status = PHS_NOMEM;
    }
    if (status == PHS_OK) {
        phs_segments(followed, k, st->horizon, st->time_tol, st->points, count);
        st->n_points = count;
        while (st->seg + 2 < count && st->points[st->seg + 1] <= t + snap_at(st, t)) {
            st->seg++;
        }
    }
    free(followed);
    return status;
}

static double segment_start(const phs_stepper* st) {
    return st->n_points ? st->points[st->seg] : -INFINITY;
}

static double segment_end(const phs_stepper* st) {
    return st->n_points ? st->points[st->seg + 1] : INFINITY;
}

/* The inputs on the current segment as pieces: a followed signal's (callbacks: its entry in
 * st->callbacks), a held input's constant. */
static void make_pieces(phs_stepper* st, const int* follow, const double* u) {
    memset(st->pieces, 0, (size_t)(6 * st->m) * sizeof(double));
    double a = segment_start(st), b = segment_end(st);
    for (int i = 0; i < st->m; i++) {
        st->callbacks[i] = NULL;
        if (follow[i] && st->signals[i].kind == PHS_SIG_CALLBACK) {
            st->callbacks[i] = &st->signals[i];
        } else if (follow[i]) {
            phs_signal_piece(&st->signals[i], a, b, st->pieces + 6 * i);
        } else {
            st->pieces[6 * i] = u[i];
        }
    }
}

static int new_integrator(phs_stepper* st, double t, const double* y, double first_step, phs_integrator** out) {
    int any_callback = 0;
    for (int i = 0; i < st->m; i++) {
        any_callback |= st->callbacks[i] != NULL;
    }
    return phs_integrator_start(st->model, &st->settings, st->atol, t, y, st->pieces,
                                any_callback ? st->callbacks : NULL, segment_end(st), first_step, out);
}

/* y at t, formed from the integrator's dense output when it is owed (a cache of the dense output:
 * logically const, so the const readers form it too). */
static void settle(const phs_stepper* cst) {
    phs_stepper* st = (phs_stepper*)cst; /* allocated by phs_stepper_new, never a const object */
    if (st->y_owed) {
        phs_integrator_dense(st->solver, st->t, st->y);
        st->y_owed = 0;
    }
}

/* An integrator for the current inputs: a fresh one at a segment's start (or the first), else
 * the running one, restarted from (t, y) when a held input changed. */
static int ensure_solver(phs_stepper* st) {
    if (st->solver == NULL || st->fresh) {
        settle(st); /* before the integrator whose dense output it is goes */
        make_pieces(st, st->follow, st->u);
        phs_integrator_free(st->solver);
        st->solver = NULL;
        st->has_solver = 0;
        double t0 = st->fresh ? st->t_start : st->t;
        PHS_CHECK(new_integrator(st, t0, st->fresh ? st->y_start : st->y, NAN, &st->solver));
    } else {
        int changed = 0;
        for (int i = 0; i < st->m && !changed; i++) {
            changed = !st->follow[i] && st->solver_u[i] != st->u[i];
        }
        if (!changed) {
            return PHS_OK;
        }
        settle(st);
        make_pieces(st, st->follow, st->u);
        PHS_CHECK(phs_integrator_set_pieces(st->solver, st->pieces));
        PHS_CHECK(phs_integrator_restart(st->solver, st->t, st->y));
    }
    memcpy(st->solver_u, st->u, (size_t)st->m * sizeof(double));
    memcpy(st->solver_follow, st->follow, (size_t)st->m * sizeof(int));
    st->fresh = 0;
    st->has_solver = 1;
    return PHS_OK;
}

static int check_finite(const double* y, int N) {
    for (int i = 0; i < N; i++) {
        if (!isfinite(y[i])) {
            return PHS_NONFINITE;
        }
    }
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
    for (;;) {
        PHS_CHECK(ensure_solver(st));
        phs_integrator* it = st->solver;
        double b = segment_end(st);
        if (isfinite(b) && b <= t_new + snap_at(st, b)) { /* the segment ends in this step: to its end */
            int64_t k = 0;
            if (phs_integrator_t(it) < b) {
                PHS_CHECK(phs_integrator_run(it, b, b, 0, NULL, NULL, &k, 0.0, NULL, NULL));
            }
            phs_integrator_y(it, st->y_start);
            PHS_CHECK(check_finite(st->y_start, st->N));
            memcpy(st->y, st->y_start, (size_t)st->N * sizeof(double));
            st->y_owed = 0;
            st->t_start = b;
            st->fresh = 1;
            if (st->seg + 2 < st->n_points) {
                st->seg++;
            } else {
                PHS_CHECK(segment_points(st, b));
            }
            if (t_new <= b + snap_at(st, b)) {
                st->t = t_new;
                return PHS_OK;
            }
            st->t = b;
            continue;
        }
        if (phs_integrator_t(it) < t_new) { /* the integrator writes the state at t_new as it passes it */
            int64_t k = 0;
            PHS_CHECK(phs_integrator_run(it, t_new, b, 1, &t_new, st->y_out, &k, 0.0, NULL, NULL));
            if (phs_integrator_t(it) > t_new) {
                memcpy(st->y, st->y_out, (size_t)st->N * sizeof(double));
            } else {
                phs_integrator_y(it, st->y);
            }
            st->y_owed = 0;
            PHS_CHECK(check_finite(st->y, st->N));
        } else { /* it ran ahead in an earlier step: y is its dense output at t_new, formed when read */
            st->y_owed = 1;
        }
        st->t = t_new;
        return PHS_OK;
    }
}

/* -- inputs following signals ------------------------------------------------------------- */
int phs_stepper_set_signals(phs_stepper* st, const phs_signal* signals) {
    if (st == NULL || (st->m && signals == NULL)) {
        return PHS_BADARG;
    }
    for (int i = 0; i < st->m; i++) {
        if (phs_signal_check(&signals[i]) != PHS_OK) {
            return PHS_BADARG;
        }
    }
    phs_signal* copy = NULL;
    double** tables = NULL;
    int status = PHS_ALLOC(copy, st->m) && PHS_ALLOC(tables, 2 * st->m) ? PHS_OK : PHS_NOMEM;
    for (int i = 0; status == PHS_OK && i < st->m; i++) {
        copy[i] = signals[i];
        int n = signals[i].n_points;
        if (n > 0 && signals[i].times != NULL) {
            status = PHS_ALLOC(tables[2 * i], n) ? PHS_OK : PHS_NOMEM;
            if (status == PHS_OK) {
                memcpy(tables[2 * i], signals[i].times, (size_t)n * sizeof(double));
                copy[i].times = tables[2 * i];
            }
        }
        if (status == PHS_OK && n > 0 && signals[i].values != NULL) {
            status = PHS_ALLOC(tables[2 * i + 1], n) ? PHS_OK : PHS_NOMEM;
            if (status == PHS_OK) {
                memcpy(tables[2 * i + 1], signals[i].values, (size_t)n * sizeof(double));
                copy[i].values = tables[2 * i + 1];
            }
        }
    }
    if (status != PHS_OK) {
        for (int i = 0; tables != NULL && i < 2 * st->m; i++) {
            free(tables[i]);
        }
        free(tables);
        free(copy);
        return status;
    }
    for (int i = 0; i < 2 * st->m; i++) {
        free(st->tables[i]);
    }
    free(st->tables);
    free(st->signals);
    st->tables = tables;
    st->signals = copy;
    return PHS_OK;
}

int phs_stepper_follow(phs_stepper* st, const int* follow, double horizon, double time_tol, double snap) {
    if (st == NULL || (st->m && follow == NULL) || !(horizon > 0) || !isfinite(horizon) || !(time_tol >= 0) ||
        !(snap >= 0) || !(snap < 1e-3)) {
        return PHS_BADARG;
    }
    int any = 0, same = horizon == st->horizon && time_tol == st->time_tol && snap == st->snap;
    for (int i = 0; i < st->m; i++) {
        any |= follow[i] != 0;
        same &= (follow[i] != 0) == st->follow[i];
    }
    if (any && st->signals == NULL) {
        return PHS_BADARG;
    }
    if (same) {
        return PHS_OK;
    }
    for (int i = 0; i < st->m; i++) {
        if (st->follow[i] && !follow[i]) { /* held from now on at the value it had */
            st->u[i] = phs_signal_at(&st->signals[i], st->t, 0);
        }
        st->follow[i] = follow[i] != 0;
    }
    st->horizon = horizon;
    st->time_tol = time_tol;
    st->snap = snap;
    PHS_CHECK(segment_points(st, st->t));
    /* the inputs change hands: a fresh integrator from the present state */
    st->fresh = 1;
    st->t_start = st->t;
    settle(st);
    memcpy(st->y_start, st->y, (size_t)st->N * sizeof(double));
    return PHS_OK;
}

double phs_stepper_t(const phs_stepper* st) {
    return st ? st->t : NAN;
}

int phs_stepper_y(const phs_stepper* st, double* y) {
    if (st == NULL || y == NULL) {
        return PHS_BADARG;
    }
    settle(st);
    memcpy(y, st->y, (size_t)st->N * sizeof(double));
    return PHS_OK;
}

double phs_stepper_y_entry(const phs_stepper* st, int i) {
    if (st == NULL || i < 0 || i >= st->N) {
        return NAN;
    }
    return st->y_owed ? phs_integrator_dense_entry(st->solver, st->t, i) : st->y[i];
}

int phs_stepper_inputs(const phs_stepper* st, double* u) {
    if (st == NULL || (st->m && u == NULL)) {
        return PHS_BADARG;
    }
    /* a followed input at the present time, or at the start of a segment it snapped to */
    double a = segment_start(st), t = a > st->t ? a : st->t;
    for (int i = 0; i < st->m; i++) {
        u[i] = st->follow[i] ? phs_signal_at(&st->signals[i], t, 0) : st->u[i];
    }
    return PHS_OK;
}

int phs_stepper_observe(phs_stepper* st, double* e, double* H, double* y_ports) {
    if (st == NULL) {
        return PHS_BADARG;
    }
    double h;
    settle(st);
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

/* -- state: times, states, inputs, which inputs follow, the segment, the integrator's state ---- */
#define STEPPER_MAGIC 0x32455453 /* "STE2" */

static int64_t solver_size(const phs_stepper* st) {
    return st->solver ? phs_integrator_state_size(st->solver) : 0;
}

static int64_t fixed_size(const phs_stepper* st) {
    return 16 + 8 + 8 * (2 + 2 * (int64_t)st->N + 2 * st->m + 3) + 4 * (2 * (int64_t)st->m + 2) + 8;
}

int64_t phs_stepper_state_size(const phs_stepper* st) {
    return st ? fixed_size(st) + solver_size(st) : -1;
}

int phs_stepper_get_state(const phs_stepper* st, void* buffer, int64_t size) {
    if (st == NULL || buffer == NULL || size != phs_stepper_state_size(st)) {
        return PHS_BADARG;
    }
    phs_bytes b = {buffer, size, 0, 0};
    settle(st);
    int32_t head[4] = {STEPPER_MAGIC, st->N, st->m, st->solver != NULL};
    int64_t inner = solver_size(st);
    int32_t flags[2] = {st->fresh, 0};
    phs_put(&b, head, sizeof head);
    phs_put(&b, &inner, 8);
    phs_put(&b, &st->t, 8);
    phs_put(&b, st->y, 8 * (int64_t)st->N);
    phs_put(&b, st->u, 8 * (int64_t)st->m);
    phs_put(&b, st->solver_u, 8 * (int64_t)st->m);
    phs_put(&b, &st->t_start, 8);
    phs_put(&b, st->y_start, 8 * (int64_t)st->N);
    phs_put(&b, &st->horizon, 8);
    phs_put(&b, &st->time_tol, 8);
    phs_put(&b, &st->snap, 8);
    phs_put(&b, st->follow, 4 * (int64_t)st->m);
    phs_put(&b, st->solver_follow, 4 * (int64_t)st->m);
    phs_put(&b, flags, sizeof flags);
    phs_put(&b, &st->seg, 8);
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
    int32_t head[4], flags[2];
    int64_t inner, seg;
    double t, t_start, horizon, time_tol, snap;
    phs_get(&b, head, sizeof head);
    phs_get(&b, &inner, 8);
    if (b.failed || head[0] != STEPPER_MAGIC || head[1] != st->N || head[2] != st->m || inner < 0 ||
        size != fixed_size(st) + inner || (head[3] != 0) != (inner > 0)) {
        return PHS_BADARG;
    }
    int N = st->N, m = st->m;
    double *y = NULL, *u = NULL, *su = NULL, *ys = NULL;
    int *follow = NULL, *sf = NULL;
    if (!PHS_ALLOC(y, N) || !PHS_ALLOC(u, m) || !PHS_ALLOC(su, m) || !PHS_ALLOC(ys, N) || !PHS_ALLOC(follow, m) ||
        !PHS_ALLOC(sf, m)) {
        free(y), free(u), free(su), free(ys), free(follow), free(sf);
        return PHS_NOMEM;
    }
    phs_get(&b, &t, 8);
    phs_get(&b, y, 8 * (int64_t)N);
    phs_get(&b, u, 8 * (int64_t)m);
    phs_get(&b, su, 8 * (int64_t)m);
    phs_get(&b, &t_start, 8);
    phs_get(&b, ys, 8 * (int64_t)N);
    phs_get(&b, &horizon, 8);
    phs_get(&b, &time_tol, 8);
    phs_get(&b, &snap, 8);
    phs_get(&b, follow, 4 * (int64_t)m);
    phs_get(&b, sf, 4 * (int64_t)m);
    phs_get(&b, flags, sizeof flags);
    phs_get(&b, &seg, 8);
    int status = b.failed || !isfinite(t) || !(horizon > 0) || !isfinite(horizon) ? PHS_BADARG : PHS_OK;
    int any = 0;
    for (int i = 0; i < m; i++) {
        any |= follow[i] != 0 || sf[i] != 0;
        if ((follow[i] != 0 && follow[i] != 1) || (sf[i] != 0 && sf[i] != 1)) {
            status = PHS_BADARG;
        }
    }
    if (any && st->signals == NULL) {
        status = PHS_BADARG; /* the state follows signals this stepper has not been given */
    }
    /* the configuration the state was taken with */
    int* old_follow = st->follow;
    double old[3] = {st->horizon, st->time_tol, st->snap};
    if (status == PHS_OK) {
        st->follow = follow;
        st->horizon = horizon;
        st->time_tol = time_tol;
        st->snap = snap;
        status = segment_points(st, 0.0);
        if (status == PHS_OK && (seg < 0 || (st->n_points ? seg + 1 >= st->n_points : seg != 0))) {
            status = PHS_BADARG;
        }
        if (status == PHS_OK) {
            st->seg = seg;
        }
    }
    phs_integrator* solver = NULL;
    if (status == PHS_OK && inner > 0) { /* an integrator of this model and settings takes the saved memory */
        make_pieces(st, sf, su);
        status = new_integrator(st, t, y, 1.0, &solver);
        if (status == PHS_OK) {
            status = phs_integrator_set_state(solver, b.data + b.at, inner);
        }
    }
    if (status == PHS_OK) {
        phs_integrator_free(st->solver);
        st->solver = solver;
        st->has_solver = solver != NULL;
        st->t = t;
        st->t_start = t_start;
        st->fresh = flags[0] != 0;
        memcpy(st->y, y, (size_t)N * sizeof(double));
        st->y_owed = 0;
        memcpy(st->u, u, (size_t)m * sizeof(double));
        memcpy(st->solver_u, su, (size_t)m * sizeof(double));
        memcpy(st->y_start, ys, (size_t)N * sizeof(double));
        memcpy(st->solver_follow, sf, (size_t)m * sizeof(int));
        free(old_follow);
        follow = NULL;
    } else {
        phs_integrator_free(solver);
        if (st->follow == follow) { /* put the configuration back */
            st->follow = old_follow;
            st->horizon = old[0];
            st->time_tol = old[1];
            st->snap = old[2];
            segment_points(st, st->t);
        }
    }
    free(y), free(u), free(su), free(ys), free(follow), free(sf);
    return status;
}
