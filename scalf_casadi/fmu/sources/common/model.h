/* The interface between the shared FMI glue (fmi2Functions.c, fmi3Functions.c, instance.c)
 * and one model (controller/model.c, plant/model.c), in the shape of the Reference-FMUs.
 *
 * Every variable is a Float64 scalar stored in inst->v[value reference] (config.h, generated
 * from the FMU's variable table, gives the value references and block offsets). The glue checks
 * every call (state machine, value references, causality, finiteness, parameter ranges) and
 * logs why it refuses; the model only implements instantiate / initialize / step / free.
 */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>

#include "config.h"

typedef enum { MODEL_OK = 0, MODEL_WARNING = 1, MODEL_ERROR = 3 } ModelStatus;

typedef enum {
    MODE_INSTANTIATED,     /* after instantiate / reset: parameters may be set */
    MODE_INITIALIZATION,   /* between enter and exit initialization mode */
    MODE_STEP,             /* after exit initialization: doStep allowed */
    MODE_TERMINATED,
    MODE_FAILED            /* a step failed: only get, reset and free are allowed */
} ModelMode;

typedef struct ModelInstance ModelInstance;

/* FMI-version-specific trampoline to the host's logger. */
typedef void (*ModelLogger)(ModelInstance* inst, ModelStatus status, const char* category,
                            const char* message);

struct ModelInstance {
    char* name;
    char* resource_dir;     /* resources folder, no trailing separator (NULL if unknown) */
    ModelMode mode;
    int logging_on;
    double time;
    double v[N_VARIABLES];  /* v[vr]: every variable, blocks contiguous */
    ModelLogger logger;
    void* host_logger;      /* the host's callback (fmi2CallbackLogger / fmi3LogMessageCallback) */
    void* host_env;         /* the host's environment pointer */
    void* model;            /* model.c's data */
};

/* ---- instance.c: shared by the FMI 2 and FMI 3 glue ---- */
ModelInstance* instance_new(const char* name, const char* resource_dir, ModelLogger logger,
                            void* host_logger, void* host_env, int logging_on);
void instance_free(ModelInstance* inst);
ModelStatus instance_set(ModelInstance* inst, const unsigned int* vr, size_t n,
                         const double* values);
ModelStatus instance_get(ModelInstance* inst, const unsigned int* vr, size_t n, double* values);
ModelStatus instance_enter_initialization(ModelInstance* inst, double start_time);
ModelStatus instance_exit_initialization(ModelInstance* inst);
ModelStatus instance_do_step(ModelInstance* inst, double t, double h);
ModelStatus instance_terminate(ModelInstance* inst);
ModelStatus instance_reset(ModelInstance* inst);
ModelStatus instance_unsupported(ModelInstance* inst, const char* function);
ModelStatus instance_no_values(ModelInstance* inst, const char* function, size_t n);

/* Formatted messages through the host's logger. Errors and warnings are always logged;
 * events only when logging is on. */
void log_error(ModelInstance* inst, const char* fmt, ...);
void log_warning(ModelInstance* inst, const char* fmt, ...);
void log_event(ModelInstance* inst, const char* fmt, ...);

/* Resource location (file URI or path) -> malloc'ed folder path without trailing '/'. */
char* resource_folder(const char* location);

/* ---- model.c: one per FMU ---- */

/* Allocate inst->model; the resources are in inst->resource_dir. */
ModelStatus model_instantiate(ModelInstance* inst);
/* Free inst->model. */
void model_free(ModelInstance* inst);
/* At exit initialization: the parameters are set, finite and in range. Fill the outputs. */
ModelStatus model_initialize(ModelInstance* inst);
/* Whether doStep(h) is possible (e.g. h a multiple of the internal step); no side effects. A
 * refused step leaves the instance as it was. */
ModelStatus model_check_step(ModelInstance* inst, double h);
/* Advance from inst->time by h (> 0, checked); the inputs are finite. Fill the outputs.
 * An error here leaves the instance failed. */
ModelStatus model_do_step(ModelInstance* inst, double h);
/* Back to the state after model_instantiate. */
ModelStatus model_reset(ModelInstance* inst);

#endif /* MODEL_H */
