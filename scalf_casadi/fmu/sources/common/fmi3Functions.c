/* FMI 3.0 co-simulation glue: every function checks its instance and forwards to instance.c.
 * Co-simulation only, without event mode; Float64 scalars only. */
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"

#define INST ((ModelInstance*)instance)
#define CHECK_INSTANCE \
    if (!instance) return fmi3Error

static fmi3Status status3(ModelStatus s) {
    return s == MODEL_OK ? fmi3OK : s == MODEL_WARNING ? fmi3Warning : fmi3Error;
}

static void logger3(ModelInstance* inst, ModelStatus status, const char* category,
                    const char* message) {
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)inst->host_logger;
    if (log) log((fmi3InstanceEnvironment)inst->host_env, status3(status), category, message);
}

FMI3_Export const char* fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    CHECK_INSTANCE;
    INST->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

static void probe_log(const char* name, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                      const char* message) {
    ModelInstance probe;
    memset(&probe, 0, sizeof probe);
    probe.name = (char*)name;
    probe.logger = logger3;
    probe.host_logger = (void*)log;
    probe.host_env = env;
    log_error(&probe, "%s", message);
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    probe_log(instanceName, instanceEnvironment, logMessage,
              "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    const char* name = instanceName ? instanceName : MODEL_NAME;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        probe_log(name, instanceEnvironment, logMessage,
                  "fmi3InstantiateCoSimulation: the instantiation token does not match this "
                  "binary (" INSTANTIATION_TOKEN ")");
        return NULL;
    }
    if (eventModeUsed) {
        probe_log(name, instanceEnvironment, logMessage,
                  "fmi3InstantiateCoSimulation: this FMU has no event mode");
        return NULL;
    }
    return (fmi3Instance)instance_new(name, resourcePath, logger3, (void*)logMessage,
                                      instanceEnvironment, loggingOn ? 1 : 0);
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    probe_log(instanceName, instanceEnvironment, logMessage,
              "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only");
    return NULL;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) { instance_free(INST); }

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance,
                                                   fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined,
                                                   fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    CHECK_INSTANCE;
    return status3(instance_enter_initialization(INST, startTime));
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK_INSTANCE;
    return status3(instance_exit_initialization(INST));
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK_INSTANCE;
    return status3(instance_terminate(INST));
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK_INSTANCE;
    return status3(instance_reset(INST));
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance,
                                      const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[],
                                      size_t nValues) {
    CHECK_INSTANCE;
    if (nValues != nValueReferences) {
        log_error(INST, "fmi3GetFloat64: %zu values for %zu scalar variables", nValues,
                  nValueReferences);
        return fmi3Error;
    }
    return status3(instance_get(INST, valueReferences, nValueReferences, values));
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance,
                                      const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[],
                                      size_t nValues) {
    CHECK_INSTANCE;
    if (nValues != nValueReferences) {
        log_error(INST, "fmi3SetFloat64: %zu values for %zu scalar variables", nValues,
                  nValueReferences);
        return fmi3Error;
    }
    return status3(instance_set(INST, valueReferences, nValueReferences, values));
}

#define NO_VALUES(name, type, qual)                                                         \
    FMI3_Export fmi3Status name(fmi3Instance instance, const fmi3ValueReference vr[],       \
                                size_t nvr, qual type values[], size_t nValues) {          \
        (void)vr;                                                                           \
        (void)values;                                                                       \
        (void)nValues;                                                                      \
        CHECK_INSTANCE;                                                                     \
        return status3(instance_no_values(INST, #name, nvr));                               \
    }

NO_VALUES(fmi3GetFloat32, fmi3Float32, )
NO_VALUES(fmi3GetInt8, fmi3Int8, )
NO_VALUES(fmi3GetUInt8, fmi3UInt8, )
NO_VALUES(fmi3GetInt16, fmi3Int16, )
NO_VALUES(fmi3GetUInt16, fmi3UInt16, )
NO_VALUES(fmi3GetInt32, fmi3Int32, )
NO_VALUES(fmi3GetUInt32, fmi3UInt32, )
NO_VALUES(fmi3GetInt64, fmi3Int64, )
NO_VALUES(fmi3GetUInt64, fmi3UInt64, )
NO_VALUES(fmi3GetBoolean, fmi3Boolean, )
NO_VALUES(fmi3GetString, fmi3String, )
NO_VALUES(fmi3SetFloat32, fmi3Float32, const)
NO_VALUES(fmi3SetInt8, fmi3Int8, const)
NO_VALUES(fmi3SetUInt8, fmi3UInt8, const)
NO_VALUES(fmi3SetInt16, fmi3Int16, const)
NO_VALUES(fmi3SetUInt16, fmi3UInt16, const)
NO_VALUES(fmi3SetInt32, fmi3Int32, const)
NO_VALUES(fmi3SetUInt32, fmi3UInt32, const)
NO_VALUES(fmi3SetInt64, fmi3Int64, const)
NO_VALUES(fmi3SetUInt64, fmi3UInt64, const)
NO_VALUES(fmi3SetBoolean, fmi3Boolean, const)
NO_VALUES(fmi3SetString, fmi3String, const)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, size_t valueSizes[], fmi3Binary values[],
                                     size_t nValues) {
    (void)vr;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    CHECK_INSTANCE;
    return status3(instance_no_values(INST, "fmi3GetBinary", nvr));
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, const size_t valueSizes[],
                                     const fmi3Binary values[], size_t nValues) {
    (void)vr;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    CHECK_INSTANCE;
    return status3(instance_no_values(INST, "fmi3SetBinary", nvr));
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, fmi3Clock values[]) {
    (void)vr;
    (void)values;
    CHECK_INSTANCE;
    return status3(instance_no_values(INST, "fmi3GetClock", nvr));
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Clock values[]) {
    (void)vr;
    (void)values;
    CHECK_INSTANCE;
    return status3(instance_no_values(INST, "fmi3SetClock", nvr));
}

#define UNSUPPORTED(name, ...)                                    \
    FMI3_Export fmi3Status name(fmi3Instance instance, __VA_ARGS__) { \
        CHECK_INSTANCE;                                            \
        return status3(instance_unsupported(INST, #name));         \
    }
#define UNSUPPORTED0(name)                                        \
    FMI3_Export fmi3Status name(fmi3Instance instance) {           \
        CHECK_INSTANCE;                                            \
        return status3(instance_unsupported(INST, #name));         \
    }

UNSUPPORTED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference vr, size_t* n)
UNSUPPORTED(fmi3GetVariableDependencies, fmi3ValueReference dependent, size_t e[],
            fmi3ValueReference independents[], size_t ei[], fmi3DependencyKind kinds[],
            size_t n)
UNSUPPORTED(fmi3GetFMUState, fmi3FMUState* s)
UNSUPPORTED(fmi3SetFMUState, fmi3FMUState s)
UNSUPPORTED(fmi3FreeFMUState, fmi3FMUState* s)
UNSUPPORTED(fmi3SerializedFMUStateSize, fmi3FMUState s, size_t* size)
UNSUPPORTED(fmi3SerializeFMUState, fmi3FMUState s, fmi3Byte b[], size_t size)
UNSUPPORTED(fmi3DeserializeFMUState, const fmi3Byte b[], size_t size, fmi3FMUState* s)
UNSUPPORTED(fmi3GetDirectionalDerivative, const fmi3ValueReference u[], size_t nu,
            const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,
            fmi3Float64 sens[], size_t nsens)
UNSUPPORTED(fmi3GetAdjointDerivative, const fmi3ValueReference u[], size_t nu,
            const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,
            fmi3Float64 sens[], size_t nsens)
UNSUPPORTED0(fmi3EnterConfigurationMode)
UNSUPPORTED0(fmi3ExitConfigurationMode)
UNSUPPORTED(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n,
            fmi3Float64 intervals[], fmi3IntervalQualifier q[])
UNSUPPORTED(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n,
            fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier q[])
UNSUPPORTED(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[])
UNSUPPORTED(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n,
            fmi3UInt64 counters[], fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n,
            const fmi3Float64 intervals[])
UNSUPPORTED(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n,
            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n,
            const fmi3Float64 s[])
UNSUPPORTED(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n,
            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
UNSUPPORTED0(fmi3EvaluateDiscreteStates)
UNSUPPORTED(fmi3UpdateDiscreteStates, fmi3Boolean* a, fmi3Boolean* b, fmi3Boolean* c,
            fmi3Boolean* d, fmi3Boolean* e, fmi3Float64* f)
UNSUPPORTED0(fmi3EnterEventMode)
UNSUPPORTED0(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3CompletedIntegratorStep, fmi3Boolean a, fmi3Boolean* b, fmi3Boolean* c)
UNSUPPORTED(fmi3SetTime, fmi3Float64 t)
UNSUPPORTED(fmi3SetContinuousStates, const fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetContinuousStateDerivatives, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetEventIndicators, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetContinuousStates, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetOutputDerivatives, const fmi3ValueReference vr[], size_t n,
            const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
UNSUPPORTED(fmi3ActivateModelPartition, fmi3ValueReference clock, fmi3Float64 t)

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* n) {
    CHECK_INSTANCE;
    if (n) *n = 0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* n) {
    CHECK_INSTANCE;
    if (n) *n = 0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK_INSTANCE;
    if (INST->mode == MODE_STEP) return fmi3OK;
    log_error(INST, "fmi3EnterStepMode: this FMU has no event mode; it is in step mode after "
              "fmi3ExitInitializationMode");
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean* eventHandlingNeeded,
                                  fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
                                  fmi3Float64* lastSuccessfulTime) {
    ModelStatus s;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK_INSTANCE;
    s = instance_do_step(INST, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = INST->time;
    return status3(s);
}
