/* A minimal FMI 3.0 co-simulation host in C: the FMI 3.0 twin of fmu_host.c.
 *
 *   fmu_host3 BINARY.so RESOURCES_PATH TOKEN VR_INPUT VR_OUTPUT VALUE T_ON T_END STEP [RUNS]
 *
 * loads the FMU's binary, instantiates it RUNS times one after the other (default 1), sets
 * input VR_INPUT to VALUE from T_ON on, steps to T_END and prints "run time output" after every
 * step; then it unloads the binary and returns from main, as an ordinary host does.
 */
#include <dlfcn.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi3Instance;
typedef int fmi3Status;
typedef uint32_t fmi3ValueReference;
typedef void (*Logger)(void *, fmi3Status, const char *, const char *);
typedef fmi3Instance (*Instantiate)(const char *, const char *, const char *, bool, bool, bool, bool,
                                    const fmi3ValueReference *, size_t, void *, Logger, void *);
typedef fmi3Status (*EnterInit)(fmi3Instance, bool, double, double, bool, double);
typedef fmi3Status (*Call)(fmi3Instance);
typedef fmi3Status (*Access)(fmi3Instance, const fmi3ValueReference *, size_t, double *, size_t);
typedef fmi3Status (*DoStep)(fmi3Instance, double, double, bool, bool *, bool *, bool *, double *);
typedef void (*FreeInstance)(fmi3Instance);

static void logger(void *env, fmi3Status status, const char *category, const char *message) {
    (void)env;
    fprintf(stderr, "[status %d %s] %s\n", status, category, message);
}

#define LOAD(type, name)                                                                           \
    type name = (type)dlsym(lib, #name);                                                           \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

int main(int argc, char **argv) {
    if (argc != 10 && argc != 11) {
        fprintf(stderr, "usage: fmu_host3 BINARY RESOURCES_PATH TOKEN VR_INPUT VR_OUTPUT VALUE T_ON T_END STEP [RUNS]\n");
        return 2;
    }
    int runs = argc == 11 ? atoi(argv[10]) : 1;
    setvbuf(stdout, NULL, _IOLBF, 0);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(Instantiate, fmi3InstantiateCoSimulation)
    LOAD(EnterInit, fmi3EnterInitializationMode)
    LOAD(Call, fmi3ExitInitializationMode)
    LOAD(Access, fmi3SetFloat64)
    LOAD(Access, fmi3GetFloat64)
    LOAD(DoStep, fmi3DoStep)
    LOAD(Call, fmi3Terminate)
    LOAD(FreeInstance, fmi3FreeInstance)
    fmi3ValueReference input = (fmi3ValueReference)atoi(argv[4]), output = (fmi3ValueReference)atoi(argv[5]);
    double value = atof(argv[6]), t_on = atof(argv[7]), t_end = atof(argv[8]), step = atof(argv[9]);
    long n = (long)(t_end / step + 0.5);
    for (int run = 0; run < runs; run++) {
        fmi3Instance c = fmi3InstantiateCoSimulation("c_host3", argv[3], argv[2], false, false, false, false, NULL, 0,
                                                     NULL, logger, NULL);
        if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); return 1; }
        if (fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0) || fmi3ExitInitializationMode(c)) {
            fprintf(stderr, "initialisation failed\n");
            return 1;
        }
        for (long k = 0; k < n; k++) {
            double t = k * step, u = t >= t_on - 1e-12 ? value : 0.0, y = 0.0, last = 0.0;
            bool event = false, terminate = false, early = false;
            if (fmi3SetFloat64(c, &input, 1, &u, 1)) { fprintf(stderr, "fmi3SetFloat64 failed\n"); return 1; }
            fmi3Status status = fmi3DoStep(c, t, step, true, &event, &terminate, &early, &last);
            if (status != 0) { fprintf(stderr, "fmi3DoStep returned %d at t = %g\n", status, t); return 1; }
            fmi3GetFloat64(c, &output, 1, &y, 1);
            printf("%d %.17g %.17g\n", run, t + step, y);
        }
        fmi3Terminate(c);
        fmi3FreeInstance(c);
    }
    fflush(stdout);
    dlclose(lib);
    return 0;
}
