/* The FMI-version-independent part of the glue: state machine, checks, logging. */
#define CONFIG_TABLES
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MESSAGE_MAX 1024

static void vlog(ModelInstance* inst, ModelStatus status, const char* category, const char* fmt,
                 va_list ap) {
    char msg[MESSAGE_MAX];
    size_t k;
    if (!inst || !inst->logger) return;
    vsnprintf(msg, sizeof msg, fmt, ap);
    /* the host may treat the message as a printf format */
    for (k = 0; msg[k]; k++)
        if (msg[k] == '%') msg[k] = ' ';
    inst->logger(inst, status, category, msg);
}

void log_error(ModelInstance* inst, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(inst, MODEL_ERROR, "logStatusError", fmt, ap);
    va_end(ap);
}

void log_warning(ModelInstance* inst, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(inst, MODEL_WARNING, "logStatusWarning", fmt, ap);
    va_end(ap);
}

void log_event(ModelInstance* inst, const char* fmt, ...) {
    va_list ap;
    if (!inst || !inst->logging_on) return;
    va_start(ap, fmt);
    vlog(inst, MODEL_OK, "logEvents", fmt, ap);
    va_end(ap);
}

static int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

char* resource_folder(const char* location) {
    const char* p = location;
    char* out;
    size_t n, k = 0;
    if (!location || !*location) return NULL;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (*p != '/') { /* file://host/path: skip the host */
            p = strchr(p, '/');
            if (!p) return NULL;
        }
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    n = strlen(p);
    out = (char*)malloc(n + 1);
    if (!out) return NULL;
    while (*p) {
        if (p[0] == '%' && hexval(p[1]) >= 0 && hexval(p[2]) >= 0) {
            out[k++] = (char)(16 * hexval(p[1]) + hexval(p[2]));
            p += 3;
        } else {
            out[k++] = *p++;
        }
    }
    while (k > 1 && out[k - 1] == '/') k--;
    out[k] = '\0';
    return out;
}

ModelInstance* instance_new(const char* name, const char* resource_dir, ModelLogger logger,
                            void* host_logger, void* host_env, int logging_on) {
    ModelInstance* inst = (ModelInstance*)calloc(1, sizeof(ModelInstance));
    if (!inst) return NULL;
    inst->logger = logger;
    inst->host_logger = host_logger;
    inst->host_env = host_env;
    inst->logging_on = logging_on;
    inst->name = (char*)malloc(strlen(name ? name : "") + 1);
    if (!inst->name) {
        free(inst);
        return NULL;
    }
    strcpy(inst->name, name ? name : "");
    inst->resource_dir = resource_folder(resource_dir);
    memcpy(inst->v, VAR_START, sizeof inst->v);
    inst->mode = MODE_INSTANTIATED;
    if (model_instantiate(inst) != MODEL_OK) {
        instance_free(inst);
        return NULL;
    }
    log_event(inst, "instantiated (resources in %s)",
              inst->resource_dir ? inst->resource_dir : "?");
    return inst;
}

void instance_free(ModelInstance* inst) {
    if (!inst) return;
    model_free(inst);
    free(inst->resource_dir);
    free(inst->name);
    free(inst);
}

static const char* mode_name(ModelMode m) {
    switch (m) {
        case MODE_INSTANTIATED: return "instantiated";
        case MODE_INITIALIZATION: return "initialization mode";
        case MODE_STEP: return "step mode";
        case MODE_TERMINATED: return "terminated";
        default: return "failed (after an error)";
    }
}

static ModelStatus check_parameter(ModelInstance* inst, unsigned int vr, double x) {
    if (!isfinite(x)) {
        log_error(inst, "parameter %s = %g is not finite: rejected", VAR_NAME[vr], x);
        return MODEL_ERROR;
    }
    if (x < VAR_MIN[vr] || x > VAR_MAX[vr]) {
        log_error(inst, "parameter %s = %g is out of its range [%g, %g]: rejected", VAR_NAME[vr],
                  x, VAR_MIN[vr], VAR_MAX[vr]);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus instance_set(ModelInstance* inst, const unsigned int* vr, size_t n,
                         const double* values) {
    size_t i;
    if (!inst) return MODEL_ERROR;
    if (n > 0 && (!vr || !values)) {
        log_error(inst, "set: NULL value references or values");
        return MODEL_ERROR;
    }
    for (i = 0; i < n; i++) {
        unsigned int r = vr[i];
        double x = values[i];
        if (r >= N_VARIABLES) {
            log_error(inst, "set: unknown value reference %u (the FMU has 0..%d)", r,
                      N_VARIABLES - 1);
            return MODEL_ERROR;
        }
        switch (VAR_CAUSALITY[r]) {
            case CAUSALITY_PARAMETER:
                if (inst->mode != MODE_INSTANTIATED && inst->mode != MODE_INITIALIZATION) {
                    log_error(inst, "set: parameter %s is fixed; it can be set before the end "
                              "of initialization only (now: %s)", VAR_NAME[r],
                              mode_name(inst->mode));
                    return MODEL_ERROR;
                }
                if (check_parameter(inst, r, x) != MODEL_OK) return MODEL_ERROR;
                break;
            case CAUSALITY_INPUT:
                if (inst->mode == MODE_TERMINATED || inst->mode == MODE_FAILED) {
                    log_error(inst, "set: input %s cannot be set when %s", VAR_NAME[r],
                              mode_name(inst->mode));
                    return MODEL_ERROR;
                }
                if (!isfinite(x)) {
                    log_error(inst, "set: input %s = %g is not finite: rejected (the previous "
                              "value %g is kept)", VAR_NAME[r], x, inst->v[r]);
                    return MODEL_ERROR;
                }
                break;
            default:
                log_error(inst, "set: %s is %s and cannot be set", VAR_NAME[r],
                          VAR_CAUSALITY[r] == CAUSALITY_OUTPUT ? "an output" : "the time");
                return MODEL_ERROR;
        }
        inst->v[r] = x;
    }
    return MODEL_OK;
}

ModelStatus instance_get(ModelInstance* inst, const unsigned int* vr, size_t n, double* values) {
    size_t i;
    if (!inst) return MODEL_ERROR;
    if (n > 0 && (!vr || !values)) {
        log_error(inst, "get: NULL value references or values");
        return MODEL_ERROR;
    }
    inst->v[VR_TIME] = inst->time;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VARIABLES) {
            log_error(inst, "get: unknown value reference %u (the FMU has 0..%d)", vr[i],
                      N_VARIABLES - 1);
            return MODEL_ERROR;
        }
        values[i] = inst->v[vr[i]];
    }
    return MODEL_OK;
}

ModelStatus instance_enter_initialization(ModelInstance* inst, double start_time) {
    if (!inst) return MODEL_ERROR;
    if (inst->mode != MODE_INSTANTIATED) {
        log_error(inst, "enter initialization mode: the FMU is %s, not instantiated",
                  mode_name(inst->mode));
        return MODEL_ERROR;
    }
    if (!isfinite(start_time)) {
        log_error(inst, "enter initialization mode: start time %g is not finite", start_time);
        return MODEL_ERROR;
    }
    inst->time = start_time;
    inst->mode = MODE_INITIALIZATION;
    return MODEL_OK;
}

ModelStatus instance_exit_initialization(ModelInstance* inst) {
    int r;
    if (!inst) return MODEL_ERROR;
    if (inst->mode != MODE_INITIALIZATION) {
        log_error(inst, "exit initialization mode: the FMU is %s, not in initialization mode",
                  mode_name(inst->mode));
        return MODEL_ERROR;
    }
    for (r = 0; r < N_VARIABLES; r++)
        if (VAR_CAUSALITY[r] == CAUSALITY_PARAMETER && check_parameter(inst, r, inst->v[r]))
            return MODEL_ERROR;
    if (model_initialize(inst) != MODEL_OK) {
        inst->mode = MODE_FAILED;
        return MODEL_ERROR;
    }
    inst->mode = MODE_STEP;
    log_event(inst, "initialized at t = %g", inst->time);
    return MODEL_OK;
}

ModelStatus instance_do_step(ModelInstance* inst, double t, double h) {
    double tol;
    if (!inst) return MODEL_ERROR;
    if (inst->mode != MODE_STEP) {
        log_error(inst, "doStep: the FMU is %s; doStep needs a finished initialization (enter "
                  "and exit initialization mode first)", mode_name(inst->mode));
        return MODEL_ERROR;
    }
    if (!isfinite(t) || !isfinite(h) || h <= 0.0) {
        log_error(inst, "doStep: bad communication point %g or step size %g (must be > 0)", t, h);
        return MODEL_ERROR;
    }
    tol = 1e-9 * fmax(1.0, fabs(t));
    if (fabs(t - inst->time) > tol) {
        log_error(inst, "doStep: communication point %.17g is not the FMU's time %.17g", t,
                  inst->time);
        return MODEL_ERROR;
    }
    if (model_check_step(inst, h) != MODEL_OK) return MODEL_ERROR;
    if (model_do_step(inst, h) != MODEL_OK) {
        inst->mode = MODE_FAILED;
        return MODEL_ERROR;
    }
    inst->time = t + h;
    return MODEL_OK;
}

ModelStatus instance_terminate(ModelInstance* inst) {
    if (!inst) return MODEL_ERROR;
    if (inst->mode != MODE_STEP && inst->mode != MODE_FAILED) {
        log_error(inst, "terminate: the FMU is %s", mode_name(inst->mode));
        return MODEL_ERROR;
    }
    inst->mode = MODE_TERMINATED;
    return MODEL_OK;
}

ModelStatus instance_reset(ModelInstance* inst) {
    if (!inst) return MODEL_ERROR;
    memcpy(inst->v, VAR_START, sizeof inst->v);
    inst->time = 0.0;
    if (model_reset(inst) != MODEL_OK) {
        inst->mode = MODE_FAILED;
        return MODEL_ERROR;
    }
    inst->mode = MODE_INSTANTIATED;
    return MODEL_OK;
}

ModelStatus instance_unsupported(ModelInstance* inst, const char* function) {
    log_error(inst, "%s is not supported by this FMU", function);
    return MODEL_ERROR;
}

ModelStatus instance_no_values(ModelInstance* inst, const char* function, size_t n) {
    if (n == 0) return MODEL_OK;
    log_error(inst, "%s: the FMU has Float64 variables only", function);
    return MODEL_ERROR;
}
