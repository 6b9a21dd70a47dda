"""Stages ``trunk`` (trunk state from the IMU and leg kinematics, estimation/state_estimator.py),
``attitude_correction`` (the attitude filter's tilt correction with the velocity filter's trunk
acceleration, estimation/attitude.py) and ``safety`` (the latched safe stop)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.control.stages import attitude, contact, gait, inputs, joints, leg_kinematics
from scalf_casadi.conventions import N_LEGS
from scalf_casadi.estimation.attitude import (
    AttitudePrediction,
    correct_attitude,
    trunk_acceleration,
)
from scalf_casadi.estimation.state_estimator import estimate_trunk
from scalf_casadi.layout import Field, Layout
from scalf_casadi.rotations import rot_z
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("trunk_output", [
    Field("R_WB", 9, "1", "trunk attitude R_WB (column-major)"),
    Field("rpy", 3, "rad", "roll, pitch, yaw"),
    Field("w_B", 3, "rad/s", "angular velocity, B"),
    Field("w_W", 3, "rad/s", "angular velocity, W"),
    Field("p_W", 3, "m", "trunk position (z: height above the stance feet), W"),
    Field("v_W", 3, "m/s", "trunk velocity, W"),
    Field("p_BF", 3 * N_LEGS, "m", "foot-centre positions relative to the trunk centre, "
          "stacked by leg, B"),
    Field("v_BF", 3 * N_LEGS, "m/s", "foot velocities relative to the trunk, stacked by leg, B"),
    Field("v_H", 3, "m/s", "trunk velocity, heading frame of W"),
    Field("height", 1, "m", "trunk height above the stance feet"),
])


def _stage() -> Stage:
    def body(M, s, P):
        S = SENSORS.unpack(s["inputs.sensors"])
        kin = (s["leg_kinematics.p_foot_B"], leg_kinematics.matrix(s, "J_foot_B"),
               leg_kinematics.matrix(s, "Jw_calf_B"))

        def leg_kin(q):
            return kin
        est = estimate_trunk(s["attitude.quat_used"], s["attitude.w_B_used"], S["acc"], S["q"],
                             s["joints.dq"], s["contact.trust"], M["p"], M["v"], leg_kin,
                             P["dt"], P["velocity_gain"], P["height_gain"], P["foot_radius"],
                             normal=M["terrain_n"])
        R_WH = rot_z(est.rpy[2])
        return (dict(p=est.p_W, v=est.v_W),
                dict(R_WB=est.R_WB, rpy=est.rpy, w_B=est.w_B, w_W=est.w_W, p_W=est.p_W,
                     v_W=est.v_W, p_BF=ca.reshape(est.p_BF.T, 3 * N_LEGS, 1),
                     v_BF=ca.reshape(est.v_BF.T, 3 * N_LEGS, 1), v_H=R_WH.T @ est.v_W,
                     height=est.p_W[2]))

    return Stage(
        "trunk", "trunk state: attitude, velocity (IMU + leg odometry), height", "", body,
        outputs=OUTPUTS,
        inputs=signals("trunk_inputs", [
            ("inputs", inputs.OUTPUTS, ["sensors"]),
            ("attitude", attitude.OUTPUTS, ["quat_used", "w_B_used"]),
            ("joints", joints.OUTPUTS, ["dq"]), ("contact", contact.OUTPUTS, ["trust"]),
            ("leg_kinematics", leg_kinematics.OUTPUTS, leg_kinematics.OUTPUTS.names)]),
        reads=pick(MEMORY, "trunk_reads", ["p", "v", "terrain_n"]),
        memory=pick(MEMORY, "trunk_memory", ["p", "v"]),
        params=pick(CTRL_PARAMS, "trunk_params", ["dt", "velocity_gain", "height_gain",
                                                  "foot_radius"]))


STAGE = _stage()
def _correct(M, s, P):
    S = SENSORS.unpack(s["inputs.sensors"])
    dt = P["dt"]
    att = AttitudePrediction(quat=s["attitude.quat"], w_B=s["attitude.w_B"],
                             bias=s["attitude.bias"], ready=s["attitude.ready"])
    a_W, a_corr = trunk_acceleration(M["a_corr"], s["trunk.v_W"], M["v"],
                                     ca.reshape(s["trunk.R_WB"], 3, 3), S["acc"], dt)
    att_next = correct_attitude(att, S["acc"], a_W, dt, P["attitude_gain"],
                                1 - s["gait.trotting"], M["att_carry"])
    return dict(att_quat=att_next.quat, gyro_bias=att_next.bias, att_ready=att_next.ready,
                a_corr=a_corr, att_carry=att_next.carry), {}


CORRECTION = Stage(
    "attitude_correction", "attitude filter, correction: tilt from the accelerometer less the "
    "trunk acceleration", "", _correct,
    inputs=signals("attitude_correction_inputs", [
        ("inputs", inputs.OUTPUTS, ["sensors"]),
        ("attitude", attitude.OUTPUTS, ["quat", "w_B", "bias", "ready"]),
        ("trunk", OUTPUTS, ["R_WB", "v_W"]), ("gait", gait.OUTPUTS, ["trotting"])]),
    reads=pick(MEMORY, "attitude_correction_reads", ["a_corr", "v", "att_carry"]),
    memory=pick(MEMORY, "attitude_correction_memory", ["att_quat", "gyro_bias", "att_ready",
                                                       "a_corr", "att_carry"]),
    params=pick(CTRL_PARAMS, "attitude_correction_params", ["dt", "attitude_gain"]))

SAFETY_OUTPUTS = Layout("safety_output", [
    Field("safe_stop", 1, "", "1 once the attitude passed safe_tilt (latched)"),
    Field("faults", 4, "ticks", "fault counters, see FAULT_KINDS"),
])


def _safety(M, s, P):
    rpy = s["trunk.rpy"]
    tilted = ca.fmax(ca.fabs(rpy[0]), ca.fabs(rpy[1])) > P["safe_tilt"]
    safe_stop = ca.logic_or(M["safe_stop"] > 0.5, tilted)
    faults = M["faults"] + ca.vertcat(s["inputs.bad_frame"], 0, 0,
                                      ca.logic_and(tilted, M["safe_stop"] < 0.5))
    return dict(safe_stop=safe_stop, faults=faults), dict(safe_stop=safe_stop, faults=faults)


SAFETY = Stage(
    "safety", "safe stop latched past safe_tilt; fault counters of the sensing", "", _safety,
    outputs=SAFETY_OUTPUTS,
    inputs=signals("safety_inputs", [("inputs", inputs.OUTPUTS, ["bad_frame"]),
                                     ("trunk", OUTPUTS, ["rpy"])]),
    reads=pick(MEMORY, "safety_reads", ["safe_stop", "faults"]),
    memory=pick(MEMORY, "safety_memory", ["safe_stop", "faults"]),
    params=pick(CTRL_PARAMS, "safety_params", ["safe_tilt"]))
