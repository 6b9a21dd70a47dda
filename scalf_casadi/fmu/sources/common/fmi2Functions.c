/* FMI 2.0 co-simulation glue: every function checks its instance and forwards to instance.c. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define INST ((ModelInstance*)c)
#define CHECK_INSTANCE \
    if (!c) return fmi2Error

static fmi2Status status2(ModelStatus s) {
    return s == MODEL_OK ? fmi2OK : s == MODEL_WARNING ? fmi2Warning : fmi2Error;
}

static void logger2(ModelInstance* inst, ModelStatus status, const char* category,
                    const char* message) {
    fmi2CallbackLogger log = (fmi2CallbackLogger)inst->host_logger;
    if (log) log((fmi2ComponentEnvironment)inst->host_env, inst->name, status2(status), category,
                 message);
}

FMI2_Export const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char* fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    CHECK_INSTANCE;
    INST->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions* functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    ModelInstance probe;
    void* host_logger = functions ? (void*)functions->logger : NULL;
    void* host_env = functions ? functions->componentEnvironment : NULL;
    (void)visible;
    /* a stack instance only to log refusals before anything is allocated */
    memset(&probe, 0, sizeof probe);
    probe.name = (char*)(instanceName ? instanceName : MODEL_NAME);
    probe.logger = logger2;
    probe.host_logger = host_logger;
    probe.host_env = host_env;
    if (fmuType != fmi2CoSimulation) {
        log_error(&probe, "fmi2Instantiate: %s supports co-simulation only", MODEL_NAME);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        log_error(&probe, "fmi2Instantiate: GUID %s does not match this binary (%s)",
                  fmuGUID ? fmuGUID : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    return (fmi2Component)instance_new(instanceName ? instanceName : MODEL_NAME,
                                       fmuResourceLocation, logger2, host_logger, host_env,
                                       loggingOn != fmi2False);
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { instance_free(INST); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    CHECK_INSTANCE;
    if (INST->mode != MODE_INSTANTIATED) {
        log_error(INST, "fmi2SetupExperiment: call it before fmi2EnterInitializationMode");
        return fmi2Error;
    }
    INST->time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK_INSTANCE;
    return status2(instance_enter_initialization(INST, INST->time));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK_INSTANCE;
    return status2(instance_exit_initialization(INST));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK_INSTANCE;
    return status2(instance_terminate(INST));
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    CHECK_INSTANCE;
    return status2(instance_reset(INST));
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    CHECK_INSTANCE;
    return status2(instance_get(INST, vr, nvr, value));
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    CHECK_INSTANCE;
    return status2(instance_set(INST, vr, nvr, value));
}

#define NO_VALUES(name, type, qual)                                                          \
    FMI2_Export fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                                qual type value[]) {                                         \
        (void)vr;                                                                            \
        (void)value;                                                                         \
        CHECK_INSTANCE;                                                                      \
        return status2(instance_no_values(INST, #name, nvr));                                \
    }

NO_VALUES(fmi2GetInteger, fmi2Integer, )
NO_VALUES(fmi2GetBoolean, fmi2Boolean, )
NO_VALUES(fmi2GetString, fmi2String, )
NO_VALUES(fmi2SetInteger, fmi2Integer, const)
NO_VALUES(fmi2SetBoolean, fmi2Boolean, const)
NO_VALUES(fmi2SetString, fmi2String, const)

#define UNSUPPORTED(name, ...)                                  \
    FMI2_Export fmi2Status name(fmi2Component c, __VA_ARGS__) {  \
        CHECK_INSTANCE;                                          \
        return status2(instance_unsupported(INST, #name));       \
    }

UNSUPPORTED(fmi2GetFMUstate, fmi2FMUstate* s)
UNSUPPORTED(fmi2SetFMUstate, fmi2FMUstate s)
UNSUPPORTED(fmi2FreeFMUstate, fmi2FMUstate* s)
UNSUPPORTED(fmi2SerializedFMUstateSize, fmi2FMUstate s, size_t* size)
UNSUPPORTED(fmi2SerializeFMUstate, fmi2FMUstate s, fmi2Byte b[], size_t size)
UNSUPPORTED(fmi2DeSerializeFMUstate, const fmi2Byte b[], size_t size, fmi2FMUstate* s)
UNSUPPORTED(fmi2GetDirectionalDerivative, const fmi2ValueReference u[], size_t nu,
            const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[])
UNSUPPORTED(fmi2SetRealInputDerivatives, const fmi2ValueReference vr[], size_t nvr,
            const fmi2Integer order[], const fmi2Real value[])
UNSUPPORTED(fmi2GetRealOutputDerivatives, const fmi2ValueReference vr[], size_t nvr,
            const fmi2Integer order[], fmi2Real value[])
UNSUPPORTED(fmi2GetStatus, const fmi2StatusKind s, fmi2Status* value)
UNSUPPORTED(fmi2GetIntegerStatus, const fmi2StatusKind s, fmi2Integer* value)
UNSUPPORTED(fmi2GetBooleanStatus, const fmi2StatusKind s, fmi2Boolean* value)
UNSUPPORTED(fmi2GetStringStatus, const fmi2StatusKind s, fmi2String* value)

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    CHECK_INSTANCE;
    return status2(instance_unsupported(INST, "fmi2CancelStep"));
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s,
                                         fmi2Real* value) {
    CHECK_INSTANCE;
    if (s == fmi2LastSuccessfulTime && value) {
        *value = INST->time;
        return fmi2OK;
    }
    return status2(instance_unsupported(INST, "fmi2GetRealStatus"));
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK_INSTANCE;
    return status2(instance_do_step(INST, currentCommunicationPoint, communicationStepSize));
}
