/* Controller FMU model: the whole tick of scalf_casadi.control.controller.Controller in C.
 *
 * One tick (dt = controller_params.dt, 1 ms) is scalf_step of the C tick API
 * (scalf_controller.h / scalf_controller.c, copied from scalf_casadi's codegen templates): the
 * rules between the three CasADi-generated functions (controller_code.c, the same code the
 * Python loop runs) live there once. doStep(h) runs h / dt ticks on the held inputs; the
 * parameters are the FMU's, handed to the tick at every doStep.
 */
#define CONTROLLER_TABLES
#include "model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "controller_code.h"
#include "scalf_controller.h"

typedef struct {
    scalf_ctx ctx; /* the tick's whole state and work (fixed size) */
    double ticks, solves, last_status;
} Controller;

/* The generated functions' dense sizes must be those config.h was generated with. */
static int check_dense(ModelInstance* inst, const char* fn, const char* what, casadi_int i,
                       const casadi_int* sp, long expected) {
    /* CasADi's compact form: {nrow, ncol, 1} for dense, else {nrow, ncol, colind..., row...} */
    casadi_int nrow = sp[0], ncol = sp[1], nnz = sp[2] == 1 ? nrow * ncol : sp[2 + ncol];
    if (nrow * ncol != expected || nnz != expected) {
        log_error(inst, "%s %s %lld has %lld x %lld (%lld nonzeros), config.h expects %ld "
                  "dense: sources out of sync", fn, what, (long long)i, (long long)nrow,
                  (long long)ncol, (long long)nnz, expected);
        return 1;
    }
    return 0;
}

static int check_sizes(ModelInstance* inst) {
    static const long sense_in[] = {N_MEMORY, N_SENSORS, N_COMMAND, N_CONTROLLER_PARAMS};
    static const long sense_out[] = {N_MEMORY, N_MPC_INPUT, 1, N_AUX, N_ESTIMATE};
    static const long mpc_in[] = {N_MPC_INPUT, N_MPC_PARAMS};
    static const long mpc_out[] = {N_U0, N_U_ALL, 1};
    static const long act_in[] = {N_MEMORY, N_AUX, N_U0, 1, N_CONTROLLER_PARAMS};
    static const long act_out[] = {N_MEMORY, N_ACTUATORS};
    int bad = 0;
    casadi_int i;
    if (controller_sense_n_in() != 4 || controller_sense_n_out() != 5 || mpc_step_n_in() != 2 ||
        mpc_step_n_out() != 3 || controller_actuate_n_in() != 5 ||
        controller_actuate_n_out() != 2) {
        log_error(inst, "the generated functions do not have the expected arguments");
        return 1;
    }
    for (i = 0; i < 4; i++)
        bad |= check_dense(inst, "controller_sense", "input", i,
                           controller_sense_sparsity_in(i), sense_in[i]);
    for (i = 0; i < 5; i++)
        bad |= check_dense(inst, "controller_sense", "output", i,
                           controller_sense_sparsity_out(i), sense_out[i]);
    for (i = 0; i < 2; i++)
        bad |= check_dense(inst, "mpc_step", "input", i, mpc_step_sparsity_in(i), mpc_in[i]);
    for (i = 0; i < 3; i++)
        bad |= check_dense(inst, "mpc_step", "output", i, mpc_step_sparsity_out(i), mpc_out[i]);
    for (i = 0; i < 5; i++)
        bad |= check_dense(inst, "controller_actuate", "input", i,
                           controller_actuate_sparsity_in(i), act_in[i]);
    for (i = 0; i < 2; i++)
        bad |= check_dense(inst, "controller_actuate", "output", i,
                           controller_actuate_sparsity_out(i), act_out[i]);
    return bad;
}

ModelStatus model_instantiate(ModelInstance* inst) {
    Controller* c;
    if (check_sizes(inst)) return MODEL_ERROR;
    if (N_CONTROLLER_PARAMS != SCALF_CTRL_PARAMS_SIZE || N_MPC_PARAMS != SCALF_MPC_PARAMS_SIZE ||
        N_MEMORY != SCALF_MEMORY_SIZE || N_ESTIMATE != SCALF_ESTIMATE_SIZE ||
        N_SENSORS != SCALF_SENSORS_SIZE || N_ACTUATORS != SCALF_N_TORQUES) {
        log_error(inst, "config.h and scalf_layout.h differ: sources out of sync");
        return MODEL_ERROR;
    }
    c = (Controller*)calloc(1, sizeof(Controller));
    if (!c) {
        log_error(inst, "out of memory");
        return MODEL_ERROR;
    }
    inst->model = c;
    if (scalf_init(&c->ctx)) {
        log_error(inst, "could not check out the generated functions' memory");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

void model_free(ModelInstance* inst) {
    Controller* c = (Controller*)inst->model;
    if (!c) return;
    scalf_release(&c->ctx);
    free(c);
    inst->model = NULL;
}

static void write_status(ModelInstance* inst, Controller* c) {
    double* s = inst->v + VR_STATUS;
    memcpy(s + STATUS_FORCES, scalf_memory(&c->ctx) + MEMORY_FORCES,
           sizeof(double) * N_STATUS_FORCES);
    s[STATUS_MPC_STATUS] = c->last_status;
    s[STATUS_MPC_SOLVES] = c->solves;
    s[STATUS_TICKS] = c->ticks;
}

ModelStatus model_initialize(ModelInstance* inst) {
    Controller* c = (Controller*)inst->model;
    double* mem = scalf_memory(&c->ctx);
    int k;
    memcpy(mem, MEMORY_INIT, sizeof(double) * N_MEMORY);
    for (k = 0; k < N_MEMORY_FROM_PARAMS; k++)
        mem[MEMORY_FROM_PARAMS[k][0]] = inst->v[MEMORY_FROM_PARAMS[k][1]];
    c->ticks = 0;
    c->solves = 0;
    c->last_status = -1;
    memset(inst->v + VR_ACTUATORS, 0, sizeof(double) * N_ACTUATORS);
    memset(inst->v + VR_ESTIMATE, 0, sizeof(double) * N_ESTIMATE);
    write_status(inst, c);
    return MODEL_OK;
}

ModelStatus model_reset(ModelInstance* inst) {
    Controller* c = (Controller*)inst->model;
    memset(scalf_memory(&c->ctx), 0, sizeof(double) * N_MEMORY);
    c->ticks = c->solves = 0;
    c->last_status = -1;
    return MODEL_OK;
}

static ModelStatus tick(ModelInstance* inst, Controller* c) {
    double* v = inst->v;
    scalf_status st;
    int k, rc = scalf_step(&c->ctx, v + VR_SENSORS, v + VR_COMMAND, v + VR_ACTUATORS, &st);
    if (rc) {
        log_error(inst, "%s failed at t = %g", rc == SCALF_ERR_SENSE ? "controller_sense"
                  : rc == SCALF_ERR_MPC ? "mpc_step" : "controller_actuate", inst->time);
        return MODEL_ERROR;
    }
    memcpy(v + VR_ESTIMATE, scalf_estimate(&c->ctx), sizeof(double) * N_ESTIMATE);
    if (st.mpc_due) {
        c->last_status = st.mpc_status;
        c->solves += 1;
    }
    c->ticks += 1;
    for (k = 0; k < N_ACTUATORS; k++)
        if (!isfinite(v[VR_ACTUATORS + k])) {
            log_error(inst, "the tick at t = %g produced a non-finite torque %s", inst->time,
                      "(check the sensor inputs)");
            return MODEL_ERROR;
        }
    return MODEL_OK;
}

static double ticks_of(double h, double dt) {
    double n = floor(h / dt + 0.5);
    return (n >= 1 && fabs(n * dt - h) <= 1e-9 * fmax(1.0, n) * dt) ? n : 0.0;
}

ModelStatus model_check_step(ModelInstance* inst, double h) {
    double dt = inst->v[VR_CONTROLLER_PARAMS + CONTROLLER_PARAMS_DT];
    if (ticks_of(h, dt) < 1) {
        log_error(inst, "doStep: the communication step %g s is not a whole multiple of the "
                  "controller tick controller_params.dt = %g s", h, dt);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_do_step(ModelInstance* inst, double h) {
    Controller* c = (Controller*)inst->model;
    double dt = inst->v[VR_CONTROLLER_PARAMS + CONTROLLER_PARAMS_DT];
    double n = ticks_of(h, dt);
    long i;
    scalf_set_params(&c->ctx, inst->v + VR_CONTROLLER_PARAMS, inst->v + VR_MPC_PARAMS);
    for (i = 0; i < (long)n; i++)
        if (tick(inst, c) != MODEL_OK) return MODEL_ERROR;
    write_status(inst, c);
    return MODEL_OK;
}
