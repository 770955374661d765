/* The FMI 3.0 co-simulation interface of a standalone FMU over fmu_model.c. The FMI 3.0 types
 * are declared here as the standard fixes them (fmi3PlatformTypes.h, fmi3FunctionTypes.h), so
 * that the sources compile alone. Arrays, clocks, event mode and intermediate updates are not
 * used: per-chamber quantities are scalars, as in FMI 2.0. */
#include <stdbool.h>
#include <stdio.h>

#include "fmi_common.h"

typedef void* fmi3Instance;
typedef void* fmi3InstanceEnvironment;
typedef void* fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char* fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte* fmi3Binary;
typedef bool fmi3Clock;

typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum { fmi3Independent, fmi3Constant, fmi3Fixed, fmi3Tunable, fmi3Discrete, fmi3Dependent } fmi3DependencyKind;
typedef enum { fmi3IntervalNotYetKnown, fmi3IntervalUnchanged, fmi3IntervalChanged } fmi3IntervalQualifier;

typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean*, fmi3Float64*);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);

typedef struct {
    uint32_t magic;
    fmu_model* model;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
} wrapper;

static void wrapper_log(void* env, const char* instance, int status, const char* category, const char* message) {
    const wrapper* w = env;
    (void)instance;
    if (w != NULL && w->logger != NULL) {
        w->logger(w->env, (fmi3Status)status, category, message);
    }
}

static fmu_model* model_of(fmi3Instance c) {
    wrapper* w = c;
    return w != NULL && w->magic == WRAPPER_MAGIC && fmu_valid(w->model) ? w->model : NULL;
}

#define MODEL(c)                \
    fmu_model* f = model_of(c); \
    if (f == NULL) {            \
        return fmi3Error;       \
    }

#define REFUSE(c, call, why)                          \
    do {                                              \
        MODEL(c);                                     \
        return (fmi3Status)fmu_refuse(f, call, why);  \
    } while (0)

static const char* NO_SUCH = "this FMU has variables of the types Float64 and Boolean only";

FMI_EXPORT const char* fmi3GetVersion(void) {
    return "3.0";
}

FMI_EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                                          const fmi3String categories[]) {
    MODEL(c);
    (void)nCategories, (void)categories;
    fmu_set_logging(f, loggingOn);
    return fmi3OK;
}

FMI_EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                     fmi3String resourcePath, fmi3Boolean visible,
                                                     fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                                     fmi3LogMessageCallback logMessage) {
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage != NULL) {
        logMessage(env, fmi3Error, "logStatusError", "this FMU is for co-simulation only (its solver is inside it)");
    }
    (void)instanceName;
    return NULL;
}

FMI_EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    wrapper* w = calloc(1, sizeof *w);
    if (w == NULL) {
        return NULL;
    }
    w->logger = logMessage;
    w->env = instanceEnvironment;
    if (eventModeUsed || nRequiredIntermediateVariables) {
        wrapper_log(w, instanceName, FMU_ERROR, "logStatusError",
                    "cannot instantiate: this FMU has no event mode and no intermediate variables");
        free(w);
        return NULL;
    }
    char* resources = fmi_resource_path(resourcePath);
    if (resources == NULL) {
        wrapper_log(w, instanceName, FMU_ERROR, "logStatusError", "cannot instantiate: no resource path given");
        free(w);
        return NULL;
    }
    w->model = fmu_new(resources, instanceName, instantiationToken, 3, wrapper_log, w, loggingOn);
    free(resources);
    if (w->model == NULL) {
        free(w);
        return NULL;
    }
    w->magic = WRAPPER_MAGIC;
    return w;
}

FMI_EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU is for co-simulation only");
    }
    return NULL;
}

FMI_EXPORT void fmi3FreeInstance(fmi3Instance c) {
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

FMI_EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                                  fmi3Float64 tolerance, fmi3Float64 startTime,
                                                  fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    MODEL(c);
    int status = fmu_setup(f, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
    if (status >= FMU_ERROR) {
        return (fmi3Status)status;
    }
    int entered = fmu_enter_initialization(f);
    return (fmi3Status)(entered > status ? entered : status);
}

FMI_EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    MODEL(c);
    return (fmi3Status)fmu_exit_initialization(f);
}

FMI_EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    REFUSE(c, "fmi3EnterEventMode", "this FMU has no event mode");
}

FMI_EXPORT fmi3Status fmi3Terminate(fmi3Instance c) {
    MODEL(c);
    return (fmi3Status)fmu_terminate(f);
}

FMI_EXPORT fmi3Status fmi3Reset(fmi3Instance c) {
    MODEL(c);
    return (fmi3Status)fmu_reset(f);
}

/* Float64 and Boolean; scalars only (nValues == nvr) */
FMI_EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     fmi3Float64 values[], size_t nValues) {
    MODEL(c);
    if (nValues != nvr) {
        return (fmi3Status)fmu_refuse(f, "fmi3GetFloat64", "this FMU has no arrays: nValues must equal nvr");
    }
    return (fmi3Status)fmu_get_real(f, vr, nvr, values);
}

FMI_EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const fmi3Float64 values[], size_t nValues) {
    MODEL(c);
    if (nValues != nvr) {
        return (fmi3Status)fmu_refuse(f, "fmi3SetFloat64", "this FMU has no arrays: nValues must equal nvr");
    }
    return (fmi3Status)fmu_set_real(f, vr, nvr, values);
}

FMI_EXPORT fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     fmi3Boolean values[], size_t nValues) {
    MODEL(c);
    if (nValues != nvr || (nvr && (vr == NULL || values == NULL))) {
        return (fmi3Status)fmu_refuse(f, "fmi3GetBoolean", "this FMU has no arrays: nValues must equal nvr");
    }
    int status = FMU_OK;
    for (size_t i = 0; i < nvr; i++) {
        int v = 0;
        int s = fmu_get_boolean(f, &vr[i], 1, &v);
        values[i] = v != 0;
        status = s > status ? s : status;
    }
    return (fmi3Status)status;
}

FMI_EXPORT fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const fmi3Boolean values[], size_t nValues) {
    MODEL(c);
    if (nValues != nvr || (nvr && (vr == NULL || values == NULL))) {
        return (fmi3Status)fmu_refuse(f, "fmi3SetBoolean", "this FMU has no arrays: nValues must equal nvr");
    }
    int status = FMU_OK;
    for (size_t i = 0; i < nvr; i++) {
        int v = values[i] ? 1 : 0;
        int s = fmu_set_boolean(f, &vr[i], 1, &v);
        status = s > status ? s : status;
    }
    return (fmi3Status)status;
}

#define NO_VARIABLES(name, type, qualifier)                                                               \
    FMI_EXPORT fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, qualifier type values[], \
                               size_t nValues) {                                                          \
        (void)vr, (void)values, (void)nValues;                                                            \
        MODEL(c);                                                                                         \
        return nvr == 0 ? fmi3OK : (fmi3Status)fmu_refuse(f, #name, NO_SUCH);                             \
    }

NO_VARIABLES(fmi3GetFloat32, fmi3Float32, )
NO_VARIABLES(fmi3GetInt8, fmi3Int8, )
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, )
NO_VARIABLES(fmi3GetInt16, fmi3Int16, )
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, )
NO_VARIABLES(fmi3GetInt32, fmi3Int32, )
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, )
NO_VARIABLES(fmi3GetInt64, fmi3Int64, )
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64, )
NO_VARIABLES(fmi3GetString, fmi3String, )
NO_VARIABLES(fmi3SetFloat32, fmi3Float32, const)
NO_VARIABLES(fmi3SetInt8, fmi3Int8, const)
NO_VARIABLES(fmi3SetUInt8, fmi3UInt8, const)
NO_VARIABLES(fmi3SetInt16, fmi3Int16, const)
NO_VARIABLES(fmi3SetUInt16, fmi3UInt16, const)
NO_VARIABLES(fmi3SetInt32, fmi3Int32, const)
NO_VARIABLES(fmi3SetUInt32, fmi3UInt32, const)
NO_VARIABLES(fmi3SetInt64, fmi3Int64, const)
NO_VARIABLES(fmi3SetUInt64, fmi3UInt64, const)
NO_VARIABLES(fmi3SetString, fmi3String, const)

FMI_EXPORT fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                                    fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    MODEL(c);
    return nvr == 0 ? fmi3OK : (fmi3Status)fmu_refuse(f, "fmi3GetBinary", NO_SUCH);
}

FMI_EXPORT fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    MODEL(c);
    return nvr == 0 ? fmi3OK : (fmi3Status)fmu_refuse(f, "fmi3SetBinary", NO_SUCH);
}

FMI_EXPORT fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr, (void)values;
    MODEL(c);
    return nvr == 0 ? fmi3OK : (fmi3Status)fmu_refuse(f, "fmi3GetClock", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3Clock values[]) {
    (void)vr, (void)values;
    MODEL(c);
    return nvr == 0 ? fmi3OK : (fmi3Status)fmu_refuse(f, "fmi3SetClock", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t* n) {
    (void)vr, (void)n;
    REFUSE(c, "fmi3GetNumberOfVariableDependencies", "not provided (the model description lists them)");
}

FMI_EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                                  size_t elementIndicesOfDependent[],
                                                  fmi3ValueReference independents[],
                                                  size_t elementIndicesOfIndependents[],
                                                  fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    REFUSE(c, "fmi3GetVariableDependencies", "not provided (the model description lists them)");
}

FMI_EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* state) {
    MODEL(c);
    return (fmi3Status)fmu_get_state(f, state);
}

FMI_EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    MODEL(c);
    return (fmi3Status)fmu_set_state(f, state);
}

FMI_EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState* state) {
    MODEL(c);
    return (fmi3Status)fmu_free_state(f, state);
}

FMI_EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t* size) {
    MODEL(c);
    return (fmi3Status)fmu_serialized_size(f, state, size);
}

FMI_EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte serialized[],
                                            size_t size) {
    MODEL(c);
    return (fmi3Status)fmu_serialize(f, state, serialized, size);
}

FMI_EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serialized[], size_t size,
                                              fmi3FMUState* state) {
    MODEL(c);
    return (fmi3Status)fmu_deserialize(f, serialized, size, state);
}

FMI_EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                                   size_t nUnknowns, const fmi3ValueReference knowns[],
                                                   size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                                   fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    REFUSE(c, "fmi3GetDirectionalDerivative", "not provided (providesDirectionalDerivatives is false)");
}

FMI_EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                               size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                               const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                               size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    REFUSE(c, "fmi3GetAdjointDerivative", "not provided (providesAdjointDerivatives is false)");
}

FMI_EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    REFUSE(c, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

FMI_EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    REFUSE(c, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

FMI_EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                             fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    REFUSE(c, "fmi3GetIntervalDecimal", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                              fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                              fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    REFUSE(c, "fmi3GetIntervalFraction", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                          fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    REFUSE(c, "fmi3GetShiftDecimal", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                           fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    REFUSE(c, "fmi3GetShiftFraction", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                             const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    REFUSE(c, "fmi3SetIntervalDecimal", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                              const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    REFUSE(c, "fmi3SetIntervalFraction", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                          const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    REFUSE(c, "fmi3SetShiftDecimal", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                           const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    REFUSE(c, "fmi3SetShiftFraction", "this FMU has no clocks");
}

FMI_EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    REFUSE(c, "fmi3EvaluateDiscreteStates", "this FMU has no event mode");
}

FMI_EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean* discreteStatesNeedUpdate,
                                               fmi3Boolean* terminateSimulation,
                                               fmi3Boolean* nominalsOfContinuousStatesChanged,
                                               fmi3Boolean* valuesOfContinuousStatesChanged,
                                               fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    REFUSE(c, "fmi3UpdateDiscreteStates", "this FMU has no event mode");
}

FMI_EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    REFUSE(c, "fmi3EnterContinuousTimeMode", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                  fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    REFUSE(c, "fmi3CompletedIntegratorStep", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    (void)time;
    REFUSE(c, "fmi3SetTime", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    (void)x, (void)nx;
    REFUSE(c, "fmi3SetContinuousStates", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nx) {
    (void)derivatives, (void)nx;
    REFUSE(c, "fmi3GetContinuousStateDerivatives", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t ni) {
    (void)eventIndicators, (void)ni;
    REFUSE(c, "fmi3GetEventIndicators", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    (void)x, (void)nx;
    REFUSE(c, "fmi3GetContinuousStates", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nx) {
    (void)nominals, (void)nx;
    REFUSE(c, "fmi3GetNominalsOfContinuousStates", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t* n) {
    (void)n;
    REFUSE(c, "fmi3GetNumberOfEventIndicators", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t* n) {
    (void)n;
    REFUSE(c, "fmi3GetNumberOfContinuousStates", "co-simulation only");
}

FMI_EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    MODEL(c);
    (void)f;
    return fmi3OK; /* stepping starts when initialisation is left */
}

FMI_EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                               const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    REFUSE(c, "fmi3GetOutputDerivatives", "not provided (maxOutputDerivativeOrder is 0)");
}

FMI_EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                                 fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                 fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation,
                                 fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime) {
    MODEL(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    int status = fmu_do_step(f, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded != NULL) {
        *eventHandlingNeeded = false;
    }
    if (terminateSimulation != NULL) {
        *terminateSimulation = false;
    }
    if (earlyReturn != NULL) {
        *earlyReturn = false;
    }
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = fmu_time(f);
    }
    return (fmi3Status)status;
}

FMI_EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                                 fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    REFUSE(c, "fmi3ActivateModelPartition", "co-simulation only");
}
