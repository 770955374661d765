/* A C host of a parametric model (no Python), as a standalone FMU uses one: lists the model's
 * parameters, refuses a fixed one, sets others by name and rebuilds, checks that a refused rebuild
 * changes nothing, computes the run's tolerances in C, runs it, then makes a variant of the
 * rebuilt model (sharing its structure) and runs that too. Built with AddressSanitizer and
 * UndefinedBehaviorSanitizer (and run under valgrind where it is installed) by
 * tests/test_engine_memory.py.
 *
 *     values_model MODEL.bin OUT.bin
 *
 * MODEL.bin: the parametric model file with run.* (as run_model.c reads them, with
 * run.atol_factor and run.magnitudes in place of run.atol), signal.*, and test.set / test.variant
 * (names as characters with offsets test.X_at, values test.X_values), test.fixed (a fixed
 * parameter's name), test.refused (a value of test.refused_name the blocks refuse).
 * OUT.bin: the rebuilt model's atol (n + 2) and run (nt, n + 2), then the variant's, as doubles.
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
            fprintf(stderr, "%s:%d: %s: %s (%s)\n", __FILE__, __LINE__, #call,          \
                    phs_status_text(status_), err);                                       \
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

/* The names and values of test.<what>: count, or -1. */
typedef struct {
    int count;
    char** names;
    double* values;
} settings_list;

static void free_list(settings_list* s) {
    for (int i = 0; s->names && i < s->count; i++) {
        free(s->names[i]);
    }
    free(s->names);
    free(s->values);
}

static int read_list(const phs_file* file, const char* what, settings_list* s) {
    char key[64];
    memset(s, 0, sizeof *s);
    snprintf(key, sizeof key, "test.%s_values", what);
    int64_t count = phs_file_count(file, key, NULL);
    snprintf(key, sizeof key, "test.%s", what);
    int64_t nchars = phs_file_count(file, key, NULL);
    if (count < 0 || nchars < 0) {
        return PHS_BADDATA;
    }
    int64_t* chars = calloc((size_t)nchars + 1, sizeof(int64_t));
    int64_t* at = calloc((size_t)count + 1, sizeof(int64_t));
    s->names = calloc((size_t)count + 1, sizeof(char*));
    s->values = calloc((size_t)count + 1, sizeof(double));
    int status = chars && at && s->names && s->values ? PHS_OK : PHS_NOMEM;
    s->count = (int)count;
    if (status == PHS_OK) {
        status = phs_file_ints(file, key, chars, nchars);
    }
    snprintf(key, sizeof key, "test.%s_at", what);
    if (status == PHS_OK) {
        status = phs_file_ints(file, key, at, count + 1);
    }
    snprintf(key, sizeof key, "test.%s_values", what);
    if (status == PHS_OK) {
        status = phs_file_reals(file, key, s->values, count);
    }
    for (int i = 0; status == PHS_OK && i < count; i++) {
        if (at[i] < 0 || at[i + 1] < at[i] || at[i + 1] > nchars || (s->names[i] = calloc((size_t)(at[i + 1] - at[i]) + 1, 1)) == NULL) {
            status = PHS_BADDATA;
            break;
        }
        for (int64_t k = at[i]; k < at[i + 1]; k++) {
            s->names[i][k - at[i]] = (char)chars[k];
        }
    }
    free(chars);
    free(at);
    return status;
}

int main(int argc, char** argv) {
    int result = 1;
    size_t size = 0;
    unsigned char* data = NULL;
    phs_file* file = NULL;
    phs_model *model = NULL, *variant = NULL;
    phs_signal* signals = NULL;
    double **times_of = NULL, **values_of = NULL;
    double *atol = NULL, *y0 = NULL, *times = NULL, *out = NULL, *mag = NULL, *before = NULL, *after = NULL;
    int* index = NULL;
    settings_list set = {0, NULL, NULL}, var = {0, NULL, NULL}, fixed = {0, NULL, NULL}, refused = {0, NULL, NULL};
    char err[1024] = "";
    int64_t sizes[8];
    FILE* f = NULL;
    if (argc != 3 || (data = slurp(argv[1], &size)) == NULL) {
        fprintf(stderr, "usage: values_model MODEL.bin OUT.bin\n");
        return 2;
    }
    CHECK(phs_model_load(data, size, &model, err, sizeof err));
    CHECK(phs_file_open(data, size, &file, err, sizeof err));
    CHECK(phs_model_sizes(model, sizes));
    int n = (int)sizes[0], m = (int)sizes[1], N = n + 2;
    int64_t nt = phs_file_count(file, "run.times", NULL), nK = phs_model_values(model, "K.data", NULL, 0);
    int count = phs_model_parameter_count(model);
    if (nt < 2 || count < 1 || nK < 1) {
        fprintf(stderr, "not a parametric model with a run\n");
        goto done;
    }
    /* every parameter listed, a fixed one refused */
    int n_fixed = 0;
    for (int i = 0; i < count; i++) {
        const char *name = NULL, *why = NULL;
        double value, start;
        int flags;
        CHECK(phs_model_parameter(model, i, &name, &value, &start, &flags, &why));
        if (phs_model_parameter_index(model, name) != i || value != start) {
            fprintf(stderr, "parameter %d (%s) is not found by its name or not at its start\n", i, name);
            goto done;
        }
        n_fixed += (flags & PHS_PARAM_FIXED) != 0 && why[0] != '\0';
    }
    CHECK(read_list(file, "set", &set));
    CHECK(read_list(file, "variant", &var));
    CHECK(read_list(file, "fixed", &fixed));
    CHECK(read_list(file, "refused", &refused));
    for (int i = 0; i < fixed.count; i++) {
        int k = phs_model_parameter_index(model, fixed.names[i]);
        if (k < 0 || phs_model_set_parameter(model, k, fixed.values[i], err, sizeof err) != PHS_BADARG ||
            strstr(err, fixed.names[i]) == NULL) {
            fprintf(stderr, "the fixed parameter %s was not refused by name (%s)\n", fixed.names[i], err);
            goto done;
        }
    }
    /* set and rebuild */
    for (int i = 0; i < set.count; i++) {
        int k = phs_model_parameter_index(model, set.names[i]);
        if (k < 0) {
            fprintf(stderr, "no parameter %s\n", set.names[i]);
            goto done;
        }
        CHECK(phs_model_set_parameter(model, k, set.values[i], err, sizeof err));
    }
    CHECK(phs_model_rebuild(model, err, sizeof err));
    /* a refused rebuild changes nothing */
    before = malloc(sizeof(double) * (size_t)nK);
    after = malloc(sizeof(double) * (size_t)nK);
    if (before == NULL || after == NULL || phs_model_values(model, "K.data", before, nK) != nK) {
        goto done;
    }
    for (int i = 0; i < refused.count; i++) {
        int k = phs_model_parameter_index(model, refused.names[i]);
        double old = 0.0;
        CHECK(phs_model_parameter(model, k, NULL, &old, NULL, NULL, NULL));
        CHECK(phs_model_set_parameter(model, k, refused.values[i], err, sizeof err));
        if (phs_model_rebuild(model, err, sizeof err) != PHS_BADARG || strstr(err, refused.names[i]) == NULL) {
            fprintf(stderr, "the rebuild with %s = %g was not refused by name (%s)\n", refused.names[i],
                    refused.values[i], err);
            goto done;
        }
        CHECK(phs_model_set_parameter(model, k, old, err, sizeof err));
    }
    phs_model_values(model, "K.data", after, nK);
    if (memcmp(before, after, sizeof(double) * (size_t)nK) != 0) {
        fprintf(stderr, "a refused rebuild changed the model\n");
        goto done;
    }
    /* the run */
    phs_settings settings;
    settings.method = (int)scalar(file, "run.method");
    settings.stages = (int)scalar(file, "run.stages");
    settings.rtol = scalar(file, "run.rtol");
    settings.max_step = scalar(file, "run.max_step");
    settings.max_steps = (int64_t)scalar(file, "run.max_steps");
    double t_end = scalar(file, "run.t_end"), time_tol = scalar(file, "run.time_tol");
    double atol_factor = scalar(file, "run.atol_factor");
    atol = malloc(sizeof(double) * N);
    y0 = malloc(sizeof(double) * N);
    times = malloc(sizeof(double) * (size_t)nt);
    out = malloc(sizeof(double) * (size_t)(nt * N));
    mag = calloc((size_t)m + 1, sizeof(double));
    signals = calloc((size_t)m + 1, sizeof(phs_signal));
    times_of = calloc((size_t)m + 1, sizeof(double*));
    values_of = calloc((size_t)m + 1, sizeof(double*));
    index = calloc((size_t)var.count + 1, sizeof(int));
    if (!atol || !y0 || !times || !out || !mag || !signals || !times_of || !values_of || !index) {
        fprintf(stderr, "out of memory\n");
        goto done;
    }
    CHECK(phs_file_reals(file, "run.y0", y0, N));
    CHECK(phs_file_reals(file, "run.times", times, nt));
    CHECK(phs_file_reals(file, "run.magnitudes", mag, m));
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
    f = fopen(argv[2], "wb");
    if (f == NULL) {
        goto done;
    }
    for (int pass = 0; pass < 2; pass++) {
        const phs_model* which = model;
        if (pass == 1) {
            for (int i = 0; i < var.count; i++) {
                index[i] = phs_model_parameter_index(model, var.names[i]);
            }
            CHECK(phs_model_variant(model, var.count, index, var.values, &variant, err, sizeof err));
            which = variant;
        }
        CHECK(phs_model_tolerances(which, mag, settings.rtol, atol_factor, atol, err, sizeof err));
        phs_run_stats stats;
        CHECK(phs_run(which, &settings, atol, signals, t_end, time_tol, y0, nt, times, out, &stats, NULL, NULL, err,
                      sizeof err));
        if (fwrite(atol, sizeof(double), (size_t)N, f) != (size_t)N ||
            fwrite(out, sizeof(double), (size_t)(nt * N), f) != (size_t)(nt * N)) {
            goto done;
        }
        printf("pass %d: %lld steps, %lld rejected\n", pass, (long long)stats.steps, (long long)stats.rejected);
    }
    printf("%d parameters, %d fixed with a reason\n", count, n_fixed);
    result = 0;
done:
    if (f != NULL) {
        fclose(f);
    }
    for (int i = 0; times_of && values_of && i < m; i++) {
        free(times_of[i]);
        free(values_of[i]);
    }
    free(times_of);
    free(values_of);
    free(signals);
    free(atol);
    free(y0);
    free(times);
    free(out);
    free(mag);
    free(before);
    free(after);
    free(index);
    free_list(&set);
    free_list(&var);
    free_list(&fixed);
    free_list(&refused);
    phs_model_free(variant); /* a variant before the model whose structure it shares */
    phs_file_free(file);
    phs_model_free(model);
    free(data);
    return result;
}
