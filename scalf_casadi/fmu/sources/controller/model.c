/* Controller FMU model: the whole tick of scalf_casadi.control.controller.Controller in C.
 *
 * One tick (dt = controller_params.dt, 1 ms):
 *   controller_sense(mem, sensors, command, params) -> mem1, mpc_input, due, aux, estimate
 *   if due > 0.5: mpc_step(mpc_input, mpc_params) -> u0, u_all, status;
 *                 solved = status == 0 ? 1 : -1 (failed: the static fallback), else solved = 0
 *   controller_actuate(mem1, aux, u0, solved, params) -> mem, tau
 * The three functions are CasADi-generated C (controller_code.c, DAQP linked statically),
 * the same code the Python loop runs. doStep(h) runs h / dt ticks on the held inputs.
 */
#define CONTROLLER_TABLES
#include "model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "controller_code.h"

typedef struct {
    double mem[N_MEMORY];
    double mem1[N_MEMORY];
    double mpc_input[N_MPC_INPUT];
    double aux[N_AUX];
    double u0[N_U0];
    double u_all[N_U_ALL];
    double zero_u[N_U0];
    double due, status, solved;
    const casadi_real** arg;
    casadi_real** res;
    casadi_int* iw;
    casadi_real* w;
    int mem_sense, mem_mpc, mem_actuate;
    double ticks, solves, last_status;
} Controller;

typedef int (*work_fn)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);

static void grow(casadi_int* a, casadi_int* r, casadi_int* iw, casadi_int* w, work_fn f) {
    casadi_int sa, sr, si, sw;
    f(&sa, &sr, &si, &sw);
    if (sa > *a) *a = sa;
    if (sr > *r) *r = sr;
    if (si > *iw) *iw = si;
    if (sw > *w) *w = sw;
}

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
    casadi_int n_arg = 0, n_res = 0, n_iw = 0, n_w = 0;
    if (check_sizes(inst)) return MODEL_ERROR;
    c = (Controller*)calloc(1, sizeof(Controller));
    if (!c) {
        log_error(inst, "out of memory");
        return MODEL_ERROR;
    }
    grow(&n_arg, &n_res, &n_iw, &n_w, controller_sense_work);
    grow(&n_arg, &n_res, &n_iw, &n_w, mpc_step_work);
    grow(&n_arg, &n_res, &n_iw, &n_w, controller_actuate_work);
    c->arg = (const casadi_real**)calloc((size_t)n_arg + 1, sizeof(casadi_real*));
    c->res = (casadi_real**)calloc((size_t)n_res + 1, sizeof(casadi_real*));
    c->iw = (casadi_int*)calloc((size_t)n_iw + 1, sizeof(casadi_int));
    c->w = (casadi_real*)calloc((size_t)n_w + 1, sizeof(casadi_real));
    inst->model = c;
    if (!c->arg || !c->res || !c->iw || !c->w) {
        log_error(inst, "out of memory");
        return MODEL_ERROR;
    }
    controller_sense_incref();
    mpc_step_incref();
    controller_actuate_incref();
    c->mem_sense = controller_sense_checkout();
    c->mem_mpc = mpc_step_checkout();
    c->mem_actuate = controller_actuate_checkout();
    if (c->mem_sense < 0 || c->mem_mpc < 0 || c->mem_actuate < 0) {
        log_error(inst, "could not check out the generated functions' memory");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

void model_free(ModelInstance* inst) {
    Controller* c = (Controller*)inst->model;
    if (!c) return;
    if (c->arg && c->res && c->iw && c->w) {
        controller_sense_release(c->mem_sense);
        mpc_step_release(c->mem_mpc);
        controller_actuate_release(c->mem_actuate);
        controller_sense_decref();
        mpc_step_decref();
        controller_actuate_decref();
    }
    free((void*)c->arg);
    free(c->res);
    free(c->iw);
    free(c->w);
    free(c);
    inst->model = NULL;
}

static void write_status(ModelInstance* inst, Controller* c) {
    double* s = inst->v + VR_STATUS;
    memcpy(s + STATUS_FORCES, c->mem + MEMORY_FORCES, sizeof(double) * N_STATUS_FORCES);
    s[STATUS_MPC_STATUS] = c->last_status;
    s[STATUS_MPC_SOLVES] = c->solves;
    s[STATUS_TICKS] = c->ticks;
}

ModelStatus model_initialize(ModelInstance* inst) {
    Controller* c = (Controller*)inst->model;
    int k;
    memcpy(c->mem, MEMORY_INIT, sizeof c->mem);
    for (k = 0; k < N_MEMORY_FROM_PARAMS; k++)
        c->mem[MEMORY_FROM_PARAMS[k][0]] = inst->v[MEMORY_FROM_PARAMS[k][1]];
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
    memset(c->mem, 0, sizeof c->mem);
    c->ticks = c->solves = 0;
    c->last_status = -1;
    return MODEL_OK;
}

static ModelStatus tick(ModelInstance* inst, Controller* c) {
    double* v = inst->v;
    const double* params = v + VR_CONTROLLER_PARAMS;
    const double* u;
    int k;

    c->arg[0] = c->mem;
    c->arg[1] = v + VR_SENSORS;
    c->arg[2] = v + VR_COMMAND;
    c->arg[3] = params;
    c->res[0] = c->mem1;
    c->res[1] = c->mpc_input;
    c->res[2] = &c->due;
    c->res[3] = c->aux;
    c->res[4] = v + VR_ESTIMATE;
    if (controller_sense(c->arg, c->res, c->iw, c->w, c->mem_sense)) {
        log_error(inst, "controller_sense failed at t = %g", inst->time);
        return MODEL_ERROR;
    }
    u = c->zero_u;
    c->solved = 0.0;
    if (c->due > 0.5) {
        c->arg[0] = c->mpc_input;
        c->arg[1] = v + VR_MPC_PARAMS;
        c->res[0] = c->u0;
        c->res[1] = c->u_all;
        c->res[2] = &c->status;
        if (mpc_step(c->arg, c->res, c->iw, c->w, c->mem_mpc)) {
            log_error(inst, "mpc_step failed at t = %g", inst->time);
            return MODEL_ERROR;
        }
        c->last_status = c->status;
        c->solves += 1;
        /* 1: new forces; -1: the QP failed (controller_actuate falls back); 0: no solve */
        c->solved = ((int)c->status == 0) ? 1.0 : -1.0;
        u = c->u0;
    }
    c->arg[0] = c->mem1;
    c->arg[1] = c->aux;
    c->arg[2] = u;
    c->arg[3] = &c->solved;
    c->arg[4] = params;
    c->res[0] = c->mem;
    c->res[1] = v + VR_ACTUATORS;
    if (controller_actuate(c->arg, c->res, c->iw, c->w, c->mem_actuate)) {
        log_error(inst, "controller_actuate failed at t = %g", inst->time);
        return MODEL_ERROR;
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
    for (i = 0; i < (long)n; i++)
        if (tick(inst, c) != MODEL_OK) return MODEL_ERROR;
    write_status(inst, c);
    return MODEL_OK;
}
