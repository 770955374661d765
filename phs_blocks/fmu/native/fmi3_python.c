/* FMI 3.0 co-simulation binary that runs a Python slave (phs_blocks' own wrapper).
 *
 * The FMI 3.0 counterpart of fmi2_python.c, replacing pythonfmu3's binary (which, like
 * pythonfmu's, finalises Python when its library is unloaded). Python is embedded as described
 * in python_embed.h; every call goes to resources/phs_fmi_bridge.py. Co-simulation only: the
 * functions of model exchange, scheduled execution, clocks, event mode and the variable types
 * the slaves do not have (Float32, Int8-UInt32, Binary) answer fmi3Error with a message.
 */
#include "python_embed.h"

#include <stdbool.h>

/* ---- FMI 3.0 types (fmi3PlatformTypes.h, fmi3FunctionTypes.h) ----------------------------- */
typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef double fmi3Float64;
typedef int32_t fmi3Int32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char *fmi3String;
typedef uint8_t fmi3Byte;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean *, fmi3Float64 *);

static void log_fmi3(Instance *c, int status, const char *category, const char *message) {
    ((fmi3LogMessageCallback)c->logger)(c->env, (fmi3Status)status, category, message);
}

/* A function this FMU does not provide: logged, fmi3Error. Only the instance argument is read
 * (the caller passes the others; the C calling convention leaves them unread). */
#define UNSUPPORTED(name)                                                                          \
    EXPORT fmi3Status name(fmi3Instance instance) {                                                \
        Instance *c = instance;                                                                    \
        if (c) emit(c, fmi3Error, "logStatusError", #name " is not supported by this FMU (co-simulation only)"); \
        return fmi3Error;                                                                          \
    }

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                      const fmi3String categories[]) {
    Instance *c = instance;
    (void)nCategories;
    (void)categories;
    if (!c) return fmi3Error;
    c->logging_on = loggingOn;
    return fmi3OK;
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU has no event mode");
        return NULL;
    }
    char resources[4096];
    uri_to_path(resourcePath, resources, sizeof resources); /* FMI 3.0 gives a path; a URI works too */
    return new_instance(instanceName, resources, instantiationToken, visible, loggingOn, logMessage ? log_fmi3 : NULL,
                        (void *)logMessage, instanceEnvironment);
}

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                 fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment instanceEnvironment,
                                                 fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU is for co-simulation only");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage, void *clockUpdate,
                                                      void *lockPreemption, void *unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU is for co-simulation only");
    return NULL;
}

EXPORT void fmi3FreeInstance(fmi3Instance instance) { free_instance(instance); }

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                              fmi3Float64 startTime, fmi3Boolean stopTimeDefined,
                                              fmi3Float64 stopTime) {
    return (fmi3Status)call(c, "enter_initialization_mode3", "(iddid)", (int)toleranceDefined, tolerance, startTime,
                            (int)stopTimeDefined, stopTime);
}
EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return (fmi3Status)call(c, "exit_initialization_mode", "()");
}
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance c) { return c ? fmi3OK : fmi3Error; }
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { return (fmi3Status)call(c, "terminate", "()"); }
EXPORT fmi3Status fmi3Reset(fmi3Instance c) { return (fmi3Status)call(c, "reset", "()"); }

EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                             fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi3Status)call(c, "do_step3", "(ddKKKK)", currentCommunicationPoint, communicationStepSize,
                            PTR(eventHandlingNeeded), PTR(terminateSimulation), PTR(earlyReturn),
                            PTR(lastSuccessfulTime));
}

#define GETTER(name, type, method)                                                                 \
    EXPORT fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, type values[], \
                           size_t nValues) {                                                       \
        return (fmi3Status)call(c, method, "(KnKn)", PTR(vr), (Py_ssize_t)nvr, PTR(values), (Py_ssize_t)nValues); \
    }
#define SETTER(name, type, method)                                                                 \
    EXPORT fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const type values[], \
                           size_t nValues) {                                                       \
        return (fmi3Status)call(c, method, "(KnKn)", PTR(vr), (Py_ssize_t)nvr, PTR(values), (Py_ssize_t)nValues); \
    }
GETTER(fmi3GetFloat64, fmi3Float64, "get_float64")
SETTER(fmi3SetFloat64, fmi3Float64, "set_float64")
GETTER(fmi3GetInt32, fmi3Int32, "get_int32")
SETTER(fmi3SetInt32, fmi3Int32, "set_int32")
GETTER(fmi3GetInt64, fmi3Int64, "get_int64")
SETTER(fmi3SetInt64, fmi3Int64, "set_int64")
GETTER(fmi3GetBoolean, fmi3Boolean, "get_boolean3")
SETTER(fmi3SetBoolean, fmi3Boolean, "set_boolean3")
GETTER(fmi3GetString, fmi3String, "get_string3")
SETTER(fmi3SetString, fmi3String, "set_string3")

EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    return (fmi3Status)call(c, "get_state", "(K)", PTR(state));
}
EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    return (fmi3Status)call(c, "set_state", "(K)", PTR(state));
}
EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    return (fmi3Status)call(c, "free_state", "(K)", PTR(state));
}
EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    return (fmi3Status)call(c, "serialized_size", "(KK)", PTR(state), PTR(size));
}
EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte serializedState[],
                                        size_t size) {
    return (fmi3Status)call(c, "serialize", "(KKn)", PTR(state), PTR(serializedState), (Py_ssize_t)size);
}
EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                          fmi3FMUState *state) {
    return (fmi3Status)call(c, "deserialize", "(KnK)", PTR(serializedState), (Py_ssize_t)size, PTR(state));
}

EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr;
    if (!c || !n) return fmi3Error;
    *n = 0; /* outputs are computed from the state: no direct feedthrough (modelDescription.xml says so too) */
    return fmi3OK;
}

UNSUPPORTED(fmi3EnterEventMode)
UNSUPPORTED(fmi3GetFloat32)
UNSUPPORTED(fmi3SetFloat32)
UNSUPPORTED(fmi3GetInt8)
UNSUPPORTED(fmi3SetInt8)
UNSUPPORTED(fmi3GetUInt8)
UNSUPPORTED(fmi3SetUInt8)
UNSUPPORTED(fmi3GetInt16)
UNSUPPORTED(fmi3SetInt16)
UNSUPPORTED(fmi3GetUInt16)
UNSUPPORTED(fmi3SetUInt16)
UNSUPPORTED(fmi3GetUInt32)
UNSUPPORTED(fmi3SetUInt32)
UNSUPPORTED(fmi3GetUInt64)
UNSUPPORTED(fmi3SetUInt64)
UNSUPPORTED(fmi3GetBinary)
UNSUPPORTED(fmi3SetBinary)
UNSUPPORTED(fmi3GetClock)
UNSUPPORTED(fmi3SetClock)
UNSUPPORTED(fmi3GetVariableDependencies)
UNSUPPORTED(fmi3GetDirectionalDerivative)
UNSUPPORTED(fmi3GetAdjointDerivative)
UNSUPPORTED(fmi3EnterConfigurationMode)
UNSUPPORTED(fmi3ExitConfigurationMode)
UNSUPPORTED(fmi3GetIntervalDecimal)
UNSUPPORTED(fmi3GetIntervalFraction)
UNSUPPORTED(fmi3GetShiftDecimal)
UNSUPPORTED(fmi3GetShiftFraction)
UNSUPPORTED(fmi3SetIntervalDecimal)
UNSUPPORTED(fmi3SetIntervalFraction)
UNSUPPORTED(fmi3SetShiftDecimal)
UNSUPPORTED(fmi3SetShiftFraction)
UNSUPPORTED(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3UpdateDiscreteStates)
UNSUPPORTED(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3CompletedIntegratorStep)
UNSUPPORTED(fmi3SetTime)
UNSUPPORTED(fmi3SetContinuousStates)
UNSUPPORTED(fmi3GetContinuousStateDerivatives)
UNSUPPORTED(fmi3GetEventIndicators)
UNSUPPORTED(fmi3GetContinuousStates)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates)
UNSUPPORTED(fmi3GetNumberOfEventIndicators)
UNSUPPORTED(fmi3GetNumberOfContinuousStates)
UNSUPPORTED(fmi3GetOutputDerivatives)
UNSUPPORTED(fmi3ActivateModelPartition)
