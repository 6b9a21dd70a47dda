"""Typed, frozen, documented configuration, loaded from TOML and checked strictly.

Every run is described by one :class:`ScenarioConfig`; a scenario file (``scenarios/*.toml``) holds
only the keys that differ from the defaults below. Loading (pydantic, strict) rejects unknown
keys, wrong types, non-finite numbers and out-of-range values with a :class:`ConfigError` whose
message names the dotted key and what is allowed. Each field documents its unit and frame in
``metadata["doc"]``.

Example::

    cfg = load_scenario("trot-forward", overrides=["controller.mpc.horizon=12"])
    cfg.controller.mpc.horizon   # 12
"""

from __future__ import annotations

import dataclasses
import functools
import tomllib
import importlib.resources
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import pydantic
import tomli_w
from typing_extensions import TypedDict  # pydantic needs this one before Python 3.12

PACKAGE_DIR = Path(str(importlib.resources.files("scalf_casadi")))
"""The installed package; the shipped scenarios, robot models and FMU sources are its data."""
REPO_ROOT = PACKAGE_DIR.parent
"""The folder holding the package: the source checkout (docs/, scripts/, tests/) when run from one
(see :func:`is_source_checkout`); ``site-packages`` when installed from a wheel."""
SCENARIO_DIR = PACKAGE_DIR / "scenarios"
MODEL_DIR = PACKAGE_DIR / "models"


@functools.cache
def is_source_checkout() -> bool:
    """True when the package runs from a source checkout (editable install or ``PYTHONPATH``):
    :data:`REPO_ROOT` holds this project's ``pyproject.toml``. False for an installed wheel."""
    try:
        meta = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())
    except (OSError, ValueError):
        return False
    return meta.get("project", {}).get("name") == "scalf_casadi"


class ConfigError(ValueError):
    """A configuration value is wrong; the message names the key and what is allowed."""


def spec(default: Any, doc: str, *, ge: float | None = None, gt: float | None = None,
         le: float | None = None, lt: float | None = None, length: int | None = None,
         choices: tuple | None = None) -> Any:
    """Dataclass field with documentation and range checks.

    Args:
        default: default value (tuples for vectors).
        doc: meaning, unit and frame of the value.
        ge, gt, le, lt: bounds applied to the number or to every element of a vector.
        length: required length of a vector.
        choices: allowed values.
    """
    meta = dict(doc=doc, ge=ge, gt=gt, le=le, lt=lt, length=length, choices=choices)
    return field(default=default, metadata=meta)


def section(cls: type) -> Any:
    """Nested config section with its defaults."""
    return field(default_factory=cls)


# --------------------------------------------------------------------------------------------
# Sections


@dataclass(frozen=True)
class CommandStep:
    """A change of the commanded velocity during the run."""

    time: float = spec(0.0, "time from which this velocity is commanded, s", ge=0.0, le=3600.0)
    velocity: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "[vx, vy, yaw_rate] in the heading frame H, m/s and rad/s", length=3,
        ge=-3.0, le=3.0)


@dataclass(frozen=True)
class CommandConfig:
    """The operator's velocity command."""

    velocity: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "[vx, vy, yaw_rate] in the heading frame H, m/s and rad/s", length=3,
        ge=-3.0, le=3.0)
    ramp_time: float = spec(1.0, "time to ramp the command from zero after the trot starts, s",
                            ge=0.0, le=60.0)
    steps: tuple[CommandStep, ...] = spec(
        (), "later changes of the command, TOML array of tables [[command.steps]] with time and "
        "velocity; each change is ramped over ramp_time (none by default)")


@dataclass(frozen=True)
class ActuatorConfig:
    """Joint actuation between the controller's torque command and the joint (plant only).

    The ideal values (the defaults) pass the command straight to the joint, as the paper's
    simulation does; ``plant.realism = "realistic"`` fills the unset keys with
    :data:`REALISM_PRESETS` ``["realistic"]``. The chain per joint: transport delay, first-order
    lag, torque-rate limit, the joint's torque limit; the joint then also feels Coulomb and
    viscous friction, which the torque sensor (a load cell on the cylinder) does not measure.
    """

    time_constant: float = spec(0.0, "first-order lag of the actuator torque, s (0: none)",
                                ge=0.0, le=0.2)
    delay: float = spec(0.0, "transport delay of the torque command, s (0: none; rounded to "
                        "whole plant steps)", ge=0.0, le=0.1)
    rate_limit: float = spec(0.0, "torque-rate limit, in multiples of the joint's torque limit "
                             "per second, 1/s (0: none; 50 = the full limit in 20 ms)",
                             ge=0.0, le=1e5)
    coulomb_friction: float = spec(0.0, "Coulomb (dry) joint friction, N m (0: none)", ge=0.0,
                                   le=500.0)
    viscous_friction: float = spec(0.0, "viscous joint friction added to the model's joint "
                                   "damping, N m s/rad (0: none)", ge=0.0, le=5000.0)


@dataclass(frozen=True)
class SensorConfig:
    """What the robot's sensors deliver besides the truth (plant only).

    The ideal values (the defaults) return MuJoCo's exact readings; ``plant.realism =
    "realistic"`` fills the unset keys with :data:`REALISM_PRESETS` ``["realistic"]``. Every draw
    is seeded by the scenario ``seed``.
    """

    torque_noise: float = spec(0.0, "white noise std of each joint-torque sensor, fraction of "
                               "the joint's torque limit", ge=0.0, le=0.2)
    torque_bias: float = spec(0.0, "bias of each joint-torque sensor, drawn per run uniformly "
                              "in +- this fraction of the joint's torque limit", ge=0.0, le=0.2)
    gyro_noise_density: float = spec(0.0, "gyro white noise (angle random walk), rad/s/sqrt(Hz)",
                                     ge=0.0, le=0.1)
    gyro_bias_walk: float = spec(0.0, "gyro bias random walk, rad/s/sqrt(s)", ge=0.0, le=0.1)
    gyro_bias: float = spec(0.0, "initial gyro bias per axis, drawn per run uniformly in +- "
                            "this, rad/s", ge=0.0, le=0.1)
    accel_noise_density: float = spec(0.0, "accelerometer white noise (velocity random walk), "
                                      "m/s^2/sqrt(Hz)", ge=0.0, le=1.0)
    accel_bias_walk: float = spec(0.0, "accelerometer bias random walk, m/s^2/sqrt(s)", ge=0.0,
                                  le=1.0)
    accel_bias: float = spec(0.0, "initial accelerometer bias per axis, drawn per run uniformly "
                             "in +- this, m/s^2", ge=0.0, le=1.0)
    encoder_resolution: float = spec(0.0, "joint-angle quantisation step (encoder count), rad "
                                     "(0: exact)", ge=0.0, le=0.01)
    orientation: bool = spec(True, "the IMU delivers an orientation (AHRS output); false: the "
                             "quat block reads [1, 0, 0, 0] and the controller must estimate its "
                             "attitude (controller.estimator.attitude = \"filter\")")
    joint_velocity: bool = spec(True, "the joints have velocity sensors; false: the dq block "
                                "reads 0 and the controller must differentiate the angles "
                                "(controller.estimator.joint_velocity = \"difference\")")


@dataclass(frozen=True)
class PlantConfig:
    """The MuJoCo plant (ground truth lives here only)."""

    realism: str = spec("ideal", "preset of actuators and sensors: 'ideal' (the paper's "
                        "simulation: the command reaches the joint, exact sensors) or "
                        "'realistic' (fills every unset plant.actuators.*, plant.sensors.* key "
                        "and the controller.estimator keys that go with them from "
                        "REALISM_PRESETS; a key set explicitly wins)",
                        choices=("ideal", "realistic"))
    scene: str = spec("scalf3/scene.xml", "MJCF scene, relative to models/ or absolute")
    timestep: float = spec(0.001, "physics time step, s", gt=0.0, le=0.005)
    com_offset: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "true trunk CoM relative to the trunk centre, frame B, m", length=3,
        ge=-0.3, le=0.3)
    friction: float = spec(0.8, "foot-floor sliding friction coefficient", gt=0.0, le=3.0)
    trunk_mass: float = spec(300.0, "trunk mass (Table 1, simulation column), kg", gt=0.0,
                             le=2000.0)
    actuators: ActuatorConfig = section(ActuatorConfig)
    sensors: SensorConfig = section(SensorConfig)


ROBOT_NAMES: tuple[str, ...] = ("scalf3", *sorted(
    d.name for d in MODEL_DIR.iterdir() if (d / "robot.toml").is_file()))
"""``robot.name`` choices: Scalf-III and every ``models/<name>/robot.toml`` (a URDF quadruped
of example-robot-data)."""


@dataclass(frozen=True)
class RobotConfig:
    """Which robot description the plant and the controller share."""

    name: str = spec("scalf3", "the robot: 'scalf3' (Scalf-III, models/scalf3) or a quadruped "
                     "of example-robot-data with a models/<name>/robot.toml; another robot fills "
                     "plant.scene, the masses, controller.height, the gait timing and every gain "
                     "scaled from Scalf-III's defaults (ROBOT_SCALING, robot_preset) unless set",
                     choices=ROBOT_NAMES)

    variant: str = spec("simulation", "Scalf-III variant of Table 1: 'simulation' (trunk 300 kg, "
                        "legs 1 kg) or 'prototype' (trunk 275 kg, legs 15 kg; the controller "
                        "then removes the legs' own dynamics from J^-T tau and adds them to its "
                        "torques); fills plant.scene, plant.trunk_mass and "
                        "controller.trunk_mass from VARIANT_PRESETS unless they are set",
                        choices=("simulation", "prototype"))


# --------------------------------------------------------------------------------------------
# Plant disturbances (Sec. V)
#
# Realised by the plant layer only (scalf_casadi/plant/: payload.py, pendulum.py, moving_load.py,
# noise.py); the controller never sees these sections. Frame B = trunk frame at the trunk-box
# centre (conventions.py); the trunk box is 1.36 x 0.57 x 0.25 m (Table 1, models/scalf3).

TRUNK_HALF_LENGTH = 0.68
"""Half the trunk length L_b / 2 (Table 1), m: the footprint bound on x in B."""
TRUNK_HALF_WIDTH = 0.285
"""Half the trunk width W_b / 2 (Table 1), m: the footprint bound on y in B."""
PAYLOAD_RAMP_S = 0.2
"""The payload mass ramps in (out) over this time after load_time (unload_time), s."""


@dataclass(frozen=True)
class PayloadConfig:
    """Payload loaded into / unloaded from the cabin while trotting (Sec. V-E, eq. 23)."""

    mass: float = spec(0.0, "payload mass m_pyl, kg (0 = no payload)", ge=0.0, le=500.0)
    position: tuple[float, float] = spec(
        (0.51, 0.20), "payload CoM [x, y] in the trunk frame B relative to the trunk centre, m "
        "(the cabin of Sec. V-E; on the trunk's top face, z = +0.125 m); inside the trunk "
        "footprint abs(x) <= 0.68, abs(y) <= 0.285", length=2, ge=-TRUNK_HALF_LENGTH,
        le=TRUNK_HALF_LENGTH)
    load_time: float = spec(0.0, "time the payload starts loading, s; 0 = loaded from the start "
                            "(no ramp), otherwise its mass ramps in over 0.2 s", ge=0.0,
                            le=3600.0)
    unload_time: float = spec(-1.0, "time the payload starts unloading (mass ramps out over "
                              "0.2 s), s; negative = never", le=3600.0)


@dataclass(frozen=True)
class PendulumImpact:
    """One pendulum impact (Sec. V-A)."""

    time: float = spec(1.0, "release time of the bob (from horizontal, at rest), s; it strikes "
                       "about 0.5 s later", ge=0.0, le=3600.0)
    direction: str = spec("left", "side of the trunk the bob comes FROM, in the trunk's heading "
                          "frame H ('left' = +y, pushes the trunk to -y)",
                          choices=("left", "right", "front", "back"))


@dataclass(frozen=True)
class PendulumConfig:
    """Pendulum-bob impacts on the trunk side (Sec. V-A: 50 kg bob, 0.7 m string)."""

    mass: float = spec(50.0, "bob mass, kg", gt=0.0, le=500.0)
    length: float = spec(0.7, "string length, pivot to bob centre, m (strike speed "
                         "sqrt(2 g L) = 3.7 m/s for 0.7 m)", ge=0.2, le=3.0)
    impacts: tuple[PendulumImpact, ...] = spec(
        (), "impacts, TOML array of tables [[pendulum.impacts]] with time and direction "
        "(none by default)")


@dataclass(frozen=True)
class MovingLoadConfig:
    """A load driven over the trunk through waypoints (the manipulator of Sec. V-D, Fig. 9)."""

    enabled: bool = spec(False, "add the driven load (its 2-axis stage is not in the controller)")
    mass: float = spec(50.0, "load mass, kg (added to the robot; the trunk mass is unchanged)",
                       gt=0.0, le=500.0)
    waypoints: tuple[tuple[float, float], ...] = spec(
        ((0.0, 0.0), (0.4, 0.0), (0.4, 0.2), (-0.3, 0.2), (-0.3, -0.2), (0.0, 0.0)),
        "load CoM waypoints [[x, y], ...] in the trunk frame B, m (default O-1-2-3-4-O of "
        "Fig. 9, numbers chosen: the paper gives none); inside abs(x) <= 0.68, abs(y) <= 0.285",
        ge=-TRUNK_HALF_LENGTH, le=TRUNK_HALF_LENGTH)
    dwell: float = spec(5.0, "rest at each waypoint (first one from t = 0), s", ge=0.0,
                        le=3600.0)
    move_time: float = spec(3.0, "minimum-jerk move between waypoints, s", gt=0.0, le=3600.0)
    height: float = spec(0.15, "load CoM above the trunk's top face, m", ge=0.0, le=1.0)


@dataclass(frozen=True)
class NoiseConfig:
    """Gaussian sensor noise of Sec. V-C / Table 2 on foot positions and contact forces."""

    position_std: float = spec(0.0, "std of the foot-position noise, per axis, B axes, m "
                               "(realised as joint-angle noise J^-1 p_noise)", ge=0.0, le=0.05)
    force_mean: float = spec(0.0, "mean of the contact-force noise, along z of B, per foot, N "
                             "(realised as joint-torque noise -J^T f_noise)", ge=-2000.0,
                             le=2000.0)
    force_std: float = spec(0.0, "std of the contact-force noise, per axis, B axes, N", ge=0.0,
                            le=2000.0)


def _check_disturbances(cfg: Any) -> None:
    """Cross-field rules of the disturbance sections (footprint, event order)."""
    p = cfg.payload
    if abs(p.position[1]) > TRUNK_HALF_WIDTH:
        raise ConfigError(f"payload.position[1]: {p.position[1]!r} is outside the trunk "
                          f"footprint (allowed: |y| <= {TRUNK_HALF_WIDTH})")
    if p.unload_time >= 0.0 and p.unload_time < p.load_time + PAYLOAD_RAMP_S:
        raise ConfigError(f"payload.unload_time: {p.unload_time!r} s must be negative (never) or "
                          f">= load_time + {PAYLOAD_RAMP_S} s = {p.load_time + PAYLOAD_RAMP_S:g}")
    w = cfg.moving_load.waypoints
    if not w:
        raise ConfigError("moving_load.waypoints: needs at least one [x, y] waypoint")
    for i, (_, y) in enumerate(w):
        if abs(y) > TRUNK_HALF_WIDTH:
            raise ConfigError(f"moving_load.waypoints[{i}][1]: {y!r} is outside the trunk "
                              f"footprint (allowed: |y| <= {TRUNK_HALF_WIDTH})")


# --------------------------------------------------------------------------------------------
# Terrain: the ground the plant builds (plant/terrain.py); the controller never reads
# this section (it estimates the terrain from its stance feet, estimation/terrain.py).


@dataclass(frozen=True)
class TerrainConfig:
    """Inclined ground of the scene (plant only; friction stays ``plant.friction``).

    Frames: the fall line's uphill direction is u = [cos h, sin h, 0] in W with h =
    ``heading_deg`` (0: uphill along +x, 90: uphill along +y). ``slope``: one inclined plane
    through the world origin, z = tan(slope) (u . [x, y]). ``ramp``: flat (z = 0) for
    s = u . [x, y] < ramp_start_m, then z = (s - ramp_start_m) tan(slope) over the horizontal
    length ramp_length_m, then flat again at z = ramp_length_m tan(slope). The robot starts at
    the world origin, standing on the ground there (trunk parallel to it).
    """

    kind: str = spec("flat", "ground shape: 'flat' (the scene's level floor, unchanged), "
                     "'slope' (one inclined plane) or 'ramp' (flat, slope, flat)",
                     choices=("flat", "slope", "ramp"))
    slope_deg: float = spec(0.0, "inclination of the slope against the horizontal, deg "
                            "(positive: the ground rises along heading_deg)", ge=-30.0, le=30.0)
    heading_deg: float = spec(0.0, "direction of the fall line's uphill side in W, measured from "
                              "+x toward +y (yaw), deg", ge=-180.0, le=360.0)
    ramp_start_m: float = spec(1.5, "ramp: horizontal distance from the world origin along the "
                               "uphill direction to the lower kink, m (the robot's footprint "
                               "reaches 0.9 m: keep it beyond)", gt=0.9, le=50.0)
    ramp_length_m: float = spec(1.5, "ramp: horizontal length of the inclined part between the "
                                "two kinks, m", gt=0.1, le=50.0)


# --------------------------------------------------------------------------------------------
# Controller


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
    """Online CoM estimation (paper eq. 17 for c_y, eq. 19-22 for c_x)."""

    k_py: float = spec(0.2, "eq. 17 gain on the lateral velocity error, m per (m/s) per s",
                       ge=0.0, le=100.0)
    k_dy: float = spec(0.02, "eq. 17 gain on the lateral acceleration error, m per (m/s^2) per s",
                       ge=0.0, le=100.0)
    k_px: float = spec(1.5e-3, "eq. 22 gain on the window sum N, m/s per count", ge=0.0, le=1.0)
    k_dx: float = spec(1e-4, "eq. 22 gain on the change of N, m per count", ge=0.0, le=0.1)
    window: int = spec(50, "sliding window of eq. 21, controller ticks", ge=1, le=200)
    dead_zone: tuple[float, float] = spec((-25.0, 25.0), "[eta, xi] of eq. 19, N", length=2,
                                          ge=-5000.0, le=5000.0)
    force_threshold: float = spec(200.0, "F_th of eq. 20: both stance feet above it, N",
                                  ge=0.0, le=5000.0)
    stance_window: tuple[float, float] = spec(
        (0.3, 0.7), "[start, end] of the stance phase (0 touchdown, 1 lift-off) in which eq. 19 "
        "compares the forces; [0, 1] is the paper's (every sample)", length=2, ge=0.0, le=1.0)
    steady_time: float = spec(1.0, "eq. 19 compares forces only this long after the command "
                              "last changed, s (0: the paper's, always)", ge=0.0, le=60.0)
    method: str = spec("wrench", "CoM and mass estimator driving the MPC, the footholds and "
                       "the stand: 'paper' (eq. 17-22 for the CoM, eq. 23-24 with payload_id.* "
                       "for the mass; the Sec. V scenarios set it) or 'wrench' (the trunk's "
                       "Newton-Euler balance with a covariance and load/unload/impact events, "
                       "estimation/wrench.py, controller.wrench.*; the default: better "
                       "on the held-out cases under realistic sensing, docs/wrench-evaluation.md)"
                       ". Both run every tick; this selects which one the controller uses",
                       choices=("paper", "wrench"))


@dataclass(frozen=True)
class PayloadIdConfig:
    """Robot mass and payload identification (paper eq. 23-24)."""

    method: str = spec("impulse", "'com-shift': eq. 24, least squares on the shift of the CoM "
                       "estimate (the paper's); 'impulse': the vertical impulse over the same n "
                       "samples (beyond the paper: independent of the CoM estimate's error)",
                       choices=("com-shift", "impulse"))
    samples: int = spec(1000, "n of eq. 24: CoM samples in the least squares, ticks", ge=10,
                        le=100000)
    cabin_position: tuple[float, float] = spec((0.51, 0.20), "c_pyl: the cabin, frame B, m",
                                               length=2, ge=-0.7, le=0.7)
    detect_mass: float = spec(10.0, "a load/unload is a change of the supported mass beyond "
                              "this, kg", gt=0.0, le=1000.0)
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
                                 "over one gait cycle, m (chosen on V-A: the paper's eq. 19 "
                                 "wanders 5-6 mm per cycle once converged, 20-30 mm while "
                                 "converging)", gt=0.0, le=0.1)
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
        "standard deviations only (not to the filters); the ideal plant's 0.5 kg / 1.5 mm: its "
        "unmodelled leg dynamics and contact (V-A ideal c_x 1.3 mm off with a white-noise "
        "sigma of 0.1 mm; the realistic preset sets its own)", length=2, ge=0.0, le=100.0)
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


@dataclass(frozen=True)
class SafetyConfig:
    """Fault handling in the controller (see ``control/controller.py`` FAULT_KINDS)."""

    max_tilt_deg: float = spec(35.0, "roll or pitch beyond which the controller latches a damped "
                               "safe stop, deg", gt=0.0, le=90.0)
    damping: float = spec(50.0, "joint damping of the safe stop, N m s/rad", ge=0.0, le=1e4)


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


@dataclass(frozen=True)
class ControllerConfig:
    """The controller (reads sensors only)."""

    rate_hz: float = spec(1000.0, "controller tick rate, Hz", ge=100.0, le=10000.0)
    backend: str = spec("compiled", "run the controller as generated C ('compiled', built once "
                        "into build/) or on CasADi's virtual machine ('casadi')",
                        choices=("compiled", "casadi"))
    height: float = spec(0.70, "nominal trunk-centre height above the ground H_b, m", gt=0.3,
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


@dataclass(frozen=True)
class FaultInjectionConfig:
    """Faults injected on purpose (robustness); times in s of simulated time, negative = never."""

    nan_burst_start: float = spec(-1.0, "start of a burst of NaN in every sensor, s", ge=-1.0)
    nan_burst_duration: float = spec(0.02, "length of the NaN burst, s", ge=0.0, le=10.0)
    dropout_leg: str = spec("FL", "leg whose joint sensors drop out (NaN)",
                            choices=("FL", "FR", "RL", "RR"))
    dropout_start: float = spec(-1.0, "start of the one-leg sensor dropout, s", ge=-1.0)
    dropout_duration: float = spec(0.05, "length of the dropout, s", ge=0.0, le=10.0)
    qp_failure_times: tuple[float, ...] = spec((), "times at which the next MPC solve is made "
                                               "to fail, s", ge=0.0)


@dataclass(frozen=True)
class ScenarioConfig:
    """One run: what to command, what the plant is, how the controller is set."""

    name: str = spec("custom", "scenario name")
    description: str = spec("", "one-line description")
    duration: float = spec(10.0, "simulated time, s", gt=0.0, le=3600.0)
    seed: int = spec(0, "seed of every random draw of the run", ge=0)
    command: CommandConfig = section(CommandConfig)
    robot: RobotConfig = section(RobotConfig)
    plant: PlantConfig = section(PlantConfig)
    payload: PayloadConfig = section(PayloadConfig)
    pendulum: PendulumConfig = section(PendulumConfig)
    moving_load: MovingLoadConfig = section(MovingLoadConfig)
    noise: NoiseConfig = section(NoiseConfig)
    terrain: TerrainConfig = section(TerrainConfig)
    controller: ControllerConfig = section(ControllerConfig)
    faults: FaultInjectionConfig = section(FaultInjectionConfig)


# --------------------------------------------------------------------------------------------
# Loading, checking and writing


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        if args[-1] is Ellipsis:
            return f"a list (each {_type_name(args[0])})"
        return f"an array of {len(args)} {_type_name(args[0])}s"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return {float: "number", int: "integer", str: "string", bool: "boolean"}.get(tp, str(tp))


@functools.cache
def _fields(cls: type) -> dict[str, tuple[Any, dict]]:
    """Field name -> (type, metadata) of a section, in declaration order."""
    hints = typing.get_type_hints(cls)
    return {f.name: (hints[f.name], dict(f.metadata)) for f in dataclasses.fields(cls)}


def _pydantic_type(tp: Any, meta: dict) -> Any:
    """The pydantic type of a field: strict scalars (no str -> number, no bool -> number), the
    bounds of ``spec()`` on the number or on every element, lists accepted for tuples."""
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if args[-1] is Ellipsis:
            return tuple[_pydantic_type(args[0], meta), ...]
        return tuple[tuple(_pydantic_type(a, meta) for a in args)]
    if dataclasses.is_dataclass(tp):
        return _section_type(tp)
    if tp is bool or (tp is str and not meta.get("choices")):
        return Annotated[tp, pydantic.Strict()]
    if tp is str:
        return Literal[meta["choices"]]  # only these strings (a literal is exact already)
    if tp in (int, float):
        bounds = {k: meta[k] for k in ("ge", "gt", "le", "lt") if meta.get(k) is not None}
        extra = {"allow_inf_nan": False} if tp is float else {}
        return Annotated[tp, pydantic.Field(strict=True, **bounds, **extra)]
    raise TypeError(f"unsupported config type {tp}")


@functools.cache
def _section_type(cls: type) -> Any:
    """A TOML table of ``cls`` (unknown keys rejected, every key optional), built into ``cls``."""
    table = TypedDict(f"{cls.__name__}Table",  # type: ignore[misc]
                      {name: _pydantic_type(tp, meta) for name, (tp, meta) in _fields(cls).items()},
                      total=False)
    table.__pydantic_config__ = pydantic.ConfigDict(extra="forbid")
    return Annotated[table, pydantic.AfterValidator(lambda d: cls(**d))]


@functools.cache
def _adapter(cls: type) -> pydantic.TypeAdapter:
    return pydantic.TypeAdapter(_section_type(cls))


def _error_order(cls: type, loc: tuple) -> list:
    """Sort key of a pydantic error location: the order in which a reader meets the problems (at
    each table its unknown keys first, alphabetically, then the fields in declaration order)."""
    key, tp = [], cls
    for part in loc:
        if dataclasses.is_dataclass(tp):
            fields = _fields(tp)
            if part not in fields:
                key.append((0, str(part)))
                break
            key.append((1, list(fields).index(part)))
            tp = fields[part][0]
        elif typing.get_origin(tp) is tuple and isinstance(part, int):
            args = typing.get_args(tp)
            key.append((1, part))
            tp = args[0] if args[-1] is Ellipsis else args[min(part, len(args) - 1)]
        else:
            break
    return key


_NUMBER_ERRORS = ("int_type", "int_from_float", "float_type", "int_parsing", "float_parsing")
_RANGE_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def _error_message(cls: type, error: dict, data: Any) -> str:
    """Today's one-line message of one pydantic error: the dotted key, the value and what is
    allowed. Follows ``error["loc"]`` through the sections and ``data``; a table or array of the
    wrong shape on the way is reported there."""
    tp, value, key, meta = cls, data, "", {}
    loc = error["loc"]
    for part in (*loc, None):
        if dataclasses.is_dataclass(tp):
            if not isinstance(value, dict):
                return f"{key or 'config'}: expected a table, got {value!r}"
            fields = _fields(tp)
            prefix = f"{key}." if key else ""
            unknown = sorted(set(value) - set(fields))
            if unknown:
                return (f"{prefix}{unknown[0]}: unknown key (allowed in "
                        f"{key or 'the top level'}: {', '.join(fields)})")
            if part is None or part not in value:
                break
            tp, meta = fields[part]
            value, key = value[part], prefix + part
        elif typing.get_origin(tp) is tuple:
            args = typing.get_args(tp)
            many = args[-1] is Ellipsis
            if not isinstance(value, (list, tuple)) or (not many and len(value) != len(args)):
                return f"{key}: expected {_type_name(tp)}, got {value!r}"
            if not isinstance(part, int) or part >= len(value):
                break
            tp = args[0] if many else args[part]
            value, key = value[part], f"{key}[{part}]"
        else:
            break
    kind = error["type"]
    if tp is bool and kind == "bool_type":
        return f"{key}: expected true or false, got {value!r}"
    if tp is str and (kind == "string_type" or not isinstance(value, str)):
        return f"{key}: expected a string, got {value!r}"
    if tp is str and kind == "literal_error":
        return f"{key}: {value!r} is not one of {list(meta['choices'])}"
    if tp in (int, float) and kind in _NUMBER_ERRORS:
        name = _type_name(tp)
        return f"{key}: expected {'an' if name[0] in 'aeiou' else 'a'} {name}, got {value!r}"
    if kind == "finite_number":
        return f"{key}: must be a finite number, got {value!r}"
    if kind in _RANGE_ERRORS:
        allowed = " and ".join(f"{sym} {meta[name]}" for name, sym in
                               (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<"))
                               if meta.get(name) is not None)
        return f"{key}: {value!r} is out of range (allowed: {allowed})"
    return f"{key or 'config'}: {error['msg']}, got {value!r}"  # not expected: pydantic's words


def _build(cls: type, data: dict) -> Any:
    """Instantiate ``cls`` from ``data`` (a TOML table), checking every key with pydantic.

    Raises:
        ConfigError: the first problem (in reading order) as one line naming the dotted key.
    """
    try:
        return _adapter(cls).validate_python(data)
    except pydantic.ValidationError as e:
        errors = e.errors(include_url=False, include_context=False, include_input=False)
        first = min(errors, key=lambda err: _error_order(cls, err["loc"]))
        raise ConfigError(_error_message(cls, first, data)) from None


def _check_defaults(cfg: Any, prefix: str = "") -> None:
    """Check cross-field rules that single fields cannot express."""
    if isinstance(cfg, ScenarioConfig):
        if cfg.robot.name != "scalf3" and cfg.robot.variant != "simulation":
            raise ConfigError(f"robot.variant: {cfg.robot.variant!r} is a Scalf-III variant; "
                              f"robot.name = {cfg.robot.name!r} allows only 'simulation'")
        if cfg.robot.name != "scalf3" and cfg.plant.realism != "ideal":
            raise ConfigError(f"plant.realism: {cfg.plant.realism!r} is Scalf-III's hydraulic "
                              f"preset (its sources: models/scalf3/README.md); with robot.name = "
                              f"{cfg.robot.name!r} use 'ideal' and set plant.actuators.* / "
                              "plant.sensors.* for that robot explicitly")
        _check_disturbances(cfg)
        _check_sensing(cfg)
        period = 1.0 / cfg.controller.rate_hz
        ratio = period / cfg.plant.timestep
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(f"controller.rate_hz: {cfg.controller.rate_hz} Hz is not an integer "
                              f"divisor of the plant rate 1/plant.timestep = "
                              f"{1.0 / cfg.plant.timestep:g} Hz")


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        child = node.setdefault(p, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{key}: {p} is a value, not a table (KEY names a value inside "
                              "tables, e.g. controller.mpc.horizon)")
        node = child
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``KEY=VALUE`` override (VALUE in TOML syntax; bare words become strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. duration=5 or "
                          "command.velocity=[0.5,0,0]")
    key, raw = (s.strip() for s in text.split("=", 1))
    if not key or not all(p.isidentifier() for p in key.split(".")):
        raise ConfigError(f"--set {text!r}: {key!r} is not a dotted key such as "
                          "controller.mpc.horizon")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if raw and all(c.isalnum() or c in "-_./" for c in raw) and raw.lower() not in ("nan", "inf"):
            value = raw
        else:
            raise ConfigError(f"--set {key}: {raw!r} is not a TOML value (numbers, true/false, "
                              "[a, b, c] or a quoted string)") from None
    return key, value


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (``scenarios/*.toml``)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def resolve_scenario_path(name_or_path: str) -> Path:
    """Path of a shipped scenario name or of a TOML file."""
    p = Path(name_or_path)
    if p.is_dir() and not (SCENARIO_DIR / f"{name_or_path}.toml").is_file():
        raise ConfigError(f"scenario {name_or_path!r} is a folder; give a TOML file or a shipped "
                          f"scenario name (one of: {', '.join(scenario_names())})")
    if p.suffix == ".toml" or p.is_file():
        if not p.is_file():
            raise ConfigError(f"scenario file {name_or_path!r} does not exist")
        return p
    shipped = SCENARIO_DIR / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    raise ConfigError(f"scenario {name_or_path!r}: no such shipped scenario (one of: "
                      f"{', '.join(scenario_names())}) nor a TOML file")


REALISM_PRESETS: dict[str, dict] = {
    "ideal": {},
    "realistic": {
        # Values and their sources: models/scalf3/README.md ("Realistic sensing and actuation").
        "plant": {
            "actuators": {"time_constant": 0.010, "delay": 0.002, "rate_limit": 50.0,
                          "coulomb_friction": 10.0, "viscous_friction": 5.0},
            "sensors": {"torque_noise": 0.01, "torque_bias": 0.005,
                        "gyro_noise_density": 4.4e-5, "gyro_bias_walk": 2.0e-6,
                        "gyro_bias": 1.2e-3, "accel_noise_density": 1.0e-3,
                        "accel_bias_walk": 1.0e-4, "accel_bias": 2.0e-2,
                        "encoder_resolution": 9.6e-5,
                        "orientation": False, "joint_velocity": False},
        },
        # The wrench estimator's noise model and offset calibration for these sensors (chosen on
        # the tuning cases trot-in-place with CoM [0.05, 0.04] and [-0.06, 0.03]; docs/theory.md).
        # The joint friction (the load cells do not see it) is estimated with the mass
        # (sigma_friction); with it the vertical innovation's std is ~17 N (was ~110 N), so
        # detect_mass 5 kg, cusum_threshold 2 N s and hold_time 0.1 s (were 20, 5, 0.15;
        # chosen on Table 3 seeds 0-1, the V-A, pendulum and 100 kg push seeds, the tuning
        # draws of scripts/wrench_subset.py and moving-load; docs/wrench-evaluation.md);
        # q_mass 1 kg/sqrt(s) (was 0.2: the mass filter kept the first seconds' bias, while the
        # torque offset and the friction settle, 2-3 kg on the tuning draws' seeds 3-4).
        # cusum_threshold stays 2 N s: 1.5 confirmed the 15-17 kg tuning draws 0.28 s after the
        # load instead of 0.37 s, but gave a false unload in the 10-minute moving-load trot
        # (550.4 s; docs/wrench-evaluation.md, "Event timing").
        # torque_offset_time 0.5 s (was 2: the offset average was still settling at a load 3 s
        # after power-on and through the 3.5 s until the payload is read, which the payload
        # inherited as a drift of m and c; Table 3 and the tune150 draws, docs/wrench-evaluation.md
        # "Payload mass and position").
        "controller": {"estimator": {"attitude": "filter", "joint_velocity": "difference"},
                       "com": {"method": "wrench"},
                       "wrench": {"sigma_force": 190.0, "detect_mass": 5.0,
                                  "sigma_moment": 300.0, "torque_offset_time": 0.5,
                                  "sigma_floor": [2.0, 0.003],
                                  "sigma_friction": [20.0, 10.0], "hold_time": 0.1,
                                  "cusum_threshold": 2.0, "q_mass": 1.0}},
    },
}
"""What ``plant.realism`` fills in: nested tables of defaults, under the keys a scenario sets."""

VARIANT_PRESETS: dict[str, dict] = {
    "simulation": {},
    "prototype": {
        # Table 1, prototype column; models/scalf3/README.md ("Prototype variant").
        "plant": {"scene": "scalf3/scene_prototype.xml", "trunk_mass": 275.0},
        # The single-rigid-body MPC carries what the feet carry: trunk 275 + legs 4 x 15 kg.
        # ... and turns with the legs' inertia too (diag(18.4, 72.1, 76.8) kg m^2 at home).
        "controller": {"trunk_mass": 335.0, "leg_dynamics": True, "body_inertia": "robot"},
    },
}
"""What ``robot.variant`` fills in (explicit keys win), like :data:`REALISM_PRESETS`."""


SCALF3_HEIGHT = 0.70
"""Scalf-III's nominal trunk height (controller.height's default), m: the length unit of the
robot scaling."""
SCALF3_MASS = 300.0
"""The mass Scalf-III's controller assumes (controller.trunk_mass's default), kg: the mass unit."""
SCALF3_LEG_MASS = 15.0
"""Scalf-III's prototype leg (Table 1), kg: the swing gains' unit (they also run the 1 kg legs)."""

ROBOT_SCALING: dict[str, tuple[float, float, float]] = {
    # key: (power of the length ratio lam, of the mass ratio mu, of the leg-mass ratio mu_leg);
    # dynamic similarity at equal Froude number: time ~ lam^0.5, force ~ mu, N/m ~ mu / lam.
    "controller.gait.step_height": (1.0, 0, 0),
    "controller.gait.contact_clearance": (1.0, 0, 0),
    "controller.gait.contact_timeout": (0.5, 0, 0),
    "controller.gait.strike_error": (0.5, 0, 0),
    "controller.gait.strike_swing_min": (0.5, 0, 0),
    "controller.gait.strike_remaining": (0.5, 0, 0),
    "controller.mpc.fz_max": (0, 1, 0),
    "controller.mpc.weights.p": (-2.0, 0, 0),
    "controller.mpc.weights.omega": (1.0, 0, 0),
    "controller.mpc.weights.v": (-1.0, 0, 0),
    "controller.mpc.weights.force": (0, -2, 0),
    "controller.swing.k_v": (0.5, 0, 0),
    "controller.swing.kp": (-1.0, 0, 1),
    "controller.swing.kd": (-0.5, 0, 1),
    "controller.swing.cp_dead_zone": (0.5, 0, 0),
    "controller.swing.i_limit": (1.0, 0, 0),
    "controller.swing.i_error_max": (0.5, 0, 0),
    "controller.stand.kp": (-1.0, 1, 0),
    "controller.stand.kd": (-0.5, 1, 0),
    "controller.stand.kp_rot": (1.0, 1, 0),
    "controller.stand.kd_rot": (1.5, 1, 0),
    "controller.estimator.velocity_gain": (-0.5, 0, 0),
    "controller.estimator.height_gain": (-0.5, 0, 0),
    "controller.com.k_dy": (0.5, 0, 0),
    "controller.com.dead_zone": (0, 1, 0),
    "controller.com.force_threshold": (0, 1, 0),
    "controller.wrench.sigma_force": (0, 1, 0),
    "controller.wrench.sigma_moment": (1.0, 1, 0),
    "controller.wrench.q_mass": (0, 1, 0),
    "controller.wrench.q_com": (1.0, 0, 0),
    "controller.wrench.detect_mass": (0, 1, 0),
    "controller.wrench.cusum_threshold": (0.5, 1, 0),
    "controller.wrench.arm_sigma": (0, 1, 0),
    "controller.wrench.load_sigma_mass": (0, 1, 0),
    "controller.wrench.load_sigma_com": (1.0, 0, 0),
    "controller.wrench.com_limit": (1.0, 0, 0),
    "controller.payload_id.detect_mass": (0, 1, 0),
    "controller.safety.damping": (1.5, 1, 0),
}
"""How each of Scalf-III's dimensional defaults scales to another robot (:func:`robot_preset`):
value = default * lam**a * mu**b * mu_leg**c with lam = height / SCALF3_HEIGHT, mu = mass /
SCALF3_MASS, mu_leg = leg mass / SCALF3_LEG_MASS. Dimensionless keys (friction, weights on
angles, the paper's k_py, ...) are not scaled."""


def _section_default(dotted: str) -> Any:
    """Default of a dotted key of :class:`ScenarioConfig`."""
    node: Any = ScenarioConfig()
    for part in dotted.split("."):
        node = getattr(node, part)
    return node


@functools.cache
def robot_values(name: str) -> dict[str, Any]:
    """``[values]`` of ``models/<name>/robot.toml``: each key's ``value`` (the sources stay in
    the file; :func:`scalf_casadi.kinematics.robot.load_robot_spec` checks every entry has one)."""
    data = tomllib.loads((MODEL_DIR / name / "robot.toml").read_text(encoding="utf-8"))
    return {k: v["value"] for k, v in data["values"].items()}


def robot_preset(name: str) -> dict:
    """What ``robot.name`` fills in (explicit keys win), like :data:`VARIANT_PRESETS`.

    Scalf-III: nothing. Another robot: its scene (``<name>/scene.xml``, generated from its URDF
    by ``scripts/gen_robot_models.py``), the trunk mass of the plant, the total mass for the
    single rigid body of the MPC with the legs' own dynamics removed (as the prototype variant),
    its nominal height, gait frequency and cabin (``models/<name>/robot.toml``), the MPC step
    (half a gait cycle over the horizon, as Scalf-III's 10 x 1/30 s at 1.5 Hz), and every gain of
    :data:`ROBOT_SCALING` scaled from Scalf-III's defaults.
    """
    if name == "scalf3":
        return {}
    v = robot_values(name)
    lam = v["height"] / SCALF3_HEIGHT
    mu = v["total_mass"] / SCALF3_MASS
    mu_leg = v["leg_mass"] / SCALF3_LEG_MASS
    out: dict = {
        "plant": {"scene": f"{name}/scene.xml", "trunk_mass": v["trunk_mass"]},
        "payload": {"position": list(v["cabin"])},
        "controller": {
            "height": v["height"], "trunk_mass": v["total_mass"], "leg_dynamics": True,
            "body_inertia": "robot",
            "gait": {"frequency_hz": v["gait_frequency"]},
            "mpc": {"dt": 1.0 / (2.0 * v["gait_frequency"] * _section_default(
                "controller.mpc.horizon"))},
            "payload_id": {"cabin_position": list(v["cabin"])},
        },
    }
    for key, (a, b, c) in ROBOT_SCALING.items():
        factor = lam ** a * mu ** b * mu_leg ** c
        default = _section_default(key)
        value = ([float(x) * factor for x in default] if isinstance(default, tuple)
                 else float(default) * factor)
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def _merge_defaults(data: dict, defaults: dict) -> None:
    """Fill the keys of ``defaults`` that ``data`` does not set (recursively, in place)."""
    for key, value in defaults.items():
        if isinstance(value, dict):
            node = data.setdefault(key, {})
            if isinstance(node, dict):  # a non-table is reported by _build with its key
                _merge_defaults(node, value)
        else:
            data.setdefault(key, value)


def apply_presets(data: dict) -> dict:
    """A copy of ``data`` with the ``plant.realism``, ``robot.variant`` and ``robot.name``
    presets filled in (explicit keys win)."""
    import copy

    out = copy.deepcopy(data)
    plant = out.get("plant", {})
    realism = plant.get("realism", "ideal") if isinstance(plant, dict) else "ideal"
    if isinstance(realism, str) and realism in REALISM_PRESETS:
        _merge_defaults(out, REALISM_PRESETS[realism])
    robot = out.get("robot", {})
    variant = robot.get("variant", "simulation") if isinstance(robot, dict) else "simulation"
    if isinstance(variant, str) and variant in VARIANT_PRESETS:
        _merge_defaults(out, VARIANT_PRESETS[variant])
    name = robot.get("name", "scalf3") if isinstance(robot, dict) else "scalf3"
    if isinstance(name, str) and name in ROBOT_NAMES:
        _merge_defaults(out, robot_preset(name))
    return out  # an unknown realism or variant value is reported by _build with the choices


def _check_sensing(cfg: ScenarioConfig) -> None:
    """The controller must not read a sensor the plant does not have."""
    s, e = cfg.plant.sensors, cfg.controller.estimator
    if not s.orientation and e.attitude == "imu":
        raise ConfigError("controller.estimator.attitude: 'imu' needs an IMU orientation output, "
                          "but plant.sensors.orientation is false (allowed: 'filter')")
    if not s.joint_velocity and e.joint_velocity == "sensor":
        raise ConfigError("controller.estimator.joint_velocity: 'sensor' needs joint velocity "
                          "sensors, but plant.sensors.joint_velocity is false (allowed: "
                          "'difference')")


def config_from_dict(data: dict) -> ScenarioConfig:
    """Checked :class:`ScenarioConfig` from a nested dict (``plant.realism`` preset applied)."""
    cfg = _build(ScenarioConfig, apply_presets(data))
    _check_defaults(cfg)
    return cfg


def load_scenario(name_or_path: str, overrides: list[str] | tuple[str, ...] = ()) -> ScenarioConfig:
    """Load a shipped scenario or a TOML file and apply ``KEY=VALUE`` overrides.

    Raises:
        ConfigError: naming the key and what is allowed.
    """
    path = resolve_scenario_path(name_or_path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: malformed TOML ({e})") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read ({e.strerror})") from None
    data.setdefault("name", path.stem)
    for text in overrides:
        key, value = parse_override(text)
        _set_dotted(data, key, value)
    return config_from_dict(data)


def to_dict(cfg: Any) -> dict:
    """Nested plain dict of a config (tuples as lists), for TOML and JSON."""
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):  # vectors, lists of vectors, lists of tables
            out[f.name] = [to_dict(x) if dataclasses.is_dataclass(x) else
                           list(x) if isinstance(x, tuple) else x for x in v]
        else:
            out[f.name] = v
    return out


def to_toml(cfg: Any) -> str:
    """The resolved config as TOML text (every key, defaults included)."""
    return tomli_w.dumps(to_dict(cfg))


def describe(cls: type = ScenarioConfig, prefix: str = "") -> list[tuple[str, Any, str]]:
    """Every key with its default and documentation, for the user guide."""
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            rows += describe(hints[f.name], f"{prefix}{f.name}.")
        else:
            rows.append((prefix + f.name, f.default, f.metadata.get("doc", "")))
            element = list_element_section(hints[f.name])
            if element is not None:
                rows += describe(element, f"{prefix}{f.name}[].")
    return rows


def list_element_section(tp: Any) -> type | None:
    """The section type of a list-of-tables field (``tuple[Section, ...]``), else None."""
    args = typing.get_args(tp) if typing.get_origin(tp) is tuple else ()
    if len(args) == 2 and args[1] is Ellipsis and dataclasses.is_dataclass(args[0]):
        return args[0]
    return None
