/* A whole run: [0, t_end] split at every breakpoint of the inputs, a fresh integrator on each
 * segment (a restart at a jump must not carry the step size or the Jacobian over the jump), the
 * states written at the output instants. */
#include <stdio.h>

#include "internal.h"

int phs_run(const phs_model* model, const phs_settings* settings, const double* atol, const phs_signal* signals,
            double t_end, double time_tol, const double* y0, int64_t nt, const double* times, double* out,
            phs_run_stats* stats, phs_progress_fn progress, void* ctx, char* err, size_t err_size) {
    if (model == NULL || settings == NULL || atol == NULL || y0 == NULL || stats == NULL ||
        (model->m && signals == NULL) || nt < 1 || times == NULL || out == NULL) {
        phs_message(err, err_size, "phs_run: a missing argument");
        return PHS_BADARG;
    }
    if (!isfinite(t_end) || !(t_end > 0) || !(time_tol >= 0) || times[0] != 0.0 || times[nt - 1] > t_end) {
        phs_message(err, err_size, "phs_run: t_end must be positive and finite, and the output times within it");
        return PHS_BADARG;
    }
    for (int64_t i = 1; i < nt; i++) {
        if (!(times[i] > times[i - 1])) {
            phs_message(err, err_size, "phs_run: the output times must increase (times[%lld])", (long long)i);
            return PHS_BADARG;
        }
    }
    int m = model->m, n = model->n, N = n + 2;
    for (int i = 0; i < m; i++) {
        if (phs_signal_check(&signals[i]) != PHS_OK) {
            phs_message(err, err_size, "phs_run: input signal %d is malformed", i);
            return PHS_BADARG;
        }
    }
    for (int i = 0; i < N; i++) {
        if (!isfinite(y0[i])) {
            phs_message(err, err_size, "the initial state is not finite (NaN or inf)");
            return PHS_NONFINITE;
        }
    }
    memset(stats, 0, sizeof *stats);
    int64_t count;
    double* points = NULL;
    double* pieces = NULL;
    double* y = NULL;
    const phs_signal** callbacks = NULL;
    int status = PHS_OK, any_callback = 0;
    for (int i = 0; i < m; i++) {
        any_callback |= signals[i].kind == PHS_SIG_CALLBACK;
    }
    /* count the segments (phs_segments needs a buffer of two at least) */
    double probe[2];
    count = phs_segments(signals, m, t_end, time_tol, probe, 2);
    if (count < 2) {
        phs_message(err, err_size, "phs_run: the inputs' breakpoints cannot be listed (too many?)");
        return PHS_BADARG;
    }
    if (!PHS_ALLOC(points, count) || !PHS_ALLOC(pieces, 6 * m) || !PHS_ALLOC(y, N) ||
        !PHS_ALLOC(callbacks, m)) {
        status = PHS_NOMEM;
    }
    if (status == PHS_OK) {
        phs_segments(signals, m, t_end, time_tol, points, count);
        memcpy(y, y0, (size_t)N * sizeof(double));
        memcpy(out, y0, (size_t)N * sizeof(double));
        for (int i = 0; i < m; i++) {
            callbacks[i] = signals[i].kind == PHS_SIG_CALLBACK ? &signals[i] : NULL;
        }
    }
    int64_t k = 1, used = 0;
    phs_settings local = *settings;
    for (int64_t seg = 0; status == PHS_OK && seg + 1 < count; seg++) {
        double a = points[seg], b = points[seg + 1];
        for (int i = 0; i < m; i++) {
            if (callbacks[i] == NULL) {
                phs_signal_piece(&signals[i], a, b, pieces + 6 * i);
            }
        }
        if (settings->max_steps > 0) {
            local.max_steps = settings->max_steps - used;
        }
        phs_integrator* it = NULL;
        status = phs_integrator_start(model, &local, atol, a, y, pieces, any_callback ? callbacks : NULL, b, NAN, &it);
        if (status == PHS_FAILED) {
            phs_message(err, err_size, "the run cannot go on: the right-hand side is not finite at the initial "
                        "state of the segment from t = %.9g s", a);
        } else if (status == PHS_NONFINITE) {
            phs_message(err, err_size, "the state at t = %.9g s is not finite (NaN or inf): a parameter or an input "
                        "out of range?", a);
        } else if (status != PHS_OK) {
            phs_message(err, err_size, "cannot start the integrator at t = %.9g s: %s", a, phs_status_text(status));
        }
        if (status == PHS_OK) {
            status = phs_integrator_run(it, b, b, nt, times, out, &k, time_tol * t_end, progress, ctx);
            if (status != PHS_OK) {
                phs_failure_message(settings->method, status, phs_integrator_t(it), err, err_size);
            }
        }
        if (status == PHS_OK) {
            phs_integrator_y(it, y);
            for (int i = 0; i < N && status == PHS_OK; i++) {
                if (!isfinite(y[i])) {
                    phs_message(err, err_size, "the state became non-finite (NaN or inf) by t = %.9g s",
                                phs_integrator_t(it));
                    status = PHS_NONFINITE;
                }
            }
        }
        if (it != NULL) {
            int64_t s[5];
            phs_integrator_stats(it, s);
            stats->steps += s[0];
            stats->rejected += s[1];
            stats->f_evals += s[2];
            stats->jacobians += s[3];
            stats->factorisations += s[4];
            used += s[0] + s[1];
            if (status == PHS_OK) {
                stats->segments += 1;
            }
        }
        phs_integrator_free(it);
    }
    if (status == PHS_OK && k < nt) {
        phs_message(err, err_size, "the run ended at t_end before the last output instant");
        status = PHS_BADARG;
    }
    free(points);
    free(pieces);
    free(y);
    free(callbacks);
    return status;
}
