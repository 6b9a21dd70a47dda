"""The controller's parameter vector and power-on memory from the config and the robot."""

from __future__ import annotations

import numpy as np

from scalf_casadi.config import ControllerConfig
from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.conventions import N_LEGS
from scalf_casadi.estimation.wrench import WRENCH_PARAMS, WRENCH_SHARED, WrenchEstimator
from scalf_casadi.kinematics.leg_momentum import leg_momentum_function
from scalf_casadi.kinematics.robot import RobotDescription
from scalf_casadi.signals import SENSORS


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
           if f.name not in WRENCH_SHARED},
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
        ddq_cutoff=cfg.wrench.ddq_cutoff_hz, wrench_payload_height=cfg.wrench.payload_height,
        friction_stance=cfg.friction.stance, friction_swing=cfg.friction.swing,
        # The height integral only with the wrench estimator, which feeds the MPC the payload's
        # mass within a second: with eq. 24's identification (seconds after the load) the
        # integral winds up under the unmodelled weight and the trunk falls when the mass
        # arrives (a held-out 134 kg payload, realistic sensing).
        height_ki=cfg.mpc.height_integral * (cfg.com.method == "wrench"),
        height_i_limit=cfg.mpc.height_integral_limit,
        trust_from_contact=float(cfg.gait.trust_from_contact and cfg.com.method == "wrench"),
        v_ref_ki=cfg.mpc.velocity_integral, v_ref_i_limit=cfg.mpc.velocity_integral_limit,
        pyl_sampling=float(cfg.payload_id.sampling == "cycles"),
        pyl_cycles=cfg.payload_id.cycles, old_cycles=cfg.payload_id.old_cycles,
        detect_velocity=float(cfg.payload_id.detect_velocity)))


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
    inertia and the nominal mass."""
    w = cfg.wrench
    names = ("c_z", "r_imu", "filter_tau", "sigma_force", "sigma_moment", "q_mass", "q_com",
             "min_support", "detect_mass", "cusum_threshold", "hold_time", "baseline_time",
             "arm_sigma", "impact_chi2", "impact_holdoff", "load_sigma_mass", "load_sigma_com",
             "com_limit", "sigma_floor", "sigma_scale", "sigma_friction", "friction_velocity",
             "small_mass", "small_threshold", "small_hold")
    mode = w.leg_balance if cfg.leg_dynamics else "off"
    inertia = robot.trunk_inertia_diag
    s_home = np.zeros(3)
    if mode != "off":
        q_home = robot.home_joint_angles(cfg.height)
        s_home = np.array(leg_momentum_function(robot)(q_home, np.zeros(q_home.size))[0]).ravel()
        if mode == "full":
            # The whole robot's inertia about its CoM (home stance) in the moment balance.
            inertia = np.diag(robot.composite_inertia_B(q_home))
    return WrenchEstimator(dt=1.0 / cfg.rate_hz, inertia=tuple(float(x) for x in inertia),
                           m_nominal=cfg.trunk_mass,
                           leg_balance=(float(mode != "off"), float(mode == "full")),
                           leg_s_home=tuple(float(x) for x in s_home),
                           **{n: getattr(w, n) for n in names})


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


SWITCH_GUARD_S = 0.10
"""Scalf-III's ``controller.wrench.switch_guard`` (the parameter ``switch_guard``): the wrench
estimator neither learns nor tests for events this long after each stance switch, s: three of
its filter time constants (60 ms, measured with the clock gait) plus the ~40 ms by which the
contact-aware stance lands later under the realistic plant (control/contact.py).
Set on tuning cases (com-offset seeds 0 and 3, realistic trot-forward, prototype
trot-sideways): with 60 ms the merged gait left V-A's wrench c_x 0.64-1.1 cm off; 90-100 ms
0.26-0.44 cm. See the wrench estimator's stage (estimation/wrench.py)."""

