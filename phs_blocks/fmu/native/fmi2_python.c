/* FMI 2.0 co-simulation binary that runs a Python slave (phs_blocks' own wrapper).
 *
 * Built by `phs-blocks fmu build` when a C compiler is present; it replaces pythonfmu's binary,
 * whose library finalises the embedded interpreter when it is unloaded (with numpy/scipy
 * imported that crashes the host at exit or at the next instantiation). Here:
 *
 * - the interpreter is never finalised: a Python this library started lives until the process
 *   ends, and a Python that was already running (a Python host) is only borrowed;
 * - no Python object points into this library (no callbacks, no C functions given to Python),
 *   so a host may unload it at any time;
 * - the Python C API is resolved at run time (dlsym), from the process (Python hosts, or a
 *   preloaded libpython) or else from a libpython this library opens itself: the binary needs
 *   no Python headers to build, uses only the stable ABI and needs no LD_PRELOAD;
 * - every call goes to resources/phs_fmi_bridge.py (stdlib only), which calls the slave
 *   (a pythonfmu Fmi2Slave) and turns every Python exception into a status and a log message:
 *   nothing here is fatal, no instance is freed behind the host's back.
 *
 * Messages with status warning and above always reach the host's logger (an instantiation
 * that fails says why, e.g. which package the host's Python lacks); fmi2OK messages only with
 * logging on.
 */
#include "python_embed.h"

/* ---- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- FMI 2.0 functions --------------------------------------------------------------------- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

static void log_fmi2(Instance *c, int status, const char *category, const char *message) {
    ((fmi2CallbackLogger)c->logger)(c->env, c->name, (fmi2Status)status, category, "%s", message);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    char resources[4096];
    if (fmuType != fmi2CoSimulation) {
        if (logger) logger(env, instanceName, fmi2Error, "logStatusError", "%s", "this FMU is for co-simulation only");
        return NULL;
    }
    uri_to_path(fmuResourceLocation, resources, sizeof resources);
    return new_instance(instanceName, resources, fmuGUID, visible, loggingOn, logger ? log_fmi2 : NULL, (void *)logger,
                        env);
}

EXPORT void fmi2FreeInstance(fmi2Component component) { free_instance(component); }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[]) {
    Instance *c = component;
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    c->logging_on = loggingOn != 0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    return (fmi2Status)call(c, "setup_experiment", "(ididd)", toleranceDefined != 0, tolerance, stopTimeDefined != 0, startTime,
                stopTime);
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return (fmi2Status)call(c, "enter_initialization_mode", "()"); }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return (fmi2Status)call(c, "exit_initialization_mode", "()"); }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)call(c, "terminate", "()"); }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)call(c, "reset", "()"); }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return (fmi2Status)call(c, "get_real", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return (fmi2Status)call(c, "get_integer", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return (fmi2Status)call(c, "get_boolean", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return (fmi2Status)call(c, "get_string", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return (fmi2Status)call(c, "set_real", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Integer value[]) {
    return (fmi2Status)call(c, "set_integer", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Boolean value[]) {
    return (fmi2Status)call(c, "set_boolean", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return (fmi2Status)call(c, "set_string", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}

/* An FMU state is a handle (1, 2, ...) into the bridge's table of Python states. */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return (fmi2Status)call(c, "get_state", "(K)", PTR(state));
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    return (fmi2Status)call(c, "set_state", "(K)", PTR(state));
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return (fmi2Status)call(c, "free_state", "(K)", PTR(state));
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    return (fmi2Status)call(c, "serialized_size", "(KK)", PTR(state), PTR(size));
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    return (fmi2Status)call(c, "serialize", "(KKn)", PTR(state), PTR(bytes), (Py_ssize_t)size);
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    return (fmi2Status)call(c, "deserialize", "(KnK)", PTR(bytes), (Py_ssize_t)size, PTR(state));
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                               fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return (fmi2Status)call(c, "unsupported", "(s)", "fmi2GetDirectionalDerivative");
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)call(c, "unsupported", "(s)", "fmi2SetRealInputDerivatives");
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)call(c, "unsupported", "(s)", "fmi2GetRealOutputDerivatives");
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)call(c, "do_step", "(dd)", currentCommunicationPoint, communicationStepSize);
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return (fmi2Status)call(c, "unsupported", "(s)", "fmi2CancelStep"); }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return (fmi2Status)call(c, "unsupported", "(s)", "fmi2GetStatus");
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    return (fmi2Status)call(c, "real_status", "(iK)", (int)s, PTR(value));
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return (fmi2Status)call(c, "unsupported", "(s)", "fmi2GetIntegerStatus");
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    return (fmi2Status)call(c, "boolean_status", "(iK)", (int)s, PTR(value));
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return (fmi2Status)call(c, "unsupported", "(s)", "fmi2GetStringStatus");
}
