"""The controller's flat vectors by name: parameters, memory, the within-tick hand-over and the
estimate (FMU variables, log channels, the generated C's offsets)."""

from __future__ import annotations

from scalf_casadi.conventions import N_JOINTS, N_LEGS
from scalf_casadi.estimation.mass_com import MASS_COM, TICK_PARAMS
from scalf_casadi.estimation.paper import PAPER_DIAGNOSTICS, PAPER_MEMORY, PAPER_PARAMS
from scalf_casadi.estimation.wrench import (
    WRENCH_CTRL_PARAMS,
    WRENCH_LATE,
    WRENCH_OUTPUT,
    WRENCH_STAGE_MEMORY,
)
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import pick


PAPER_LATE_MEMORY = ("stl_count", "hc_sum", "hc_count", "hc_means", "col_td")
"""Fields of the paper's memory placed later in :data:`MEMORY` (added after the first ones)."""


def _fields(layout: Layout, *names: str) -> tuple[Field, ...]:
    """The fields ``names`` of ``layout`` (defined there once), in the order given."""
    return pick(layout, layout.name, names).fields

FAULT_KINDS = ("sensor_not_finite", "qp_failed", "torque_limit", "attitude_limit")
"""What the controller detects and counts (ticks, or solves for qp_failed), in MEMORY.faults.

sensor_not_finite: a NaN or Inf in the sensor frame (or command): each bad scalar is replaced
    by its last finite value (hold), the frame is counted.
qp_failed: the MPC's QP failed (not finite, infeasible, not solved): the stance feet get the
    static distribution of the weight (``fallback``) instead. A solve that reaches the solve
    budget is not a failure: its projected forces are applied and the tick's status flags it.
torque_limit: a joint torque was clipped at its limit.
attitude_limit: roll or pitch passed ``safe_tilt``: the controller latches a damped safe stop.
"""

CTRL_PARAMS = Layout("controller_params", [
    *_fields(TICK_PARAMS, "dt"),
    Field("height", 1, "m", "nominal trunk-centre height above the ground H_b"),
    *_fields(TICK_PARAMS, "period"),
    Field("step_height", 1, "m", "swing apex h_step (eq. 11)"),
    *_fields(TICK_PARAMS, "stand_time"),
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
    *_fields(TICK_PARAMS, "trunk_mass", "foot_radius"),
    Field("tau_max", N_JOINTS, "N m", "joint torque limits"),
    # the paper's estimator (estimation/paper.py):
    *_fields(PAPER_PARAMS, "adapt_com", "identify_payload", "k_py", "k_dy", "k_px", "k_dx",
             "window", "dead_zone", "force_threshold", "stance_window", "steady_time",
             "pyl_samples", "cabin", "detect_mass", "settle_time", "stand_window",
             "pyl_method"),
    Field("safe_tilt", 1, "rad", "roll or pitch beyond which the controller stops safely"),
    Field("safe_damping", 1, "N m s/rad", "joint damping of the safe stop"),
    # swing-torque lead compensation of the actuator lag
    Field("lead_lag", 1, "s", "actuator time constant the swing torques are pre-compensated "
          "for (0: none)"),
    Field("lead_target", 1, "s", "effective time constant of actuator + lead"),
    # leg dynamics (robot.variant = "prototype")
    Field("leg_dynamics", 1, "1", "1: remove the legs' own dynamics from J^-T tau (eq. 20) and "
          "add them to the stance and swing torques"),
    # controller-side sensing (estimation/attitude.py, estimation/joint_velocity.py):
    Field("attitude_filter", 1, "1", "1: attitude from the gyro + accelerometer filter; 0: the "
          "IMU quaternion"),
    Field("attitude_gain", 1, "1/s", "attitude filter: tilt-correction gain k_p"),
    Field("joint_velocity_difference", 1, "1", "1: joint velocities from the filtered "
          "difference of the angles; 0: the velocity sensors"),
    Field("joint_velocity_cutoff", 1, "Hz", "low-pass cutoff of the differenced joint "
          "velocities"),
    # eq. 24 'settled' sampling trigger
    *_fields(PAPER_PARAMS, "pyl_start", "settled_stances", "settled_change", "settle_timeout"),
    # push recovery: capture-point term of the foothold (control/swing.py)
    Field("k_cp", 2, "1", "capture-point gains (x, y) beyond eq. 10"),
    Field("cp_dead_zone", 2, "m/s", "velocity error (x, y) below which eq. 10 is the paper's"),
    # wrench estimator (estimation/wrench.py, estimation/torque_offset.py):
    Field("com_method", 1, "", "CoM and mass estimator used: 0 paper (eq. 17-24), 1 wrench"),
    *[f for f in WRENCH_CTRL_PARAMS.fields[:-3] if f.name[len("wrench_"):] not in WRENCH_LATE],
    Field("torque_offset_time", 1, "s", "torque-offset calibration: averaging time (0: off)"),
    Field("actuator_lag", 1, "s", "torque-offset calibration: assumed actuator time constant"),
    # contact-aware stance (control/contact.py):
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
    # the wrench estimator's switch guard as a parameter (SWITCH_GUARD_S)
    *_fields(WRENCH_CTRL_PARAMS, "switch_guard"),
    # terrain (estimation/terrain.py; controller.terrain.*):
    Field("terrain_estimate", 1, "1", "1: estimate the ground plane and use it (G(alpha, beta) of "
          "eq. 1, the MPC in the terrain frame, the trunk reference, swing and height along the "
          "normal); 0: flat ground"),
    Field("terrain_tau", 1, "s", "low-pass time constant of the estimated ground normal"),
    Field("follow_pitch", 1, "1", "fraction of the terrain's pitch the trunk reference follows"),
    Field("follow_roll", 1, "1", "fraction of the terrain's roll the trunk reference follows"),
    Field("contact_speed", 1, "m/s", "contact-aware stance: a late foot slower than this in W "
          "(and within contact_reach of the ground) is down"),
    Field("contact_reach", 1, "m", "contact-aware stance: clearance bound of that test"),
    # wrench estimator: friction-aware balance (estimation/wrench.py):
    *_fields(WRENCH_CTRL_PARAMS, *["wrench_" + n for n in WRENCH_LATE]),
    # split switch guard, heavy legs (controller.wrench.heavy_legs; estimation/wrench.py
    # event_guard): the learning's own guard after each stance switch
    *_fields(WRENCH_CTRL_PARAMS, "learn_guard"),
    # Legs' joint accelerations in eq. 20's tau_leg (controller.wrench.leg_acceleration):
    Field("leg_acceleration", 1, "1", "1: tau_leg of the sensing (eq. 20) includes M(q) ddq "
          "with ddq the filtered difference of the joint velocities; 0: ddq = 0"),
    Field("ddq_cutoff", 1, "Hz", "low-pass cutoff of that joint-acceleration estimate"),
    # slopes: the identified payload's height in the wrench balance's c_z
    # (controller.wrench.payload_height)
    *_fields(WRENCH_CTRL_PARAMS, "wrench_payload_height"),
    # joint-friction feed-forward and the height integral (control/friction.py):
    Field("friction_stance", 1, "1", "fraction of the estimated joint friction fed forward on "
          "stance legs"),
    Field("friction_swing", 1, "1", "fraction of the estimated joint friction fed forward on "
          "swing legs"),
    Field("height_ki", 1, "1/s", "gain of the height integral in the MPC's height reference "
          "(0: off)"),
    Field("height_i_limit", 1, "m", "bound of the height integral's reference offset"),
    Field("v_ref_ki", 1, "1/s", "gain of the velocity integral in the MPC's velocity reference "
          "(0: off)"),
    Field("v_ref_i_limit", 1, "m/s", "bound of the velocity integral's reference offset"),
    # contact-aware stance: the leg odometry's weight from the sensed contact (contact stage)
    Field("trust_from_contact", 1, "1", "1: a leg's odometry weight ramps up from its sensed "
          "contact; 0: from the scheduled touchdown"),
    # eq. 24 sampling over whole gait cycles, detection means (controller.payload_id.*):
    *_fields(PAPER_PARAMS, "pyl_sampling", "pyl_cycles", "old_cycles", "detect_velocity"),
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
    # the paper's estimator (estimation/paper.py):
    *[f for f in PAPER_MEMORY.fields if f.name not in PAPER_LATE_MEMORY],
    Field("last_sensors", SENSORS.size, "", "last finite value of every sensor scalar"),
    Field("faults", len(FAULT_KINDS), "ticks", "fault counters, see FAULT_KINDS"),
    Field("safe_stop", 1, "", "1 once the attitude passed safe_tilt: damped stop, latched"),
    # swing-torque lead compensation of the actuator lag
    Field("swing_lead", N_JOINTS, "N m", "low-passed swing torques (lead filter state)"),
    # controller-side sensing (estimation/attitude.py, estimation/joint_velocity.py):
    Field("att_quat", 4, "1", "attitude filter: orientation q_WB [w, x, y, z]"),
    Field("gyro_bias", 3, "rad/s", "attitude filter: gyro-bias estimate, B"),
    Field("att_ready", 1, "", "attitude filter: 1 once roll and pitch were initialised"),
    Field("a_corr", 3, "m/s^2", "attitude filter: low-passed velocity-filter correction, W"),
    Field("att_carry", 3, "rad", "attitude filter: tilt error beyond the bound, carried over"),
    Field("q_prev", N_JOINTS, "rad", "joint angles of the last tick"),
    Field("dq_est", N_JOINTS, "rad/s", "filtered difference of the joint angles"),
    # eq. 24 'settled' sampling trigger
    *_fields(PAPER_MEMORY, "stl_count"),
    # wrench estimator (estimation/wrench.py, estimation/torque_offset.py):
    *WRENCH_STAGE_MEMORY.fields,
    Field("tau_cmd", N_JOINTS, "N m", "torque command of the last tick"),
    Field("tau_model", N_JOINTS, "N m", "torque command through the assumed actuator lag"),
    Field("tau_offset", N_JOINTS, "N m", "torque-sensor offset estimate"),
    # contact-aware stance (control/contact.py):
    Field("contact", N_LEGS, "1", "latched contact of the scheduled stance legs"),
    Field("gait_shift", 1, "s", "phase shift of the trot clock (strikes, control/gait.py)"),
    # Velocity integral of the foothold (control/swing.py velocity_integral):
    Field("v_int", 2, "m", "landing-point offset from the integrated velocity error, H"),
    # terrain (estimation/terrain.py):
    Field("terrain_n", 3, "1", "estimated unit normal of the ground plane, W"),
    Field("terrain_feet", 3 * N_LEGS, "m", "latest contact point of each leg, W (odometry "
          "origin)"),
    Field("terrain_p", 3, "m", "trunk position by the integrated velocity estimate, W"),
    Field("terrain_ready", 1, "", "1 once the ground plane was initialised"),
    # Legs' joint accelerations in eq. 20's tau_leg (controller.wrench.leg_acceleration):
    Field("dq_sel_prev", N_JOINTS, "rad/s", "the selected joint velocities of the last tick"),
    Field("ddq_est", N_JOINTS, "rad/s^2", "filtered difference of the selected joint "
          "velocities"),
    # height integral of the MPC's height reference (control/friction.py height_integral):
    Field("z_int", 1, "m", "offset of the MPC's height reference from the integrated height "
          "error"),
    Field("v_ref_int", 2, "m/s", "offset of the MPC's velocity reference [vx, vy] from the "
          "integrated velocity error, heading frame"),
    Field("contact_delay", N_LEGS, "s", "time after the scheduled touchdown at which each "
          "stance leg's contact latched (contact-aware stance)"),
    # eq. 24 sampling over whole gait cycles (controller.payload_id.sampling):
    *_fields(PAPER_MEMORY, *PAPER_LATE_MEMORY[1:]),
])
"""Everything the controller remembers from one tick to the next."""

ESTIMATE_WRENCH = ("m", "sigma_m", "c", "sigma_c", "p_pyl", "event", "event_time", "chi2",
                   "innov_z", "sigma_pyl")
"""The wrench estimator's outputs (WRENCH_OUTPUT) in the estimate, as ``wrench_<name>``."""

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
    # the selected estimator's (controller.com.method), then the paper's diagnostics:
    *MASS_COM.fields,
    *PAPER_DIAGNOSTICS.fields,
    Field("faults", len(FAULT_KINDS), "ticks", "fault counters, see FAULT_KINDS"),
    Field("safe_stop", 1, "", "1 after a safe stop"),
    # the wrench estimator's (runs every tick whatever com_method; estimation/wrench.py):
    *[Field("wrench_" + f.name, f.size, f.unit, "wrench: " + f.doc) for f in WRENCH_OUTPUT.fields
      if f.name in ESTIMATE_WRENCH],
    # terrain (estimation/terrain.py):
    Field("terrain_n", 3, "1", "estimated unit normal of the ground plane, W"),
    Field("terrain_angles", 2, "rad", "alpha, beta of eq. 1 from that normal"),
])
"""Outputs of the tick besides torques (logs, FMU outputs)."""

