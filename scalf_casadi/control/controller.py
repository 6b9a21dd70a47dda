"""The controller tick as CasADi functions with explicit state (memory in, memory out).

One tick at 1 kHz reads a sensor frame and the command and writes 12 joint torques:

1. ``controller_sense`` (mem, sensors, command, params) -> (mem', mpc_input, due, aux, estimate):
   state estimation, trot schedule, swing legs (eq. 10-11 + VMC), the four-foot stand
   distribution, and the MPC input (stance feet, next landing points, CoM and payload estimates).
2. ``mpc_step`` (mpc_input, mpc_params) -> forces of the stance pair (eq. 5-9), only when ``due``
   (every ``decimation`` ticks and at every touchdown).
3. ``controller_actuate`` (mem', aux, u0, solved) -> (mem'', tau): stance torques
   tau = -J^T R_WB^T F (forces held between solves), torque limits.

Python (:class:`Controller`), the generated C and the FMU run these same three functions; the
only logic outside them is "call ``mpc_step`` if ``due``".
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from scalf_casadi.config import ControllerConfig, ScenarioConfig
from scalf_casadi.control.contact import (contact_update, foot_clearance, foot_resting,
                                          late_swing_time)
from scalf_casadi.control.gait import strike_shift, trot_phase
from scalf_casadi.control.mpc import MpcProblem, MpcSolver
from scalf_casadi.control.stand import distribute_wrench, stand_wrench
from scalf_casadi.control.swing import (landing_point, swing_reference, velocity_integral,
                                        virtual_model_force)
from scalf_casadi.conventions import GRAVITY, N_JOINTS, N_LEGS, TROT_PAIRS
from scalf_casadi.estimation.attitude import (correct_attitude, predict_attitude,
                                              trunk_acceleration)
from scalf_casadi.estimation.com import WINDOW_MAX, clamp_com, update_c_x, update_c_y
from scalf_casadi.estimation.joint_velocity import difference_velocity
from scalf_casadi.estimation.payload import (
    COLLECTING, IDLE, SETTLING, eq24_solution, eq24_terms, settled_trigger,
)
from scalf_casadi.estimation.state_estimator import estimate_trunk, odometry_trust
from scalf_casadi.estimation.terrain import terrain_angles, terrain_rotation, terrain_step
from scalf_casadi.estimation.torque_offset import torque_offset_step
from scalf_casadi.estimation.wrench import (WRENCH_INPUT, WRENCH_MEMORY, WRENCH_OUTPUT,
                                            WRENCH_PARAMS, WrenchEstimator,
                                            build_wrench_function)
from scalf_casadi.kinematics.leg import contact_point_forces_from_torques, leg_kinematics_function
from scalf_casadi.kinematics.leg_dynamics import leg_dynamics_function
from scalf_casadi.kinematics.robot import RobotDescription, load_robot, robot_description
from scalf_casadi.layout import Field, Layout
from scalf_casadi.model.state import MPC_INPUT, TRUNK_STATE
from scalf_casadi.model.trunk import gravity_vector
from scalf_casadi.rotations import quat_to_rot, rot_to_rpy, rot_z
from scalf_casadi.signals import COMMAND, SENSORS

FAULT_KINDS = ("sensor_not_finite", "qp_failed", "torque_limit", "attitude_limit")
"""What the controller detects and counts (ticks, or solves for qp_failed), in MEMORY.faults.

sensor_not_finite: a NaN or Inf in the sensor frame (or command): each bad scalar is replaced
    by its last finite value (hold), the frame is counted.
qp_failed: the MPC's QP failed or hit its iteration limit: the stance feet get the static
    distribution of the weight (``fallback``) instead.
torque_limit: a joint torque was clipped at its limit.
attitude_limit: roll or pitch passed ``safe_tilt``: the controller latches a damped safe stop.
"""

_WRENCH_SHARED = {"dt": "dt", "m_nominal": "trunk_mass"}
"""Wrench-estimator parameters that are controller parameters already (name -> CTRL_PARAMS)."""
_WRENCH_LATE = ("sigma_friction", "friction_velocity")
"""Wrench-estimator parameters added later: their block is at the end of CTRL_PARAMS."""

CTRL_PARAMS = Layout("controller_params", [
    Field("dt", 1, "s", "controller tick"),
    Field("height", 1, "m", "nominal trunk-centre height above the ground H_b"),
    Field("period", 1, "s", "gait period T"),
    Field("step_height", 1, "m", "swing apex h_step (eq. 11)"),
    Field("stand_time", 1, "s", "four-foot standing time before the trot"),
    Field("k_v", 2, "s", "velocity-error gains of eq. 10"),
    Field("swing_kp", 3, "N/m", "swing-foot virtual spring, H"),
    Field("swing_kd", 3, "N s/m", "swing-foot virtual damper, H"),
    Field("stand_kp", 3, "N/m", "stand: trunk position spring"),
    Field("stand_kd", 3, "N s/m", "stand: trunk velocity damper"),
    Field("stand_kp_rot", 3, "N m/rad", "stand: attitude spring"),
    Field("stand_kd_rot", 3, "N m s/rad", "stand: attitude damper"),
    Field("velocity_gain", 1, "1/s", "estimator: leg-odometry velocity gain"),
    Field("height_gain", 1, "1/s", "estimator: leg-kinematics height gain"),
    Field("decimation", 1, "ticks", "MPC solved every N ticks (and at touchdown)"),
    Field("trunk_mass", 1, "kg", "trunk mass m_r assumed by the controller"),
    Field("foot_radius", 1, "m", "foot sphere radius"),
    Field("tau_max", N_JOINTS, "N m", "joint torque limits"),
    Field("adapt_com", 1, "1", "1: estimate and compensate the CoM (eq. 17-22)"),
    Field("identify_payload", 1, "1", "1: measure m_r and identify payloads (eq. 23-24)"),
    Field("k_py", 1, "1/s", "eq. 17 velocity gain"),
    Field("k_dy", 1, "s^-1 s", "eq. 17 acceleration gain"),
    Field("k_px", 1, "m/s", "eq. 22 gain on N"),
    Field("k_dx", 1, "m", "eq. 22 gain on the change of N"),
    Field("window", 1, "ticks", "eq. 21 sliding window"),
    Field("dead_zone", 2, "N", "[eta, xi] of eq. 19"),
    Field("force_threshold", 1, "N", "F_th of eq. 20"),
    Field("stance_window", 2, "1", "part of the stance phase where eq. 19 compares forces"),
    Field("steady_time", 1, "s", "eq. 19 compares forces only this long after a command change"),
    Field("pyl_samples", 1, "ticks", "n of eq. 24"),
    Field("cabin", 2, "m", "c_pyl, B"),
    Field("detect_mass", 1, "kg", "load/unload detection threshold"),
    Field("settle_time", 1, "s", "wait before sampling the CoM"),
    Field("stand_window", 1, "s", "m_r measured over the end of the stand"),
    Field("pyl_method", 1, "", "0: eq. 24 least squares on the CoM shift; 1: vertical impulse"),
    Field("safe_tilt", 1, "rad", "roll or pitch beyond which the controller stops safely"),
    Field("safe_damping", 1, "N m s/rad", "joint damping of the safe stop"),
    # swing-torque lead compensation of the actuator lag (issue 8, actuator-lag sweep)
    Field("lead_lag", 1, "s", "actuator time constant the swing torques are pre-compensated "
          "for (0: none)"),
    Field("lead_target", 1, "s", "effective time constant of actuator + lead"),
    # leg dynamics (robot.variant = "prototype", issue 8)
    Field("leg_dynamics", 1, "1", "1: remove the legs' own dynamics from J^-T tau (eq. 20) and "
          "add them to the stance and swing torques"),
    # Issue 8, controller-side sensing (estimation/attitude.py, estimation/joint_velocity.py):
    Field("attitude_filter", 1, "1", "1: attitude from the gyro + accelerometer filter; 0: the "
          "IMU quaternion"),
    Field("attitude_gain", 1, "1/s", "attitude filter: tilt-correction gain k_p"),
    Field("joint_velocity_difference", 1, "1", "1: joint velocities from the filtered "
          "difference of the angles; 0: the velocity sensors"),
    Field("joint_velocity_cutoff", 1, "Hz", "low-pass cutoff of the differenced joint "
          "velocities"),
    # Eq. 24 'settled' sampling trigger (issue 8, evaluation).
    Field("pyl_start", 1, "", "0: sample after settle_time; 1: once the CoM estimate settled"),
    Field("settled_stances", 1, "stances", "settled: quiet stances in a row"),
    Field("settled_change", 1, "m", "settled: largest change of the estimate per gait cycle"),
    Field("settle_timeout", 1, "s", "settled: latest start after the detection"),
    # Push recovery (issue 8): capture-point term of the foothold (control/swing.py).
    Field("k_cp", 2, "1", "capture-point gains (x, y) beyond eq. 10"),
    Field("cp_dead_zone", 2, "m/s", "velocity error (x, y) below which eq. 10 is the paper's"),
    # Issue 9, wrench estimator (estimation/wrench.py, estimation/torque_offset.py):
    Field("com_method", 1, "", "CoM and mass estimator used: 0 paper (eq. 17-24), 1 wrench"),
    *[Field("wrench_" + f.name, f.size, f.unit, "wrench estimator: " + f.doc)
      for f in WRENCH_PARAMS.fields if f.name not in _WRENCH_SHARED
      and f.name not in _WRENCH_LATE],
    Field("torque_offset_time", 1, "s", "torque-offset calibration: averaging time (0: off)"),
    Field("actuator_lag", 1, "s", "torque-offset calibration: assumed actuator time constant"),
    # Issue 8, contact-aware stance (control/contact.py):
    Field("contact_aware", 1, "1", "1: a scheduled stance leg gets forces and odometry weight "
          "only once in contact; 0: the clock"),
    Field("contact_clearance", 1, "m", "foot clearance below which a stance foot is in contact"),
    Field("contact_timeout", 1, "s", "time after the scheduled touchdown when a foot counts as "
          "in contact anyway"),
    Field("strike_error", 1, "m/s", "lateral velocity error that makes the swing legs land "
          "sooner"),
    Field("strike_swing_min", 1, "s", "shortest swing before it may be shortened"),
    Field("strike_remaining", 1, "s", "stance time left after the clock jumps ahead"),
    # Velocity integral of the foothold (control/swing.py velocity_integral):
    Field("k_i", 2, "1", "integral gains (x, y) of the velocity error in eq. 10's landing point"),
    Field("i_limit", 2, "m", "bound of the integral's landing-point offset (x, y)"),
    Field("i_error_max", 1, "m/s", "velocity error clip of the integral (pushes do not wind it)"),
    # Issue 10, robots: the wrench estimator's switch guard as a parameter (SWITCH_GUARD_S).
    Field("switch_guard", 1, "s", "wrench estimator: no learning nor event test this long after "
          "each stance switch"),
    # Issue 10, terrain (estimation/terrain.py; controller.terrain.*):
    Field("terrain_estimate", 1, "1", "1: estimate the ground plane and use it (G(alpha, beta) of "
          "eq. 1, the MPC in the terrain frame, the trunk reference, swing and height along the "
          "normal); 0: flat ground"),
    Field("terrain_tau", 1, "s", "low-pass time constant of the estimated ground normal"),
    Field("follow_pitch", 1, "1", "fraction of the terrain's pitch the trunk reference follows"),
    Field("follow_roll", 1, "1", "fraction of the terrain's roll the trunk reference follows"),
    Field("contact_speed", 1, "m/s", "contact-aware stance: a late foot slower than this in W "
          "(and within contact_reach of the ground) is down"),
    Field("contact_reach", 1, "m", "contact-aware stance: clearance bound of that test"),
    # Issue 9 follow-up, wrench estimator: friction-aware balance (estimation/wrench.py):
    *[Field("wrench_" + f.name, f.size, f.unit, "wrench estimator: " + f.doc)
      for f in WRENCH_PARAMS.fields if f.name in _WRENCH_LATE],
    # Split switch guard, heavy legs (controller.wrench.heavy_legs; estimation/wrench.py
    # event_guard): the learning's own guard after each stance switch.
    Field("learn_guard", 1, "s", "wrench estimator: no learning this long after each stance "
          "switch (switch_guard for light legs, 0 for heavy legs with their dynamics removed; "
          "the event tests keep switch_guard)"),
    # Legs' joint accelerations in eq. 20's tau_leg (controller.wrench.leg_acceleration):
    Field("leg_acceleration", 1, "1", "1: tau_leg of the sensing (eq. 20) includes M(q) ddq "
          "with ddq the filtered difference of the joint velocities; 0: ddq = 0"),
    Field("ddq_cutoff", 1, "Hz", "low-pass cutoff of that joint-acceleration estimate"),
    # Issue 10, slopes: the identified payload's height in the wrench balance's c_z
    # (controller.wrench.payload_height).
    Field("wrench_payload_height", 1, "m", "wrench estimator: assumed CoM height of an "
          "identified payload above the trunk centre, B (c_z = (m_r c_z + m_pyl h) / m)"),
])
"""Gains and robot constants of the tick (FMU parameters)."""

MEMORY = Layout("controller_memory", [
    Field("t", 1, "s", "controller time since start"),
    Field("p", 3, "m", "trunk position estimate (z: height above the stance feet), W"),
    Field("v", 3, "m/s", "trunk velocity estimate, W"),
    Field("foot_ref", 3 * N_LEGS, "m", "swing-foot references, H relative to the trunk centre"),
    Field("forces", 3 * N_LEGS, "N", "ground forces held for each foot, W"),
    Field("pair", 1, "", "standing pair at the last tick (-1 four feet, 0 A, 1 B)"),
    Field("ticks_since_mpc", 1, "ticks", "ticks since the last MPC solve"),
    Field("r_com", 3, "m", "CoM offset estimate, B"),
    Field("m_pyl", 1, "kg", "payload mass estimate"),
    Field("com_window", WINDOW_MAX, "1", "eq. 21 ring buffer of S_flag"),
    Field("com_index", 1, "", "next slot of the ring buffer"),
    Field("com_n", 1, "count", "N_{k-1} of eq. 21-22"),
    Field("m_r", 1, "kg", "robot mass m_r (measured while standing)"),
    Field("m_r_sum", 1, "N", "sum of total vertical force over the stand window"),
    Field("m_r_count", 1, "ticks", "samples in m_r_sum"),
    Field("fz_sum", 1, "N", "sum of total vertical force over the current half-cycle"),
    Field("fz_count", 1, "ticks", "samples in fz_sum"),
    Field("force_mass", 1, "kg", "mean total vertical force / g of the last half-cycle"),
    Field("force_ref", 1, "kg", "force_mass after the last identification (0: use m_r)"),
    Field("detections", 1, "", "consecutive half-cycles beyond the detection threshold"),
    Field("pyl_state", 1, "", "0 idle, 1 settling, 2 collecting (eq. 24)"),
    Field("pyl_sign", 1, "", "+1 load, -1 unload"),
    Field("pyl_timer", 1, "s", "time since the detection"),
    Field("c_old", 2, "m", "CoM estimate before the load/unload, B"),
    Field("s_ab", 1, "kg m^2", "eq. 24 running sum m_r (c_old - c_j).(c_j - c_pyl)"),
    Field("s_aa", 1, "m^2", "eq. 24 running sum |c_j - c_pyl|^2"),
    Field("s_n", 1, "ticks", "samples in the sums"),
    Field("detected_at", 1, "s", "time of the last load/unload detection (-1 none)"),
    Field("vz_start", 1, "m/s", "vertical velocity at the start of the half-cycle"),
    Field("c_hist", 6, "m", "CoM estimate at the last three touchdowns (newest first), B"),
    Field("imp_sum", 1, "N s", "vertical impulse over the collection window (impulse mode)"),
    Field("vz_col_start", 1, "m/s", "vertical velocity when the collection started"),
    Field("m_ref", 1, "kg", "trotting average of the half-cycle masses (0: use m_r)"),
    Field("cmd_prev", 3, "m/s, rad/s", "command of the previous tick"),
    Field("cmd_steady", 1, "s", "time since the command last changed"),
    Field("last_sensors", SENSORS.size, "", "last finite value of every sensor scalar"),
    Field("faults", len(FAULT_KINDS), "ticks", "fault counters, see FAULT_KINDS"),
    Field("safe_stop", 1, "", "1 once the attitude passed safe_tilt: damped stop, latched"),
    # swing-torque lead compensation of the actuator lag (issue 8, actuator-lag sweep)
    Field("swing_lead", N_JOINTS, "N m", "low-passed swing torques (lead filter state)"),
    # Issue 8, controller-side sensing (estimation/attitude.py, estimation/joint_velocity.py):
    Field("att_quat", 4, "1", "attitude filter: orientation q_WB [w, x, y, z]"),
    Field("gyro_bias", 3, "rad/s", "attitude filter: gyro-bias estimate, B"),
    Field("att_ready", 1, "", "attitude filter: 1 once roll and pitch were initialised"),
    Field("a_corr", 3, "m/s^2", "attitude filter: low-passed velocity-filter correction, W"),
    Field("att_carry", 3, "rad", "attitude filter: tilt error beyond the bound, carried over"),
    Field("q_prev", N_JOINTS, "rad", "joint angles of the last tick"),
    Field("dq_est", N_JOINTS, "rad/s", "filtered difference of the joint angles"),
    # Eq. 24 'settled' sampling trigger (issue 8, evaluation).
    Field("stl_count", 1, "stances", "stances in a row with a settled CoM estimate"),
    # Issue 9, wrench estimator (estimation/wrench.py, estimation/torque_offset.py):
    Field("wrench", WRENCH_MEMORY.size, "", "wrench estimator memory (layout WRENCH_MEMORY)"),
    Field("wrench_m_r", 1, "kg", "wrench mass estimate before the first load/unload"),
    Field("tau_cmd", N_JOINTS, "N m", "torque command of the last tick"),
    Field("tau_model", N_JOINTS, "N m", "torque command through the assumed actuator lag"),
    Field("tau_offset", N_JOINTS, "N m", "torque-sensor offset estimate"),
    # Issue 8, contact-aware stance (control/contact.py):
    Field("contact", N_LEGS, "1", "latched contact of the scheduled stance legs"),
    Field("gait_shift", 1, "s", "phase shift of the trot clock (strikes, control/gait.py)"),
    # Velocity integral of the foothold (control/swing.py velocity_integral):
    Field("v_int", 2, "m", "landing-point offset from the integrated velocity error, H"),
    # Issue 10, terrain (estimation/terrain.py):
    Field("terrain_n", 3, "1", "estimated unit normal of the ground plane, W"),
    Field("terrain_feet", 3 * N_LEGS, "m", "latest contact point of each leg, W (odometry "
          "origin)"),
    Field("terrain_p", 3, "m", "trunk position by the integrated velocity estimate, W"),
    Field("terrain_ready", 1, "", "1 once the ground plane was initialised"),
    # Legs' joint accelerations in eq. 20's tau_leg (controller.wrench.leg_acceleration):
    Field("dq_sel_prev", N_JOINTS, "rad/s", "the selected joint velocities of the last tick"),
    Field("ddq_est", N_JOINTS, "rad/s^2", "filtered difference of the selected joint "
          "velocities"),
])
"""Everything the controller remembers from one tick to the next."""

AUX = Layout("controller_aux", [
    Field("tau_free", N_JOINTS, "N m", "torques of swing legs (and of the stand distribution)"),
    Field("force_map", 9 * N_LEGS, "m", "per leg -J^T R_WB^T (row-major 3x3)"),
    Field("stance", N_LEGS, "1", "legs standing by schedule"),
    Field("fallback", 3 * N_LEGS, "N", "static distribution of the weight (failed QP), W"),
])
"""What ``controller_sense`` hands to ``controller_actuate`` within one tick."""

ESTIMATE = Layout("estimate", [
    Field("rpy", 3, "rad", "roll, pitch, yaw"),
    Field("v_H", 3, "m/s", "trunk velocity, H"),
    Field("height", 1, "m", "trunk height above the stance feet"),
    Field("stance", N_LEGS, "1", "scheduled stance"),
    Field("r_com", 3, "m", "CoM offset estimate, B"),
    Field("m_pyl", 1, "kg", "payload mass estimate"),
    Field("m_r", 1, "kg", "robot mass estimate m_r"),
    Field("contact_fz", N_LEGS, "N", "vertical ground force on each foot from J^-T tau (eq. 20)"),
    Field("s_flag", 1, "", "S_flag of eq. 19"),
    Field("force_mass", 1, "kg", "mean total vertical force / g of the last half-cycle"),
    Field("pyl_state", 1, "", "payload identification state"),
    Field("detected_at", 1, "s", "time of the last load/unload detection (-1 none)"),
    Field("faults", len(FAULT_KINDS), "ticks", "fault counters, see FAULT_KINDS"),
    Field("safe_stop", 1, "", "1 after a safe stop"),
    # Issue 9, wrench estimator (runs every tick whatever com_method; estimation/wrench.py):
    Field("wrench_m", 1, "kg", "wrench: total supported mass estimate"),
    Field("wrench_sigma_m", 1, "kg", "wrench: std of the mass"),
    Field("wrench_c", 2, "m", "wrench: CoM estimate [c_x, c_y], B"),
    Field("wrench_sigma_c", 2, "m", "wrench: std of c_x, c_y"),
    Field("wrench_p_pyl", 2, "m", "wrench: position of the last payload change, B"),
    Field("wrench_event", 1, "", "wrench: event confirmed this tick (0 none, 1 load, 2 unload, "
          "3 impact)"),
    Field("wrench_event_time", 1, "s", "wrench: estimated onset of that event (-1 none)"),
    Field("wrench_chi2", 1, "1", "wrench: chi-square of the horizontal force innovation"),
    Field("wrench_innov_z", 1, "N", "wrench: vertical force innovation (low-passed), W"),
    # Issue 10, terrain (estimation/terrain.py):
    Field("terrain_n", 3, "1", "estimated unit normal of the ground plane, W"),
    Field("terrain_angles", 2, "rad", "alpha, beta of eq. 1 from that normal"),
])
"""Outputs of the tick besides torques (logs, FMU outputs)."""


def controller_params(cfg: ControllerConfig, robot: RobotDescription) -> np.ndarray:
    """Pack :data:`CTRL_PARAMS` from the config and the robot description."""
    return CTRL_PARAMS.pack(dict(
        dt=1.0 / cfg.rate_hz, height=cfg.height, period=1.0 / cfg.gait.frequency_hz,
        step_height=cfg.gait.step_height, stand_time=cfg.gait.stand_time, k_v=cfg.swing.k_v,
        swing_kp=cfg.swing.kp, swing_kd=cfg.swing.kd, stand_kp=cfg.stand.kp,
        stand_kd=cfg.stand.kd, stand_kp_rot=cfg.stand.kp_rot, stand_kd_rot=cfg.stand.kd_rot,
        velocity_gain=cfg.estimator.velocity_gain, height_gain=cfg.estimator.height_gain,
        decimation=cfg.mpc.decimation, trunk_mass=cfg.trunk_mass,
        foot_radius=robot.foot_radius, tau_max=robot.torque_limits,
        adapt_com=float(cfg.adapt_com), identify_payload=float(cfg.identify_payload),
        k_py=cfg.com.k_py, k_dy=cfg.com.k_dy, k_px=cfg.com.k_px, k_dx=cfg.com.k_dx,
        window=cfg.com.window, dead_zone=cfg.com.dead_zone,
        force_threshold=cfg.com.force_threshold, stance_window=cfg.com.stance_window,
        steady_time=cfg.com.steady_time,
        pyl_samples=cfg.payload_id.samples,
        cabin=cfg.payload_id.cabin_position, detect_mass=cfg.payload_id.detect_mass,
        settle_time=cfg.payload_id.settle_time, stand_window=cfg.payload_id.stand_window,
        pyl_method=float(cfg.payload_id.method == "impulse"),
        safe_tilt=float(np.deg2rad(cfg.safety.max_tilt_deg)), safe_damping=cfg.safety.damping,
        lead_lag=cfg.swing.lead_lag, lead_target=cfg.swing.lead_target,
        leg_dynamics=float(cfg.leg_dynamics),
        attitude_filter=float(cfg.estimator.attitude == "filter"),
        attitude_gain=cfg.estimator.attitude_gain,
        joint_velocity_difference=float(cfg.estimator.joint_velocity == "difference"),
        joint_velocity_cutoff=cfg.estimator.joint_velocity_cutoff_hz,
        pyl_start=float(cfg.payload_id.start == "settled"),
        settled_stances=cfg.payload_id.settled_stances,
        settled_change=cfg.payload_id.settled_change,
        settle_timeout=cfg.payload_id.settle_timeout,
        k_cp=cfg.swing.k_cp, cp_dead_zone=cfg.swing.cp_dead_zone,
        com_method=float(cfg.com.method == "wrench"),
        **{"wrench_" + f.name: v for f, v in zip(
            WRENCH_PARAMS.fields,
            WRENCH_PARAMS.unpack(wrench_estimator(cfg, robot).params_vector()).values())
           if f.name not in _WRENCH_SHARED},
        torque_offset_time=cfg.wrench.torque_offset_time, actuator_lag=cfg.wrench.actuator_lag,
        contact_aware=float(cfg.gait.contact_aware), contact_clearance=cfg.gait.contact_clearance,
        contact_timeout=cfg.gait.contact_timeout, strike_error=cfg.gait.strike_error,
        strike_swing_min=cfg.gait.strike_swing_min, strike_remaining=cfg.gait.strike_remaining,
        k_i=cfg.swing.k_i, i_limit=cfg.swing.i_limit, i_error_max=cfg.swing.i_error_max,
        switch_guard=cfg.wrench.switch_guard,
        terrain_estimate=float(cfg.terrain.estimate), terrain_tau=cfg.terrain.time_constant,
        follow_pitch=cfg.terrain.follow_pitch, follow_roll=cfg.terrain.follow_roll,
        contact_speed=cfg.terrain.contact_speed, contact_reach=cfg.terrain.contact_reach,
        learn_guard=learn_guard(cfg, robot),
        leg_acceleration=float(cfg.wrench.leg_acceleration),
        ddq_cutoff=cfg.wrench.ddq_cutoff_hz, wrench_payload_height=cfg.wrench.payload_height))


def learn_guard(cfg: ControllerConfig, robot: RobotDescription) -> float:
    """The wrench estimator's learning guard after a stance switch, s (``switch_guard``, or 0
    when the legs are heavy: the four legs' mass over the robot's at least
    ``controller.wrench.heavy_legs`` with their dynamics removed, ``leg_dynamics``). The legs'
    touchdown / lift-off forces (no joint-acceleration term in eq. 20's tau_leg) cancel over a
    gait cycle only with the guard window's samples in (docs/robots.md)."""
    fraction = float(np.sum(robot.leg_masses)) / robot.total_mass
    heavy = cfg.leg_dynamics and fraction >= cfg.wrench.heavy_legs
    return min(cfg.wrench.heavy_legs_guard, cfg.wrench.switch_guard) if heavy \
        else cfg.wrench.switch_guard


def wrench_estimator(cfg: ControllerConfig, robot: RobotDescription) -> WrenchEstimator:
    """The wrench estimator's description from ``controller.wrench.*``, the tick, the trunk
    inertia and the nominal mass (issue 9)."""
    w = cfg.wrench
    names = ("c_z", "r_imu", "filter_tau", "sigma_force", "sigma_moment", "q_mass", "q_com",
             "min_support", "detect_mass", "cusum_threshold", "hold_time", "baseline_time",
             "arm_sigma", "impact_chi2", "impact_holdoff", "load_sigma_mass", "load_sigma_com",
             "com_limit", "sigma_floor", "sigma_friction", "friction_velocity")
    return WrenchEstimator(dt=1.0 / cfg.rate_hz,
                           inertia=tuple(float(x) for x in robot.trunk_inertia_diag),
                           m_nominal=cfg.trunk_mass, **{n: getattr(w, n) for n in names})


def initial_memory(cfg: ControllerConfig) -> np.ndarray:
    """Memory at power-on: standing at the nominal height, at rest."""
    wrench0 = WrenchEstimator(m_nominal=cfg.trunk_mass).initial_memory(cfg.trunk_mass)
    return MEMORY.pack(dict(p=[0.0, 0.0, cfg.height], pair=-1.0, wrench=wrench0,
                            wrench_m_r=cfg.trunk_mass,
                            ticks_since_mpc=float(cfg.mpc.decimation), m_r=cfg.trunk_mass,
                            detected_at=-1.0, cmd_steady=cfg.com.steady_time,
                            last_sensors=SENSORS.pack(dict(quat=[1.0, 0.0, 0.0, 0.0]),
                                                      default=0.0),
                            att_quat=[1.0, 0.0, 0.0, 0.0], contact=[1.0] * N_LEGS,
                            terrain_n=[0.0, 0.0, 1.0]),
                       default=0.0)


def build_sense_function(robot: RobotDescription, height: float) -> ca.Function:
    """``controller_sense``: estimation, gait, swing, stand, MPC input (see module doc).

    ``height`` (m) places the neutral footholds (feet under the thigh joints) of eq. 10.
    """
    mem = ca.SX.sym("mem", MEMORY.size)
    sens = ca.SX.sym("sensors", SENSORS.size)
    cmd_in = ca.SX.sym("command", COMMAND.size)
    par = ca.SX.sym("params", CTRL_PARAMS.size)
    M, P = MEMORY.unpack(mem), CTRL_PARAMS.unpack(par)
    # Fault: a NaN or Inf scalar is replaced by its last finite value (NaN fails the test).
    finite = ca.fabs(sens) < 1e300
    sens_ok = ca.if_else(finite, sens, M["last_sensors"])
    bad_frame = ca.sum1(finite) < SENSORS.size
    cmd_finite = ca.fabs(cmd_in) < 1e300
    bad_frame = ca.logic_or(bad_frame, ca.sum1(cmd_finite) < COMMAND.size)
    cmd = ca.if_else(cmd_finite, cmd_in, 0)
    S = SENSORS.unpack(sens_ok)
    dt, period = P["dt"], P["period"]
    leg_kin = leg_kinematics_function(robot)
    contact_point_forces = contact_point_forces_from_torques(robot)
    neutral_B = robot.home_foot_positions_B(height)

    t = M["t"] + dt
    use_filter = P["attitude_filter"] > 0.5
    R_pre = quat_to_rot(ca.if_else(use_filter, M["att_quat"], S["quat"]))
    # Trot clock, shifted ahead after a lateral strike (control/gait.py; the last tick's velocity
    # estimate in the heading frame of the current attitude).
    gait0 = trot_phase(t, period, P["stand_time"], M["gait_shift"])
    yaw_pre = ca.atan2(R_pre[1, 0], R_pre[0, 0])
    v_err_y = (rot_z(yaw_pre).T @ M["v"])[1] - cmd[1]
    gait_shift = strike_shift(M["gait_shift"], gait0.trotting, gait0.t_switch, gait0.t_swing,
                              v_err_y, P["strike_error"], P["strike_swing_min"],
                              P["strike_remaining"])
    gait = trot_phase(t, period, P["stand_time"], gait_shift)
    # Contact-aware stance (control/contact.py): a scheduled stance leg gets forces and odometry
    # weight once its foot is sensed down (kinematics, the last tick's height).
    kin_pre = leg_kin(S["q"])
    p_pre = ca.reshape(kin_pre[0], 3, N_LEGS).T
    stance_prev = ca.if_else(M["pair"] < 0, ca.DM.ones(N_LEGS),
                             ca.vertcat(*_stance_of_pair(M["pair"])))
    t_in_stance = period / 2 - gait.t_switch
    # Issue 8: attitude and joint velocities from the controller's own filters if selected.
    dq_diff = difference_velocity(S["q"], M["q_prev"], M["dq_est"], dt,
                                  P["joint_velocity_cutoff"], M["t"] < 0.5 * dt)
    dq = ca.if_else(P["joint_velocity_difference"] > 0.5, dq_diff, S["dq"])
    clearance = foot_clearance(p_pre, R_pre, M["p"][2], P["foot_radius"], M["terrain_n"])
    # Issue 10: a late foot at rest near the ground is down (uneven ground, control/contact.py).
    resting = foot_resting(p_pre, kin_pre[1], dq, R_pre, S["gyro"], M["v"], clearance,
                           P["contact_speed"], P["contact_reach"])
    contact = contact_update(M["contact"], gait.stance, stance_prev, gait.trotting, t_in_stance,
                             clearance, P["contact_aware"], P["contact_clearance"],
                             P["contact_timeout"], resting)
    late = gait.stance - contact          # scheduled stance, not yet in contact
    trust = odometry_trust(gait.stance, gait.trotting, t_in_stance, period / 2) * contact
    att = predict_attitude(M["att_quat"], M["gyro_bias"], M["att_ready"], S["gyro"], S["acc"],
                           dt)
    est = estimate_trunk(ca.if_else(use_filter, att.quat, S["quat"]),
                         ca.if_else(use_filter, att.w_B, S["gyro"]), S["acc"], S["q"], dq, trust,
                         M["p"], M["v"], leg_kin, dt, P["velocity_gain"], P["height_gain"],
                         P["foot_radius"], normal=M["terrain_n"])
    a_W, a_corr = trunk_acceleration(M["a_corr"], est.v_W, M["v"], est.R_WB, S["acc"], dt)
    att_next = correct_attitude(att, S["acc"], a_W, dt, P["attitude_gain"], 1 - gait.trotting,
                                M["att_carry"])
    R_WB, yaw = est.R_WB, est.rpy[2]
    tilted = ca.fmax(ca.fabs(est.rpy[0]), ca.fabs(est.rpy[1])) > P["safe_tilt"]
    safe_stop = ca.logic_or(M["safe_stop"] > 0.5, tilted)
    R_WH = rot_z(yaw)
    v_H_W = R_WH.T @ est.v_W   # heading frame of W (the logged estimate)
    # Issue 10, terrain (estimation/terrain.py): the ground plane through the stance feet. The
    # swing legs, the landing points and the MPC work in the terrain frame T (z along the
    # normal, R_WT = Ry(beta) Rx(alpha)) and its heading frame Ht = T turned by the trunk's yaw
    # in T; on flat ground (n = e_z) T = W and Ht = H.
    ter = terrain_step(M["terrain_n"], M["terrain_feet"], M["terrain_p"], M["terrain_ready"],
                       est.v_W, R_WB, est.p_BF, trust, dt, P["foot_radius"], P["terrain_tau"],
                       P["terrain_estimate"])
    alpha, beta = terrain_angles(ter.n)
    R_WT = terrain_rotation(ter.n)
    rpy_T = rot_to_rpy(R_WT.T @ R_WB)          # trunk attitude about the terrain
    R_TH = rot_z(rpy_T[2])
    R_WH = R_WT @ R_TH                          # Ht: the heading frame on the terrain
    R_HB = R_WH.T @ R_WB
    v_H = R_WH.T @ est.v_W
    w_T = R_WT.T @ est.w_W
    # Trunk reference: parallel to the terrain (follow 1) or level in W (follow 0), as roll and
    # pitch about T; the MPC and the stand see the attitude error against it.
    rp_level = rot_to_rpy(R_WT.T @ rot_z(yaw))[0:2]
    rpy_err = ca.vertcat(rpy_T[0] - (1 - P["follow_roll"]) * rp_level[0],
                         rpy_T[1] - (1 - P["follow_pitch"]) * rp_level[1], rpy_T[2])
    cmd_v = cmd[0:3]
    v_d_H = ca.vertcat(cmd_v[0], cmd_v[1], 0)
    height = est.p_W[2]
    (fa, ha), (fb, hb) = TROT_PAIRS
    touchdown = ca.logic_and(gait.trotting, gait.pair != M["pair"])
    # The legs' own dynamics (kinematics/leg_dynamics.py): tau = tau_leg - J^T F. Joint and trunk
    # angular accelerations neglected (measured: models/scalf3/README.md, "Prototype variant").
    zero12, zero3 = ca.DM.zeros(N_JOINTS), ca.DM.zeros(3)
    # dq and w_B: the selected joint velocities and the (bias-corrected) angular velocity.
    tau_leg = P["leg_dynamics"] * leg_dynamics_function(robot)(S["q"], dq, zero12, est.w_B,
                                                                 zero3, S["acc"])
    # Sensing only (the feed-forward keeps ddq = 0): the joint accelerations by a filtered
    # difference of dq, M(q) ddq added to tau_leg (the swing leg's inertial torque, the stance
    # leg's touchdown deceleration; docs/robots.md).
    ddq = difference_velocity(dq, M["dq_sel_prev"], M["ddq_est"], dt, P["ddq_cutoff"],
                              M["t"] < 0.5 * dt)
    tau_leg_s = P["leg_dynamics"] * leg_dynamics_function(robot)(
        S["q"], dq, P["leg_acceleration"] * ddq, est.w_B, zero3, S["acc"])
    S_net = dict(S, tau=S["tau"] - tau_leg_s)  # eq. 20 then reads F = -J^-T (tau - tau_leg)
    # Issue 10, slopes: eq. 20 at the contact point, the foot radius along the estimated ground
    # normal below each sphere centre (kinematics/leg.py contact_point_forces_from_torques; at
    # the centre a 15 deg slope's tangential forces read as +1.7 % of vertical support).
    d_B = ca.repmat(-P["foot_radius"] * (R_WB.T @ ter.n), N_LEGS, 1)

    def contact_forces(q, tau):
        return contact_point_forces(q, tau, d_B)

    ce = _com_and_payload(M, P, S_net, gait, R_WB, R_WH, v_H, cmd[0:3], t, touchdown, contact_forces)
    wr = _wrench_estimate(M, P, S, S_net["tau"], gait, contact, est, t, contact_forces, dq,
                          normal_W=ter.n)
    # controller.com.method selects the CoM and the mass (0 paper: eq. 17-24, 1 wrench; the
    # if_else keeps the paper's values bit for bit). The wrench estimator's values reach the
    # MPC only with controller.adapt_com (else the nominal CoM [0, 0, c_z]) and
    # controller.identify_payload (else the nominal mass trunk_mass, no payload); its filters
    # run whatever (logs, ESTIMATE's wrench_* outputs).
    use_wrench = P["com_method"] > 0.5
    wr_com = ca.if_else(P["adapt_com"] > 0.5, wr["r_com"], ca.vertcat(0, 0, P["wrench_c_z"]))
    wr_ident = P["identify_payload"] > 0.5
    r_com_B = ca.if_else(use_wrench, wr_com, ce["r_com"])
    m_r_sel = ca.if_else(use_wrench, ca.if_else(wr_ident, wr["m_r"], P["trunk_mass"]), ce["m_r"])
    m_pyl_sel = ca.if_else(use_wrench, ca.if_else(wr_ident, wr["m_pyl"], 0), ce["m_pyl"])
    c_xy_H = (R_HB @ r_com_B)[0:2]
    # The foothold's velocity integral runs with the wrench estimator only: the paper's eq. 17 is
    # itself an integral of the lateral velocity error, and two integrators of one error would
    # split the foothold offset between them and bias its c_y.
    v_int = velocity_integral(M["v_int"], v_H[0:2] - v_d_H[0:2], gait.trotting * (1 - safe_stop),
                              P["dt"], P["k_i"] * use_wrench, P["i_limit"], P["i_error_max"])

    # Issue 10: on inclined ground the gravity line through the trunk centre meets the ground
    # h tan(slope) downhill of the point under it; a diagonal stance pair balances only if
    # that point lies on its diagonal, so the footholds are centred on it (Fig. 3's compensation
    # with the CoM's projection along gravity; 0 on flat ground), Ht axes.
    G_H = R_TH.T @ gravity_vector(alpha, beta)
    c_terrain = -P["height"] * G_H[0:2] / G_H[2]

    # Swing legs: eq. 10 landing point, eq. 11 reference, VMC force -> torques.
    tau_free = ca.SX.zeros(N_JOINTS)
    foot_ref_next = ca.SX.zeros(3 * N_LEGS)
    land_H = []
    new_swing = []
    for i in range(N_LEGS):
        hip_H = R_HB @ ca.DM(neutral_B[i])
        land = landing_point(hip_H, v_H, v_d_H, w_T[2], cmd_v[2], period, P["k_v"],
                             c_xy_H + v_int + c_terrain,
                             P["k_cp"], P["cp_dead_zone"], P["height"])
        land_H.append(land)
        p_F_H = R_HB @ est.p_BF[i, :].T
        v_F_H = R_HB @ (ca.cross(est.w_B, est.p_BF[i, :].T) + est.v_BF[i, :].T)
        was_stance = ca.if_else(M["pair"] < 0, 1, _stance_of_pair(M["pair"])[i])
        lifted = ca.logic_and(gait.stance[i] < 0.5, was_stance > 0.5)
        new_swing.append(lifted)
        xy_prev = ca.if_else(lifted, p_F_H[0:2], M["foot_ref"][3 * i:3 * i + 2])
        # A late stance leg (scheduled, no contact yet) goes on with its swing, reaching down.
        t_sw = ca.if_else(late[i] > 0.5, late_swing_time(gait.t_switch, period), gait.t_swing)
        p_ref, v_ref = swing_reference(xy_prev, land, t_sw, period, dt, height,
                                       P["foot_radius"], P["step_height"])
        f_H = virtual_model_force(p_ref, v_ref, p_F_H, v_F_H, P["swing_kp"], P["swing_kd"])
        tau_i = est.J_B[i].T @ (R_HB.T @ f_H)
        # swing: J^T F_vmc + tau_leg; stance: tau_leg here, -J^T R^T F added by actuate
        tau_free[3 * i:3 * i + 3] = (1 - contact[i]) * tau_i + tau_leg[3 * i:3 * i + 3]
        foot_ref_next[3 * i:3 * i + 3] = ca.if_else(contact[i] > 0.5, p_F_H, p_ref)

    # Stance-force map tau = -J^T R_WB^T F (paper Sec. III), plus tau_leg held in tau_free.
    force_map = ca.SX.zeros(9 * N_LEGS)
    for i in range(N_LEGS):
        Mi = -est.J_B[i].T @ R_WB.T
        force_map[9 * i:9 * i + 9] = ca.reshape(Mi.T, 9, 1)

    # Foot positions relative to the trunk centre, W axes.
    r_W = ca.vertcat(*[(R_WB @ est.p_BF[i, :].T).T for i in range(N_LEGS)])
    r_com_W = R_WB @ r_com_B

    # Static distribution of a PD wrench over the scheduled stance feet: the four-foot stand
    # before the trot (all four stand then) and the fallback of a failed QP while trotting.
    mass = m_r_sel + m_pyl_sel
    wrench = stand_wrench(rpy_err, est.w_W, est.p_W, est.v_W, P["height"], mass, P["stand_kp"],
                          P["stand_kd"], P["stand_kp_rot"], P["stand_kd_rot"])
    static_forces = distribute_wrench(r_W - ca.repmat(r_com_W.T, N_LEGS, 1), gait.stance, wrench)

    # MPC input: current pair and the landing points of the next pair (eq. 10), terrain frame T
    # (W on flat ground); the MPC's forces come back in T (controller_actuate turns them to W).
    pair_now = ca.if_else(gait.trotting, gait.pair, 0)
    is_b = pair_now > 0.5
    r_T = r_W @ R_WT
    front, hind = ca.if_else(is_b, r_T[fb, :].T, r_T[fa, :].T), ca.if_else(is_b, r_T[hb, :].T,
                                                                            r_T[ha, :].T)
    ground_z = -height + P["foot_radius"]
    v_d_T = R_TH @ v_d_H

    def landing_T(leg):
        xy = land_H[leg]
        # Where the hip will be at touchdown: move along the command for the remaining time.
        return R_TH @ ca.vertcat(xy, 0) + v_d_T * gait.t_switch + ca.vertcat(0, 0, ground_z)

    nfront = ca.if_else(is_b, landing_T(fa), landing_T(fb))
    nhind = ca.if_else(is_b, landing_T(ha), landing_T(hb))
    # X(0) in the order of TRUNK_STATE, in T, with eq. 1's G(alpha, beta) of the estimated
    # terrain; the attitude as its error against the trunk reference (the MPC's reference
    # attitude is [0, 0, yaw]: parallel to T).
    x0 = ca.vertcat(rpy_err, R_WT.T @ est.p_W, w_T, R_WT.T @ est.v_W,
                    gravity_vector(alpha, beta))
    assert x0.numel() == TRUNK_STATE.size
    mpc_input = ca.vertcat(x0, cmd_v, P["height"] - P["foot_radius"], front, hind, nfront, nhind,
                           gait.t_switch, period / 2, r_com_B,
                           m_r_sel + m_pyl_sel - P["trunk_mass"])
    assert mpc_input.numel() == MPC_INPUT.size

    # A late foot that touches gets the held forces of its pair; solve again then.
    arrived = ca.sum1(contact * (1 - M["contact"]) * stance_prev) > 0.5
    due = ca.logic_and(gait.trotting, ca.logic_or(ca.logic_or(touchdown, arrived),
                                                  M["ticks_since_mpc"] + 1 >= P["decimation"]))

    forces_held = ca.if_else(gait.trotting, _mask_forces(M["forces"], gait.stance),
                             static_forces)
    faults = M["faults"] + ca.vertcat(bad_frame, 0, 0, ca.logic_and(tilted, M["safe_stop"] < 0.5))
    # Safe stop (latched): no stance forces, every joint damped.
    tau_free = ca.if_else(safe_stop, -P["safe_damping"] * dq, tau_free)
    stance_out = ca.if_else(safe_stop, ca.DM.zeros(N_LEGS), contact)
    due = ca.logic_and(due, 1 - safe_stop)
    mem_next = MEMORY.pack_sx(dict(
        t=t, p=est.p_W, v=est.v_W, foot_ref=foot_ref_next, forces=forces_held, pair=gait.pair,
        ticks_since_mpc=M["ticks_since_mpc"] + 1, last_sensors=sens_ok, faults=faults,
        safe_stop=safe_stop, swing_lead=M["swing_lead"], att_quat=att_next.quat,
        gyro_bias=att_next.bias, att_ready=att_next.ready, a_corr=a_corr,
        att_carry=att_next.carry, q_prev=S["q"], dq_est=dq_diff,
        **{k: ce[k] for k in _ESTIMATOR_MEMORY}, wrench=wr["mem"], wrench_m_r=wr["m_r"],
        tau_cmd=M["tau_cmd"], tau_model=wr["tau_model"], tau_offset=wr["tau_offset"],
        contact=contact, gait_shift=gait_shift, v_int=v_int, terrain_n=ter.n,
        terrain_feet=ter.feet, terrain_p=ter.p, terrain_ready=ter.ready,
        dq_sel_prev=dq, ddq_est=ddq))
    aux = AUX.pack_sx(dict(tau_free=tau_free, force_map=force_map, stance=stance_out,
                           fallback=static_forces))
    estimate = ESTIMATE.pack_sx(dict(
        rpy=est.rpy, v_H=v_H_W, height=height, stance=gait.stance, r_com=r_com_B,
        m_pyl=m_pyl_sel, m_r=m_r_sel, contact_fz=ce["contact_fz"], s_flag=ce["s_flag"],
        force_mass=ce["force_mass"], pyl_state=ce["pyl_state"], detected_at=ce["detected_at"],
        faults=faults, safe_stop=safe_stop, wrench_m=wr["out"]["m"],
        wrench_sigma_m=wr["out"]["sigma_m"], wrench_c=wr["out"]["c"],
        wrench_sigma_c=wr["out"]["sigma_c"], wrench_p_pyl=wr["out"]["p_pyl"],
        wrench_event=wr["out"]["event"], wrench_event_time=wr["out"]["event_time"],
        wrench_chi2=wr["out"]["chi2_h"], wrench_innov_z=wr["out"]["innov_z"],
        terrain_n=ter.n, terrain_angles=ca.vertcat(alpha, beta)))
    # cse: the leg Jacobians and their J^-T are built by the leg kinematics, eq. 20 (twice: the
    # paper's estimator reads the raw torques, the wrench estimator the offset-corrected ones)
    # and the leg dynamics; merging the identical subexpressions removes ~14 % of the tick's
    # instructions without changing a result.
    return ca.Function("controller_sense", [mem, sens, cmd_in, par],
                       [mem_next, mpc_input, due, aux, estimate],
                       ["mem", "sensors", "command", "params"],
                       ["mem_next", "mpc_input", "due", "aux", "estimate"], {"cse": True})


_ESTIMATOR_MEMORY = ("r_com", "m_pyl", "com_window", "com_index", "com_n", "m_r", "m_r_sum",
                     "m_r_count", "fz_sum", "fz_count", "force_mass", "force_ref", "detections",
                     "pyl_state", "pyl_sign", "pyl_timer", "c_old", "s_ab", "s_aa", "s_n",
                     "detected_at", "vz_start", "c_hist", "imp_sum", "vz_col_start", "m_ref", "cmd_prev", "cmd_steady",
                     "stl_count")


def _com_and_payload(M, P, S, gait, R_WB, R_WH, v_H, cmd_v, t, touchdown, contact_forces):
    v_z = v_H[2]
    """CoM estimation (eq. 17, 19-22) and mass / payload identification (eq. 20, 23-24).

    Returns the new values of the estimator memory fields (and a few outputs) by name.
    """
    dt = P["dt"]
    F_B = contact_forces(S["q"], S["tau"])                                   # eq. 20
    fz = ca.vertcat(*[(R_WB @ F_B[3 * i:3 * i + 3])[2] for i in range(N_LEGS)])
    (fa, ha), (fb, hb) = TROT_PAIRS
    pair_b = gait.pair > 0.5
    adapt = P["adapt_com"] * gait.trotting
    half = P["period"] / 2
    phase = (half - gait.t_switch) / half          # 0 at touchdown, 1 at lift-off
    # While the command changes the MPC accelerates the trunk: its front/hind split then says
    # nothing about the CoM, so eq. 19 waits steady_time after the last change.
    changed = ca.mmax(ca.fabs(cmd_v - M["cmd_prev"])) > 1e-9
    steady = ca.if_else(changed, 0, M["cmd_steady"] + dt)
    a_H = R_WH.T @ (R_WB @ S["acc"] + ca.vertcat(0, 0, -GRAVITY))
    c_y = update_c_y(M["r_com"][1], v_H[1] - cmd_v[1], a_H[1], dt, P["k_py"], P["k_dy"], adapt)
    cx = update_c_x(M["r_com"][0], ca.if_else(pair_b, fz[fb], fz[fa]),
                    ca.if_else(pair_b, fz[hb], fz[ha]), M["com_window"], M["com_index"],
                    M["com_n"], P["window"], dt, P["k_px"], P["k_dx"], P["dead_zone"][0],
                    P["dead_zone"][1], P["force_threshold"], adapt,
                    settled=ca.logic_and(ca.logic_and(phase >= P["stance_window"][0],
                                                      phase <= P["stance_window"][1]),
                                         steady >= P["steady_time"]))
    c_xy = ca.vertcat(clamp_com(cx.c_xy), clamp_com(c_y))

    # m_r: mean total vertical force over the end of the four-foot stand.
    ident = P["identify_payload"] > 0.5
    fz_total = ca.sum1(fz)
    in_window = ca.logic_and(1 - gait.trotting, t > P["stand_time"] - P["stand_window"])
    m_r_sum = M["m_r_sum"] + in_window * fz_total
    m_r_count = M["m_r_count"] + in_window
    m_r = ca.if_else(ca.logic_and(ident, m_r_count > 0),
                     m_r_sum / (ca.fmax(m_r_count, 1) * GRAVITY), P["trunk_mass"])

    # Load / unload detection on half-cycle means of the total vertical force.
    # Impulse over the half-cycle = m (g T + delta v_z): removing the vertical-momentum change
    # (estimated velocity) makes the mean exact even when the trunk bobs (beyond the paper).
    complete = ca.logic_and(touchdown, M["fz_count"] > 0)
    span = ca.fmax(M["fz_count"], 1) * dt
    dvz = v_z - M["vz_start"]
    force_mass = ca.if_else(complete, M["fz_sum"] * dt / (GRAVITY * span + dvz),
                            M["force_mass"])
    fz_sum = ca.if_else(touchdown, 0, M["fz_sum"]) + gait.trotting * fz_total
    fz_count = ca.if_else(touchdown, 0, M["fz_count"]) + gait.trotting
    force_ref = ca.if_else(M["force_ref"] > 0, M["force_ref"], m_r)
    change = force_mass - force_ref
    beyond = ca.fabs(change) > P["detect_mass"]
    detections = ca.if_else(complete, ca.if_else(beyond, M["detections"] + 1, 0),
                            M["detections"])
    state = M["pyl_state"]
    # Trotting reference of the supported mass: a slow average of the half-cycle masses while
    # nothing is being identified (the baseline the impulse mode subtracts).
    m_ref = ca.if_else(M["m_ref"] > 0, M["m_ref"], m_r)
    m_ref_next = ca.if_else(ca.logic_and(ca.logic_and(complete, state < 0.5), 1 - beyond),
                            m_ref + 0.2 * (force_mass - m_ref), m_ref)
    detect = ca.logic_and(ca.logic_and(complete, detections >= 2),
                          ca.logic_and(state < 0.5, ident))

    # Identification (eq. 24) from running sums. c_old is the estimate three touchdowns ago:
    # detection needs two loaded half-cycles, and the estimate starts moving with the load.
    settling, collecting = state == SETTLING, state == COLLECTING
    timer = ca.if_else(detect, 0, M["pyl_timer"] + dt)
    m_before = m_r + M["m_pyl"]
    ab, aa = eq24_terms(c_xy, M["c_old"], P["cabin"], m_before)
    s_ab = ca.if_else(detect, 0, M["s_ab"] + collecting * ab)
    s_aa = ca.if_else(detect, 0, M["s_aa"] + collecting * aa)
    s_n = ca.if_else(detect, 0, M["s_n"] + collecting)
    finish = ca.logic_and(collecting, s_n >= P["pyl_samples"])
    # "impulse" mode (beyond the paper): the same n samples, weighed by their vertical impulse.
    # Start of the n samples: after settle_time ('timer'), or ('settled') once the CoM estimate
    # has settled (a small change over a gait cycle at settled_stances touchdowns in a row), at the
    # latest after settle_timeout: eq. 24 needs the adapted estimate (the paper's Sec. IV-C).
    stl_count = settled_trigger(M["stl_count"], c_xy, M["c_hist"][2:4], touchdown, detect,
                                P["settled_change"])
    waited = timer >= P["settle_time"]
    settled = ca.logic_or(stl_count >= P["settled_stances"], timer >= P["settle_timeout"])
    start = ca.logic_and(settling, ca.if_else(P["pyl_start"] > 0.5,
                                              ca.logic_and(waited, settled), waited))
    imp = ca.if_else(start, 0, M["imp_sum"] + collecting * fz_total * dt)
    vz0 = ca.if_else(start, v_z, M["vz_col_start"])
    m_impulse = imp / (GRAVITY * ca.fmax(s_n, 1) * dt + (v_z - vz0)) - m_ref
    m_shift = eq24_solution(s_ab, s_aa, M["pyl_sign"])
    m_imp = ca.if_else(M["pyl_sign"] > 0, ca.fmax(m_impulse, 0), ca.fmin(m_impulse, 0))
    m_new = ca.if_else(P["pyl_method"] > 0.5, m_imp, m_shift)
    m_pyl = ca.if_else(finish, M["m_pyl"] + m_new, M["m_pyl"])
    new_state = ca.if_else(detect, SETTLING,
                           ca.if_else(start, COLLECTING, ca.if_else(finish, IDLE, state)))
    return dict(
        r_com=ca.vertcat(c_xy, 0), m_pyl=m_pyl, com_window=cx.window, com_index=cx.index,
        com_n=cx.n_sum, m_r=m_r, m_r_sum=m_r_sum, m_r_count=m_r_count, fz_sum=fz_sum,
        fz_count=fz_count, force_mass=force_mass,
        force_ref=ca.if_else(finish, force_mass, force_ref),
        detections=ca.if_else(detect, 0, detections), pyl_state=new_state,
        pyl_sign=ca.if_else(detect, ca.sign(change), M["pyl_sign"]), pyl_timer=timer,
        c_old=ca.if_else(detect, M["c_hist"][4:6], M["c_old"]), s_ab=s_ab, s_aa=s_aa, s_n=s_n,
        c_hist=ca.if_else(touchdown, ca.vertcat(c_xy, M["c_hist"][0:4]), M["c_hist"]),
        detected_at=ca.if_else(detect, t, M["detected_at"]), contact_fz=fz, s_flag=cx.s_flag,
        vz_start=ca.if_else(touchdown, v_z, M["vz_start"]), imp_sum=imp, vz_col_start=vz0,
        cmd_prev=cmd_v, cmd_steady=steady, stl_count=stl_count,
        m_ref=ca.if_else(finish, m_ref + m_new, m_ref_next))


SWITCH_GUARD_S = 0.10
"""Scalf-III's ``controller.wrench.switch_guard`` (the parameter ``switch_guard``): the wrench
estimator neither learns nor tests for events this long after each stance switch, s: three of its filter time constants (60 ms, measured with the clock gait) plus the ~40 ms by
which the contact-aware stance lands later under the realistic plant (control/contact.py).
Set on tuning cases (com-offset seeds 0 and 3, realistic trot-forward, prototype
trot-sideways): with 60 ms the merged gait left V-A's wrench c_x 0.64-1.1 cm off; 90-100 ms
0.26-0.44 cm. See :func:`_wrench_estimate`."""


def _wrench_estimate(M, P, S, tau_net, gait, contact, est, t, contact_forces, dq,
                     normal_W) -> dict:
    """The wrench estimator's tick inside ``controller_sense`` (issue 9; docs/theory.md recipe).

    ``tau_net`` (12,) N m: the measured torques with the legs' own dynamics removed (eq. 20).
    The torque-sensor offset (estimation/torque_offset.py) is subtracted here only. Returns by
    name: ``mem`` (WRENCH_MEMORY), ``out`` (WRENCH_OUTPUT unpacked), ``r_com`` (3,) B,
    ``m_r`` (mass before the first load/unload) and ``m_pyl`` (m - m_r), kg, and the offset
    calibration's ``tau_model``, ``tau_offset`` (12,) N m.
    """
    tau_corr, tau_model, tau_offset = torque_offset_step(
        tau_net, M["tau_cmd"], M["tau_model"], M["tau_offset"], P["dt"], P["actuator_lag"],
        P["torque_offset_time"], M["t"] < 0.5 * P["dt"])
    F_B = contact_forces(S["q"], tau_corr)                                   # eq. 20
    R_WB = est.R_WB
    # Ground forces of the stance feet in contact (a swing leg's, or a late stance leg's, J^-T tau
    # is its swing force, control/contact.py) and
    # the contact points (foot centre minus the foot radius along the ground normal), W axes.
    f_W = ca.vertcat(*[contact[i] * (R_WB @ F_B[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    # Switch guard: with an actuator lag the old pair unloads ~10-15 ms after the scheduled
    # switch, so for a moment the scheduled forces miss (or, with a force-based contact test,
    # double count) ~700 N; measured on trot-in-place (realistic plant) as a chi-square of
    # 260-680 at every switch (impact alarms). For SWITCH_GUARD_S after a switch the estimator
    # gets zero stance weights: no update, no event test (its low-passes keep running).
    since = P["period"] / 2 - gait.t_switch
    guard = ca.logic_and(gait.trotting, since < P["switch_guard"])
    # Split guard: the event tests keep switch_guard, the learning its own (learn_guard).
    learn_off = ca.logic_and(gait.trotting, since < P["learn_guard"])
    stance_w = contact * (1 - learn_off)
    # (issue 10: along the estimated ground normal ``normal_W`` (3,) W)
    r_W = ca.vertcat(*[R_WB @ est.p_BF[i, :].T - P["foot_radius"] * normal_W
                       for i in range(N_LEGS)])
    # Friction patterns (the friction-aware balance): eq. 20 of tanh(dq / v) and of dq (dq: the
    # selected joint velocities), for the feet in contact, W axes.
    P_c = contact_forces(S["q"], ca.tanh(dq / P["wrench_friction_velocity"]))
    P_v = contact_forces(S["q"], dq)
    phi_c_W = ca.vertcat(*[contact[i] * (R_WB @ P_c[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    phi_v_W = ca.vertcat(*[contact[i] * (R_WB @ P_v[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    inputs = WRENCH_INPUT.pack_sx(dict(t=t, stance=stance_w, f_W=f_W, r_W=r_W, acc=S["acc"],
                                       gyro=est.w_B, R_WB=ca.reshape(R_WB.T, 9, 1),
                                       phi_c_W=phi_c_W, phi_v_W=phi_v_W,
                                       event_guard=guard))
    # Issue 10, slopes: c_z of trunk + identified payload, the payload at payload_height (last
    # tick's masses). On inclined ground c_z x F is not ~0 and c_z unobservable (one gravity
    # direction): a c_z error dz biases c_x by dz tan(slope) (0.56 cm for V-E's 60 kg, 0.125 m
    # high, on 15 deg); on flat ground nothing changes.
    W0 = WRENCH_MEMORY.unpack(M["wrench"])
    _, m_pyl_prev = _robot_and_payload(W0["m"], W0["m_base"], W0["n_events"])
    m_prev = ca.fmax(W0["m"], 1.0)
    c_z = ((m_prev - m_pyl_prev) * P["wrench_c_z"] + m_pyl_prev * P["wrench_payload_height"]) \
        / m_prev
    values = {f.name: P[_WRENCH_SHARED.get(f.name, "wrench_" + f.name)]
              for f in WRENCH_PARAMS.fields}
    values["c_z"] = c_z
    params = WRENCH_PARAMS.pack_sx(values)
    mem_next, out = build_wrench_function()(M["wrench"], inputs, params)
    o = WRENCH_OUTPUT.unpack(out)
    W = WRENCH_MEMORY.unpack(mem_next)
    m_r, m_pyl = _robot_and_payload(o["m"], o["m_base"], W["n_events"])
    return dict(mem=mem_next, out=o, r_com=ca.vertcat(o["c"], c_z), m_r=m_r,
                m_pyl=m_pyl, tau_model=tau_model, tau_offset=tau_offset)


def _robot_and_payload(m, m_base, n_events):
    """(m_r, m_pyl) of the wrench estimator's total mass ``m`` (kg): m_r is the mass before the
    first load/unload, refined by the filter since (``m_base``; ``m`` itself before any change,
    counted in ``n_events`` [load, unload, impact]), and m_pyl = m - m_r."""
    m_r = ca.if_else((n_events[0] + n_events[1]) < 0.5, m, m_base)
    return m_r, m - m_r


def _stance_of_pair(pair) -> list:
    """Stance flags (4 expressions) of a pair index (0 A, 1 B)."""
    out = [0] * N_LEGS
    for p, legs in enumerate(TROT_PAIRS):
        for leg in legs:
            out[leg] = pair if p == 1 else 1 - pair
    return out


def _mask_forces(forces, stance) -> ca.SX:
    return ca.vertcat(*[forces[3 * i:3 * i + 3] * stance[i] for i in range(N_LEGS)])


def _swing_lead(tau_free, state, stance, safe_stop, P) -> tuple[ca.SX, ca.SX]:
    """Lead compensation of a first-order actuator lag on the swing-leg torques.

    The actuator's lag ``T = lead_lag`` is, per tick ``dt``, ``y[k] = a y[k-1] + (1 - a) u[k]``
    with ``a = exp(-dt / T)``. The lead ``D(z) = (1 - b) (1 - a z^-1) / ((1 - a) (1 - b z^-1))``,
    ``b = exp(-dt / T_e)`` with ``T_e = lead_target``, cancels that pole: actuator and lead
    together are the lag ``(1 - b) / (1 - b z^-1)`` of time constant ``T_e``. Split into a
    low-pass ``l[k] = l[k-1] + (1 - b) (u[k] - l[k-1])`` (state ``swing_lead``):
    ``out = u + g (u - l)``, ``g = (a - b) / (b (1 - a))`` (about ``T / T_e - 1``).
    Applied to swing legs only (stance torques come from the MPC forces, which step at every
    solve), not during the safe stop; ``T <= T_e`` leaves the torques unchanged, bit for bit.
    Returns (torques (12,), new state (12,)), N m.
    """
    T, Te = P["lead_lag"], P["lead_target"]
    on = T > Te
    a = ca.exp(-P["dt"] / ca.fmax(T, 1e-6))
    b = ca.exp(-P["dt"] / ca.fmax(Te, 1e-6))
    lp = state + (1 - b) * (tau_free - state)
    gain = ca.if_else(on, (a - b) / (b * (1 - a)), 0)
    swing = ca.vertcat(*[ca.repmat(1 - stance[i], 3, 1) for i in range(N_LEGS)]) * (1 - safe_stop)
    out = ca.if_else(on, tau_free + swing * gain * (tau_free - lp), tau_free)
    return out, lp


def build_actuate_function() -> ca.Function:
    """``controller_actuate``: new MPC forces (if solved) -> stance torques, limits."""
    mem = ca.SX.sym("mem", MEMORY.size)
    aux = ca.SX.sym("aux", AUX.size)
    u0 = ca.SX.sym("u0", 6)
    solved = ca.SX.sym("solved")
    par = ca.SX.sym("params", CTRL_PARAMS.size)
    M, A, P = MEMORY.unpack(mem), AUX.unpack(aux), CTRL_PARAMS.unpack(par)
    is_b = M["pair"] > 0.5
    (fa, ha), (fb, hb) = TROT_PAIRS
    new = ca.SX.zeros(3 * N_LEGS)
    R_WT = terrain_rotation(M["terrain_n"])   # the MPC solved in the terrain frame T (issue 10)
    for leg, (src_a, src_b) in {fa: (0, None), ha: (1, None), fb: (None, 0), hb: (None, 1)}.items():
        src = src_a if src_a is not None else src_b
        f = R_WT @ u0[3 * src:3 * src + 3]
        on = is_b if src_b is not None else 1 - is_b
        new[3 * leg:3 * leg + 3] = on * f
    # solved: 1 new forces, 0 no solve this tick (hold), -1 the QP failed (fallback).
    forces = ca.if_else(solved > 0.5, new, ca.if_else(solved < -0.5, A["fallback"], M["forces"]))
    tau_swing, lead_state = _swing_lead(A["tau_free"], M["swing_lead"], A["stance"],
                                        M["safe_stop"], P)
    tau = tau_swing
    for i in range(N_LEGS):
        Mi = ca.reshape(A["force_map"][9 * i:9 * i + 9], 3, 3).T
        tau[3 * i:3 * i + 3] += A["stance"][i] * (Mi @ forces[3 * i:3 * i + 3])
    clipped = ca.sum1(ca.fabs(tau) > P["tau_max"]) > 0
    tau = ca.fmin(ca.fmax(tau, -P["tau_max"]), P["tau_max"])
    ticks = ca.if_else(ca.fabs(solved) > 0.5, 0, M["ticks_since_mpc"])
    faults = M["faults"] + ca.vertcat(0, solved < -0.5, clipped, 0)
    fields = {f.name: M[f.name] for f in MEMORY.fields}
    fields.update(forces=forces, ticks_since_mpc=ticks, faults=faults, swing_lead=lead_state,
                  tau_cmd=tau)
    mem_next = MEMORY.pack_sx(fields)
    return ca.Function("controller_actuate", [mem, aux, u0, solved, par], [mem_next, tau],
                       ["mem", "aux", "u0", "solved", "params"], ["mem_next", "tau"])


@functools.lru_cache(maxsize=4)
def controller_functions(robot: RobotDescription, height: float, mpc_problem: MpcProblem
                         ) -> tuple[MpcSolver, tuple[ca.Function, ca.Function, ca.Function]]:
    """The MPC solver and the three functions of :attr:`Controller.FUNCTION_NAMES`, built once
    per process for each (robot, height, MPC problem).

    Building the graphs takes ~1 s, and every number that differs between runs of one robot
    (gains, estimator settings, the payload prior) is in the parameter vectors, not in the
    graph: a Dask worker or a test session that runs many scenarios builds them once. The
    functions are immutable; each :class:`Controller` wraps them with buffers of its own.
    """
    mpc = MpcSolver.build(mpc_problem)
    return mpc, (build_sense_function(robot, height), mpc.mpc_step, build_actuate_function())


@dataclass(frozen=True)
class ControllerProblem:
    """Description of the controller: config and robot; no side effects."""

    cfg: ControllerConfig
    robot: RobotDescription

    @classmethod
    def from_config(cls, cfg: ControllerConfig, robot: RobotDescription | None = None):
        """From the controller section and a robot (default: the simulation model)."""
        return cls(cfg=cfg, robot=robot or load_robot())

    @classmethod
    def from_scenario(cls, cfg: ScenarioConfig) -> ControllerProblem:
        """The controller of a scenario, with the robot its plant simulates
        (:func:`~scalf_casadi.kinematics.robot.robot_description`, ``robot.variant``)."""
        return cls(cfg=cfg.controller, robot=robot_description(cfg))


class BackendUnavailable(RuntimeError):
    """The requested backend cannot be loaded here (e.g. no C compiler); the controller then
    runs on CasADi's virtual machine."""


FunctionLoader = Callable[[str, list], dict]
"""``loader(name, functions) -> {function name: callable}``: builds and loads the controller's
CasADi functions as compiled code (injected by ``sim.backends``; control does not know how it is
compiled). Each callable takes the inputs positionally and returns the outputs (numpy vectors).
An entry ``"scalf_step"`` with ``raw_call`` and the context's buffers (``codegen.tick.CTick``:
the C tick) makes :class:`Controller` run each tick as that one call. Raises
:class:`BackendUnavailable`."""


class VmFunction:
    """A CasADi function on CasADi's virtual machine with the loader's call interface."""

    def __init__(self, f: ca.Function) -> None:
        self.name = f.name()
        self._f = f

    def __call__(self, *args) -> list[np.ndarray]:
        out = self._f.call([ca.DM(np.ravel(a)) for a in args])
        return [o.full().ravel() for o in out]


class Controller:
    """The built controller: the three functions, parameter vectors and the explicit memory.

    ``step(sensors, command) -> tau`` runs one tick; ``mem`` (layout :data:`MEMORY`) is the
    whole controller state. ``backend`` "compiled" runs the functions as generated C through
    ``loader`` (see :data:`FunctionLoader`; ``scalf_casadi.sim.backends.build_controller``
    injects the one of ``codegen``); "casadi" runs the same graphs on CasADi's virtual machine.
    A loader that raises :class:`BackendUnavailable` (no C compiler) falls back to "casadi" with
    a warning.

    After :meth:`step`: ``last_estimate`` (ESTIMATE), ``last_solve_s`` (the MPC's wall time, s,
    or None without a solve this tick), ``last_mpc_input`` (MPC_INPUT of that solve) and
    :attr:`forces` (12,) the ground forces asked, W, N; with compiled functions these are the
    buffers themselves, valid until the next tick (copy to keep).
    """

    FUNCTION_NAMES = ("controller_sense", "mpc_step", "controller_actuate")

    def __init__(self, problem: ControllerProblem, backend: str | None = None,
                 loader: FunctionLoader | None = None) -> None:
        cfg, robot = problem.cfg, problem.robot
        self.problem = problem
        self.mpc, functions = controller_functions(robot, cfg.height,
                                                   MpcProblem.from_config(cfg.mpc))
        self.functions = list(functions)
        self.backend = backend or cfg.backend
        self._sense, self._mpc, self._actuate = self._load(self.backend, loader)
        self._params = controller_params(cfg, robot)
        inertia = (robot.trunk_inertia_diag if cfg.body_inertia == "trunk" else
                   np.diag(robot.composite_inertia_B(robot.home_joint_angles(cfg.height))))
        self.mpc_params = self.mpc.problem.params_vector(cfg.mpc, cfg.trunk_mass, inertia)
        self._mem = initial_memory(cfg)
        self.last_solve_s: float | None = None
        self.last_estimate = np.zeros(ESTIMATE.size)
        self.last_mpc_input: np.ndarray | None = None
        self.last_status = 0
        self._fail_next_solve = False
        self._chained = self._chain()

    def _load(self, backend: str, loader: FunctionLoader | None) -> list:
        self._tick = None
        if backend == "compiled":
            if loader is None:
                raise ValueError("the 'compiled' backend needs a loader: build the controller "
                                 "with scalf_casadi.sim.backends.build_controller")
            try:
                fns = loader("scalf_controller", self.functions)
                self._tick = fns.get("scalf_step")
                return [fns[n] for n in self.FUNCTION_NAMES]
            except BackendUnavailable as e:
                warnings.warn(f"{e}: running the controller on CasADi's virtual machine",
                              stacklevel=3)
                self.backend = "casadi"
        elif backend != "casadi":
            raise ValueError(f"backend {backend!r} is not 'compiled' or 'casadi'")
        return [VmFunction(f) for f in self.functions]

    def _chain(self) -> bool:
        """Run every tick as the C tick's one ``scalf_step`` (the loader's ``"scalf_step"``,
        see :data:`FunctionLoader`): the parameter vectors and the memory become views of its
        context (copied in once). Returns whether the loader gave one (else :meth:`step` calls
        the three functions one by one, with the same rules)."""
        tick = self._tick
        if tick is None or not hasattr(tick, "raw_call"):
            return False
        tick.params[:] = self._params
        tick.mpc_params[:] = self.mpc_params
        tick.mem[:] = self._mem
        self._params, self.mpc_params, self._mem = tick.params, tick.mpc_params, tick.mem
        self.last_estimate = tick.estimate
        self._tick_fn, self._tick_args = tick.raw_call
        self._tick_io = (tick.sensors, tick.command, tick.tau, tick.status, tick.mpc_input)
        self.step = self._step_chained  # the hot path without the dispatch (same signature)
        return True

    @property
    def mem(self) -> np.ndarray:
        """(MEMORY.size,) the controller's memory (the buffer the next tick reads)."""
        return self._mem

    @mem.setter
    def mem(self, value: np.ndarray) -> None:
        if self._chained:
            self._mem[:] = value
        else:
            self._mem = np.array(value, dtype=float)

    @property
    def params(self) -> np.ndarray:
        """(CTRL_PARAMS.size,) the controller's parameters."""
        return self._params

    @params.setter
    def params(self, value: np.ndarray) -> None:
        if self._chained:
            self._params[:] = value
        else:
            self._params = np.array(value, dtype=float)

    @property
    def forces(self) -> np.ndarray:
        """(12,) ground force asked of each foot (legs FL FR RL RR x (x, y, z)), W, N."""
        return self._mem[_FORCES]

    def step(self, sensors: np.ndarray, command: np.ndarray) -> np.ndarray:
        """One tick. sensors: (SENSORS.size,), command: (3,) -> tau (12,), N m."""
        if self._chained:
            return self._step_chained(sensors, command)
        mem1, mpc_in, due, aux, est = self._sense(self._mem, sensors, command, self._params)
        solved = 0.0
        u0 = _ZERO_U
        self.last_solve_s = None
        if due[0] > 0.5:
            self.last_mpc_input = mpc_in
            t0 = time.perf_counter()
            u0, _, status = self._mpc(mpc_in, self.mpc_params)
            self.last_solve_s = time.perf_counter() - t0
            self.last_status = int(status[0])
            if self._fail_next_solve:  # fault injection (tests, issue 5): as if the QP failed
                self.last_status, self._fail_next_solve = FORCED_FAILURE, False
            solved = 1.0 if self.last_status == 0 else -1.0
        self.last_estimate = est.copy()
        mem, tau = self._actuate(mem1, aux, u0, solved, self._params)
        self._mem = mem.copy()
        return tau.copy()

    def _step_chained(self, sensors: np.ndarray, command: np.ndarray) -> np.ndarray:
        """:meth:`step` as one call of the C tick (``scalf_step``: the same rules on the same
        values); ``last_estimate`` and ``last_mpc_input`` are then the context's buffers."""
        s_in, c_in, tau, status, mpc_input = self._tick_io
        s_in[:] = sensors
        c_in[:] = command
        rc = self._tick_fn(*self._tick_args)
        if rc:
            raise RuntimeError(f"scalf_step returned {rc}")
        if status.mpc_due:
            self.last_mpc_input = mpc_input
            self.last_solve_s = status.mpc_s
            self.last_status = status.mpc_status
        else:
            self.last_solve_s = None
        return tau.copy()

    def inject_qp_failure(self) -> None:
        """Make the next MPC solve report a failure (fault-injection tests)."""
        if self._chained:
            self._tick.inject_qp_failure()
        else:
            self._fail_next_solve = True

    def memory(self) -> dict:
        """The memory by name (copies), for logs."""
        return MEMORY.unpack(self._mem.copy())


_ZERO_U = np.zeros(6)
_FORCES = MEMORY.slice("forces")
FORCED_FAILURE = 99
"""Status reported for an injected QP failure."""
