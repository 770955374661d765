/* A C host of the engine alone (no Python): reads a model file with a run's description, runs it
 * whole (phs_run), then again in communication steps (phs_stepper) with a state saved, restored
 * and continued, and writes the outputs for the test to compare. Built with AddressSanitizer (and
 * run under valgrind where it is installed) by tests/test_engine_memory.py.
 *
 *     run_model MODEL.bin OUT.bin
 *
 * OUT.bin: the run's states (nt, n + 2), then the stepper's states at the same times, as doubles.
 * Exit status 0 on success; a message and status 1 otherwise. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "phs_engine.h"

#define CHECK(call)                                                                       \
    do {                                                                                  \
        int status_ = (call);                                                             \
        if (status_ != PHS_OK) {                                                          \
            fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, #call,               \
                    phs_status_text(status_));                                            \
            goto done;                                                                    \
        }                                                                                 \
    } while (0)

static unsigned char* slurp(const char* path, size_t* size) {
    FILE* f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char* data = malloc(n > 0 ? (size_t)n : 1);
    if (data != NULL && fread(data, 1, (size_t)n, f) != (size_t)n) {
        free(data);
        data = NULL;
    }
    fclose(f);
    *size = (size_t)n;
    return data;
}

static double scalar(const phs_file* file, const char* name) {
    double v = NAN;
    phs_file_reals(file, name, &v, 1);
    return v;
}

int main(int argc, char** argv) {
    int result = 1;
    size_t size = 0;
    unsigned char* data = NULL;
    phs_file* file = NULL;
    phs_model* model = NULL;
    phs_stepper* stepper = NULL;
    phs_signal* signals = NULL;
    double **times_of = NULL, **values_of = NULL;
    double *atol = NULL, *y0 = NULL, *times = NULL, *out = NULL, *steps = NULL, *u = NULL, *saved_y = NULL;
    unsigned char* saved = NULL;
    char err[512] = "";
    int64_t sizes[8];
    if (argc != 3 || (data = slurp(argv[1], &size)) == NULL) {
        fprintf(stderr, "usage: run_model MODEL.bin OUT.bin\n");
        return 2;
    }
    CHECK(phs_model_load(data, size, &model, err, sizeof err));
    CHECK(phs_file_open(data, size, &file, err, sizeof err));
    CHECK(phs_model_sizes(model, sizes));
    int n = (int)sizes[0], m = (int)sizes[1], N = n + 2;
    int64_t nt = phs_file_count(file, "run.times", NULL);
    if (nt < 2) {
        fprintf(stderr, "no run.times\n");
        goto done;
    }
    phs_settings settings;
    settings.method = (int)scalar(file, "run.method");
    settings.stages = (int)scalar(file, "run.stages");
    settings.rtol = scalar(file, "run.rtol");
    settings.max_step = scalar(file, "run.max_step");
    settings.max_steps = (int64_t)scalar(file, "run.max_steps");
    double t_end = scalar(file, "run.t_end"), time_tol = scalar(file, "run.time_tol");
    atol = malloc(sizeof(double) * N);
    y0 = malloc(sizeof(double) * N);
    times = malloc(sizeof(double) * (size_t)nt);
    out = malloc(sizeof(double) * (size_t)(nt * N));
    steps = malloc(sizeof(double) * (size_t)(nt * N));
    u = calloc((size_t)m + 1, sizeof(double));
    signals = calloc((size_t)m + 1, sizeof(phs_signal));
    times_of = calloc((size_t)m + 1, sizeof(double*));
    values_of = calloc((size_t)m + 1, sizeof(double*));
    if (!atol || !y0 || !times || !out || !steps || !u || !signals || !times_of || !values_of) {
        fprintf(stderr, "out of memory\n");
        goto done;
    }
    CHECK(phs_file_reals(file, "run.atol", atol, N));
    CHECK(phs_file_reals(file, "run.y0", y0, N));
    CHECK(phs_file_reals(file, "run.times", times, nt));
    for (int i = 0; i < m; i++) {
        char key[64];
        snprintf(key, sizeof key, "signal.%d.kind", i);
        signals[i].kind = (int)scalar(file, key);
        snprintf(key, sizeof key, "signal.%d.p", i);
        CHECK(phs_file_reals(file, key, signals[i].p, 6));
        snprintf(key, sizeof key, "signal.%d.times", i);
        int64_t points = phs_file_count(file, key, NULL);
        if (points > 0) {
            times_of[i] = malloc(sizeof(double) * (size_t)points);
            values_of[i] = malloc(sizeof(double) * (size_t)points);
            if (!times_of[i] || !values_of[i]) {
                goto done;
            }
            CHECK(phs_file_reals(file, key, times_of[i], points));
            snprintf(key, sizeof key, "signal.%d.values", i);
            CHECK(phs_file_reals(file, key, values_of[i], points));
            signals[i].n_points = (int)points;
            signals[i].times = times_of[i];
            signals[i].values = values_of[i];
        }
    }
    /* a whole run */
    phs_run_stats stats;
    int status = phs_run(model, &settings, atol, signals, t_end, time_tol, y0, nt, times, out, &stats, NULL, NULL,
                         err, sizeof err);
    if (status != PHS_OK) {
        fprintf(stderr, "phs_run: %s\n", err);
        goto done;
    }
    /* the same in communication steps: inputs held at the signals' values at each step's start
     * (a different discretisation of the inputs: the test compares it loosely), a state saved at
     * the middle, restored after the end, the second half run again: bit for bit */
    CHECK(phs_stepper_new(model, &settings, atol, 0.0, y0, &stepper));
    memcpy(steps, y0, sizeof(double) * N);
    int64_t half = nt / 2, state_size = 0;
    for (int64_t k = 1; k < nt; k++) {
        for (int i = 0; i < m; i++) {
            u[i] = phs_signal_at(&signals[i], times[k - 1], 0);
        }
        CHECK(phs_stepper_set_inputs(stepper, u));
        CHECK(phs_stepper_advance(stepper, times[k]));
        CHECK(phs_stepper_y(stepper, steps + k * N));
        if (k == half) {
            state_size = phs_stepper_state_size(stepper);
            saved = malloc((size_t)state_size);
            if (saved == NULL) {
                goto done;
            }
            CHECK(phs_stepper_get_state(stepper, saved, state_size));
        }
    }
    saved_y = malloc(sizeof(double) * N);
    if (saved_y == NULL || saved == NULL) {
        goto done;
    }
    CHECK(phs_stepper_set_state(stepper, saved, state_size));
    for (int64_t k = half + 1; k < nt; k++) {
        for (int i = 0; i < m; i++) {
            u[i] = phs_signal_at(&signals[i], times[k - 1], 0);
        }
        CHECK(phs_stepper_set_inputs(stepper, u));
        CHECK(phs_stepper_advance(stepper, times[k]));
        CHECK(phs_stepper_y(stepper, saved_y));
        if (memcmp(saved_y, steps + k * N, sizeof(double) * N) != 0) {
            fprintf(stderr, "the restored stepper differs at output %lld\n", (long long)k);
            goto done;
        }
    }
    double e_H;
    CHECK(phs_stepper_observe(stepper, NULL, &e_H, NULL));
    FILE* f = fopen(argv[2], "wb");
    if (f == NULL) {
        goto done;
    }
    size_t wrote = fwrite(out, sizeof(double), (size_t)(nt * N), f) + fwrite(steps, sizeof(double), (size_t)(nt * N), f);
    fclose(f);
    if (wrote != (size_t)(2 * nt * N)) {
        goto done;
    }
    printf("%lld steps, %lld rejected, %lld segments\n", (long long)stats.steps, (long long)stats.rejected,
           (long long)stats.segments);
    result = 0;
done:
    if (result && err[0]) {
        fprintf(stderr, "%s\n", err);
    }
    for (int i = 0; times_of && values_of && i < m; i++) {
        free(times_of[i]);
        free(values_of[i]);
    }
    free(times_of);
    free(values_of);
    free(signals);
    free(saved);
    free(saved_y);
    free(atol);
    free(y0);
    free(times);
    free(out);
    free(steps);
    free(u);
    phs_stepper_free(stepper);
    phs_file_free(file);
    phs_model_free(model);
    free(data);
    return result;
}
