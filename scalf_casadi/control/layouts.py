"""The controller's flat vectors by name: parameters, memory, the within-tick hand-over and the
estimate (FMU variables, log channels, the generated C's offsets)."""

from __future__ import annotations

from scalf_casadi.conventions import N_JOINTS, N_LEGS
from scalf_casadi.estimation.com import WINDOW_MAX
from scalf_casadi.estimation.wrench import WRENCH_MEMORY, WRENCH_PARAMS
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS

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

