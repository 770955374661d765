/* A minimal FMI 2.0 co-simulation host in C: no Python in the program itself.
 *
 *   fmu_host BINARY.so RESOURCES_URI GUID VR_INPUT VR_OUTPUT VALUE T_ON T_END STEP [RUNS]
 *
 * loads the FMU's binary, instantiates it, sets input VR_INPUT to VALUE from T_ON on, steps to
 * T_END and prints "time output" after every step; with RUNS > 1 it frees the instance and
 * does it again (re-instantiation in one process), printing each run. At the end it unloads
 * the binary and returns from main, as an ordinary host does: a binary that finalises its
 * Python there (pythonfmu's) may crash the process at this point.
 *
 * phs_blocks' FMU binary opens libpython itself (resources/libpython.txt, $PHS_BLOCKS_LIBPYTHON);
 * pythonfmu's needs it preloaded (LD_PRELOAD=/path/to/libpython3.x.so). Either way PYTHONPATH
 * must name the site-packages that hold the FMU's requirements.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef int fmi2Status;

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    (void)category;
    fprintf(stderr, "[%s status %d] ", instance, status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fprintf(stderr, "\n");
}

typedef fmi2Component (*Instantiate)(fmi2String, int, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                     fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*Call)(fmi2Component);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void (*FreeInstance)(fmi2Component);

#define LOAD(type, name)                                                                           \
    type name = (type)dlsym(lib, #name);                                                           \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

int main(int argc, char **argv) {
    if (argc != 10 && argc != 11) {
        fprintf(stderr, "usage: fmu_host BINARY RESOURCES_URI GUID VR_INPUT VR_OUTPUT VALUE T_ON T_END STEP [RUNS]\n");
        return 2;
    }
    int runs = argc == 11 ? atoi(argv[10]) : 1;
    setvbuf(stdout, NULL, _IOLBF, 0);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(Instantiate, fmi2Instantiate)
    LOAD(SetupExperiment, fmi2SetupExperiment)
    LOAD(Call, fmi2EnterInitializationMode)
    LOAD(Call, fmi2ExitInitializationMode)
    LOAD(SetReal, fmi2SetReal)
    LOAD(GetReal, fmi2GetReal)
    LOAD(DoStep, fmi2DoStep)
    LOAD(Call, fmi2Terminate)
    LOAD(FreeInstance, fmi2FreeInstance)

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference input = (fmi2ValueReference)atoi(argv[4]), output = (fmi2ValueReference)atoi(argv[5]);
    double value = atof(argv[6]), t_on = atof(argv[7]), t_end = atof(argv[8]), step = atof(argv[9]);
    long n = (long)(t_end / step + 0.5);
    for (int run = 0; run < runs; run++) {
        fmi2Component c = fmi2Instantiate("c_host", 1 /* fmi2CoSimulation */, argv[3], argv[2], &callbacks, 0, 0);
        if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
        if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(c) ||
            fmi2ExitInitializationMode(c)) { fprintf(stderr, "initialisation failed\n"); return 1; }
        for (long k = 0; k < n; k++) {
            double t = k * step, u = t >= t_on - 1e-12 ? value : 0.0, y = 0.0;
            if (fmi2SetReal(c, &input, 1, &u)) { fprintf(stderr, "fmi2SetReal failed at t = %g\n", t); return 1; }
            fmi2Status status = fmi2DoStep(c, t, step, 1);
            if (status != 0) { fprintf(stderr, "fmi2DoStep returned %d at t = %g\n", status, t); return 1; }
            fmi2GetReal(c, &output, 1, &y);
            printf("%d %.17g %.17g\n", run, t + step, y);
        }
        fmi2Terminate(c);
        fmi2FreeInstance(c);
    }
    fflush(stdout);
    dlclose(lib);
    return 0;
}
