/* The FMI 2.0 co-simulation interface of a standalone FMU over fmu_model.c. The FMI 2.0 types
 * are declared here as the standard fixes them (fmi2TypesPlatform.h, fmi2FunctionTypes.h), so
 * that the sources compile alone. */
#include <stdio.h>

#include "fmi_common.h"

typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void* (*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void*);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    uint32_t magic;
    fmu_model* model;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} wrapper;

/* The logger takes a format: a '%' of the message is written '%%'. */
static void wrapper_log(void* env, const char* instance, int status, const char* category, const char* message) {
    const wrapper* w = env;
    if (w == NULL || w->logger == NULL) {
        return;
    }
    char text[2600];
    size_t k = 0;
    for (const char* p = message; *p && k + 2 < sizeof text; p++) {
        if (*p == '%') {
            text[k++] = '%';
        }
        text[k++] = *p;
    }
    text[k] = '\0';
    w->logger(w->env, instance, (fmi2Status)status, category, text);
}

static fmu_model* model_of(fmi2Component c) {
    wrapper* w = c;
    return w != NULL && w->magic == WRAPPER_MAGIC && fmu_valid(w->model) ? w->model : NULL;
}

#define MODEL(c)                        \
    fmu_model* f = model_of(c);         \
    if (f == NULL) {                    \
        return fmi2Error;               \
    }

FMI_EXPORT const char* fmi2GetTypesPlatform(void) {
    return "default";
}

FMI_EXPORT const char* fmi2GetVersion(void) {
    return "2.0";
}

FMI_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                          const fmi2String categories[]) {
    MODEL(c);
    (void)nCategories;
    (void)categories;
    fmu_set_logging(f, loggingOn);
    return fmi2OK;
}

FMI_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                         fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                                         fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    wrapper* w = calloc(1, sizeof *w);
    if (w == NULL) {
        return NULL;
    }
    if (functions != NULL) {
        w->logger = functions->logger;
        w->env = functions->componentEnvironment;
    }
    if (fmuType != fmi2CoSimulation) {
        wrapper_log(w, instanceName, FMU_ERROR, "logStatusError",
             "this FMU is for co-simulation only (its solver is inside it: see docs/fmu.md, Model Exchange)");
        free(w);
        return NULL;
    }
    char* resources = fmi_resource_path(fmuResourceLocation);
    if (resources == NULL) {
        char text[600];
        snprintf(text, sizeof text, "cannot instantiate: the resource location %.400s is not a local folder",
                 fmuResourceLocation ? fmuResourceLocation : "(none)");
        wrapper_log(w, instanceName, FMU_ERROR, "logStatusError", text);
        free(w);
        return NULL;
    }
    w->model = fmu_new(resources, instanceName, fmuGUID, 2, wrapper_log, w, loggingOn);
    free(resources);
    if (w->model == NULL) {
        free(w);
        return NULL;
    }
    w->magic = WRAPPER_MAGIC;
    return w;
}

FMI_EXPORT void fmi2FreeInstance(fmi2Component c) {
    fmu_model* f = model_of(c);
    if (f == NULL) {
        return;
    }
    wrapper* w = c;
    w->magic = 0;
    fmu_free(f);
    w->model = NULL;
    free(w);
}

FMI_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                          fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    MODEL(c);
    return (fmi2Status)fmu_setup(f, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
}

FMI_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    MODEL(c);
    return (fmi2Status)fmu_enter_initialization(f);
}

FMI_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    MODEL(c);
    return (fmi2Status)fmu_exit_initialization(f);
}

FMI_EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    MODEL(c);
    return (fmi2Status)fmu_terminate(f);
}

FMI_EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    MODEL(c);
    return (fmi2Status)fmu_reset(f);
}

FMI_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    MODEL(c);
    return (fmi2Status)fmu_get_real(f, vr, nvr, value);
}

FMI_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  const fmi2Real value[]) {
    MODEL(c);
    return (fmi2Status)fmu_set_real(f, vr, nvr, value);
}

FMI_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2Boolean value[]) {
    MODEL(c);
    return (fmi2Status)fmu_get_boolean(f, vr, nvr, value);
}

FMI_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2Boolean value[]) {
    MODEL(c);
    return (fmi2Status)fmu_set_boolean(f, vr, nvr, value);
}

FMI_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2Integer value[]) {
    MODEL(c);
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : (fmi2Status)fmu_refuse(f, "fmi2GetInteger", "this FMU has no Integer variables");
}

FMI_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2Integer value[]) {
    MODEL(c);
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : (fmi2Status)fmu_refuse(f, "fmi2SetInteger", "this FMU has no Integer variables");
}

FMI_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                    fmi2String value[]) {
    MODEL(c);
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : (fmi2Status)fmu_refuse(f, "fmi2GetString", "this FMU has no String variables");
}

FMI_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                    const fmi2String value[]) {
    MODEL(c);
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : (fmi2Status)fmu_refuse(f, "fmi2SetString", "this FMU has no String variables");
}

FMI_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state) {
    MODEL(c);
    return (fmi2Status)fmu_get_state(f, state);
}

FMI_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    MODEL(c);
    return (fmi2Status)fmu_set_state(f, state);
}

/* The standard passes a pointer to the handle; fmusim 0.0.39 passes the handle itself: both work. */
FMI_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state) {
    MODEL(c);
    return (fmi2Status)fmu_free_state(f, state);
}

FMI_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size) {
    MODEL(c);
    return (fmi2Status)fmu_serialized_size(f, state, size);
}

FMI_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serialized[],
                                            size_t size) {
    MODEL(c);
    return (fmi2Status)fmu_serialize(f, state, (unsigned char*)serialized, size);
}

FMI_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serialized[], size_t size,
                                              fmi2FMUstate* state) {
    MODEL(c);
    return (fmi2Status)fmu_deserialize(f, (const unsigned char*)serialized, size, state);
}

FMI_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknowns[],
                                                   size_t nUnknown, const fmi2ValueReference knowns[], size_t nKnown,
                                                   const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    MODEL(c);
    (void)unknowns, (void)nUnknown, (void)knowns, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return (fmi2Status)fmu_refuse(f, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative "
                                  "is false)");
}

FMI_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                  const fmi2Integer order[], const fmi2Real value[]) {
    MODEL(c);
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)fmu_refuse(f, "fmi2SetRealInputDerivatives", "this FMU does not interpolate inputs "
                                  "(canInterpolateInputs is false)");
}

FMI_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], fmi2Real value[]) {
    MODEL(c);
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)fmu_refuse(f, "fmi2GetRealOutputDerivatives", "not provided "
                                  "(maxOutputDerivativeOrder is 0)");
}

FMI_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                 fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    MODEL(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_do_step(f, currentCommunicationPoint, communicationStepSize);
}

FMI_EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    MODEL(c);
    return (fmi2Status)fmu_refuse(f, "fmi2CancelStep", "steps are never pending (they return when done)");
}

FMI_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    MODEL(c);
    (void)s, (void)value;
    return (fmi2Status)fmu_refuse(f, "fmi2GetStatus", "steps are never pending");
}

FMI_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    MODEL(c);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = fmu_time(f);
        return fmi2OK;
    }
    fmu_refuse(f, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is provided");
    return fmi2Discard;
}

FMI_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
    MODEL(c);
    (void)s, (void)value;
    fmu_refuse(f, "fmi2GetIntegerStatus", "no such status");
    return fmi2Discard;
}

FMI_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
    MODEL(c);
    if (s == fmi2Terminated && value != NULL) {
        *value = 0;
        return fmi2OK;
    }
    fmu_refuse(f, "fmi2GetBooleanStatus", "only fmi2Terminated is provided");
    return fmi2Discard;
}

FMI_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
    MODEL(c);
    (void)s, (void)value;
    fmu_refuse(f, "fmi2GetStringStatus", "no such status");
    return fmi2Discard;
}
