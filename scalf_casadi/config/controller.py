"""The controller's sections (``controller.*``): MPC (eq. 9), gait, swing, stand, safety.

The estimators' sections (``controller.estimator``, ``com``, ``payload_id``, ``wrench``,
``terrain``) are in :mod:`scalf_casadi.config.estimation`; :class:`ControllerConfig` holds both.
"""

from __future__ import annotations

from dataclasses import dataclass

from scalf_casadi.config.base import section, spec
from scalf_casadi.config.estimation import (
    ComEstimatorConfig,
    ControllerTerrainConfig,
    EstimatorConfig,
    PayloadIdConfig,
    WrenchConfig,
)


@dataclass(frozen=True)
class MpcWeights:
    """Diagonal state weights Q of eq. 9 (per horizon step) and the force weight R."""

    theta: tuple[float, float, float] = spec((5e4, 5e4, 1e3), "roll, pitch, yaw weight, 1/rad^2",
                                             length=3, ge=0.0)
    p: tuple[float, float, float] = spec((0.0, 0.0, 5e4), "x, y, z position weight, 1/m^2",
                                         length=3, ge=0.0)
    omega: tuple[float, float, float] = spec((10.0, 10.0, 10.0),
                                             "angular velocity weight (W), s^2/rad^2", length=3,
                                             ge=0.0)
    v: tuple[float, float, float] = spec((1e3, 1e3, 1e3), "linear velocity weight (W), s^2/m^2",
                                         length=3, ge=0.0)
    force: float = spec(3e-5, "weight of every contact-force component, 1/N^2", gt=0.0)


@dataclass(frozen=True)
class MpcConfig:
    """The condensed convex MPC of eq. 5-9."""

    horizon: int = spec(10, "prediction horizon l, steps", ge=1, le=50)
    dt: float = spec(1.0 / 30.0, "prediction step, s", gt=0.0, le=0.2)
    decimation: int = spec(10, "solve every N controller ticks (and at every touchdown)", ge=1,
                           le=100)
    mu: float = spec(0.6, "friction coefficient of the friction pyramid", gt=0.0, le=2.0)
    fz_max: float = spec(4000.0, "maximum vertical force of one foot, N", gt=0.0)
    height_integral: float = spec(0.0, "beyond the paper: gain k_h of the integral of the "
                                  "height error H_b - h added to the MPC's height reference "
                                  "while trotting, with controller.com.method = 'wrench' "
                                  "only (eq. 24 reads the payload's mass too late: the "
                                  "integral winds up; control/friction.py; 0: off, the "
                                  "paper's z_ref), 1/s", ge=0.0, le=20.0)
    height_integral_limit: float = spec(0.05, "bound of the height integral's reference "
                                        "offset, m", ge=0.0, le=0.2)
    velocity_integral: float = spec(0.0, "beyond the paper: gain of the integral of the "
                                    "velocity error v_d - v (heading frame, x and y) added to "
                                    "the MPC's velocity reference while trotting, with "
                                    "controller.com.method = 'wrench' only (eq. 17 is the "
                                    "paper's integral of that error; control/friction.py; 0: "
                                    "off, the paper's reference), 1/s",
                                    ge=0.0, le=10.0)
    velocity_integral_limit: float = spec(0.1, "bound of each component of the velocity "
                                          "integral's reference offset, m/s", ge=0.0, le=1.0)
    weights: MpcWeights = section(MpcWeights)


@dataclass(frozen=True)
class GaitConfig:
    """Trot timing."""

    frequency_hz: float = spec(1.5, "gait-cycle frequency 1/T, Hz", gt=0.2, le=5.0)
    duty: float = spec(0.5, "duty factor (the two-foot MPC of eq. 1 needs 0.5)", ge=0.5, le=0.5)
    step_height: float = spec(0.10, "swing apex above the stance height, h_step of eq. 11, m",
                              gt=0.0, le=0.3)
    stand_time: float = spec(0.5, "time standing on four feet before the trot starts, s",
                             ge=0.0, le=60.0)
    contact_aware: bool = spec(True, "beyond the paper, contact-aware stance: a scheduled "
                               "stance leg gets MPC forces and leg-odometry weight only once its "
                               "foot is sensed on the ground (leg kinematics); until then it "
                               "keeps reaching "
                               "down under swing control (control/contact.py); false: the clock")
    contact_clearance: float = spec(0.01, "contact-aware stance: clearance of the foot sphere "
                                    "above the estimated ground below which it is in contact, m",
                                    gt=0.0, le=0.2)
    contact_timeout: float = spec(0.1, "contact-aware stance: time after the scheduled touchdown "
                                  "when a foot not sensed down gets its forces anyway, s",
                                  ge=0.0, le=0.3)
    trust_from_contact: bool = spec(False, "contact-aware stance: a stance leg's weight in the "
                                    "leg odometry ramps up from its sensed contact rather than "
                                    "from the scheduled touchdown (a late foot's last descent and "
                                    "impact slip are not read as trunk velocity), with "
                                    "controller.com.method = 'wrench' only (with it the paper's "
                                    "eq. 17-22 c_x was 0.2-0.5 cm further off: realistic "
                                    "com-offset, seeds 1 and 3)")
    strike_error: float = spec(0.6, "beyond the paper, push recovery: lateral velocity error "
                               "|v_y - v_d,y| (H) beyond which the trot clock jumps ahead so the "
                               "swing legs land sooner (control/gait.py; 10: off), m/s", gt=0.0,
                               le=10.0)
    strike_swing_min: float = spec(0.1, "step sooner: shortest swing before it may be "
                                   "shortened, s", ge=0.0, le=0.5)
    strike_remaining: float = spec(0.06, "step sooner: stance time left after the jump, s",
                                   gt=0.0, le=0.5)


@dataclass(frozen=True)
class SwingConfig:
    """Foothold (eq. 10) and swing-foot virtual-model control."""

    k_v: tuple[float, float] = spec((0.2, 0.25), "velocity-error gains k_x, k_y of eq. 10, s",
                                    length=2, ge=0.0, le=1.0)
    kp: tuple[float, float, float] = spec((3000.0, 3000.0, 3000.0),
                                          "virtual spring of the swing foot (H), N/m", length=3,
                                          ge=0.0)
    kd: tuple[float, float, float] = spec((60.0, 60.0, 60.0),
                                          "virtual damper of the swing foot (H), N s/m", length=3,
                                          ge=0.0)
    lead_lag: float = spec(0.0, "actuator time constant the swing-leg torques are "
                           "pre-compensated for by a lead filter (T s + 1) / (T_e s + 1), s "
                           "(0: none; e.g. plant.actuators.time_constant + delay)", ge=0.0,
                           le=0.2)
    lead_target: float = spec(0.005, "effective time constant T_e of actuator + lead, s",
                              gt=0.0, le=0.2)
    k_cp: tuple[float, float] = spec((0.0, 0.25), "push recovery beyond the paper: gains (x, y) "
                                     "of the capture-point term k_cp sqrt(H_b / g) dz(v - v_d) "
                                     "added to eq. 10's landing point (0: the paper's eq. 10), 1",
                                     length=2, ge=0.0, le=5.0)
    cp_dead_zone: tuple[float, float] = spec((0.5, 0.5), "dead zone (x, y) of the velocity error "
                                             "v - v_d (H) inside which the capture-point term is "
                                             "0, m/s", length=2, ge=0.0, le=5.0)
    k_i: tuple[float, float] = spec((0.0, 0.5), "beyond the paper: integral gains (x, y) of "
                                    "the velocity error v - v_d (H) added to eq. 10's landing "
                                    "point, with controller.com.method = 'wrench' only (eq. 17 "
                                    "is the paper's integral; 0: eq. 10 alone), 1", length=2,
                                    ge=0.0, le=5.0)
    i_limit: tuple[float, float] = spec((0.05, 0.05), "bound (x, y) of the integral's "
                                        "landing-point offset, m", length=2, ge=0.0, le=0.2)
    i_error_max: float = spec(0.2, "velocity error clip of the integral (a push does not wind "
                              "it up), m/s", gt=0.0, le=2.0)


@dataclass(frozen=True)
class FrictionConfig:
    """Joint-friction feed-forward (beyond the paper; control/friction.py): the wrench
    estimator's friction estimate k_c tanh(dq / v) + k_v dq added to the joint torques (zero
    without a friction prior, controller.wrench.sigma_friction = [0, 0])."""

    stance: float = spec(0.0, "fraction of the estimated joint friction fed forward on stance "
                         "legs (the stance legs move under load on a trot: the friction takes "
                         "part of the MPC's forces; 0: off, the default: with it the realistic "
                         "slope-up fell), 1", ge=0.0, le=1.5)
    swing: float = spec(0.0, "fraction of the estimated joint friction fed forward on swing "
                        "legs (the swing foot's virtual-model tracking; 0: off, the default), 1",
                        ge=0.0, le=1.5)


@dataclass(frozen=True)
class StandConfig:
    """Four-foot standing balance (before the trot starts; fallback force distribution)."""

    kp: tuple[float, float, float] = spec((5e3, 5e3, 4e4), "trunk position spring, N/m",
                                          length=3, ge=0.0)
    kd: tuple[float, float, float] = spec((2e3, 2e3, 6e3), "trunk velocity damper, N s/m",
                                          length=3, ge=0.0)
    kp_rot: tuple[float, float, float] = spec((8e3, 2e4, 5e3), "trunk attitude spring, N m/rad",
                                              length=3, ge=0.0)
    kd_rot: tuple[float, float, float] = spec((800.0, 2000.0, 800.0),
                                              "trunk attitude damper, N m s/rad", length=3, ge=0.0)


@dataclass(frozen=True)
class SafetyConfig:
    """Fault handling in the controller (see ``control/controller.py`` FAULT_KINDS)."""

    max_tilt_deg: float = spec(35.0, "roll or pitch beyond which the controller latches a damped "
                               "safe stop, deg", gt=0.0, le=90.0)
    damping: float = spec(50.0, "joint damping of the safe stop, N m s/rad", ge=0.0, le=1e4)


@dataclass(frozen=True)
class ControllerConfig:
    """The controller (reads sensors only)."""

    rate_hz: float = spec(1000.0, "controller tick rate, Hz", ge=100.0, le=10000.0)
    backend: str = spec("compiled", "run the controller as generated C ('compiled', built once "
                        "into build/) or on CasADi's virtual machine ('casadi')",
                        choices=("compiled", "casadi"))
    height: float = spec(0.70, "nominal trunk-centre height above the ground H_b, m", gt=0.15,
                         le=0.85)
    trunk_mass: float = spec(300.0, "trunk mass m_r the controller assumes, kg", gt=0.0,
                             le=2000.0)
    adapt_com: bool = spec(True, "estimate the CoM online and compensate it (eq. 17-22, 10, 18)")
    identify_payload: bool = spec(True, "measure m_r and identify payloads (eq. 23-24)")
    mpc: MpcConfig = section(MpcConfig)
    com: ComEstimatorConfig = section(ComEstimatorConfig)
    wrench: WrenchConfig = section(WrenchConfig)
    payload_id: PayloadIdConfig = section(PayloadIdConfig)
    gait: GaitConfig = section(GaitConfig)
    swing: SwingConfig = section(SwingConfig)
    friction: FrictionConfig = section(FrictionConfig)
    stand: StandConfig = section(StandConfig)
    estimator: EstimatorConfig = section(EstimatorConfig)
    safety: SafetyConfig = section(SafetyConfig)
    terrain: ControllerTerrainConfig = section(ControllerTerrainConfig)
    body_inertia: str = spec("trunk", "inertia of the MPC's single rigid body: 'trunk' (the "
                             "trunk's, from the MJCF; legs neglected as in the paper) or 'robot' "
                             "(trunk and legs at the home stance about their common CoM, "
                             "diagonal of Pinocchio's composite rigid-body inertia; "
                             "robot.variant = 'prototype' sets it)", choices=("trunk", "robot"))
    leg_dynamics: bool = spec(False, "remove the legs' own dynamics (RNEA on the moving trunk, "
                              "kinematics/leg_dynamics.py) from the measured torques before "
                              "eq. 20 and add them to the stance and swing torques (off for the "
                              "1 kg legs of the simulation model; robot.variant = 'prototype' "
                              "turns it on)")
