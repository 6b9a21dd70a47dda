"""What ``plant.realism``, ``robot.variant`` and ``robot.name`` fill in."""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from scalf_casadi.config.plant import SensorConfig
from scalf_casadi.config.robot import ROBOT_NAMES
from scalf_casadi.config.scenario import ScenarioConfig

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
        # q_com 5 mm/sqrt(s) (default 1): with this noise model (sigma_moment 300 N m) the CoM
        # filter followed a moving load with a ~3 s lag (V-D's waypoints 28-30 % off after a 5 s
        # dwell); tried 1 and 5 on V-D at 0.5 m/s, seed 1 (waypoint error x 28.3 -> 1.4 %,
        # y 26.0 -> 5.7 %); V-D's 0.2 m/s run judges it (docs/wrench-evaluation.md).
        # The reported sigmas (sigma_scale, sigma_floor; the filters are untouched): the
        # filters' own sigmas (~4 mm with this q_com, ~0.84 kg) were 2-4 times the errors, and a
        # [2 kg, 3 mm] floor on top put every held-out sample within 1 sigma. Scaled by
        # [0.42, 0.3] (the low-passed residuals are smaller than the raw ones the noise model
        # bounds), no floor. The payload's sigma (sigma_pyl) carries m_base's error, frozen at
        # the first load while the mass still settles after power-on (+0.4 kg mean on the
        # tuning payloads); the torque-offset calibration's bias of m (the 0.2 kg floor before)
        # is common to m and m_base and drops out of the payload. The mass scale is the ratio
        # of the payload's RMS error to the filter's sigma of m - m_base (0.42) on the tuning
        # payloads (15, 20, 60 kg, seeds 1-10), the CoM's chosen on the trot-in-place CoMs
        # (seeds 1-3); scripts/wrench_sigma_shares.py, docs/wrench-evaluation.md.
        # The small-step test (small_mass 3 kg, small_threshold 3 N s, small_hold 0.3 s): a
        # second CUSUM against a slow mass reference finds payloads of 3-5 kg that the fast test
        # (detect_mass 5 kg) missed; chosen on the tune-small positions, seeds 0-2
        # (scripts/wrench_floor.py), checked on the 10-minute moving-load trot and the 100 kg
        # pushes (docs/wrench-evaluation.md, "The payload floor").
        # The joint friction takes part of the stance forces (control/friction.py): the MPC's
        # height reference integrates the height error (the trunk stood 2 cm low without it).
        # ... and its velocity reference integrates the velocity error (slope-up: 16 % slow).
        # The feet land late through the actuator lag and the friction: the leg odometry's
        # weight ramps up from the sensed contact (slope-up: velocity estimate 3.3 -> 1.1 cm/s
        # too fast along the slope, seed 0; estimation/state_estimator.py odometry_trust).
        # The contact-aware stance for every method, the paper's too (its method preset leaves
        # the clock's stance, which the ideal plant trots with): with the actuator lag a
        # scheduled stance foot lands late, and the clock's stance forces on a foot still in
        # the air made V-A fall at 1.46 s (seed 0; 5 of 5 seeds trot 20 s with it).
        "controller": {"estimator": {"attitude": "filter", "joint_velocity": "difference"},
                       "mpc": {"height_integral": 2.0, "velocity_integral": 1.0},
                       "gait": {"trust_from_contact": True, "contact_aware": True},
                       "com": {"method": "wrench"},
                       "wrench": {"sigma_force": 190.0, "detect_mass": 5.0,
                                  "sigma_moment": 300.0, "torque_offset_time": 0.5,
                                  "sigma_floor": [0.0, 0.0], "sigma_scale": [0.42, 0.3],
                                  "q_com": 0.005,
                                  "sigma_friction": [20.0, 10.0], "hold_time": 0.1,
                                  "cusum_threshold": 2.0, "q_mass": 1.0,
                                  "small_mass": 3.0, "small_threshold": 3.0,
                                  "small_hold": 0.3}},
    },
}
"""What ``plant.realism`` fills in for Scalf-III: nested tables of defaults, under the keys a
scenario sets (another robot: :func:`realism_preset`)."""

ACTUATION_PRESETS: dict[str, dict] = {
    # Scalf-III's valve-controlled cylinders with load cells (models/scalf3/README.md): HyQ's are
    # of the same kind (Semini et al. 2011, "Design of HyQ", Proc. IMechE I 225(6)).
    "hydraulic": {"plant": {"sensors": {"orientation": False, "joint_velocity": False}}},
    # A motor through a gearbox: the torque follows the current loop (the lag), no flow limit
    # (rate_limit 0), the torque sensor is the motor-current estimate (it does not see the
    # gearbox friction, which MuJoCo applies as joint friction). Encoders deliver angles; the
    # velocity is their difference, as on Scalf-III.
    "electric": {"plant": {"actuators": {"rate_limit": 0.0},
                           "sensors": {"orientation": False, "joint_velocity": False}}},
}
"""What ``plant.realism = "realistic"`` fills in for a robot of ``robot.toml``'s ``[actuation]
kind``, before the robot's own values (``[realistic]``) and the controller settings of
:data:`REALISM_PRESETS` scaled to the robot (:func:`realism_preset`)."""

VARIANT_PRESETS: dict[str, dict] = {
    "simulation": {},
    "prototype": {
        # Table 1, prototype column; models/scalf3/README.md ("Prototype variant").
        "plant": {"scene": "scalf3/scene_prototype.xml", "trunk_mass": 275.0},
        # The single-rigid-body MPC carries what the feet carry: trunk 275 + legs 4 x 15 kg.
        # ... and turns with the legs' inertia too (diag(18.4, 72.1, 76.8) kg m^2 at home).
        # The wrench estimator balances the legs' momenta too ("full": in the paper's band
        # 0.35 s after the start instead of 1.29 s with "com", the realistic com-offset, seed 0;
        # models/scalf3/README.md). Not the default: on the URDF robots' payload case "full"
        # read the payload worse (ANYmal C 1.7 -> 16.8 %, A1 2.0 -> 5.6 %, Laikago 0.8 -> 3.9 %,
        # ideal; docs/robots.md), not explained yet.
        "controller": {"trunk_mass": 335.0, "leg_dynamics": True, "body_inertia": "robot",
                       "wrench": {"leg_balance": "full"}},
    },
}
"""What ``robot.variant`` fills in (explicit keys win), like :data:`REALISM_PRESETS`."""


METHOD_PRESETS: dict[str, dict] = {
    # The paper's estimator as the paper states it: its free parameters (xi, eta, F_f^th,
    # F_h^th, the eq. 21 window, k_px, k_dx, k_py, k_dy, eq. 24's n and sampling) chosen by the
    # search on the tuning cases (docs/results/paper-search/README.md, chosen.toml), and none of
    # our additions where the paper has nothing of the kind: eq. 19 on every sample of the
    # stance and no wait after a command change, eq. 24 on the CoM shift sampled over whole gait
    # cycles (Sec. V-E), plain half-cycle means for the detection, no capture-point term, no
    # strike shift, the clock's stance. Kept (the robot does not trot without it): the force
    # cost around the static support in the MPC (control/mpc.py).
    "paper": {
        "controller": {
            # Stage 1 (c_y on V-A), stages 2-3 (c_x on V-A, then the pendulum).
            "com": {"k_py": 0.3, "k_dy": 0.0, "k_px": 5e-4, "k_dx": 0.0, "window": 200,
                    "dead_zone": [-1.0, 101.0], "force_threshold": [200.0, 400.0],
                    "stance_window": [0.0, 1.0], "steady_time": 0.0},
            # Stage 4 (eq. 24 on the Table 3 cells [0.09, -0.07] m 60 kg, [0, 0] m 20 kg).
            "payload_id": {"method": "com-shift", "sampling": "cycles", "start": "settled",
                           "cycles": 4, "old_cycles": 1, "settled_change": 0.004,
                           "settled_stances": 3, "detect_velocity": False,
                           "settle_time": 0.0, "settle_timeout": 11.0},
            "swing": {"k_cp": [0.0, 0.0]},
            "gait": {"strike_error": 10.0, "contact_aware": False},
        },
    },
    # Our tuned variant of the same estimator: the defaults of controller.com.* / payload_id.*.
    "paper-tuned": {},
    "wrench": {},
}
"""What ``controller.com.method`` fills in (explicit keys win; applied after the realism
preset, before the robot preset). Values of :data:`ROBOT_SCALING`'s keys are Scalf-III's and
scale to another robot like its defaults (:func:`method_preset`)."""


_UNSCALED = frozenset({"controller.gait.strike_error"})
"""Keys whose preset value means "off" (strike_error 10 m/s) and is not scaled."""


def method_preset(method: str, robot: str) -> dict:
    """:data:`METHOD_PRESETS` ``[method]`` for ``robot``: the dimensional values of
    :data:`ROBOT_SCALING`'s keys scaled from Scalf-III's as :func:`robot_preset` scales the
    defaults."""
    import copy

    out = copy.deepcopy(METHOD_PRESETS[method])
    if robot == "scalf3":
        return out
    v = robot_values(robot)
    ratios = (v["height"] / SCALF3_HEIGHT, v["total_mass"] / SCALF3_MASS,
              v["leg_mass"] / SCALF3_LEG_MASS)
    for key, powers in ROBOT_SCALING.items():
        if key in _UNSCALED:
            continue
        node: Any = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict) or parts[-1] not in node:
            continue
        factor = ratios[0] ** powers[0] * ratios[1] ** powers[1] * ratios[2] ** powers[2]
        value = node[parts[-1]]
        node[parts[-1]] = ([float(x) * factor for x in value] if isinstance(value, list)
                           else float(value) * factor)
    return out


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
    "controller.mpc.height_integral": (-0.5, 0, 0),
    "controller.mpc.height_integral_limit": (1.0, 0, 0),
    "controller.mpc.velocity_integral": (-0.5, 0, 0),
    "controller.mpc.velocity_integral_limit": (0.5, 0, 0),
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
    """Every value of robot ``name``: what its URDF gives
    (:func:`scalf_casadi.kinematics.robot.urdf_values`: masses, trunk box, standing height, gait
    frequency and speed by Froude scaling, cabin) and the ``[values]`` of
    ``models/<name>/robot.toml`` (what no URDF says). The sources stay with them
    (:func:`robot_sources`)."""
    from scalf_casadi.kinematics.robot import load_robot_spec, urdf_values

    spec = load_robot_spec(name)
    return {**{k: v for k, v in spec.values.items()},
            **{k: value for k, (value, _) in urdf_values(name).items()}}


def robot_sources(name: str) -> dict[str, str]:
    """The source of each of :func:`robot_values` (``URDF...``, ``Froude...``, a data sheet,
    ``assumed: ...`` or ``chosen: ...``)."""
    from scalf_casadi.kinematics.robot import load_robot_spec, urdf_values

    return {**{k: v for k, v in load_robot_spec(name).sources.items()
               if not k.startswith(("realistic.", "realistic_controller."))},
            **{k: source for k, (_, source) in urdf_values(name).items()}}


def robot_preset(name: str) -> dict:
    """What ``robot.name`` fills in (explicit keys win), like :data:`VARIANT_PRESETS`.

    Scalf-III: nothing. Another robot: its scene (``<name>/scene.xml``, generated from its URDF
    by ``scripts/gen_robot_models.py``), the trunk mass of the plant, the total mass for the
    single rigid body of the MPC with the legs' own dynamics removed (as the prototype variant),
    its nominal height, gait frequency and cabin (derived from the URDF, :func:`robot_values`),
    the MPC step (half a gait cycle over the horizon, as Scalf-III's 10 x 1/30 s at 1.5 Hz), and
    every gain of :data:`ROBOT_SCALING` scaled from Scalf-III's defaults.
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


def realism_preset(realism: str, name: str) -> dict:
    """What ``plant.realism`` fills in for robot ``name`` (explicit keys win).

    Scalf-III: :data:`REALISM_PRESETS`. Another robot, ``"realistic"``: its ``robot.toml``
    ``[realistic]`` values (actuators and sensors from data sheets, each with its source; e.g.
    the current loop's bandwidth as the lag ``1 / (2 pi f)``, the gearbox friction, the encoder
    count through the gear), the :data:`ACTUATION_PRESETS` of its kind, and the controller
    settings of Scalf-III's realistic preset with every dimensional value scaled by
    :data:`ROBOT_SCALING` (the wrench estimator's noise levels ~ mass, ...), then the robot's
    ``[realistic_controller]`` settings.
    """
    if name == "scalf3" or realism != "realistic":
        return REALISM_PRESETS.get(realism, {})
    import copy

    from scalf_casadi.kinematics.robot import load_robot_spec

    spec = load_robot_spec(name)
    own = spec.realistic
    out = copy.deepcopy(ACTUATION_PRESETS[spec.actuation])
    plant = out.setdefault("plant", {})
    for key, value in own.items():
        section = "sensors" if key in _SENSOR_KEYS else "actuators"
        plant.setdefault(section, {})[key] = value
    controller = copy.deepcopy(REALISM_PRESETS["realistic"]["controller"])
    for key in ROBOT_SCALING:
        *path, last = key.split(".")[1:]
        node = controller
        for part in path:
            node = node.get(part, {})
        if last in node and not isinstance(node[last], str):
            factor = _scale_factor(name, key)
            value = node[last]
            node[last] = ([float(x) * factor for x in value] if isinstance(value, list)
                          else float(value) * factor)
    # Two-element values of mixed units, scaled per element: the reported sigma's floor
    # [kg, m] ~ [mass, length]; the friction prior is twice the friction this robot's plant
    # has, as Scalf-III's [20 N m, 10 N m s/rad] is twice its [10, 5].
    wrench = controller["wrench"]
    v = robot_values(name)
    floor = wrench["sigma_floor"]
    wrench["sigma_floor"] = [floor[0] * v["total_mass"] / SCALF3_MASS,
                             floor[1] * v["height"] / SCALF3_HEIGHT]
    actuators = plant.get("actuators", {})
    wrench["sigma_friction"] = [2.0 * actuators.get("coulomb_friction", 0.0),
                                2.0 * actuators.get("viscous_friction", 0.0)]
    # The robot's own controller settings under realistic sensing (robot.toml, each with the
    # case it was chosen on), over Scalf-III's scaled ones.
    for key, value in spec.realistic_controller.items():
        *path, last = key.split(".")
        node = controller
        for part in path:
            node = node.setdefault(part, {})
        node[last] = value
    out["controller"] = controller
    return out


_SENSOR_KEYS = frozenset(f.name for f in dataclasses.fields(SensorConfig))
"""The ``[realistic]`` keys of a robot.toml that belong to ``plant.sensors`` (the others go to
``plant.actuators``, whose strict loader names any unknown key)."""


def _scale_factor(name: str, key: str) -> float:
    """``lam**a mu**b mu_leg**c`` of :data:`ROBOT_SCALING` ``[key]`` for robot ``name``."""
    v = robot_values(name)
    a, b, c = ROBOT_SCALING[key]
    return ((v["height"] / SCALF3_HEIGHT) ** a * (v["total_mass"] / SCALF3_MASS) ** b
            * (v["leg_mass"] / SCALF3_LEG_MASS) ** c)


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
    """A copy of ``data`` with the ``plant.realism``, ``controller.com.method``,
    ``robot.variant`` and ``robot.name`` presets filled in (explicit keys win)."""
    import copy

    out = copy.deepcopy(data)
    plant = out.get("plant", {})
    realism = plant.get("realism", "ideal") if isinstance(plant, dict) else "ideal"
    robot = out.get("robot", {})
    name = robot.get("name", "scalf3") if isinstance(robot, dict) else "scalf3"
    if isinstance(realism, str) and realism in REALISM_PRESETS:
        _merge_defaults(out, realism_preset(realism, name if name in ROBOT_NAMES else "scalf3"))
    controller = out.get("controller", {})
    com = controller.get("com", {}) if isinstance(controller, dict) else {}
    method = com.get("method", _section_default("controller.com.method")) \
        if isinstance(com, dict) else None
    if isinstance(method, str) and method in METHOD_PRESETS and isinstance(name, str) \
            and (name == "scalf3" or name in ROBOT_NAMES):
        _merge_defaults(out, method_preset(method, name))
    variant = robot.get("variant", "simulation") if isinstance(robot, dict) else "simulation"
    if isinstance(variant, str) and variant in VARIANT_PRESETS:
        _merge_defaults(out, VARIANT_PRESETS[variant])
    if isinstance(name, str) and name in ROBOT_NAMES:
        _merge_defaults(out, robot_preset(name))
    return out  # an unknown realism or variant value is reported by _build with the choices
