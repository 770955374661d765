/* A small FMI 2.0 / 3.0 co-simulation host in C for Linux (dlopen) and Windows (LoadLibrary,
 * built with mingw-w64 and run under wine by the tests): no Python anywhere.
 *
 *   fmu_host VERSION BINARY RESOURCES TOKEN T_END STEP VR_OUT RUNS [VR=VALUE ...]
 *
 * Per run: instantiates the FMU (VERSION 2 or 3; RESOURCES a URI for 2, a path for 3), sets the
 * real parameters VR=VALUE in initialization mode (fmi2SetReal / fmi3SetFloat64), runs it
 * on its scenario's own inputs (use_scenario_inputs) from 0 to T_END in steps of STEP added up
 * as a master does, prints "t value" of VR_OUT after every step (%.17g), saving the FMU state
 * half way; then resets the instance, initialises it with the parameters at their starts, restores
 * the saved state (which brings its parameters back) and runs the second half again: its last
 * value must be the first pass's, bit for bit. Then it frees the instance and
 * then calls it again with the freed handle (the FMU must refuse, not crash; not with
 * FMU_HOST_NO_FREED_CALL set, for a memory checker); RUNS runs in one
 * process. Then it unloads the binary and returns from main. Exit status 0 when every call that
 * should succeed did. */
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#if defined(_WIN32)
#include <windows.h>
#define OPEN(path) ((void*)LoadLibraryA(path))
#define SYMBOL(lib, name) ((void*)GetProcAddress((HMODULE)(lib), name))
#define CLOSE(lib) FreeLibrary((HMODULE)(lib))
#else
#include <dlfcn.h>
#define OPEN(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#define CLOSE(lib) dlclose(lib)
#endif

typedef struct {
    void (*logger)(void*, const char*, int, const char*, const char*, ...);
    void* (*allocate)(size_t, size_t);
    void (*free)(void*);
    void (*step_finished)(void*, int);
    void* env;
} callbacks2;

static void logger2(void* env, const char* instance, int status, const char* category, const char* message, ...) {
    (void)env, (void)instance, (void)category;
    if (status >= 2) {
        fprintf(stderr, "[%d] %s\n", status, message);
    }
}

static void logger3(void* env, int status, const char* category, const char* message) {
    (void)env, (void)category;
    if (status >= 2) {
        fprintf(stderr, "[%d] %s\n", status, message);
    }
}

static void* need(void* lib, const char* name, int* ok) {
    void* f = SYMBOL(lib, name);
    if (f == NULL) {
        fprintf(stderr, "no symbol %s\n", name);
        *ok = 0;
    }
    return f;
}

typedef void* (*inst2_fn)(const char*, int, const char*, const char*, const callbacks2*, int, int);
typedef void* (*inst3_fn)(const char*, const char*, const char*, bool, bool, bool, bool, const uint32_t*, size_t,
                          void*, void (*)(void*, int, const char*, const char*), void*);
typedef void (*free_fn)(void*);
typedef int (*setup2_fn)(void*, int, double, double, int, double);
typedef int (*enter3_fn)(void*, bool, double, double, bool, double);
typedef int (*mode_fn)(void*);
typedef int (*step2_fn)(void*, double, double, int);
typedef int (*step3_fn)(void*, double, double, bool, bool*, bool*, bool*, double*);
typedef int (*get2_fn)(void*, const unsigned*, size_t, double*);
typedef int (*get3_fn)(void*, const uint32_t*, size_t, double*, size_t);
typedef int (*set2_fn)(void*, const unsigned*, size_t, const double*);
typedef int (*set3_fn)(void*, const uint32_t*, size_t, const double*, size_t);
typedef int (*state_fn)(void*, void**);
typedef int (*set_state_fn)(void*, void*);

int main(int argc, char** argv) {
    if (argc < 9) {
        fprintf(stderr, "usage: fmu_host VERSION BINARY RESOURCES TOKEN T_END STEP VR_OUT RUNS [VR=VALUE ...]\n");
        return 2;
    }
    int n_set = argc - 9;
    unsigned set_vr[64];
    double set_value[64];
    if (n_set > 64) {
        fprintf(stderr, "at most 64 VR=VALUE\n");
        return 2;
    }
    for (int k = 0; k < n_set; k++) {
        char* at = NULL;
        set_vr[k] = (unsigned)strtoul(argv[9 + k], &at, 10);
        if (at == NULL || *at != '=') {
            fprintf(stderr, "not VR=VALUE: %s\n", argv[9 + k]);
            return 2;
        }
        set_value[k] = strtod(at + 1, NULL);
    }
    int version = atoi(argv[1]), runs = atoi(argv[8]), ok = 1;
    double t_end = atof(argv[5]), step = atof(argv[6]);
    unsigned vr = (unsigned)atoi(argv[7]);
    void* lib = OPEN(argv[2]);
    if (lib == NULL) {
        fprintf(stderr, "cannot load %s\n", argv[2]);
        return 1;
    }
    const char* prefix = version == 2 ? "fmi2" : "fmi3";
    char name[64];
#define FN(type, what) (snprintf(name, sizeof name, "%s%s", prefix, what), (type)need(lib, name, &ok))
    free_fn free_instance = FN(free_fn, "FreeInstance");
    mode_fn exit_init = FN(mode_fn, "ExitInitializationMode"), terminate = FN(mode_fn, "Terminate");
    inst2_fn inst2 = version == 2 ? FN(inst2_fn, "Instantiate") : NULL;
    setup2_fn setup2 = version == 2 ? FN(setup2_fn, "SetupExperiment") : NULL;
    mode_fn enter2 = version == 2 ? FN(mode_fn, "EnterInitializationMode") : NULL;
    step2_fn step2 = version == 2 ? FN(step2_fn, "DoStep") : NULL;
    get2_fn get2 = version == 2 ? FN(get2_fn, "GetReal") : NULL;
    set2_fn set2 = version == 2 ? FN(set2_fn, "SetReal") : NULL;
    set3_fn set3 = version == 3 ? FN(set3_fn, "SetFloat64") : NULL;
    mode_fn reset = FN(mode_fn, "Reset");
    state_fn get_state = FN(state_fn, version == 2 ? "GetFMUstate" : "GetFMUState");
    set_state_fn set_state = FN(set_state_fn, version == 2 ? "SetFMUstate" : "SetFMUState");
    state_fn free_state = FN(state_fn, version == 2 ? "FreeFMUstate" : "FreeFMUState");
    inst3_fn inst3 = version == 3 ? FN(inst3_fn, "InstantiateCoSimulation") : NULL;
    enter3_fn enter3 = version == 3 ? FN(enter3_fn, "EnterInitializationMode") : NULL;
    step3_fn step3 = version == 3 ? FN(step3_fn, "DoStep") : NULL;
    get3_fn get3 = version == 3 ? FN(get3_fn, "GetFloat64") : NULL;
    if (!ok) {
        return 1;
    }
    callbacks2 cb = {logger2, calloc, free, NULL, NULL};
    for (int run = 0; run < runs && ok; run++) {
        void* c = version == 2 ? inst2("actuator", 1, argv[4], argv[3], &cb, 0, 0)
                               : inst3("actuator", argv[4], argv[3], false, false, false, false, NULL, 0, NULL,
                                       logger3, NULL);
        if (c == NULL) {
            fprintf(stderr, "instantiation failed\n");
            return 1;
        }
        ok &= (version == 2 ? setup2(c, 0, 0.0, 0.0, 1, t_end) == 0 && enter2(c) == 0
                            : enter3(c, false, 0.0, 0.0, true, t_end) == 0);
        for (int k = 0; ok && k < n_set; k++) {
            ok &= (version == 2 ? set2(c, &set_vr[k], 1, &set_value[k]) : set3(c, &set_vr[k], 1, &set_value[k], 1)) == 0;
        }
        ok &= exit_init(c) == 0;
        double t = 0.0, value = 0.0;
        bool event = false, stop = false, early = false;
        double last = 0.0, t_half = 0.0;
        void* state = NULL;
        while (ok && t < t_end - 0.5 * step) {
            if (state == NULL && t >= 0.5 * t_end - 0.5 * step) {
                ok &= get_state(c, &state) == 0;
                t_half = t;
            }
            ok &= (version == 2 ? step2(c, t, step, 1) : step3(c, t, step, true, &event, &stop, &early, &last)) == 0;
            t += step;
            ok &= (version == 2 ? get2(c, &vr, 1, &value) : get3(c, &vr, 1, &value, 1)) == 0;
            printf("%.17g %.17g\n", t, value);
        }
        if (ok && state != NULL) { /* reset, initialise with the starts, restore, run the second half again */
            double again = 0.0, t2 = t_half;
            ok &= reset(c) == 0;
            ok &= (version == 2 ? setup2(c, 0, 0.0, 0.0, 1, t_end) == 0 && enter2(c) == 0
                                : enter3(c, false, 0.0, 0.0, true, t_end) == 0);
            ok &= exit_init(c) == 0;
            ok &= set_state(c, state) == 0;
            while (ok && t2 < t_end - 0.5 * step) {
                ok &= (version == 2 ? step2(c, t2, step, 1) : step3(c, t2, step, true, &event, &stop, &early, &last)) == 0;
                t2 += step;
            }
            ok &= (version == 2 ? get2(c, &vr, 1, &again) : get3(c, &vr, 1, &again, 1)) == 0;
            if (ok && again != value) {
                fprintf(stderr, "the restored run ends at %.17g, the first at %.17g\n", again, value);
                ok = 0;
            }
            ok &= free_state(c, &state) == 0;
        }
        ok &= terminate(c) == 0;
        free_instance(c);
        /* a master's bug: the freed handle again; refused (fmi2Error / fmi3Error), not followed
         * (not under a memory checker, for which it is the use after free it is) */
        if (getenv("FMU_HOST_NO_FREED_CALL") == NULL &&
            ((version == 2 ? step2(c, t, step, 1) : step3(c, t, step, true, &event, &stop, &early, &last)) == 0)) {
            fprintf(stderr, "a step on a freed instance succeeded\n");
            ok = 0;
        }
        if (getenv("FMU_HOST_NO_FREED_CALL") == NULL) {
            free_instance(c);
        }
    }
    CLOSE(lib);
    return ok ? 0 : 1;
}
