"""The controller's estimator sections: state estimator, CoM (eq. 17-22), payload (eq. 23-24),
the wrench estimator and the terrain estimate (``controller.estimator``, ``com``,
``payload_id``, ``wrench``, ``terrain``)."""

from __future__ import annotations

from dataclasses import dataclass

from scalf_casadi.config.base import spec


@dataclass(frozen=True)
class EstimatorConfig:
    """Trunk state estimation from IMU and stance-leg kinematics."""

    velocity_gain: float = spec(30.0, "complementary-filter gain pulling the IMU-integrated "
                                "velocity to leg odometry, 1/s", gt=0.0, le=1000.0)
    height_gain: float = spec(30.0, "filter gain pulling height to leg kinematics, 1/s", gt=0.0,
                              le=1000.0)
    attitude: str = spec("imu", "roll and pitch from the IMU's orientation output ('imu') or "
                         "from the controller's own gyro + accelerometer filter ('filter')",
                         choices=("imu", "filter"))
    attitude_gain: float = spec(0.5, "attitude filter: gain pulling the gyro-integrated roll and "
                                "pitch to the accelerometer's gravity direction, 1/s (the gyro "
                                "bias is estimated with gain^2 / 4; see estimation/attitude.py)",
                                gt=0.0, le=100.0)
    joint_velocity: str = spec("sensor", "joint velocities from the velocity sensors ('sensor') "
                               "or the controller's filtered difference of the angles "
                               "('difference')", choices=("sensor", "difference"))
    joint_velocity_cutoff_hz: float = spec(100.0, "low-pass cutoff of the differenced joint "
                                           "velocities, Hz", gt=0.0, le=500.0)


@dataclass(frozen=True)
class ComEstimatorConfig:
    """Online CoM estimation (paper eq. 17 for c_y, eq. 19-22 for c_x).

    The defaults are the ``"paper-tuned"`` variant's; ``method = "paper"`` fills the paper's
    free parameters chosen for it (:data:`~scalf_casadi.config.presets.METHOD_PRESETS`).
    """

    k_py: float = spec(0.2, "eq. 17 gain on the lateral velocity error, m per (m/s) per s",
                       ge=0.0, le=100.0)
    k_dy: float = spec(0.02, "eq. 17 gain on the lateral acceleration error, m per (m/s^2) per s",
                       ge=0.0, le=100.0)
    k_px: float = spec(1.5e-3, "eq. 22 gain on the window sum N, m/s per count", ge=0.0, le=1.0)
    k_dx: float = spec(1e-4, "eq. 22 gain on the change of N, m per count", ge=0.0, le=0.1)
    window: int = spec(50, "sliding window of eq. 21, controller ticks (samples)", ge=1, le=400)
    dead_zone: tuple[float, float] = spec((-25.0, 25.0), "[eta, xi] of eq. 19 (eta < xi), N",
                                          length=2, ge=-5000.0, le=5000.0)
    force_threshold: tuple[float, float] = spec(
        (200.0, 200.0), "[F_f^th, F_h^th] of eq. 19-20: eq. 19 compares the forces only while "
        "the front stance foot carries more than F_f^th and the hind one more than F_h^th, N",
        length=2, ge=0.0, le=5000.0)
    stance_window: tuple[float, float] = spec(
        (0.3, 0.7), "beyond the paper: [start, end] of the stance phase (0 touchdown, 1 "
        "lift-off) in which eq. 19 compares the forces; [0, 1] is the paper's (every sample)",
        length=2, ge=0.0, le=1.0)
    steady_time: float = spec(1.0, "beyond the paper: eq. 19 compares forces only this long "
                              "after the command last changed, s (0: the paper's, always)",
                              ge=0.0, le=60.0)
    method: str = spec("wrench", "CoM and mass estimator driving the MPC, the footholds and "
                       "the stand: 'paper' (eq. 17-22 for the CoM, eq. 23-24 for the mass, as "
                       "the paper states them: its free parameters as chosen by the search of "
                       "docs/results/paper-search/ and none of our additions; the Sec. V "
                       "scenarios set it), 'paper-tuned' (the same estimator with our defaults "
                       "of controller.com.* and payload_id.*: stance window, wait after a "
                       "command change, impulse identification, and the capture-point term, "
                       "strike shift and contact-aware stance) or 'wrench' (the trunk's "
                       "Newton-Euler balance with a covariance and load/unload/impact events, "
                       "estimation/wrench.py, controller.wrench.*; the default: better "
                       "on the held-out cases under realistic sensing, docs/wrench-evaluation.md)"
                       ". 'paper' fills its values as defaults (explicit keys win). All run "
                       "every tick; this selects which one the controller uses",
                       choices=("paper", "paper-tuned", "wrench"))


@dataclass(frozen=True)
class PayloadIdConfig:
    """Robot mass and payload identification (paper eq. 23-24)."""

    method: str = spec("impulse", "'com-shift': eq. 24, least squares on the shift of the CoM "
                       "estimate (the paper's); 'impulse': the vertical impulse over the same n "
                       "samples (beyond the paper: independent of the CoM estimate's error)",
                       choices=("com-shift", "impulse"))
    sampling: str = spec("touchdown", "eq. 24's c_old and samples: 'touchdown' (c_old the "
                         "estimate at the touchdown three before the detection; n = samples "
                         "ticks from the start) or 'cycles' (Sec. V-E: c_old the mean estimate "
                         "over old_cycles whole gait cycles ending before the load; the samples "
                         "over cycles whole gait cycles, from a touchdown; with start = "
                         "'settled' the settled test compares whole-cycle means; "
                         "estimation/payload.py)", choices=("touchdown", "cycles"))
    samples: int = spec(1000, "n of eq. 24 with sampling 'touchdown': CoM samples in the least "
                        "squares, ticks", ge=10, le=100000)
    cycles: int = spec(2, "n of eq. 24 with sampling 'cycles': whole gait cycles of CoM samples "
                       "(every tick of them) in the least squares", ge=1, le=100)
    old_cycles: int = spec(2, "sampling 'cycles': whole gait cycles before the load over which "
                           "c_old is averaged", ge=1, le=8)
    cabin_position: tuple[float, float] = spec((0.51, 0.20), "c_pyl: the cabin, frame B, m",
                                               length=2, ge=-0.7, le=0.7)
    detect_mass: float = spec(10.0, "a load/unload is a change of the supported mass beyond "
                              "this, kg", gt=0.0, le=1000.0)
    detect_velocity: bool = spec(True, "beyond the paper: the half-cycle force means of the "
                                 "load/unload detection remove the change of vertical momentum "
                                 "(estimated velocity), exact while the trunk bobs; false: the "
                                 "plain mean of the total vertical force")
    settle_time: float = spec(3.0, "wait after a detection before sampling the CoM, s", ge=0.0,
                              le=60.0)
    stand_window: float = spec(0.3, "end of the four-foot stand over which m_r is measured, s",
                               gt=0.0, le=60.0)
    # Sampling trigger of eq. 24 (realistic sensing): the paper samples "once the robot has already
    # adapted"; a fixed settle_time starts too early when the CoM estimate moves far.
    start: str = spec("timer", "when the n samples start after a detection: 'timer' (after "
                      "settle_time) or 'settled' (after settle_time, once the CoM estimate has "
                      "settled: at settled_stances touchdowns in a row neither axis moved more "
                      "than settled_change over the last gait cycle; at the latest "
                      "settle_timeout after the detection). 'settled' is what eq. 24 "
                      "(method 'com-shift') needs; 'impulse' does not use the CoM estimate",
                      choices=("timer", "settled"))
    settled_stances: int = spec(6, "'settled' trigger: touchdowns in a row with a settled "
                                "estimate", ge=1, le=1000)
    settled_change: float = spec(0.008, "'settled' trigger: largest change of c_x and of c_y "
                                 "over one gait cycle, m (of the estimate at a touchdown with "
                                 "sampling 'touchdown', of its whole-cycle mean with 'cycles'; "
                                 "chosen on V-A: the paper's eq. 19 wanders 5-6 mm per cycle "
                                 "once converged, 20-30 mm while converging)", gt=0.0, le=0.1)
    settle_timeout: float = spec(15.0, "'settled' trigger: start sampling at the latest this "
                                 "long after the detection, s", ge=0.0, le=600.0)


@dataclass(frozen=True)
class WrenchConfig:
    """The wrench estimator (``controller.com.method = "wrench"``, estimation/wrench.py).

    Mass m and CoM [c_x, c_y] (frame B, from the trunk centre) from the trunk's force and moment
    balance with the measured ground forces (eq. 20, legs' dynamics removed), the accelerometer
    and the filtered gyro; Kalman filters with random-walk states. The tick, the trunk inertia
    and the nominal mass come from ``controller.rate_hz``, the robot and ``trunk_mass``.
    Defaults are those of :class:`~scalf_casadi.estimation.wrench.WrenchEstimator`.
    """

    c_z: float = spec(0.0, "CoM height relative to the trunk centre, frame B, m (not estimated: "
                      "unobservable with nearly vertical forces)", ge=-0.3, le=0.3)
    r_imu: tuple[float, float, float] = spec((0.0, 0.0, 0.0), "IMU position relative to the "
                                             "trunk centre, frame B, m", length=3, ge=-1.0,
                                             le=1.0)
    filter_tau: float = spec(0.02, "time constant of the low-pass on every regression term, s",
                             gt=0.0, le=1.0)
    sigma_force: float = spec(40.0, "raw per-tick std of the total-force residual per component, "
                              "N (mass filter noise; scales the impact test)", gt=0.0, le=1e5)
    sigma_moment: float = spec(30.0, "raw per-tick std of the moment residual per component, N m",
                               gt=0.0, le=1e5)
    q_mass: float = spec(0.2, "random walk of the mass, kg/sqrt(s)", ge=0.0, le=1e3)
    q_com: float = spec(0.001, "random walk of c_x, c_y, m/sqrt(s)", ge=0.0, le=1.0)
    min_support: float = spec(0.5, "updates need the filtered vertical support above this "
                              "fraction of trunk_mass g", ge=0.0, le=2.0)
    detect_mass: float = spec(10.0, "smallest payload step detected, kg (CUSUM drift = half of "
                              "it times g)", gt=0.0, le=1000.0)
    cusum_threshold: float = spec(5.0, "CUSUM alarm: excess vertical impulse beyond the drift, "
                                  "N s", gt=0.0, le=1e4)
    hold_time: float = spec(0.15, "a load/unload suspicion is confirmed after this, s", gt=0.0,
                            le=10.0)
    baseline_time: float = spec(1.0, "time constant of the per-stance-pattern mean of the "
                                "vertical innovation the load test subtracts, s", gt=0.0,
                                le=100.0)
    small_mass: float = spec(0.0, "small-step test (the payload floor): smallest payload step "
                             "it detects, kg: a second CUSUM, drift half of it times g, on the "
                             "vertical innovation against a slow reference of the mass (the fast "
                             "test's innovation decays as the filter learns a small step); 0: "
                             "off", ge=0.0, le=1000.0)
    small_threshold: float = spec(3.0, "small-step test: CUSUM alarm, excess vertical impulse "
                                  "beyond its drift, N s", gt=0.0, le=1e4)
    small_hold: float = spec(0.3, "small-step test: a suspicion it raises is confirmed after "
                             "this, s", gt=0.0, le=10.0)
    arm_sigma: float = spec(2.0, "the load/unload test runs only while sigma_m is below this, "
                            "kg", gt=0.0, le=1000.0)
    impact_chi2: float = spec(400.0, "impact alarm: chi-square (2 dof) of the horizontal force "
                              "innovation", gt=0.0, le=1e8)
    impact_holdoff: float = spec(0.3, "updates frozen this long after the last impact alarm, s",
                                 ge=0.0, le=10.0)
    load_sigma_mass: float = spec(50.0, "mass std added at a confirmed load/unload, kg", ge=0.0,
                                  le=1000.0)
    load_sigma_com: float = spec(0.1, "c_x, c_y std added at a confirmed load/unload, m",
                                 ge=0.0, le=1.0)
    com_limit: float = spec(0.3, "bound of abs(c_x) and abs(c_y), m", gt=0.0, le=1.0)
    sigma_floor: tuple[float, float] = spec(
        (0.5, 0.0015), "[mass kg, CoM m] systematic error added in quadrature to the reported "
        "standard deviations only (not to the filters; the mass's to that of m and of the "
        "payload m - m_base); the ideal plant's 0.5 kg / 1.5 mm: its "
        "unmodelled leg dynamics and contact (V-A ideal c_x 1.3 mm off with a white-noise "
        "sigma of 0.1 mm; the realistic preset sets its own)", length=2, ge=0.0, le=100.0)
    sigma_scale: tuple[float, float] = spec(
        (1.0, 1.0), "[mass, CoM] factor on the filters' standard deviations in the reported ones "
        "only (not in the filters; the mass's on those of m and of the payload m - m_base, "
        "whose variance includes m_base's, frozen at the first load/unload): the filters' noise levels are the raw residuals' bounds the "
        "event tests need, larger than what the estimates average; 1: the filters' own (the "
        "realistic preset sets its own)", length=2, gt=0.0, le=10.0)
    torque_offset_time: float = spec(
        0.0, "online torque-sensor offset calibration (beyond the paper): time constant of the "
        "per-joint average of (measured torque - own command through actuator_lag), s; the "
        "offset is subtracted before eq. 20 in the wrench path only (0: off)", ge=0.0, le=1000.0)
    actuator_lag: float = spec(0.01, "first-order actuator lag the calibration assumes between "
                               "the controller's torque command and the torque sensor, s",
                               ge=0.0, le=0.2)
    switch_guard: float = spec(0.10, "after each stance switch the estimator neither learns nor "
                               "tests for events this long, s (control/controller.py "
                               "SWITCH_GUARD_S; its window drops the legs' touchdown and "
                               "lift-off forces, which biases mass and CoM on heavy-legged "
                               "robots: docs/robots.md)", ge=0.0, le=0.5)
    heavy_legs: float = spec(0.35, "split switch guard: when the four legs' mass over the "
                             "robot's is at least this (and controller.leg_dynamics removes "
                             "their dynamics) the estimator also learns during switch_guard "
                             "(the event tests stay guarded), 1", ge=0.0, le=1.0)
    heavy_legs_guard: float = spec(0.0, "split switch guard: the learning's guard after each "
                                   "stance switch when the legs are heavy (heavy_legs), s",
                                   ge=0.0, le=0.5)
    leg_acceleration: bool = spec(False, "add the legs' joint accelerations M(q) ddq to the "
                                  "legs' dynamics removed before eq. 20 (with "
                                  "controller.leg_dynamics; ddq: filtered difference of the "
                                  "joint-velocity estimate; off: on the prototype it "
                                  "lowers the wrench c_x error but raises eq. 20's stance force "
                                  "bias 4 -> 12 N, docs/robots.md)")
    ddq_cutoff_hz: float = spec(2.0, "low-pass cutoff of that joint-acceleration estimate, Hz "
                                "(set on the prototype's realistic trot-in-place, seed 0)",
                                ge=0.1, le=500.0)
    sigma_friction: tuple[float, float] = spec(
        (0.0, 0.0), "friction-aware balance (beyond the paper): prior std of the joint friction "
        "[Coulomb N m, viscous N m s/rad] estimated online with the mass (the torque sensors, "
        "load cells on the cylinders, do not see it); 0: that term is not estimated", length=2,
        ge=0.0, le=1000.0)
    friction_velocity: float = spec(0.05, "friction-aware balance: velocity scale of the "
                                    "Coulomb pattern tanh(dq / v), rad/s", gt=0.0, le=10.0)
    payload_height: float = spec(0.125, "slopes: assumed CoM height of an identified "
                                 "payload above the trunk centre, frame B, m (Scalf-III's cabin "
                                 "floor, the trunk's top face): the balance's c_z becomes "
                                 "(m_r c_z + m_pyl payload_height) / m, since on inclined ground "
                                 "c_z x F is no longer ~0 and only the CoM's projection along "
                                 "gravity is observable", ge=-1.0, le=1.0)
    leg_balance: str = spec(
        "com", "heavy legs in the balance (with controller.leg_dynamics only; else 'off'; "
        "robot.variant = 'prototype' sets 'full'): "
        "'off' one rigid body; 'com' the legs' configuration-dependent CoM as known (the "
        "estimate is the home-stance CoM plus the legs' shift, the whole robot's CoM now); "
        "'full' also the legs' momentum rates relative to the trunk (filtered differences) and "
        "the whole robot's inertia (kinematics/leg_momentum.py)",
        choices=("off", "com", "full"))


@dataclass(frozen=True)
class ControllerTerrainConfig:
    """Terrain estimation from the stance feet and its use (estimation/terrain.py)."""

    estimate: bool = spec(True, "estimate the ground plane from the recent stance-foot contact "
                          "points and use it: G(alpha, beta) of eq. 1 and the MPC in the terrain "
                          "frame, the trunk reference, swing heights, landing points and the "
                          "height estimate along the terrain normal; false: flat (alpha = beta "
                          "= 0, the paper's simulation)")
    time_constant: float = spec(0.15, "low-pass time constant of the plane's normal, s", gt=0.0,
                                le=5.0)
    follow_pitch: float = spec(1.0, "fraction of the terrain's pitch (about the trunk's lateral "
                               "axis) the trunk reference follows: 1 parallel to the terrain, 0 "
                               "level in W", ge=0.0, le=1.0)
    follow_roll: float = spec(1.0, "fraction of the terrain's roll (about the trunk's heading) the "
                              "trunk reference follows: 1 parallel to the terrain, 0 level in W",
                              ge=0.0, le=1.0)
    contact_speed: float = spec(0.15, "contact-aware stance on uneven ground: a scheduled "
                                "stance foot not yet sensed down counts as down once it is "
                                "slower than this in W (the late swing reaches down at ~0.9 "
                                "m/s; control/contact.py foot_resting), m/s (0: off)", ge=0.0,
                                le=1.0)
    contact_reach: float = spec(0.05, "clearance above the estimated ground plane within which "
                                "that test applies, m", gt=0.0, le=0.3)
