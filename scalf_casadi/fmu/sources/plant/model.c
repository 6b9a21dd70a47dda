/* Plant FMU model: Scalf-III in MuJoCo, as scalf_casadi.plant.scalf3.Scalf3Plant without
 * disturbances or sensor noise.
 *
 * The MJCF scene is a resource (SCENE_FILE under resources/); MuJoCo indices are looked up by
 * name (config.h). At initialization the parameters are applied as the Python plant does
 * (trunk mass, trunk inertial position with body_sameframe cleared, foot and floor friction,
 * time step), the data is reset to the "home" keyframe and mj_forward fills the outputs.
 * doStep(h) applies the held joint torques for h / timestep physics steps.
 *
 * MuJoCo errors (which by default exit the process) are caught with a handler installed only
 * around MuJoCo calls and reported as FMI errors; an unstable step (bad qacc) is an error too.
 */
#define PLANT_TABLES
#include "model.h"

#include <math.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

typedef struct {
    mjModel* m;
    mjData* d;
    int trunk_body, trunk_geom, floor_geom, root_qpos, root_dof, key_home;
    int foot_geom[N_FEET];
    int actuator[N_ACTUATORS];
    int sensor_adr[N_SENSORS];
    mjtNum trunk_ipos0[3]; /* the model's trunk CoM (0 for Scalf-III; off-centre in a URDF's) */
    int bad_qacc;
} Plant;

/* ---- MuJoCo error handling ---- */
static jmp_buf* g_jump = NULL;
static char g_message[512];

static void on_mujoco_error(const char* msg) {
    snprintf(g_message, sizeof g_message, "%s", msg ? msg : "");
    if (g_jump) longjmp(*g_jump, 1);
}

static void on_mujoco_warning(const char* msg) {
    snprintf(g_message, sizeof g_message, "%s", msg ? msg : "");
}

typedef struct {
    void (*error)(const char*);
    void (*warning)(const char*);
    jmp_buf* jump;
} Guard;

static void guard_begin(Guard* g, jmp_buf* jump) {
    g->error = mju_user_error;
    g->warning = mju_user_warning;
    g->jump = g_jump;
    g_jump = jump;
    g_message[0] = '\0';
    mju_user_error = on_mujoco_error;
    mju_user_warning = on_mujoco_warning;
}

static void guard_end(const Guard* g) {
    mju_user_error = g->error;
    mju_user_warning = g->warning;
    g_jump = g->jump;
}

/* ---- model ---- */

static int lookup(ModelInstance* inst, const mjModel* m, int type, const char* kind,
                  const char* name) {
    int id = mj_name2id(m, type, name);
    if (id < 0) log_error(inst, "the MJCF scene has no %s named %s", kind, name);
    return id;
}

ModelStatus model_instantiate(ModelInstance* inst) {
    Plant* p;
    char path[4096], err[1024] = "";
    int i, bad = 0, root;
    mjModel* m;
    if (!inst->resource_dir) {
        log_error(inst, "no resource location given: the MJCF scene cannot be found");
        return MODEL_ERROR;
    }
    snprintf(path, sizeof path, "%s/%s", inst->resource_dir, SCENE_FILE);
    {
        jmp_buf jump;
        Guard g;
        guard_begin(&g, &jump);
        if (setjmp(jump)) {
            guard_end(&g);
            log_error(inst, "MuJoCo failed loading %s: %s", path, g_message);
            return MODEL_ERROR;
        }
        m = mj_loadXML(path, NULL, err, sizeof err);
        guard_end(&g);
    }
    if (!m) {
        log_error(inst, "MuJoCo could not load %s: %s", path, err);
        return MODEL_ERROR;
    }
    p = (Plant*)calloc(1, sizeof(Plant));
    if (!p) {
        mj_deleteModel(m);
        log_error(inst, "out of memory");
        return MODEL_ERROR;
    }
    p->m = m;
    inst->model = p;
    p->trunk_body = lookup(inst, m, mjOBJ_BODY, "body", TRUNK_BODY);
    p->trunk_geom = lookup(inst, m, mjOBJ_GEOM, "geom", TRUNK_GEOM);
    p->floor_geom = lookup(inst, m, mjOBJ_GEOM, "geom", FLOOR_GEOM);
    p->key_home = lookup(inst, m, mjOBJ_KEY, "keyframe", HOME_KEY);
    root = lookup(inst, m, mjOBJ_JOINT, "joint", ROOT_JOINT);
    bad = p->trunk_body < 0 || p->trunk_geom < 0 || p->floor_geom < 0 || p->key_home < 0 ||
          root < 0;
    if (p->trunk_body >= 0)
        for (i = 0; i < 3; i++) p->trunk_ipos0[i] = m->body_ipos[3 * p->trunk_body + i];
    if (root >= 0) {
        p->root_qpos = m->jnt_qposadr[root];
        p->root_dof = m->jnt_dofadr[root];
    }
    for (i = 0; i < N_FEET; i++) {
        p->foot_geom[i] = lookup(inst, m, mjOBJ_GEOM, "geom", FOOT_GEOMS[i]);
        bad |= p->foot_geom[i] < 0;
    }
    for (i = 0; i < N_ACTUATORS; i++) {
        p->actuator[i] = lookup(inst, m, mjOBJ_ACTUATOR, "actuator", ACTUATOR_NAMES[i]);
        bad |= p->actuator[i] < 0;
    }
    for (i = 0; i < N_SENSORS; i++) {
        int s = lookup(inst, m, mjOBJ_SENSOR, "sensor", SENSOR_NAMES[i]);
        if (s < 0) {
            bad = 1;
            continue;
        }
        if (SENSOR_COMPONENT[i] >= m->sensor_dim[s]) {
            log_error(inst, "sensor %s has %d components, not %d", SENSOR_NAMES[i],
                      m->sensor_dim[s], SENSOR_COMPONENT[i] + 1);
            bad = 1;
            continue;
        }
        p->sensor_adr[i] = m->sensor_adr[s] + SENSOR_COMPONENT[i];
    }
    return bad ? MODEL_ERROR : MODEL_OK;
}

void model_free(ModelInstance* inst) {
    Plant* p = (Plant*)inst->model;
    if (!p) return;
    if (p->d) mj_deleteData(p->d);
    if (p->m) mj_deleteModel(p->m);
    free(p);
    inst->model = NULL;
}

static int leg_of_geom(const Plant* p, int g) {
    int i;
    for (i = 0; i < N_FEET; i++)
        if (p->foot_geom[i] == g) return i;
    return -1;
}

/* Outputs: the sensor frame and the ground truth (as Scalf3Plant.sensors and .truth). */
static void write_outputs(ModelInstance* inst, Plant* p) {
    const mjModel* m = p->m;
    const mjData* d = p->d;
    double* s = inst->v + VR_SENSORS;
    double* t = inst->v + VR_TRUTH;
    const mjtNum* q = d->qpos + p->root_qpos;
    const mjtNum* qd = d->qvel + p->root_dof;
    const mjtNum* R = d->xmat + 9 * p->trunk_body;
    double w = q[3], x = q[4], y = q[5], z = q[6], c, sn, sp;
    mjtNum wrench[6];
    int i, contact = 0;
    for (i = 0; i < N_SENSORS; i++) s[i] = d->sensordata[p->sensor_adr[i]];
    for (i = 0; i < 3; i++) t[TRUTH_P_W + i] = q[i];
    t[TRUTH_RPY + 0] = atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
    sp = 2 * (w * y - z * x);
    t[TRUTH_RPY + 1] = asin(sp < -1.0 ? -1.0 : sp > 1.0 ? 1.0 : sp);
    t[TRUTH_RPY + 2] = atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
    c = cos(t[TRUTH_RPY + 2]);
    sn = sin(t[TRUTH_RPY + 2]);
    t[TRUTH_V_H + 0] = c * qd[0] + sn * qd[1];
    t[TRUTH_V_H + 1] = -sn * qd[0] + c * qd[1];
    t[TRUTH_V_H + 2] = qd[2];
    /* qvel[3:6] is the body-frame angular velocity; the yaw rate is its world z component */
    t[TRUTH_YAW_RATE] = R[6] * qd[3] + R[7] * qd[4] + R[8] * qd[5];
    t[TRUTH_HEIGHT] = q[2];
    for (i = 0; i < N_FEET; i++) t[TRUTH_FZ + i] = 0.0;
    for (i = 0; i < d->ncon; i++) {
        int g1 = d->contact[i].geom[0], g2 = d->contact[i].geom[1];
        int leg = leg_of_geom(p, g1);
        if (leg < 0) leg = leg_of_geom(p, g2);
        if (leg >= 0) {
            mj_contactForce(m, d, i, wrench);
            t[TRUTH_FZ + leg] += fabs(wrench[0] * d->contact[i].frame[2]);
        }
        if ((g1 == p->trunk_geom && g2 == p->floor_geom) ||
            (g2 == p->trunk_geom && g1 == p->floor_geom))
            contact = 1;
    }
    t[TRUTH_TRUNK_CONTACT] = contact;
}

ModelStatus model_initialize(ModelInstance* inst) {
    Plant* p = (Plant*)inst->model;
    mjModel* m = p->m;
    const double* par = inst->v + VR_PLANT_PARAMS;
    jmp_buf jump;
    Guard g;
    int i;
    m->opt.timestep = par[PLANT_PARAMS_TIMESTEP];
    m->body_mass[p->trunk_body] = par[PLANT_PARAMS_TRUNK_MASS];
    /* plant.com_offset moves the model's trunk CoM (as plant/scalf3.py) */
    for (i = 0; i < 3; i++)
        m->body_ipos[3 * p->trunk_body + i] = p->trunk_ipos0[i] + par[PLANT_PARAMS_COM_OFFSET + i];
    /* the compiler marked the trunk's inertial frame as the body frame (ipos = 0), and MuJoCo
       then skips ipos: clear the flag or the offset is ignored */
    m->body_sameframe[p->trunk_body] = 0;
    for (i = 0; i < N_FEET; i++) m->geom_friction[3 * p->foot_geom[i]] = par[PLANT_PARAMS_FRICTION];
    m->geom_friction[3 * p->floor_geom] = par[PLANT_PARAMS_FRICTION];
    guard_begin(&g, &jump);
    if (setjmp(jump)) {
        guard_end(&g);
        log_error(inst, "MuJoCo failed at initialization: %s", g_message);
        return MODEL_ERROR;
    }
    if (!p->d) p->d = mj_makeData(m);
    if (p->d) {
        mj_resetDataKeyframe(m, p->d, p->key_home);
        mj_forward(m, p->d);
    }
    guard_end(&g);
    if (!p->d) {
        log_error(inst, "MuJoCo could not allocate its data");
        return MODEL_ERROR;
    }
    p->bad_qacc = p->d->warning[mjWARN_BADQACC].number;
    p->d->time = inst->time; /* the master's start time (the Python plant starts at 0) */
    write_outputs(inst, p);
    return MODEL_OK;
}

ModelStatus model_reset(ModelInstance* inst) {
    Plant* p = (Plant*)inst->model;
    if (p->d) {
        mj_deleteData(p->d);
        p->d = NULL;
    }
    return MODEL_OK;
}

static double ticks_of(double h, double dt) {
    double n = floor(h / dt + 0.5);
    return (n >= 1 && fabs(n * dt - h) <= 1e-9 * fmax(1.0, n) * dt) ? n : 0.0;
}

ModelStatus model_check_step(ModelInstance* inst, double h) {
    double dt = ((Plant*)inst->model)->m->opt.timestep;
    if (ticks_of(h, dt) < 1) {
        log_error(inst, "doStep: the communication step %g s is not a whole multiple of the "
                  "physics step plant_params.timestep = %g s", h, dt);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_do_step(ModelInstance* inst, double h) {
    Plant* p = (Plant*)inst->model;
    const double dt = p->m->opt.timestep;
    const double* tau = inst->v + VR_ACTUATORS;
    double n = ticks_of(h, dt);
    jmp_buf jump;
    Guard g;
    long k;
    int i;
    guard_begin(&g, &jump);
    if (setjmp(jump)) {
        guard_end(&g);
        log_error(inst, "MuJoCo failed at t = %g: %s", p->d->time, g_message);
        return MODEL_ERROR;
    }
    for (k = 0; k < (long)n; k++) {
        for (i = 0; i < N_ACTUATORS; i++) p->d->ctrl[p->actuator[i]] = tau[i];
        mj_step(p->m, p->d);
        if (p->d->warning[mjWARN_BADQACC].number != p->bad_qacc) {
            guard_end(&g);
            log_error(inst, "the simulation became unstable (MuJoCo: bad qacc) at t = %g; "
                      "MuJoCo reset its state", p->d->time);
            return MODEL_ERROR;
        }
    }
    guard_end(&g);
    write_outputs(inst, p);
    for (i = 0; i < N_SENSORS; i++)
        if (!isfinite(inst->v[VR_SENSORS + i])) {
            log_error(inst, "non-finite sensor output at t = %g", p->d->time);
            return MODEL_ERROR;
        }
    return MODEL_OK;
}
