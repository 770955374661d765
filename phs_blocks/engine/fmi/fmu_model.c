/* A standalone FMU's instance (fmu_model.h): what the FMI 2.0 and 3.0 wrappers share. */
#include "fmu_model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../phs_engine.h"

#define FMU_MAGIC 0x46534850u   /* "PHSF" */
#define STATE_MAGIC 0x53534850u /* "PHSS" */
#define STATE_VERSION 1
#define MODEL_FILE "phs_model.bin"
#define FORMAT 2 /* fmu.version: the FMU entries' layout */

enum { PHASE_INSTANTIATED = 0, PHASE_INITIALIZATION = 1, PHASE_STEPPING = 2, PHASE_TERMINATED = 3 };
enum { OUT_STATE = 0, OUT_EFFORT = 1, OUT_PORT = 2, OUT_H = 3 };
enum { CHECK_FINITE = 0, CHECK_NONNEGATIVE = 1, CHECK_POSITIVE = 2 };
/* why a variable holds the steps back (issue codes) */
enum { ISSUE_NONE = 0, ISSUE_VALUE = 1, ISSUE_FIXED = 2, ISSUE_OUTPUT = 3, ISSUE_BUILT = 4 };

typedef struct {
    uint32_t magic;
    const fmu_model* owner;
    size_t size;
    unsigned char* data;
} fmu_state;

struct fmu_model {
    uint32_t magic;
    int fmi_version;
    char* instance;
    fmu_log_fn log;
    void* env;
    int logging_on;
    /* the model and the FMU's description of it */
    phs_model* model;
    phs_eval* ev;
    int n, m, N, n_ports, n_out, n_par, n_real;
    uint32_t vr_use, vr_time;
    char* text;
    const char** names; /* n_real */
    char* token;
    int64_t *out_kind, *out_ptr, *out_index, *par_check;
    double *out_coef, *out_offset, *par_start, *input_start;
    phs_signal* signals;
    double** signal_data; /* 2 m */
    double *y0, *atol_scales, atol_factor;
    /* parameters: the engine's index of each (-1: none), the input whose magnitude it is (an
     * <input>_nominal; -1: none), fixed at build and why; the inputs' magnitudes at build */
    int64_t *par_engine, *par_input, *par_fixed;
    char* why_text;
    const char** par_why; /* n_par */
    double* input_mag;
    /* the model the run uses: the built one (run NULL) or the variant of the set parameters,
     * with its parameter values, rest state and tolerance scales (y0, atol_scales) */
    phs_model* run;
    double *run_par, *y0_base, *scales_base, *y0_new, *scales_new, *mags, *set_value;
    int* set_index;
    phs_settings settings;
    int stages_given;
    double rtol_default, t_end, time_tol, snap, input_tol, audit_factor, max_step;
    int64_t audit_every, max_steps;
    /* the run */
    int phase, use_scenario_inputs, failed, force_hold, stop_defined, tolerance_defined;
    double start_time, stop_time, tolerance, rtol;
    double *values, *held, *atol, *y, *e, *yp, *u;
    unsigned char* issue; /* n_real + 1: the last is use_scenario_inputs */
    int n_issue;          /* how many of them are set (count_issues after every change) */
    int *set_by_master, *follow;
    phs_stepper* stepper;
    int states_stale, efforts_stale, efforts_ok;
    double H;
    int64_t audit_steps;
    double audit_H0, audit_scale;
    int audit_said;
    fmu_state** states;
    int n_states, cap_states;
    char failure[600];
};

/* -- logging ----------------------------------------------------------------------------------- */
static const char* category(int status) {
    switch (status) {
    case FMU_WARNING:
        return "logStatusWarning";
    case FMU_DISCARD:
        return "logStatusDiscard";
    case FMU_ERROR:
        return "logStatusError";
    case FMU_FATAL:
        return "logStatusFatal";
    default:
        return "logAll";
    }
}

static void vlog(fmu_log_fn log, void* env, const char* instance, int logging_on, int status, const char* format,
                 va_list args) {
    if (log == NULL || (status == FMU_OK && !logging_on)) {
        return;
    }
    char text[1200];
    vsnprintf(text, sizeof text, format, args);
    log(env, instance ? instance : "", status, category(status), text);
}

void fmu_log(fmu_model* f, int status, const char* format, ...) {
    va_list args;
    va_start(args, format);
    vlog(f->log, f->env, f->instance, f->logging_on, status, format, args);
    va_end(args);
}

void fmu_set_logging(fmu_model* f, int on) {
    f->logging_on = on != 0;
}

int fmu_valid(const void* p) {
    return p != NULL && ((const fmu_model*)p)->magic == FMU_MAGIC;
}

/* -- reading the model file ------------------------------------------------------------------ */
static unsigned char* slurp(const char* path, size_t* size) {
    FILE* file = fopen(path, "rb");
    if (file == NULL) {
        return NULL;
    }
    unsigned char* data = NULL;
    long n = -1;
    if (fseek(file, 0, SEEK_END) == 0 && (n = ftell(file)) >= 0 && fseek(file, 0, SEEK_SET) == 0) {
        data = malloc(n > 0 ? (size_t)n : 1);
        if (data != NULL && fread(data, 1, (size_t)n, file) != (size_t)n) {
            free(data);
            data = NULL;
        }
    }
    fclose(file);
    *size = n > 0 ? (size_t)n : 0;
    return data;
}

static int64_t count_of(const phs_file* file, const char* name) {
    return phs_file_count(file, name, NULL);
}

static int read_reals(const phs_file* file, const char* name, int64_t count, double** out) {
    if (count_of(file, name) != count) {
        return 0;
    }
    *out = calloc(count > 0 ? (size_t)count : 1, sizeof(double));
    return *out != NULL && phs_file_reals(file, name, *out, count) == PHS_OK;
}

static int read_ints(const phs_file* file, const char* name, int64_t count, int64_t** out) {
    if (count_of(file, name) != count) {
        return 0;
    }
    *out = calloc(count > 0 ? (size_t)count : 1, sizeof(int64_t));
    return *out != NULL && phs_file_ints(file, name, *out, count) == PHS_OK;
}

static double read_scalar(const phs_file* file, const char* name, int* ok) {
    double v = NAN;
    if (count_of(file, name) != 1 || phs_file_reals(file, name, &v, 1) != PHS_OK) {
        *ok = 0;
    }
    return v;
}

/* Text stored as int64 words of 8 bytes each, little-endian, NUL-padded. */
static char* read_text(const phs_file* file, const char* name, size_t* length) {
    int64_t words = count_of(file, name);
    if (words < 0 || words > (1 << 24)) {
        return NULL;
    }
    int64_t* w = NULL;
    char* out = calloc((size_t)words * 8 + 1, 1);
    if (out == NULL || !read_ints(file, name, words, &w)) {
        free(w);
        free(out);
        return NULL;
    }
    for (int64_t i = 0; i < words; i++) {
        uint64_t u = (uint64_t)w[i];
        for (int b = 0; b < 8; b++) {
            out[8 * i + b] = (char)((u >> (8 * b)) & 0xff);
        }
    }
    free(w);
    *length = (size_t)words * 8;
    return out;
}

static int read_signal(fmu_model* f, const phs_file* file, int i) {
    char key[64];
    int ok = 1;
    phs_signal* s = &f->signals[i];
    snprintf(key, sizeof key, "fmu.signal.%d.kind", i);
    s->kind = (int)read_scalar(file, key, &ok);
    snprintf(key, sizeof key, "fmu.signal.%d.p", i);
    if (count_of(file, key) != 6 || phs_file_reals(file, key, s->p, 6) != PHS_OK) {
        return 0;
    }
    snprintf(key, sizeof key, "fmu.signal.%d.times", i);
    int64_t n = count_of(file, key);
    if (n > 0) {
        char vkey[64];
        snprintf(vkey, sizeof vkey, "fmu.signal.%d.values", i);
        if (n > (1 << 26) || !read_reals(file, key, n, &f->signal_data[2 * i]) ||
            !read_reals(file, vkey, n, &f->signal_data[2 * i + 1])) {
            return 0;
        }
        s->n_points = (int)n;
        s->times = f->signal_data[2 * i];
        s->values = f->signal_data[2 * i + 1];
    }
    return ok && s->kind != PHS_SIG_CALLBACK && phs_signal_check(s) == PHS_OK;
}

/* Everything of the FMU in the model file, checked; 0 and a message on failure. */
static int load(fmu_model* f, const unsigned char* data, size_t size, char* err, size_t err_size) {
    phs_file* file = NULL;
    int64_t sizes[8];
    if (phs_model_load(data, size, &f->model, err, err_size) != PHS_OK ||
        phs_file_open(data, size, &file, err, err_size) != PHS_OK || phs_model_sizes(f->model, sizes) != PHS_OK ||
        phs_eval_new(f->model, &f->ev) != PHS_OK) {
        phs_file_free(file);
        return 0;
    }
    int ok = 1;
    ok &= (int)read_scalar(file, "fmu.version", &ok) == FORMAT;
    f->n = (int)sizes[0];
    f->m = (int)sizes[1];
    f->n_ports = (int)sizes[2];
    f->N = f->n + 2;
    double n_out = read_scalar(file, "fmu.n_outputs", &ok), n_par = read_scalar(file, "fmu.n_parameters", &ok);
    ok &= n_out >= 0 && n_out < 1e6 && n_par >= 0 && n_par < 1e6 && read_scalar(file, "fmu.n_inputs", &ok) == f->m;
    if (!ok) {
        snprintf(err, err_size, "%s: not a model file of this FMU's format (fmu.version %d)", MODEL_FILE, FORMAT);
        phs_file_free(file);
        return 0;
    }
    f->n_out = (int)n_out;
    f->n_par = (int)n_par;
    f->n_real = f->m + f->n_out + f->n_par;
    f->vr_use = (uint32_t)f->n_real;
    f->vr_time = (uint32_t)f->n_real + 1;
    size_t length = 0, token_length = 0;
    f->text = read_text(file, "fmu.names", &length);
    f->token = read_text(file, "fmu.token", &token_length);
    f->names = calloc((size_t)f->n_real + 1, sizeof(char*));
    ok &= f->text != NULL && f->token != NULL && f->names != NULL;
    for (size_t at = 0, k = 0; ok && k < (size_t)f->n_real; k++) { /* NUL-separated */
        if (at >= length) {
            ok = 0;
            break;
        }
        f->names[k] = f->text + at;
        at += strlen(f->text + at) + 1;
    }
    int64_t n_terms = count_of(file, "fmu.out.index");
    ok &= n_terms >= 0 && read_ints(file, "fmu.out.kind", f->n_out, &f->out_kind) &&
          read_ints(file, "fmu.out.ptr", f->n_out + 1, &f->out_ptr) &&
          read_ints(file, "fmu.out.index", n_terms, &f->out_index) &&
          read_reals(file, "fmu.out.coef", n_terms, &f->out_coef) &&
          read_reals(file, "fmu.out.offset", f->n_out, &f->out_offset) &&
          read_reals(file, "fmu.par.start", f->n_par, &f->par_start) &&
          read_ints(file, "fmu.par.check", f->n_par, &f->par_check) &&
          read_reals(file, "fmu.input.start", f->m, &f->input_start) && read_reals(file, "fmu.y0", f->N, &f->y0) &&
          read_reals(file, "fmu.atol.scales", f->N, &f->atol_scales) &&
          read_ints(file, "fmu.par.engine", f->n_par, &f->par_engine) &&
          read_ints(file, "fmu.par.input", f->n_par, &f->par_input) &&
          read_ints(file, "fmu.par.fixed", f->n_par, &f->par_fixed) &&
          read_reals(file, "fmu.input.magnitude", f->m, &f->input_mag);
    size_t why_length = 0;
    f->why_text = ok ? read_text(file, "fmu.par.why", &why_length) : NULL;
    f->par_why = calloc((size_t)f->n_par + 1, sizeof(char*));
    ok &= f->why_text != NULL && f->par_why != NULL;
    int n_engine = phs_model_parameter_count(f->model);
    for (size_t at = 0, k = 0; ok && k < (size_t)f->n_par; k++) { /* NUL-separated, one per parameter */
        if (at >= why_length) {
            ok = 0;
            break;
        }
        f->par_why[k] = f->why_text + at;
        at += strlen(f->why_text + at) + 1;
        ok &= f->par_engine[k] >= -1 && f->par_engine[k] < n_engine && f->par_input[k] >= -1 &&
              f->par_input[k] < f->m && (f->par_fixed[k] == 0 || f->par_fixed[k] == 1);
        ok &= f->par_fixed[k] || f->par_engine[k] >= 0 || f->par_input[k] >= 0; /* settable: it reaches something */
    }
    for (int k = 0; ok && k < f->n_out; k++) { /* every term within the vector it reads */
        int64_t kind = f->out_kind[k], a = f->out_ptr[k], b = f->out_ptr[k + 1];
        int64_t limit = kind == OUT_STATE ? f->N : kind == OUT_EFFORT ? f->n : kind == OUT_PORT ? f->n_ports : 0;
        ok &= kind >= OUT_STATE && kind <= OUT_H && a >= 0 && b >= a && b <= n_terms && (k > 0 || a == 0);
        for (int64_t p = a; ok && p < b; p++) {
            ok &= f->out_index[p] >= 0 && f->out_index[p] < limit;
        }
    }
    ok &= n_terms == (f->n_out ? f->out_ptr[f->n_out] : 0);
    f->atol_factor = read_scalar(file, "fmu.atol.factor", &ok);
    f->settings.method = (int)read_scalar(file, "fmu.method", &ok);
    f->stages_given = (int)read_scalar(file, "fmu.stages", &ok);
    f->rtol_default = read_scalar(file, "fmu.rtol", &ok);
    f->max_step = read_scalar(file, "fmu.max_step", &ok);
    f->max_steps = (int64_t)read_scalar(file, "fmu.max_steps", &ok);
    f->t_end = read_scalar(file, "fmu.t_end", &ok);
    f->time_tol = read_scalar(file, "fmu.time_tol", &ok);
    f->snap = read_scalar(file, "fmu.snap", &ok);
    f->input_tol = read_scalar(file, "fmu.input_tol", &ok);
    f->audit_every = (int64_t)read_scalar(file, "fmu.audit_every", &ok);
    f->audit_factor = read_scalar(file, "fmu.audit_factor", &ok);
    ok &= f->rtol_default > 0 && f->rtol_default < 1 && f->t_end > 0 && isfinite(f->t_end) && f->audit_every > 0;
    f->signals = calloc((size_t)f->m + 1, sizeof(phs_signal));
    f->signal_data = calloc(2 * (size_t)f->m + 1, sizeof(double*));
    ok &= f->signals != NULL && f->signal_data != NULL;
    for (int i = 0; ok && i < f->m; i++) {
        ok &= read_signal(f, file, i);
    }
    phs_file_free(file);
    if (!ok) {
        snprintf(err, err_size, "%s: the FMU's entries are missing or inconsistent", MODEL_FILE);
    }
    return ok;
}

static int allocate_run(fmu_model* f) {
    int ok = 1;
    ok &= (f->values = calloc((size_t)f->n_real + 1, sizeof(double))) != NULL;
    ok &= (f->issue = calloc((size_t)f->n_real + 2, 1)) != NULL;
    ok &= (f->held = calloc((size_t)f->m + 1, sizeof(double))) != NULL;
    ok &= (f->u = calloc((size_t)f->m + 1, sizeof(double))) != NULL;
    ok &= (f->set_by_master = calloc((size_t)f->m + 1, sizeof(int))) != NULL;
    ok &= (f->follow = calloc((size_t)f->m + 1, sizeof(int))) != NULL;
    ok &= (f->atol = calloc((size_t)f->N, sizeof(double))) != NULL;
    ok &= (f->y = calloc((size_t)f->N, sizeof(double))) != NULL;
    ok &= (f->e = calloc((size_t)f->n + 1, sizeof(double))) != NULL;
    ok &= (f->yp = calloc((size_t)f->n_ports + 1, sizeof(double))) != NULL;
    ok &= (f->run_par = calloc((size_t)f->n_par + 1, sizeof(double))) != NULL;
    ok &= (f->y0_base = calloc((size_t)f->N, sizeof(double))) != NULL;
    ok &= (f->scales_base = calloc((size_t)f->N, sizeof(double))) != NULL;
    ok &= (f->y0_new = calloc((size_t)f->N, sizeof(double))) != NULL;
    ok &= (f->scales_new = calloc((size_t)f->N, sizeof(double))) != NULL;
    ok &= (f->mags = calloc((size_t)f->m + 1, sizeof(double))) != NULL;
    ok &= (f->set_value = calloc((size_t)f->n_par + 1, sizeof(double))) != NULL;
    ok &= (f->set_index = calloc((size_t)f->n_par + 1, sizeof(int))) != NULL;
    if (ok) { /* the built model: its parameters at their starts */
        memcpy(f->run_par, f->par_start, (size_t)f->n_par * sizeof(double));
        memcpy(f->y0_base, f->y0, (size_t)f->N * sizeof(double));
        memcpy(f->scales_base, f->atol_scales, (size_t)f->N * sizeof(double));
    }
    return ok;
}

/* -- the instance ---------------------------------------------------------------------------- */
static void fresh_run(fmu_model* f) {
    phs_stepper_free(f->stepper);
    f->stepper = NULL;
    f->phase = PHASE_INSTANTIATED;
    f->use_scenario_inputs = 1;
    f->failed = 0;
    f->failure[0] = '\0';
    f->force_hold = 1;
    f->start_time = 0.0;
    f->stop_defined = 0;
    f->stop_time = f->t_end;
    f->tolerance_defined = 0;
    f->tolerance = f->rtol_default;
    f->rtol = f->rtol_default;
    memcpy(f->values, f->input_start, (size_t)f->m * sizeof(double));
    memset(f->values + f->m, 0, (size_t)f->n_out * sizeof(double));
    memcpy(f->values + f->m + f->n_out, f->par_start, (size_t)f->n_par * sizeof(double));
    memset(f->issue, 0, (size_t)f->n_real + 1);
    f->n_issue = 0;
    memset(f->set_by_master, 0, (size_t)f->m * sizeof(int));
    memcpy(f->held, f->input_start, (size_t)f->m * sizeof(double));
    f->states_stale = f->efforts_stale = 1;
    f->audit_steps = 0;
    f->audit_H0 = f->audit_scale = 0.0;
    f->audit_said = 0;
}

fmu_model* fmu_new(const char* resources, const char* instance, const char* token, int fmi_version,
                   fmu_log_fn log, void* env, int logging_on) {
    char err[600] = "";
    fmu_model* f = calloc(1, sizeof *f);
    char* path = NULL;
    unsigned char* data = NULL;
    size_t size = 0;
    const char* name = instance ? instance : "";
    if (f == NULL) {
        if (log) {
            log(env, name, FMU_ERROR, "logStatusError", "out of memory");
        }
        return NULL;
    }
    f->log = log;
    f->env = env;
    f->logging_on = logging_on != 0;
    f->fmi_version = fmi_version;
    f->instance = malloc(strlen(name) + 1);
    if (f->instance != NULL) {
        strcpy(f->instance, name);
    }
    size_t length = resources ? strlen(resources) : 0;
    path = malloc(length + sizeof(MODEL_FILE) + 2);
    int ok = f->instance != NULL && path != NULL && resources != NULL;
    if (!ok) {
        snprintf(err, sizeof err, resources == NULL ? "no resource location given" : "out of memory");
    } else {
        strcpy(path, resources);
        if (length && resources[length - 1] != '/' && resources[length - 1] != '\\') {
            strcat(path, "/");
        }
        strcat(path, MODEL_FILE);
        data = slurp(path, &size);
        if (data == NULL) {
            snprintf(err, sizeof err, "cannot read %.400s (the FMU's resources folder)", path);
            ok = 0;
        }
    }
    ok = ok && load(f, data, size, err, sizeof err) && allocate_run(f);
    if (ok && token != NULL && strcmp(token, f->token) != 0) {
        snprintf(err, sizeof err, "the %s %.100s given at instantiation is not this FMU's (%.100s)",
                 fmi_version == 2 ? "GUID" : "instantiation token", token, f->token);
        ok = 0;
    }
    free(path);
    free(data);
    if (!ok) {
        if (log) {
            char text[700];
            snprintf(text, sizeof text, "cannot instantiate: %s", err[0] ? err : "out of memory");
            log(env, name, FMU_ERROR, "logStatusError", text);
        }
        f->magic = FMU_MAGIC; /* fmu_free checks it */
        fmu_free(f);
        return NULL;
    }
    fresh_run(f);
    f->magic = FMU_MAGIC;
    fmu_log(f, FMU_OK, "instantiated: %d states, %d inputs, %d outputs, %d parameters (the C engine, no Python)",
            f->n, f->m, f->n_out, f->n_par);
    return f;
}

void fmu_free(fmu_model* f) {
    if (!fmu_valid(f)) {
        return;
    }
    f->magic = 0;
    for (int i = 0; i < f->n_states; i++) {
        f->states[i]->magic = 0;
        free(f->states[i]->data);
        free(f->states[i]);
    }
    free(f->states);
    phs_stepper_free(f->stepper);
    phs_eval_free(f->ev);
    phs_model_free(f->run); /* a variant of f->model: freed first */
    phs_model_free(f->model);
    for (int i = 0; f->signal_data != NULL && i < 2 * f->m; i++) {
        free(f->signal_data[i]);
    }
    free(f->signal_data);
    free(f->signals);
    void* owned[] = {f->instance, f->text, (void*)f->names, f->token, f->out_kind, f->out_ptr, f->out_index,
                     f->par_check, f->out_coef, f->out_offset, f->par_start, f->input_start, f->y0, f->atol_scales,
                     f->values, f->held, f->atol, f->y, f->e, f->yp, f->u, f->issue, f->set_by_master, f->follow,
                     f->par_engine, f->par_input, f->par_fixed, f->why_text, (void*)f->par_why, f->input_mag,
                     f->run_par, f->y0_base, f->scales_base, f->y0_new, f->scales_new, f->mags, f->set_value,
                     f->set_index};
    for (size_t i = 0; i < sizeof owned / sizeof owned[0]; i++) {
        free(owned[i]);
    }
    free(f);
}

/* -- variables ------------------------------------------------------------------------------- */
static int is_input(const fmu_model* f, uint32_t vr) {
    return vr < (uint32_t)f->m;
}
static int is_output(const fmu_model* f, uint32_t vr) {
    return vr >= (uint32_t)f->m && vr < (uint32_t)(f->m + f->n_out);
}
static int is_parameter(const fmu_model* f, uint32_t vr) {
    return vr >= (uint32_t)(f->m + f->n_out) && vr < (uint32_t)f->n_real;
}

static const char* issue_text(const fmu_model* f, int slot, char* out, size_t size) {
    const char* name = slot < f->n_real ? f->names[slot] : "use_scenario_inputs";
    switch (f->issue[slot]) {
    case ISSUE_VALUE:
        snprintf(out, size, "%s has a value it cannot take", name);
        break;
    case ISSUE_FIXED:
        snprintf(out, size, "%s is a fixed parameter: set it before %s (reset the instance to change it)", name,
                 f->fmi_version == 2 ? "fmi2ExitInitializationMode" : "fmi3ExitInitializationMode");
        break;
    case ISSUE_OUTPUT:
        snprintf(out, size, "%s is an output and cannot be set", name);
        break;
    case ISSUE_BUILT:
        snprintf(out, size, "%s is fixed at build: %s (set it back to its start %.17g)", name,
                 f->par_why[slot - f->m - f->n_out], f->par_start[slot - f->m - f->n_out]);
        break;
    default:
        snprintf(out, size, "%s", "");
    }
    return out;
}

static void count_issues(fmu_model* f) {
    int n = 0;
    for (int i = 0; i <= f->n_real; i++) {
        n += f->issue[i] != ISSUE_NONE;
    }
    f->n_issue = n;
}

static int n_issues(const fmu_model* f) {
    return f->n_issue;
}

/* Why the steps are refused ("" when they are not). */
static const char* not_ready(const fmu_model* f, char* out, size_t size) {
    out[0] = '\0';
    char one[400];
    for (int i = 0; i <= f->n_real; i++) {
        if (f->issue[i] != ISSUE_NONE) {
            size_t at = strlen(out);
            snprintf(out + at, size - at, "%s%s", at ? "; " : "", issue_text(f, i, one, sizeof one));
        }
    }
    if (out[0] == '\0' && f->failed) {
        snprintf(out, size, "%s", f->failure);
    }
    if (out[0] == '\0' && f->phase != PHASE_STEPPING) {
        snprintf(out, size, "%s called in the %s phase (call %s first)",
                 f->fmi_version == 2 ? "fmi2DoStep" : "fmi3DoStep",
                 f->phase == PHASE_TERMINATED ? "terminated" : f->phase == PHASE_INSTANTIATED ? "instantiated"
                                                                                            : "initialization",
                 f->fmi_version == 2 ? "fmi2ExitInitializationMode" : "fmi3ExitInitializationMode");
    }
    return out;
}

static void fail(fmu_model* f, const char* format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(f->failure, sizeof f->failure, format, args);
    va_end(args);
    f->failed = 1;
    fmu_log(f, FMU_ERROR, "%s", f->failure);
}

static void update_follow(fmu_model* f) {
    int changed = 0;
    for (int k = 0; k < f->m; k++) {
        int follow = f->use_scenario_inputs && !f->set_by_master[k];
        changed |= follow != f->follow[k];
        f->follow[k] = follow;
    }
    if (changed && f->stepper != NULL) {
        double horizon = f->stop_defined && f->stop_time > f->start_time ? f->stop_time : f->t_end;
        int status = phs_stepper_follow(f->stepper, f->follow, horizon, f->time_tol, f->snap);
        if (status != PHS_OK) {
            fail(f, "cannot hand the inputs over: %s", phs_status_text(status));
        }
        f->force_hold = 1;
    }
}

/* The followed inputs' values now (their signals). */
static void followed_values(fmu_model* f) {
    if (f->stepper != NULL && phs_stepper_inputs(f->stepper, f->u) == PHS_OK) {
        for (int k = 0; k < f->m; k++) {
            if (f->follow[k]) {
                f->values[k] = f->u[k];
            }
        }
    }
}

static double parameter_problem(const fmu_model* f, int p, double value, char* why, size_t size) {
    const char* name = f->names[f->m + f->n_out + p];
    why[0] = '\0';
    if (!isfinite(value)) {
        snprintf(why, size, "%s = %g is not finite", name, value);
    } else if (f->par_check[p] == CHECK_NONNEGATIVE && value < 0) {
        snprintf(why, size, "%s = %g must not be negative", name, value);
    } else if (f->par_check[p] == CHECK_POSITIVE && !(value > 0)) {
        snprintf(why, size, "%s = %g must be positive", name, value);
    }
    return why[0] != '\0';
}

int fmu_set_real(fmu_model* f, const uint32_t* vr, size_t n, const double* values) {
    if (n && (vr == NULL || values == NULL)) {
        fmu_log(f, FMU_ERROR, "set: a NULL array of value references or values");
        return FMU_ERROR;
    }
    int status = FMU_OK, touched = 0; /* touched: an issue changed (recounted once) */
    char why[400];
    for (size_t i = 0; i < n; i++) {
        uint32_t r = vr[i];
        double value = values[i];
        if (is_input(f, r)) {
            if (!f->set_by_master[r]) {
                f->set_by_master[r] = 1; /* the master has taken this input over, until reset */
                update_follow(f);
            }
            f->values[r] = value;
            if (!isfinite(value)) {
                fmu_log(f, FMU_ERROR, "input %s = %g is not finite: steps are discarded until it is set to a finite "
                        "value", f->names[r], value);
                status = FMU_ERROR;
            }
        } else if ((touched = 1) && is_output(f, r)) {
            f->issue[r] = ISSUE_OUTPUT;
            fmu_log(f, FMU_ERROR, "%s", issue_text(f, (int)r, why, sizeof why));
            status = FMU_ERROR;
        } else if (is_parameter(f, r)) {
            int p = (int)r - f->m - f->n_out;
            if (value == f->values[r] && f->issue[r] == ISSUE_NONE) {
                continue;
            }
            if (f->phase != PHASE_INSTANTIATED && f->phase != PHASE_INITIALIZATION) {
                f->issue[r] = ISSUE_FIXED;
                fmu_log(f, FMU_ERROR, "%s", issue_text(f, (int)r, why, sizeof why));
                status = FMU_ERROR;
            } else if (parameter_problem(f, p, value, why, sizeof why)) {
                f->issue[r] = ISSUE_VALUE;
                fmu_log(f, FMU_ERROR, "%s; keeping %s = %g", why, f->names[r], f->values[r]);
                status = FMU_ERROR;
            } else if (f->par_fixed[p] && value != f->par_start[p]) {
                /* it changes the model's structure (or nothing in C recomputes it): refused, never
                 * ignored; the values of the others follow at fmu_exit_initialization */
                f->issue[r] = ISSUE_BUILT;
                fmu_log(f, FMU_ERROR, "%s; asked %g", issue_text(f, (int)r, why, sizeof why), value);
                status = FMU_ERROR;
            } else {
                f->issue[r] = ISSUE_NONE;
                f->values[r] = value;
            }
        } else {
            fmu_log(f, FMU_ERROR, "value reference %u is not a real variable of this FMU", (unsigned)r);
            status = FMU_ERROR;
        }
    }
    if (touched) {
        count_issues(f);
    }
    return status;
}

int fmu_set_boolean(fmu_model* f, const uint32_t* vr, size_t n, const int* values) {
    if (n && (vr == NULL || values == NULL)) {
        fmu_log(f, FMU_ERROR, "set: a NULL array of value references or values");
        return FMU_ERROR;
    }
    int status = FMU_OK;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != f->vr_use) {
            fmu_log(f, FMU_ERROR, "value reference %u is not a Boolean variable", (unsigned)vr[i]);
            status = FMU_ERROR;
        } else if ((values[i] != 0) != f->use_scenario_inputs) {
            if (f->phase != PHASE_INSTANTIATED && f->phase != PHASE_INITIALIZATION) {
                char why[400];
                f->issue[f->n_real] = ISSUE_FIXED;
                fmu_log(f, FMU_ERROR, "%s", issue_text(f, f->n_real, why, sizeof why));
                status = FMU_ERROR;
            } else {
                f->use_scenario_inputs = values[i] != 0;
                update_follow(f);
            }
        }
    }
    count_issues(f);
    return status;
}

int fmu_get_boolean(fmu_model* f, const uint32_t* vr, size_t n, int* values) {
    if (n && (vr == NULL || values == NULL)) {
        fmu_log(f, FMU_ERROR, "get: a NULL array of value references or values");
        return FMU_ERROR;
    }
    int status = FMU_OK;
    for (size_t i = 0; i < n; i++) {
        values[i] = vr[i] == f->vr_use ? f->use_scenario_inputs : 0;
        if (vr[i] != f->vr_use) {
            fmu_log(f, FMU_ERROR, "value reference %u is not a Boolean variable", (unsigned)vr[i]);
            status = FMU_ERROR;
        }
    }
    return status;
}

/* The state (y) and, when asked, the efforts, energy and port outputs at the present time. */
static int refresh(fmu_model* f, int efforts) {
    if (f->states_stale) {
        if (f->stepper != NULL) {
            phs_stepper_y(f->stepper, f->y);
        } else {
            memcpy(f->y, f->y0, (size_t)f->N * sizeof(double));
        }
        f->states_stale = 0;
    }
    if (efforts && f->efforts_stale) {
        int status = f->stepper != NULL ? phs_stepper_observe(f->stepper, f->e, &f->H, f->yp)
                                        : phs_observe(f->ev, 1, f->y, f->e, &f->H, f->yp);
        f->efforts_stale = 0;
        f->efforts_ok = status == PHS_OK;
    }
    return !efforts || f->efforts_ok;
}

static double output(fmu_model* f, int k, int* ok) {
    int64_t kind = f->out_kind[k];
    if (kind == OUT_STATE && f->stepper != NULL) { /* only the entries it reads (the same values) */
        double acc = f->out_offset[k];
        for (int64_t p = f->out_ptr[k]; p < f->out_ptr[k + 1]; p++) {
            acc = acc + f->out_coef[p] * phs_stepper_y_entry(f->stepper, (int)f->out_index[p]);
        }
        return acc;
    }
    if (!refresh(f, kind != OUT_STATE)) {
        *ok = 0;
        return NAN;
    }
    if (kind == OUT_H) {
        return f->H;
    }
    const double* v = kind == OUT_STATE ? f->y : kind == OUT_EFFORT ? f->e : f->yp;
    double acc = f->out_offset[k];
    for (int64_t p = f->out_ptr[k]; p < f->out_ptr[k + 1]; p++) {
        acc = acc + f->out_coef[p] * v[f->out_index[p]];
    }
    return acc;
}

int fmu_get_real(fmu_model* f, const uint32_t* vr, size_t n, double* values) {
    if (n && (vr == NULL || values == NULL)) {
        fmu_log(f, FMU_ERROR, "get: a NULL array of value references or values");
        return FMU_ERROR;
    }
    int status = FMU_OK;
    for (size_t i = 0; i < n; i++) {
        uint32_t r = vr[i];
        if (is_output(f, r)) {
            int ok = 1;
            values[i] = output(f, (int)r - f->m, &ok);
            if (!ok) {
                fmu_log(f, FMU_ERROR, "%s: the state is outside the model's domain", f->names[r]);
                status = FMU_ERROR;
            }
        } else if (r < (uint32_t)f->n_real) {
            values[i] = f->values[r];
        } else if (f->fmi_version == 3 && r == f->vr_time) {
            values[i] = fmu_time(f);
        } else {
            values[i] = NAN;
            fmu_log(f, FMU_ERROR, "value reference %u is not a real variable of this FMU", (unsigned)r);
            status = FMU_ERROR;
        }
    }
    return status;
}

int fmu_refuse(fmu_model* f, const char* call, const char* why) {
    fmu_log(f, FMU_ERROR, "%s: %s", call, why);
    return FMU_ERROR;
}

/* -- the model of the parameters' values ----------------------------------------------------- */
/* The model of the parameter values par (n_par) in *out: NULL for the built one when every value
 * is its start (y0 and scales then the build's, bit for bit), else a variant of the built model
 * with the set parameters (phs_model_variant: the values, the rest state and the kernels'
 * parameters recomputed in C, the blocks checking theirs), its rest state in y0 and its
 * tolerances' scales (the natural scales and the input energy in C, for the inputs' magnitudes,
 * a voltage's from <input>_nominal) in scales (N each). 0 and why on failure (nothing made). */
static int model_for(fmu_model* f, const double* par, phs_model** out, double* y0, double* scales, char* err,
                     size_t err_size) {
    int count = 0, nominal = 0;
    *out = NULL;
    memcpy(f->mags, f->input_mag, (size_t)f->m * sizeof(double));
    for (int p = 0; p < f->n_par; p++) {
        if (par[p] == f->par_start[p]) {
            continue;
        }
        if (f->par_engine[p] >= 0) {
            f->set_index[count] = (int)f->par_engine[p];
            f->set_value[count++] = par[p];
        } else if (f->par_input[p] >= 0) {
            f->mags[f->par_input[p]] = par[p];
            nominal = 1;
        }
    }
    if (count == 0 && !nominal) {
        memcpy(y0, f->y0_base, (size_t)f->N * sizeof(double));
        memcpy(scales, f->scales_base, (size_t)f->N * sizeof(double));
        return 1;
    }
    phs_model* variant = NULL;
    if (count > 0 && phs_model_variant(f->model, count, f->set_index, f->set_value, &variant, err, err_size) != PHS_OK) {
        return 0;
    }
    const phs_model* use = variant != NULL ? variant : f->model;
    /* scales (atol with rtol = atol_factor = 1: the factor 1 * 1 leaves them exact) */
    int status = phs_model_tolerances(use, f->mags, 1.0, 1.0, scales, err, err_size);
    if (status != PHS_OK) {
        if (err_size && err[0] == '\0') {
            snprintf(err, err_size, "the tolerances: %s", phs_status_text(status));
        }
        phs_model_free(variant);
        return 0;
    }
    if (variant != NULL) {
        if (phs_model_values(variant, "x_rest", y0, f->n) != f->n) {
            snprintf(err, err_size, "the rest state of the rebuilt model cannot be read");
            phs_model_free(variant);
            return 0;
        }
        y0[f->n] = y0[f->n + 1] = 0.0; /* the energy integrals */
    } else {
        memcpy(y0, f->y0_base, (size_t)f->N * sizeof(double));
    }
    *out = variant;
    return 1;
}

/* Make run (NULL: the built model) the model of the run, its rest state and scales those in
 * f->y0_new / f->scales_new, its parameter values par. No stepper may use the old one. */
static int use_model(fmu_model* f, phs_model* run, const double* par) {
    phs_eval* ev = NULL;
    if (phs_eval_new(run != NULL ? run : f->model, &ev) != PHS_OK) {
        return 0;
    }
    phs_eval_free(f->ev);
    f->ev = ev;
    if (f->run != run) {
        phs_model_free(f->run);
        f->run = run;
    }
    memcpy(f->y0, f->y0_new, (size_t)f->N * sizeof(double));
    memcpy(f->atol_scales, f->scales_new, (size_t)f->N * sizeof(double));
    memcpy(f->run_par, par, (size_t)f->n_par * sizeof(double));
    f->states_stale = f->efforts_stale = 1;
    return 1;
}

static int same_parameters(const fmu_model* f, const double* par) {
    return f->n_par == 0 || memcmp(par, f->run_par, (size_t)f->n_par * sizeof(double)) == 0;
}

/* -- the experiment and the steps ------------------------------------------------------------ */
int fmu_setup(fmu_model* f, int tolerance_defined, double tolerance, double start, int stop_defined, double stop) {
    if (f->phase != PHASE_INSTANTIATED) {
        fmu_log(f, FMU_ERROR, "the experiment is set up before initialisation, once (reset the instance first)");
        return FMU_ERROR;
    }
    if (!isfinite(start) || (stop_defined && !(stop >= start))) {
        fmu_log(f, FMU_ERROR, "start time %g and stop time %g: the start must be finite and the stop not before it",
                start, stop);
        return FMU_ERROR;
    }
    f->start_time = start;
    f->stop_defined = stop_defined != 0 && isfinite(stop);
    f->stop_time = f->stop_defined ? stop : f->t_end;
    f->tolerance_defined = tolerance_defined != 0;
    f->tolerance = tolerance;
    return FMU_OK;
}

int fmu_enter_initialization(fmu_model* f) {
    if (f->phase != PHASE_INSTANTIATED) {
        fmu_log(f, FMU_ERROR, "initialisation is entered once, after instantiation (reset the instance first)");
        return FMU_ERROR;
    }
    f->phase = PHASE_INITIALIZATION;
    return FMU_OK;
}

int fmu_exit_initialization(fmu_model* f) {
    if (f->phase != PHASE_INITIALIZATION && f->phase != PHASE_INSTANTIATED) {
        fmu_log(f, FMU_ERROR, "initialisation is left once (reset the instance first)");
        return FMU_ERROR;
    }
    f->phase = PHASE_STEPPING;
    char why[2000];
    if (n_issues(f)) {
        fail(f, "cannot initialise: %s", not_ready(f, why, sizeof why));
        return FMU_ERROR;
    }
    const double* par = f->values + f->m + f->n_out;
    if (!same_parameters(f, par)) { /* the model of the set values: values, rest state, tolerances */
        phs_model* run = NULL;
        why[0] = '\0';
        if (!model_for(f, par, &run, f->y0_new, f->scales_new, why, sizeof why)) {
            fail(f, "cannot initialise: the engine refuses the parameters' values: %s",
                 why[0] ? why : "(no reason given)");
            return FMU_ERROR;
        }
        if (!use_model(f, run, par)) {
            phs_model_free(run);
            fail(f, "cannot initialise: out of memory");
            return FMU_ERROR;
        }
        fmu_log(f, FMU_OK, "the model's values, rest state and tolerances recomputed from the parameters");
    }
    f->rtol = f->rtol_default;
    if (f->tolerance_defined) {
        if (f->tolerance >= 1e-13 && f->tolerance < 1) {
            f->rtol = f->tolerance;
        } else {
            fmu_log(f, FMU_WARNING, "tolerance %g from the experiment is outside [1e-13, 1): using the scenario's "
                    "rtol %g", f->tolerance, f->rtol_default);
        }
    }
    f->settings.rtol = f->rtol;
    f->settings.stages = f->stages_given ? f->stages_given : (f->rtol >= 1e-5 ? 5 : 7);
    f->settings.max_step = f->max_step;
    f->settings.max_steps = f->max_steps;
    double factor = f->atol_factor * f->rtol; /* as tolerances.py: atol_factor * rtol * scales */
    for (int i = 0; i < f->N; i++) {
        f->atol[i] = factor * f->atol_scales[i];
    }
    int status = phs_stepper_new(f->run != NULL ? f->run : f->model, &f->settings, f->atol, f->start_time, f->y0,
                                 &f->stepper);
    if (status == PHS_OK) {
        status = phs_stepper_set_signals(f->stepper, f->signals);
    }
    if (status != PHS_OK) {
        phs_stepper_free(f->stepper);
        f->stepper = NULL;
        fail(f, "cannot initialise: %s", phs_status_text(status));
        return FMU_ERROR;
    }
    for (int k = 0; k < f->m; k++) {
        f->follow[k] = -1; /* update_follow hands every input to its owner */
    }
    update_follow(f);
    if (f->failed) {
        return FMU_ERROR;
    }
    followed_values(f);
    f->force_hold = 1;
    f->states_stale = f->efforts_stale = 1;
    if (!refresh(f, 1)) {
        fail(f, "cannot initialise: the initial state is outside the model's domain");
        return FMU_ERROR;
    }
    f->audit_steps = 0;
    f->audit_H0 = f->H;
    f->audit_scale = 0.0;
    f->audit_said = 0;
    return FMU_OK;
}

double fmu_time(const fmu_model* f) {
    return f->stepper != NULL ? phs_stepper_t(f->stepper) : f->start_time;
}

static void check_audit(fmu_model* f) {
    if (!refresh(f, 1)) {
        return;
    }
    double supplied = f->y[f->n], dissipated = f->y[f->n + 1];
    double scale = fabs(supplied) > fabs(f->H) ? fabs(supplied) : fabs(f->H);
    f->audit_scale = scale > f->audit_scale ? scale : f->audit_scale;
    double residual = fabs(f->H - f->audit_H0 - (supplied - dissipated));
    if (f->audit_scale > 0 && residual > f->audit_factor * f->rtol * f->audit_scale) {
        f->audit_said = 1;
        fmu_log(f, FMU_WARNING, "the energy balance is off by %.2g of max(|E_supplied|, H) at t = %.9g s (more "
                "than %g x rtol %g): the tolerance is likely too loose for this drive (lower it, or use "
                "simulation.method: discrete_gradient)", residual / f->audit_scale, fmu_time(f), f->audit_factor,
                f->rtol);
    }
}

int fmu_do_step(fmu_model* f, double t, double h) {
    char why[2000];
    const char* call = f->fmi_version == 2 ? "fmi2DoStep" : "fmi3DoStep";
    if (n_issues(f) || f->failed || f->phase != PHASE_STEPPING || f->stepper == NULL) {
        fmu_log(f, FMU_ERROR, "%s", not_ready(f, why, sizeof why));
        return FMU_DISCARD;
    }
    double now = phs_stepper_t(f->stepper);
    if (!(fabs(t - now) <= 1e-9 * (fabs(now) > 1.0 ? fabs(now) : 1.0))) {
        fmu_log(f, FMU_ERROR, "%s at t = %.12g s, but the FMU is at t = %.12g s", call, t, now);
        return FMU_DISCARD;
    }
    if (!isfinite(h) || !isfinite(now + h)) { /* first: a NaN is not "negative" */
        fmu_log(f, FMU_ERROR, "communication step size %g is not finite: step discarded", h);
        return FMU_DISCARD;
    }
    if (!(h >= 0)) {
        fmu_log(f, FMU_ERROR, "communication step size %g must not be negative", h);
        return FMU_DISCARD;
    }
    int changed = f->force_hold;
    for (int k = 0; k < f->m; k++) {
        if (f->follow[k]) {
            continue;
        }
        double a = f->values[k], b = f->held[k];
        if (!isfinite(a)) {
            fmu_log(f, FMU_ERROR, "input %s = %g is not finite: step from t = %.9g s discarded", f->names[k], a, t);
            return FMU_DISCARD;
        }
        if (fabs(a - b) > f->input_tol * (fabs(a) > fabs(b) ? fabs(a) : fabs(b))) {
            changed = 1;
        }
    }
    if (changed) { /* inputs that moved by less than input_tol keep their held value */
        for (int k = 0; k < f->m; k++) {
            if (!f->follow[k]) {
                f->held[k] = f->values[k];
            }
            f->u[k] = f->held[k];
        }
        int status = phs_stepper_set_inputs(f->stepper, f->u);
        if (status != PHS_OK) {
            fmu_log(f, FMU_ERROR, "cannot hold the inputs: %s", phs_status_text(status));
            return FMU_DISCARD;
        }
        f->force_hold = 0;
    }
    int status = phs_stepper_advance(f->stepper, now + h);
    f->states_stale = f->efforts_stale = 1;
    if (status != PHS_OK) {
        phs_failure_message(f->settings.method, status, phs_stepper_t(f->stepper), why, sizeof why);
        fail(f, "step from t = %.9g s over %.9g s failed: %s; restore a saved FMU state or reset to go on", t, h, why);
        return FMU_DISCARD;
    }
    followed_values(f);
    f->audit_steps++;
    if (f->audit_steps % f->audit_every == 0 && !f->audit_said) {
        check_audit(f);
    }
    return FMU_OK;
}

int fmu_terminate(fmu_model* f) {
    if (f->phase == PHASE_INSTANTIATED) {
        fmu_log(f, FMU_ERROR, "terminate before initialisation");
        return FMU_ERROR;
    }
    f->phase = PHASE_TERMINATED;
    return FMU_OK;
}

int fmu_reset(fmu_model* f) {
    fresh_run(f);
    return FMU_OK;
}

/* -- FMU states ------------------------------------------------------------------------------ */
typedef struct {
    unsigned char* data;
    size_t size, at;
    int failed;
} buffer;

static void put(buffer* b, const void* src, size_t size) {
    if (b->failed || size > b->size - b->at) {
        b->failed = 1;
        return;
    }
    if (b->data != NULL && size) {
        memcpy(b->data + b->at, src, size);
    }
    b->at += size;
}

static void get(buffer* b, void* dst, size_t size) {
    if (b->failed || size > b->size - b->at) {
        b->failed = 1;
        return;
    }
    if (size) {
        memcpy(dst, b->data + b->at, size);
    }
    b->at += size;
}

/* The instance's state as bytes (data NULL: only count them). */
static size_t write_state(fmu_model* f, unsigned char* data, size_t size) {
    buffer b = {data, data ? size : (size_t)-1, 0, 0};
    int64_t inner = f->stepper != NULL ? phs_stepper_state_size(f->stepper) : 0;
    uint32_t head[4] = {STATE_MAGIC, STATE_VERSION, (uint32_t)strlen(f->token), (uint32_t)f->n_real};
    int32_t flags[8] = {f->phase, f->use_scenario_inputs, f->failed, f->force_hold, f->stop_defined,
                        f->tolerance_defined, f->audit_said, f->stepper != NULL};
    double reals[6] = {f->start_time, f->stop_time, f->tolerance, f->rtol, f->audit_H0, f->audit_scale};
    put(&b, head, sizeof head);
    put(&b, f->token, strlen(f->token));
    put(&b, flags, sizeof flags);
    put(&b, reals, sizeof reals);
    put(&b, &f->audit_steps, 8);
    put(&b, f->values, (size_t)f->n_real * sizeof(double));
    put(&b, f->issue, (size_t)f->n_real + 1);
    put(&b, f->set_by_master, (size_t)f->m * sizeof(int));
    put(&b, f->held, (size_t)f->m * sizeof(double));
    put(&b, f->failure, sizeof f->failure);
    put(&b, &inner, 8);
    if (b.failed) {
        return 0;
    }
    if (inner > 0 && data != NULL) {
        if ((size_t)inner > b.size - b.at ||
            phs_stepper_get_state(f->stepper, b.data + b.at, inner) != PHS_OK) {
            return 0;
        }
    }
    return b.at + (size_t)inner;
}

static int read_state(fmu_model* f, const unsigned char* data, size_t size, char* why, size_t why_size) {
    buffer b = {(unsigned char*)data, size, 0, 0};
    uint32_t head[4];
    int32_t flags[8];
    double reals[6];
    int64_t audit_steps, inner;
    get(&b, head, sizeof head);
    if (b.failed || head[0] != STATE_MAGIC || head[1] != STATE_VERSION || head[2] != strlen(f->token) ||
        head[3] != (uint32_t)f->n_real || head[2] > size - b.at || memcmp(data + b.at, f->token, head[2]) != 0) {
        snprintf(why, why_size, "the %zu bytes are no state of this FMU", size);
        return 0;
    }
    b.at += head[2];
    double* values = calloc((size_t)f->n_real + 1, sizeof(double));
    unsigned char* issue = calloc((size_t)f->n_real + 2, 1);
    int* owner = calloc((size_t)f->m + 1, sizeof(int));
    double* held = calloc((size_t)f->m + 1, sizeof(double));
    char failure[sizeof f->failure];
    phs_stepper* stepper = NULL;
    int ok = values != NULL && issue != NULL && owner != NULL && held != NULL;
    if (ok) {
        get(&b, flags, sizeof flags);
        get(&b, reals, sizeof reals);
        get(&b, &audit_steps, 8);
        get(&b, values, (size_t)f->n_real * sizeof(double));
        get(&b, issue, (size_t)f->n_real + 1);
        get(&b, owner, (size_t)f->m * sizeof(int));
        get(&b, held, (size_t)f->m * sizeof(double));
        get(&b, failure, sizeof failure);
        get(&b, &inner, 8);
        failure[sizeof failure - 1] = '\0';
        ok = !b.failed && inner >= 0 && (size_t)inner == size - b.at && (flags[7] != 0) == (inner > 0) &&
             flags[0] >= PHASE_INSTANTIATED && flags[0] <= PHASE_TERMINATED && isfinite(reals[3]) &&
             reals[3] > 0;
        if (!ok) {
            snprintf(why, why_size, "the state's %zu bytes are damaged", size);
        }
    }
    /* the model of the saved parameters (the present one, or a variant made for them) */
    const double* par = values != NULL ? values + f->m + f->n_out : NULL;
    int same = ok && same_parameters(f, par);
    phs_model* run = NULL;
    if (ok && !same) {
        char err[400] = "";
        ok = model_for(f, par, &run, f->y0_new, f->scales_new, err, sizeof err);
        if (!ok) {
            snprintf(why, why_size, "the state's parameters are refused: %s", err);
        }
    }
    if (ok && inner > 0) { /* a stepper of the saved settings continues from the saved memory */
        phs_settings s = f->settings;
        double* atol = calloc((size_t)f->N, sizeof(double));
        const double* scales = same ? f->atol_scales : f->scales_new;
        s.rtol = reals[3];
        s.stages = f->stages_given ? f->stages_given : (s.rtol >= 1e-5 ? 5 : 7);
        s.max_step = f->max_step;
        s.max_steps = f->max_steps;
        ok = atol != NULL;
        for (int i = 0; ok && i < f->N; i++) {
            atol[i] = f->atol_factor * s.rtol * scales[i];
        }
        const phs_model* model = same ? (f->run != NULL ? f->run : f->model) : (run != NULL ? run : f->model);
        ok = ok && phs_stepper_new(model, &s, atol, reals[0], same ? f->y0 : f->y0_new, &stepper) == PHS_OK &&
             phs_stepper_set_signals(stepper, f->signals) == PHS_OK &&
             phs_stepper_set_state(stepper, data + b.at, inner) == PHS_OK;
        if (ok) {
            f->settings = s;
            memcpy(f->atol, atol, (size_t)f->N * sizeof(double));
        } else {
            snprintf(why, why_size, "the state's integrator does not fit this FMU");
        }
        free(atol);
    }
    if (ok) {
        phs_stepper_free(f->stepper);
        f->stepper = NULL;
        if (!same && !use_model(f, run, par)) {
            ok = 0;
            snprintf(why, why_size, "out of memory");
        } else {
            run = NULL; /* the instance's now */
        }
    }
    if (ok) {
        f->stepper = stepper;
        stepper = NULL;
        f->phase = flags[0];
        f->use_scenario_inputs = flags[1] != 0;
        f->failed = flags[2] != 0;
        f->force_hold = flags[3] != 0;
        f->stop_defined = flags[4] != 0;
        f->tolerance_defined = flags[5] != 0;
        f->audit_said = flags[6] != 0;
        f->start_time = reals[0];
        f->stop_time = reals[1];
        f->tolerance = reals[2];
        f->rtol = reals[3];
        f->audit_H0 = reals[4];
        f->audit_scale = reals[5];
        f->audit_steps = audit_steps;
        memcpy(f->values, values, (size_t)f->n_real * sizeof(double));
        memcpy(f->issue, issue, (size_t)f->n_real + 1);
        count_issues(f);
        memcpy(f->held, held, (size_t)f->m * sizeof(double));
        memcpy(f->failure, failure, sizeof failure);
        for (int k = 0; k < f->m; k++) {
            f->set_by_master[k] = owner[k] != 0;
            f->follow[k] = f->use_scenario_inputs && !f->set_by_master[k];
        }
        f->states_stale = f->efforts_stale = 1;
    }
    phs_stepper_free(stepper);
    phs_model_free(run); /* a variant that did not serve */
    free(values);
    free(issue);
    free(owner);
    free(held);
    return ok;
}

static int known_state(const fmu_model* f, const void* p) {
    for (int i = 0; p != NULL && i < f->n_states; i++) {
        if (f->states[i] == p) {
            return i;
        }
    }
    return -1;
}

static fmu_state* new_handle(fmu_model* f) {
    if (f->n_states == f->cap_states) {
        int cap = f->cap_states ? 2 * f->cap_states : 4;
        fmu_state** grown = realloc(f->states, (size_t)cap * sizeof *grown);
        if (grown == NULL) {
            return NULL;
        }
        f->states = grown;
        f->cap_states = cap;
    }
    fmu_state* s = calloc(1, sizeof *s);
    if (s != NULL) {
        s->magic = STATE_MAGIC;
        s->owner = f;
        f->states[f->n_states++] = s;
    }
    return s;
}

int fmu_get_state(fmu_model* f, void** state) {
    if (state == NULL) {
        fmu_log(f, FMU_ERROR, "get FMU state: no place to write the state's handle to");
        return FMU_ERROR;
    }
    size_t size = write_state(f, NULL, 0);
    unsigned char* data = size ? malloc(size) : NULL;
    if (data == NULL || write_state(f, data, size) != size) {
        free(data);
        fmu_log(f, FMU_ERROR, "get FMU state: out of memory, or the state cannot be written");
        return FMU_ERROR;
    }
    fmu_state* s = known_state(f, *state) >= 0 ? (fmu_state*)*state : new_handle(f);
    if (s == NULL) {
        free(data);
        fmu_log(f, FMU_ERROR, "get FMU state: out of memory");
        return FMU_ERROR;
    }
    free(s->data);
    s->data = data;
    s->size = size;
    *state = s;
    return FMU_OK;
}

int fmu_set_state(fmu_model* f, void* state) {
    if (known_state(f, state) < 0) {
        fmu_log(f, FMU_ERROR, "set FMU state: %p is no FMU state of this instance", state);
        return FMU_ERROR;
    }
    fmu_state* s = state;
    char why[200];
    if (!read_state(f, s->data, s->size, why, sizeof why)) {
        fmu_log(f, FMU_ERROR, "set FMU state: %s", why);
        return FMU_ERROR;
    }
    return FMU_OK;
}

int fmu_free_state(fmu_model* f, void* p) {
    if (p == NULL) {
        return FMU_OK;
    }
    int i = known_state(f, p);
    void** pointer = NULL;
    if (i < 0) { /* the standard passes a pointer to the handle (fmusim 0.0.39 the handle itself) */
        pointer = p;
        i = known_state(f, *pointer);
        if (i < 0) {
            if (*pointer == NULL) {
                return FMU_OK;
            }
            fmu_log(f, FMU_ERROR, "free FMU state: %p is no FMU state of this instance", *pointer);
            return FMU_ERROR;
        }
    }
    fmu_state* s = f->states[i];
    s->magic = 0;
    free(s->data);
    free(s);
    f->states[i] = f->states[--f->n_states];
    if (pointer != NULL) {
        *pointer = NULL;
    }
    return FMU_OK;
}

int fmu_serialized_size(fmu_model* f, void* state, size_t* size) {
    if (known_state(f, state) < 0 || size == NULL) {
        fmu_log(f, FMU_ERROR, "serialized FMU state size: %p is no FMU state of this instance", state);
        return FMU_ERROR;
    }
    *size = ((fmu_state*)state)->size;
    return FMU_OK;
}

int fmu_serialize(fmu_model* f, void* state, unsigned char* out, size_t size) {
    if (known_state(f, state) < 0 || (out == NULL && size)) {
        fmu_log(f, FMU_ERROR, "serialize FMU state: %p is no FMU state of this instance", state);
        return FMU_ERROR;
    }
    fmu_state* s = state;
    if (size != s->size) {
        fmu_log(f, FMU_ERROR, "serialize FMU state: the buffer has %zu bytes, the state %zu", size, s->size);
        return FMU_ERROR;
    }
    memcpy(out, s->data, size);
    return FMU_OK;
}

int fmu_deserialize(fmu_model* f, const unsigned char* data, size_t size, void** state) {
    if (state == NULL || (data == NULL && size)) {
        fmu_log(f, FMU_ERROR, "deserialize FMU state: a NULL argument");
        return FMU_ERROR;
    }
    size_t token = strlen(f->token);
    uint32_t head[4];
    if (size < sizeof head + token || (memcpy(head, data, sizeof head), head[0] != STATE_MAGIC) ||
        head[1] != STATE_VERSION || head[2] != token || memcmp(data + sizeof head, f->token, token) != 0) {
        fmu_log(f, FMU_ERROR, "deserialize FMU state: the %zu bytes are no state of this FMU", size);
        return FMU_ERROR;
    }
    unsigned char* copy = malloc(size);
    fmu_state* s = copy != NULL ? (known_state(f, *state) >= 0 ? (fmu_state*)*state : new_handle(f)) : NULL;
    if (s == NULL) {
        free(copy);
        fmu_log(f, FMU_ERROR, "deserialize FMU state: out of memory");
        return FMU_ERROR;
    }
    memcpy(copy, data, size);
    free(s->data);
    s->data = copy;
    s->size = size;
    *state = s;
    return FMU_OK;
}
