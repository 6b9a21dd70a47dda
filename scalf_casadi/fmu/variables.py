"""FMU variable tables: one table per FMU, built from the layouts, the only source of truth.

A :class:`VariableTable` is a list of :class:`Block` s, each one layout (``signals.SENSORS``,
``controller.CTRL_PARAMS``, ``state.MPC_PARAMS``, ...) with one causality. Every scalar of a block
is one FMI Float64 variable named ``<layout>.<field>`` (size 1) or ``<layout>.<field>[i]``
(structured naming); value references are assigned once, here, in block order, after
``time`` (value reference 0). A block's scalars have consecutive value references, so the C
side sees a block as one contiguous ``double`` vector (``inst->v + VR_<BLOCK>``) that it hands
to the CasADi-generated functions without copying.

From a table come:

* ``modelDescription.xml`` for FMI 2.0 and FMI 3.0 co-simulation (:meth:`model_description`);
* ``config.h`` (:meth:`config_h`): the model identifier, the instantiation token, the value
  reference and size of every block and the offset of every field (``VR_SENSORS``,
  ``SENSORS_QUAT``, ``N_SENSORS_QUAT``, ...), and the per-variable causality, start, min, max
  and name tables the shared FMI glue checks ``set`` calls against.

Ranges (FMI ``min``/``max``, inclusive) are given where the physics fixes them (positive masses,
``mu > 0``, at least one tick, ...); the C glue rejects an out-of-range parameter with an error.
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import numpy as np

from scalf_casadi.conventions import JOINT_NAMES, LEGS, N_JOINTS, N_LEGS
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import TRUTH  # noqa: F401 - the plant FMU's truth outputs

CAUSALITIES = ("independent", "parameter", "input", "output")

Range = tuple[float | None, float | None]

# --------------------------------------------------------------------------------------------
# Layouts that only the FMUs define (the others come from signals, controller, model.state)

ACTUATORS = Layout("actuators", [
    Field("tau", N_JOINTS, "N m", "joint torque command, legs FL FR RL RR x (hip, thigh, calf)"),
])
"""Controller output = plant input."""

PLANT_PARAMS = Layout("plant_params", [
    Field("com_offset", 3, "m", "true trunk CoM relative to the trunk centre, B"),
    Field("trunk_mass", 1, "kg", "trunk mass"),
    Field("friction", 1, "1", "foot-floor sliding friction coefficient"),
    Field("timestep", 1, "s", "physics step (doStep takes whole multiples of it)"),
    # The scenario's seed and whose CoM the truth output is
    Field("seed", 1, "", "seed of the plant's random draws (sensor noise and biases)"),
    Field("legs_in_com_truth", 1, "", "1: truth_extra.com is the whole robot's CoM (the "
          "prototype), 0: trunk + payload + moving load"),
    Field("torque_input", 1, "", "0: actuators.tau is the torque command, passed through "
          "plant_actuators' delay, lag, rate limit and the joints' torque limits; 1: it is the "
          "joint torque, applied as it is (an actuator FMU upstream computes and limits it)"),
    Field("interface_damping", 1, "N m s/rad", "b of the actuator's Jacobi remedy (already in "
          "plant_actuators.viscous_friction): the torque sensors read the applied torque net "
          "of it, tau - b dq (0: the applied torque)"),
])
"""Parameters of the plant FMU (values of ``config.PlantConfig``, ``seed``)."""

MAX_IMPACTS = 8
"""Pendulum impacts a plant FMU can carry (slots of ``pendulum.impact_time``)."""
MAX_WAYPOINTS = 8
"""Moving-load waypoints a plant FMU can carry (slots of ``moving_load.waypoints``)."""
DIRECTIONS = ("left", "right", "front", "back")
"""``pendulum.impact_direction`` codes 0..3 (``config.PendulumImpact.direction``)."""

PAYLOAD = Layout("payload", [
    Field("mass", 1, "kg", "payload mass m_pyl (0: none; > 0 needs an FMU built with a payload)"),
    Field("position", 2, "m", "payload CoM [x, y] on the trunk's top face, B"),
    Field("load_time", 1, "s", "start of the 0.2 s loading ramp (0: loaded from the start)"),
    Field("unload_time", 1, "s", "start of the 0.2 s unloading ramp (negative: never)"),
])
"""Payload of Sec. V-E (``config.PayloadConfig``; ``plant/payload.py``)."""

PENDULUM = Layout("pendulum", [
    Field("mass", 1, "kg", "bob mass"),
    Field("length", 1, "m", "string length, pivot to bob centre"),
    Field("impact_time", MAX_IMPACTS, "s", "release time of each bob (negative: never; a slot "
          "needs a bob in the FMU's model)"),
    Field("impact_direction", MAX_IMPACTS, "", "side each bob comes from in H: 0 left, 1 right, "
          "2 front, 3 back"),
])
"""Pendulum impacts of Sec. V-A (``config.PendulumConfig``; ``plant/pendulum.py``)."""

MOVING_LOAD = Layout("moving_load", [
    Field("mass", 1, "kg", "load mass (the FMU's model must have the moving load)"),
    Field("height", 1, "m", "load CoM above the trunk's top face"),
    Field("dwell", 1, "s", "rest at each waypoint"),
    Field("move_time", 1, "s", "minimum-jerk move between waypoints"),
    Field("n_waypoints", 1, "", "number of waypoints used (1..MAX_WAYPOINTS)"),
    Field("waypoints", 2 * MAX_WAYPOINTS, "m",
          "waypoints [x0, y0, x1, y1, ...] of the load CoM, B"),
])
"""The load moved over the trunk of Sec. V-D (``config.MovingLoadConfig``;
``plant/moving_load.py``)."""

NOISE = Layout("noise", [
    Field("position_std", 1, "m", "std of the foot-position noise per axis, B (Table 2)"),
    Field("force_mean", 1, "N", "mean of the contact-force noise along z of B, per foot"),
    Field("force_std", 1, "N", "std of the contact-force noise per axis, B"),
])
"""Sensor noise of Sec. V-C (``config.NoiseConfig``; ``plant/noise.py``)."""

PLANT_ACTUATORS = Layout("plant_actuators", [
    Field("time_constant", 1, "s", "first-order lag of the actuator torque (0: none)"),
    Field("delay", 1, "s", "transport delay of the torque command (0: none)"),
    Field("rate_limit", 1, "1/s", "torque-rate limit, multiples of the torque limit per second "
          "(0: none)"),
    Field("coulomb_friction", 1, "N m", "Coulomb joint friction (0: none)"),
    Field("viscous_friction", 1, "N m s/rad", "viscous joint friction (0: none)"),
])
"""Actuation of a real robot (``config.ActuatorConfig``; ``plant/actuators.py``)."""

PLANT_SENSORS = Layout("plant_sensors", [
    Field("torque_noise", 1, "1", "torque-sensor white noise std, fraction of the limit"),
    Field("torque_bias", 1, "1", "torque-sensor bias bound, fraction of the limit"),
    Field("gyro_noise_density", 1, "rad/s/sqrt(Hz)", "gyro white noise density"),
    Field("gyro_bias_walk", 1, "rad/s/sqrt(s)", "gyro bias random walk"),
    Field("gyro_bias", 1, "rad/s", "initial gyro bias bound per axis"),
    Field("accel_noise_density", 1, "m/s^2/sqrt(Hz)", "accelerometer white noise density"),
    Field("accel_bias_walk", 1, "m/s^2/sqrt(s)", "accelerometer bias random walk"),
    Field("accel_bias", 1, "m/s^2", "initial accelerometer bias bound per axis"),
    Field("encoder_resolution", 1, "rad", "joint-angle quantisation step (0: exact)"),
    Field("orientation", 1, "", "1: the IMU gives an orientation, 0: quat reads [1, 0, 0, 0]"),
    Field("joint_velocity", 1, "", "1: joint velocity sensors, 0: dq reads 0"),
])
"""Sensors of a real robot (``config.SensorConfig``; ``plant/sensing.py``)."""

EXTERNAL_WRENCH = Layout("external_wrench", [
    Field("force", 3, "N", "force on the trunk at its CoM, W"),
    Field("torque", 3, "N m", "torque on the trunk, W"),
])
"""Plant input besides the torques: a push from the master or a third FMU (MuJoCo's
``xfrc_applied`` of the trunk; 0 in ``scalf run``)."""

JOINT_STATE = Layout("joint_state", [
    Field("q", N_JOINTS, "rad", "true joint angle (MuJoCo qpos), legs FL FR RL RR x (hip, "
          "thigh, calf)"),
    Field("dq", N_JOINTS, "rad/s", "true joint velocity (MuJoCo qvel)"),
])
"""Plant output for an actuator FMU: the joints' true state (a cylinder moves with the joint;
the controller reads ``sensors.q``/``sensors.dq``, with the sensor errors, instead)."""

# The actuator FMU's interface: the documented variable names any actuator FMU between the
# controller and the plant has (``scalf ssp --actuator FILE.fmu``). The actuator models
# (fmu/actuator.py) are checked against these fields, in this order.
ACTUATOR_INPUT = Layout("actuator_input", [
    Field("tau_ref", N_JOINTS, "N m", "joint torque reference from the controller"),
    Field("q", N_JOINTS, "rad", "joint angle (the plant's joint_state.q)"),
    Field("dq", N_JOINTS, "rad/s", "joint velocity (the plant's joint_state.dq)"),
])
"""Actuator FMU inputs: the controller's ``actuators.tau`` and the plant's ``joint_state``."""

ACTUATOR_OUTPUT = Layout("actuator_output", [
    Field("tau", N_JOINTS, "N m", "joint torque the actuator applies (to the plant's "
          "actuators.tau)"),
    Field("p_a", N_JOINTS, "Pa", "pressure of cylinder chamber A (0: not modelled)"),
    Field("p_b", N_JOINTS, "Pa", "pressure of cylinder chamber B (0: not modelled)"),
    Field("spool", N_JOINTS, "1", "servo-valve spool position, -1..1 (0: not modelled)"),
    Field("flow", N_JOINTS, "m^3/s", "oil flow each valve draws from the supply (0: not "
          "modelled)"),
    Field("p_supply", 1, "Pa", "supply pressure (0: not modelled)"),
    Field("power", 1, "W", "hydraulic power drawn from the supply (0: not modelled)"),
])
"""Actuator FMU outputs; only ``tau`` is required of a user's actuator FMU."""

ACTUATOR_COUPLING = Layout("actuator_coupling", [
    Field("look_ahead", 1, "", "1: publish the torque of one more step on the joint states "
          "extrapolated q + h dq (a Jacobi master's plant applies it over the next step); 0: "
          "the torque at the end of the step"),
    Field("interface_damping", 1, "N m s/rad", "b: the output torque is tau + b dq (dq the "
          "input); the plant's joint damping must grow by the same b (0: none)"),
])
"""The actuator FMU's co-simulation remedy for Jacobi masters (``sim.actuator_loop.
JacobiRemedy``; docs/cosimulation.md). 0, 0: off, the doStep is the model's step."""
ACTUATOR_COUPLING_RANGES: dict[str, Range] = {"look_ahead": (0.0, 1.0),
                                              "interface_damping": (0.0, 1.0e5)}


#: Labels of the scalars of a field, used in the descriptions (matched by name and size).
LABELS: dict[str, tuple[str, ...]] = {
    "q": JOINT_NAMES, "dq": JOINT_NAMES, "tau": JOINT_NAMES, "tau_max": JOINT_NAMES,
    "tau_ref": JOINT_NAMES, "p_a": JOINT_NAMES, "p_b": JOINT_NAMES, "spool": JOINT_NAMES,
    "flow": JOINT_NAMES,
    "stance": LEGS, "contact_fz": LEGS, "fz": LEGS,
    "quat": ("w", "x", "y", "z"), "rpy": ("roll", "pitch", "yaw"),
    "velocity": ("vx", "vy", "yaw rate"),
}

#: Per-scalar units where one field mixes units.
UNITS: dict[tuple[str, str], tuple[str, ...]] = {
    ("command", "velocity"): ("m/s", "m/s", "rad/s"),
}

_POS: Range = (0.0, None)

CTRL_RANGES: dict[str, Range] = {
    "dt": (1e-4, 1e-2), "height": (0.3, 0.85), "period": (0.2, 5.0),
    "step_height": (0.0, 0.3), "stand_time": (0.0, 60.0), "k_v": (0.0, 2.0),
    "swing_kp": _POS, "swing_kd": _POS, "stand_kp": _POS, "stand_kd": _POS,
    "stand_kp_rot": _POS, "stand_kd_rot": _POS, "velocity_gain": _POS, "height_gain": _POS,
    "decimation": (1.0, 1000.0), "trunk_mass": (1.0, 2000.0), "foot_radius": (0.0, 0.2),
    "tau_max": _POS, "adapt_com": (0.0, 1.0), "identify_payload": (0.0, 1.0),
    "k_py": (0.0, 10.0), "k_dy": (0.0, 1.0), "k_px": (0.0, 1.0), "k_dx": (0.0, 0.1),
    "window": (1.0, None),  # upper bound: the ring buffer, see controller_table
    "force_threshold": _POS, "pyl_samples": (1.0, None), "cabin": (-0.7, 0.7),
    "detect_mass": (1e-3, 1000.0), "settle_time": (0.0, 60.0), "stand_window": (1e-3, 60.0),
    "pyl_method": (0.0, 1.0), "safe_tilt": (1e-3, 3.1416), "safe_damping": _POS,
    "lead_lag": (0.0, 0.2), "lead_target": (1e-4, 0.2),
    # leg dynamics (robot.variant = "prototype")
    "leg_dynamics": (0.0, 1.0),
    # Controller-side sensing for realistic sensors (the config's bounds):
    "attitude_filter": (0.0, 1.0), "attitude_gain": (1e-6, 100.0),
    "joint_velocity_difference": (0.0, 1.0), "joint_velocity_cutoff": (1e-6, 500.0),
    # Eq. 24 'settled' sampling trigger.
    "pyl_start": (0.0, 1.0), "settled_stances": (1.0, 1000.0), "settled_change": (1e-6, 0.1),
    "settle_timeout": (0.0, 600.0),
    "pyl_sampling": (0.0, 1.0), "pyl_cycles": (1.0, 100.0), "old_cycles": (1.0, 8.0),
    "detect_velocity": (0.0, 1.0),
    "k_cp": (0.0, 5.0), "cp_dead_zone": (0.0, 5.0),
    # Wrench estimator (controller.com.method, controller.wrench.*; the config's bounds)
    "com_method": (0.0, 1.0), "wrench_inertia": (1e-3, None),
    "wrench_r_imu": (-1.0, 1.0), "wrench_c_z": (-0.3, 0.3), "wrench_filter_tau": (1e-6, 1.0),
    "wrench_sigma_force": (1e-6, 1e5), "wrench_sigma_moment": (1e-6, 1e5),
    "wrench_q_mass": (0.0, 1e3), "wrench_q_com": (0.0, 1.0),
    "wrench_min_support": (0.0, 2.0), "wrench_detect_mass": (1e-3, 1000.0),
    "wrench_cusum_threshold": (1e-6, 1e4), "wrench_hold_time": (1e-6, 10.0),
    "wrench_baseline_time": (1e-6, 100.0), "wrench_arm_sigma": (1e-6, 1000.0),
    "wrench_impact_chi2": (1e-6, 1e8), "wrench_impact_holdoff": (0.0, 10.0),
    "wrench_load_sigma_mass": (0.0, 1000.0), "wrench_load_sigma_com": (0.0, 1.0),
    "wrench_com_limit": (1e-6, 1.0), "wrench_sigma_floor": (0.0, 100.0),
    "wrench_sigma_scale": (1e-6, 10.0),
    # Friction-aware balance of the wrench estimator
    "wrench_sigma_friction": (0.0, 1000.0), "wrench_friction_velocity": (1e-4, 10.0),
    "wrench_small_mass": (0.0, 1000.0), "wrench_small_threshold": (1e-6, 1e4),
    "wrench_small_hold": (1e-6, 10.0),
    "torque_offset_time": (0.0, 1000.0), "actuator_lag": (0.0, 0.2),
    # Contact-aware stance (controller.gait.contact_*; the config's bounds)
    "contact_aware": (0.0, 1.0), "contact_clearance": (1e-6, 0.2), "contact_timeout": (0.0, 0.3),
    "strike_error": (1e-6, 10.0), "strike_swing_min": (0.0, 0.5), "strike_remaining": (1e-6, 0.5),
    # Velocity integral of the foothold (controller.swing.k_i, i_limit, i_error_max)
    "k_i": (0.0, 5.0), "i_limit": (0.0, 0.2), "i_error_max": (1e-6, 2.0),
    # Other robots: the wrench estimator's switch guard (controller.wrench.switch_guard)
    "switch_guard": (0.0, 0.5),
    # Terrain (controller.terrain.*)
    "terrain_estimate": (0.0, 1.0), "terrain_tau": (1e-3, 5.0), "follow_pitch": (0.0, 1.0),
    "follow_roll": (0.0, 1.0), "contact_speed": (0.0, 1.0), "contact_reach": (1e-6, 0.3),
    # Split switch guard, heavy legs (controller.wrench.heavy_legs)
    "learn_guard": (0.0, 0.5),
    # Legs' joint accelerations in tau_leg (controller.wrench.leg_acceleration, ddq_cutoff_hz)
    "leg_acceleration": (0.0, 1.0), "ddq_cutoff": (0.1, 500.0),
    # Slopes: the identified payload's height in the wrench balance's c_z
    "wrench_payload_height": (-1.0, 1.0),
}
"""Inclusive ranges of ``CTRL_PARAMS`` (strictly positive values get a small positive min)."""

MPC_RANGES: dict[str, Range] = {
    "m_r": (1.0, 2000.0), "inertia": (1e-3, None), "mu": (1e-3, 2.0), "fz_max": (1.0, None),
    "q_theta": _POS, "q_p": _POS, "q_omega": _POS, "q_v": _POS, "r_force": (1e-12, None),
}
"""Inclusive ranges of ``MPC_PARAMS`` (the condensed Hessian needs r_force > 0)."""

PLANT_RANGES: dict[str, Range] = {
    "com_offset": (-0.3, 0.3), "trunk_mass": (1.0, 2000.0), "friction": (1e-3, 3.0),
    "timestep": (1e-5, 5e-3), "seed": (0.0, 2.0 ** 53), "legs_in_com_truth": (0.0, 1.0),
    "torque_input": (0.0, 1.0), "interface_damping": (0.0, 1.0e5),
}
"""Inclusive ranges of :data:`PLANT_PARAMS` (those of ``config.PlantConfig``)."""

DISTURBANCE_RANGES: dict[str, dict[str, Range]] = {
    "payload": {"mass": (0.0, 500.0), "position": (-0.68, 0.68), "load_time": (0.0, 3600.0),
                "unload_time": (None, 3600.0)},
    "pendulum": {"mass": (1e-3, 500.0), "length": (0.2, 3.0), "impact_time": (None, 3600.0),
                 "impact_direction": (0.0, 3.0)},
    "moving_load": {"mass": (1e-3, 500.0), "height": (0.0, 1.0), "dwell": (0.0, 3600.0),
                    "move_time": (1e-3, 3600.0), "n_waypoints": (1.0, float(MAX_WAYPOINTS)),
                    "waypoints": (-0.68, 0.68)},
    "noise": {"position_std": (0.0, 0.05), "force_mean": (-2000.0, 2000.0),
              "force_std": (0.0, 2000.0)},
    "plant_actuators": {"time_constant": (0.0, 0.2), "delay": (0.0, 0.1),
                        "rate_limit": (0.0, 1e5), "coulomb_friction": (0.0, 500.0),
                        "viscous_friction": (0.0, 5000.0)},
    "plant_sensors": {"torque_noise": (0.0, 0.2), "torque_bias": (0.0, 0.2),
                      "gyro_noise_density": (0.0, 0.1), "gyro_bias_walk": (0.0, 0.1),
                      "gyro_bias": (0.0, 0.1), "accel_noise_density": (0.0, 1.0),
                      "accel_bias_walk": (0.0, 1.0), "accel_bias": (0.0, 1.0),
                      "encoder_resolution": (0.0, 0.01), "orientation": (0.0, 1.0),
                      "joint_velocity": (0.0, 1.0)},
}
"""Inclusive ranges of the plant FMU's disturbance and realism blocks (the config's bounds)."""


# --------------------------------------------------------------------------------------------
# The table


@dataclass(frozen=True)
class Variable:
    """One FMI Float64 scalar.

    Attributes:
        name: FMI name (structured convention).
        vr: value reference (also its index in the C value vector).
        causality: one of :data:`CAUSALITIES`.
        start: start value (None for ``time``; outputs are ``calculated``, their start is only
            the C initial value).
        min, max: inclusive range or None.
        unit: unit ("" for none).
        description: meaning, frame and (for arrays) which element.
        block: C name of the block (``SENSORS``), or ``TIME``.
        index: index of the scalar in its block.
    """

    name: str
    vr: int
    causality: str
    start: float | None
    min: float | None
    max: float | None
    unit: str
    description: str
    block: str
    index: int


@dataclass(frozen=True)
class Block:
    """One layout as a block of variables of one causality.

    Attributes:
        layout: the layout; its name prefixes the variable names.
        causality: ``parameter``, ``input`` or ``output``.
        start: start values (layout size; outputs too: the value before the first step).
        ranges: inclusive range per field name.
    """

    layout: Layout
    causality: str
    start: np.ndarray
    ranges: Mapping[str, Range] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.causality not in CAUSALITIES[1:]:
            raise ValueError(f"block {self.layout.name}: bad causality {self.causality!r}")
        start = np.asarray(self.start, dtype=float).ravel()
        if start.size != self.layout.size:
            raise ValueError(f"block {self.layout.name}: {start.size} start values for "
                             f"{self.layout.size} scalars")
        if not np.all(np.isfinite(start)):
            raise ValueError(f"block {self.layout.name}: non-finite start values")
        object.__setattr__(self, "start", start)
        unknown = set(self.ranges) - set(self.layout.names)
        if unknown:
            raise ValueError(f"block {self.layout.name}: ranges for unknown fields {unknown}")

    @property
    def c_name(self) -> str:
        return self.layout.name.upper()


@dataclass(frozen=True)
class VariableTable:
    """The variables of one FMU; value references are assigned in block order after ``time``.

    Attributes:
        identifier: FMI model identifier (the binary's name).
        description: one line.
        blocks: the blocks in value-reference order.
        step_size: default communication step (and fixed internal step), s.
        stop_time: default experiment stop time, s.
    """

    identifier: str
    description: str
    blocks: tuple[Block, ...]
    step_size: float = 1e-3
    stop_time: float = 10.0

    def __post_init__(self) -> None:
        names = [b.layout.name for b in self.blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.identifier}: duplicate block names {names}")

    # -- value references ---------------------------------------------------------------------

    def first_vr(self, block: str) -> int:
        """Value reference of the first scalar of block ``block`` (layout name)."""
        vr = 1
        for b in self.blocks:
            if b.layout.name == block:
                return vr
            vr += b.layout.size
        raise KeyError(f"{self.identifier}: no block {block!r}")

    def block(self, name: str) -> Block:
        for b in self.blocks:
            if b.layout.name == name:
                return b
        raise KeyError(f"{self.identifier}: no block {name!r}")

    def vrs(self, block: str, field_name: str | None = None) -> list[int]:
        """Value references of a block (or of one field of it), in layout order."""
        b = self.block(block)
        first = self.first_vr(block)
        sl = slice(0, b.layout.size) if field_name is None else b.layout.slice(field_name)
        return list(range(first + sl.start, first + sl.stop))

    @property
    def n_variables(self) -> int:
        return 1 + sum(b.layout.size for b in self.blocks)

    def variables(self) -> list[Variable]:
        """Every variable, ``time`` first, in value-reference order."""
        out = [Variable("time", 0, "independent", None, None, None, "s",
                        "simulation time", "TIME", 0)]
        vr = 1
        for b in self.blocks:
            for f in b.layout.fields:
                lo, hi = b.ranges.get(f.name, (None, None))
                labels = LABELS.get(f.name)
                units = UNITS.get((b.layout.name, f.name))
                for i in range(f.size):
                    k = b.layout.slice(f.name).start + i
                    name = (f"{b.layout.name}.{f.name}" if f.size == 1
                            else f"{b.layout.name}.{f.name}[{i}]")
                    desc = f.doc
                    if f.size > 1:
                        label = labels[i] if labels and len(labels) == f.size else f"element {i}"
                        desc = f"{f.doc} ({label})"
                    unit = units[i] if units else f.unit
                    out.append(Variable(name, vr, b.causality, float(b.start[k]), lo, hi, unit,
                                        desc, b.c_name, k))
                    vr += 1
        return out

    def guid(self, digest: str) -> str:
        """Instantiation token (FMI 2 guid) derived from the build hash."""
        return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"scalf_casadi/{self.identifier}/"
                                                        f"{digest}")) + "}"

    # -- modelDescription.xml -------------------------------------------------------------------

    def model_description(self, fmi_version: int, guid: str, generation_tool: str,
                          generation_date: str | None = None) -> str:
        """``modelDescription.xml`` text for FMI ``fmi_version`` (2 or 3) co-simulation."""
        if fmi_version not in (2, 3):
            raise ValueError(f"FMI version {fmi_version!r} is not 2 or 3")
        variables = self.variables()
        units = sorted({v.unit for v in variables if v.unit})
        date = f" generationDateAndTime={quoteattr(generation_date)}" if generation_date else ""
        head = [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<fmiModelDescription fmiVersion="{fmi_version}.0" '
            f'modelName={quoteattr(self.identifier)} '
            + (f'guid="{guid}"' if fmi_version == 2 else f'instantiationToken="{guid}"')
            + f' description={quoteattr(self.description)} '
            f'generationTool={quoteattr(generation_tool)}{date} '
            'variableNamingConvention="structured"'
            + (' numberOfEventIndicators="0"' if fmi_version == 2 else "") + ">",
        ]
        if fmi_version == 2:
            head.append(f'  <CoSimulation modelIdentifier="{self.identifier}" '
                        'canHandleVariableCommunicationStepSize="true" '
                        'canNotUseMemoryManagementFunctions="true" '
                        'canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>')
        else:
            head.append(f'  <CoSimulation modelIdentifier="{self.identifier}" '
                        'canHandleVariableCommunicationStepSize="true" '
                        f'fixedInternalStepSize="{_num(self.step_size)}" '
                        'canGetAndSetFMUState="false" canSerializeFMUState="false" '
                        'hasEventMode="false"/>')
        lines = head
        lines.append("  <UnitDefinitions>")
        lines += [f"    <Unit name={quoteattr(u)}/>" for u in units]
        lines.append("  </UnitDefinitions>")
        lines.append("  <LogCategories>")
        for cat, doc in LOG_CATEGORIES:
            lines.append(f'    <Category name="{cat}" description={quoteattr(doc)}/>')
        lines.append("  </LogCategories>")
        lines.append(f'  <DefaultExperiment startTime="0" stopTime="{_num(self.stop_time)}" '
                     f'stepSize="{_num(self.step_size)}"/>')
        lines.append("  <ModelVariables>")
        for v in variables:
            lines += _variable_xml(v, fmi_version)
        lines.append("  </ModelVariables>")
        outputs = [v for v in variables if v.causality == "output"]
        lines.append("  <ModelStructure>")
        if fmi_version == 2:
            index = {v.vr: k + 1 for k, v in enumerate(variables)}
            lines.append("    <Outputs>")
            # Co-simulation outputs change in doStep only: no direct feedthrough.
            lines += [f'      <Unknown index="{index[v.vr]}" dependencies=""/>' for v in outputs]
            lines.append("    </Outputs>")
            lines.append("    <InitialUnknowns>")
            lines += [f'      <Unknown index="{index[v.vr]}"/>' for v in outputs]
            lines.append("    </InitialUnknowns>")
        else:
            lines += [f'    <Output valueReference="{v.vr}" dependencies=""/>' for v in outputs]
            lines += [f'    <InitialUnknown valueReference="{v.vr}"/>' for v in outputs]
        lines.append("  </ModelStructure>")
        lines.append("</fmiModelDescription>")
        return "\n".join(lines) + "\n"

    # -- config.h ---------------------------------------------------------------------------

    def config_h(self, guid: str, extra: str = "") -> str:
        """The C header of value references, offsets and per-variable tables (see module doc).

        ``extra`` (C text) is appended before the closing ``#endif``: model-specific constants.
        """
        variables = self.variables()
        n = len(variables)
        L = [f"/* config.h of {self.identifier}: generated by scalf_casadi.fmu.variables from",
             " * the FMU's variable table (which also wrote modelDescription.xml). Do not edit. */",
             "#ifndef CONFIG_H", "#define CONFIG_H", "",
             f"#define MODEL_IDENTIFIER {self.identifier}",
             f'#define MODEL_NAME "{self.identifier}"',
             f'#define INSTANTIATION_TOKEN "{guid}"',
             f"#define N_VARIABLES {n}",
             f"#define DEFAULT_STEP_SIZE {_num(self.step_size)}", "",
             "/* value reference 0 */", "#define VR_TIME 0", ""]
        for b in self.blocks:
            first = self.first_vr(b.layout.name)
            L.append(f"/* block {b.layout.name}: {b.causality}, {b.layout.size} scalars, "
                     f"value references {first}..{first + b.layout.size - 1} */")
            L.append(f"#define VR_{b.c_name} {first}")
            L.append(f"#define N_{b.c_name} {b.layout.size}")
            for f in b.layout.fields:
                c = f"{b.c_name}_{f.name.upper()}"
                L.append(f"#define {c} {b.layout.slice(f.name).start}  /* offset; {f.unit or '-'}"
                         f": {_c_comment(f.doc)} */")
                L.append(f"#define N_{c} {f.size}")
            L.append("")
        L += ["enum { CAUSALITY_INDEPENDENT, CAUSALITY_PARAMETER, CAUSALITY_INPUT, "
              "CAUSALITY_OUTPUT };", "",
              "#ifdef CONFIG_TABLES  /* defined by the glue (instance.c) only */",
              "#include <math.h>"]
        caus = {c: i for i, c in enumerate(CAUSALITIES)}
        L.append(f"static const unsigned char VAR_CAUSALITY[{n}] = {{")
        L += _c_rows([str(caus[v.causality]) for v in variables])
        L.append("};")
        L.append(f"static const double VAR_START[{n}] = {{")
        L += _c_rows([_c_num(v.start if v.start is not None else 0.0) for v in variables])
        L.append("};")
        L.append(f"static const double VAR_MIN[{n}] = {{")
        L += _c_rows([_c_num(v.min) if v.min is not None else "-INFINITY" for v in variables])
        L.append("};")
        L.append(f"static const double VAR_MAX[{n}] = {{")
        L += _c_rows([_c_num(v.max) if v.max is not None else "INFINITY" for v in variables])
        L.append("};")
        L.append(f"static const char* const VAR_NAME[{n}] = {{")
        L += _c_rows([f'"{v.name}"' for v in variables], per_line=4)
        L.append("};")
        L.append("#endif  /* CONFIG_TABLES */")
        if extra:
            L += ["", extra.rstrip()]
        L += ["", "#endif  /* CONFIG_H */", ""]
        return "\n".join(L)


LOG_CATEGORIES = (
    ("logStatusError", "errors: bad calls and values (always logged)"),
    ("logStatusWarning", "warnings"),
    ("logEvents", "instantiation, initialisation, step-size changes"),
)


def _num(x: float) -> str:
    return repr(float(x))


def _c_num(x: float) -> str:
    s = repr(float(x))
    return s if any(c in s for c in ".en") else s + ".0"


def _c_comment(s: str) -> str:
    return s.replace("*/", "* /")


def _c_rows(items: Sequence[str], per_line: int = 8) -> list[str]:
    return ["    " + ", ".join(items[i:i + per_line]) + ","
            for i in range(0, len(items), per_line)]


def _variable_xml(v: Variable, fmi_version: int) -> list[str]:
    attrs = f"name={quoteattr(v.name)} valueReference=\"{v.vr}\""
    desc = f" description={quoteattr(v.description)}" if v.description else ""
    if v.causality == "independent":
        kind = 'causality="independent" variability="continuous"'
    elif v.causality == "parameter":
        kind = 'causality="parameter" variability="fixed" initial="exact"'
    elif v.causality == "input":
        kind = 'causality="input" variability="continuous"'
    else:
        kind = 'causality="output" variability="continuous" initial="calculated"'
    typed = []
    if v.causality in ("parameter", "input"):
        typed.append(f'start="{_num(v.start)}"')
    if v.unit:
        typed.append(f"unit={quoteattr(v.unit)}")
    if v.min is not None:
        typed.append(f'min="{_num(v.min)}"')
    if v.max is not None:
        typed.append(f'max="{_num(v.max)}"')
    t = " ".join(typed)
    if fmi_version == 2:
        return [f"    <ScalarVariable {attrs} {kind}{desc}>",
                f"      <Real{' ' + t if t else ''}/>",
                "    </ScalarVariable>"]
    return [f"    <Float64 {attrs} {kind}{desc}{' ' + t if t else ''}/>"]


# --------------------------------------------------------------------------------------------
# The two FMUs


CONTROLLER_IDENTIFIER = "scalf3_controller"
PLANT_IDENTIFIER = "scalf3_plant"


def controller_table(params: np.ndarray, mpc_params: np.ndarray,
                     status_layout: Layout) -> VariableTable:
    """Variables of the controller FMU.

    Args:
        params: start values, layout ``CTRL_PARAMS`` (``controller_params(cfg, robot)``).
        mpc_params: start values, layout ``MPC_PARAMS`` (``params_vector(...)``).
        status_layout: the extra outputs (see ``fmu.build.CONTROLLER_STATUS``).
    """
    from scalf_casadi.control.controller import CTRL_PARAMS, ESTIMATE
    from scalf_casadi.estimation.com import WINDOW_MAX
    from scalf_casadi.model.state import MPC_PARAMS
    from scalf_casadi.signals import COMMAND, SENSORS

    ctrl_ranges = {k: v for k, v in CTRL_RANGES.items() if k in CTRL_PARAMS.names}
    if "window" in ctrl_ranges:
        ctrl_ranges["window"] = (1.0, float(WINDOW_MAX))
    mpc_ranges = {k: v for k, v in MPC_RANGES.items() if k in MPC_PARAMS.names}
    sensors0 = np.zeros(SENSORS.size)
    sensors0[SENSORS.slice("quat").start] = 1.0  # identity attitude
    return VariableTable(
        identifier=CONTROLLER_IDENTIFIER,
        description="Scalf-III convex-MPC trot controller (state estimation, gait, swing, MPC "
                    "with its own QP solver, CoM and payload estimation) as CasADi-generated C",
        blocks=(
            Block(CTRL_PARAMS, "parameter", params, ctrl_ranges),
            Block(MPC_PARAMS, "parameter", mpc_params, mpc_ranges),
            Block(SENSORS, "input", sensors0),
            Block(COMMAND, "input", np.zeros(COMMAND.size)),
            Block(ACTUATORS, "output", np.zeros(ACTUATORS.size)),
            Block(ESTIMATE, "output", np.zeros(ESTIMATE.size)),
            Block(status_layout, "output", np.zeros(status_layout.size)),
        ),
        step_size=float(np.asarray(params)[CTRL_PARAMS.index("dt")]))


PLANT_PARAMETER_BLOCKS = (PLANT_PARAMS, PAYLOAD, PENDULUM, MOVING_LOAD, NOISE, PLANT_ACTUATORS,
                          PLANT_SENSORS)
"""The parameter blocks of the plant FMU, in value-reference order."""


def plant_table(params: Mapping[str, np.ndarray] | np.ndarray) -> VariableTable:
    """Variables of the plant FMU.

    Args:
        params: start values per parameter block name (:data:`PLANT_PARAMETER_BLOCKS`;
            :func:`plant_parameters`), or the :data:`PLANT_PARAMS` vector alone (the other
            blocks then hold the undisturbed, ideal plant). The outputs are ``calculated``: the
            FMU fills them from the home keyframe at initialisation.
    """
    from scalf_casadi.signals import SENSORS, TRUTH_EXTRA

    if not isinstance(params, Mapping):
        params = {**plant_parameters(None), "plant_params": np.asarray(params, dtype=float)}
    ranges = {"plant_params": PLANT_RANGES, **DISTURBANCE_RANGES}
    blocks = [Block(layout, "parameter", params[layout.name], ranges[layout.name])
              for layout in PLANT_PARAMETER_BLOCKS]
    return VariableTable(
        identifier=PLANT_IDENTIFIER,
        description="Scalf-III in MuJoCo (the scenario's compiled model as a resource): joint "
                    "torques and an external trunk wrench in, the sensor frame and ground truth "
                    "out; payload, pendulum, moving load, sensor noise and real actuation and "
                    "sensing as parameters; starts at the home keyframe",
        blocks=(
            *blocks,
            Block(ACTUATORS, "input", np.zeros(ACTUATORS.size)),
            Block(EXTERNAL_WRENCH, "input", np.zeros(EXTERNAL_WRENCH.size)),
            Block(SENSORS, "output", np.zeros(SENSORS.size)),
            Block(TRUTH, "output", np.zeros(TRUTH.size)),
            Block(TRUTH_EXTRA, "output", np.zeros(TRUTH_EXTRA.size)),
            Block(JOINT_STATE, "output", np.zeros(JOINT_STATE.size)),
        ),
        step_size=float(np.asarray(params["plant_params"])[PLANT_PARAMS.index("timestep")]))


def plant_params_vector(plant_cfg, seed: int = 0, legs_in_com_truth: bool = False,
                        torque_input: bool = False, interface_damping: float = 0.0
                        ) -> np.ndarray:
    """Pack :data:`PLANT_PARAMS` from a ``config.PlantConfig`` (``torque_input``: the torques
    come from an actuator FMU and are applied directly; ``interface_damping``: the Jacobi
    remedy's ``b``, N m s/rad, which the torque sensors take out)."""
    return PLANT_PARAMS.pack(dict(com_offset=plant_cfg.com_offset,
                                  trunk_mass=plant_cfg.trunk_mass,
                                  friction=plant_cfg.friction, timestep=plant_cfg.timestep,
                                  seed=float(seed), legs_in_com_truth=float(legs_in_com_truth),
                                  torque_input=float(torque_input),
                                  interface_damping=float(interface_damping)))


def plant_parameters(cfg, torque_input: bool = False) -> dict[str, np.ndarray]:
    """Start values of every plant-FMU parameter block from a ``config.ScenarioConfig`` (None:
    the default scenario), by block name (``torque_input``: ``plant_params.torque_input = 1``,
    the torques of an actuator FMU applied directly).

    Raises:
        ValueError: more pendulum impacts or moving-load waypoints than the FMU has slots for.
    """
    from scalf_casadi.config import ScenarioConfig

    cfg = cfg if cfg is not None else ScenarioConfig()
    pay, pen, ml, noise = cfg.payload, cfg.pendulum, cfg.moving_load, cfg.noise
    a, s = cfg.plant.actuators, cfg.plant.sensors
    if len(pen.impacts) > MAX_IMPACTS:
        raise ValueError(f"pendulum.impacts: the plant FMU carries at most {MAX_IMPACTS}, "
                         f"got {len(pen.impacts)}")
    if len(ml.waypoints) > MAX_WAYPOINTS:
        raise ValueError(f"moving_load.waypoints: the plant FMU carries at most "
                         f"{MAX_WAYPOINTS}, got {len(ml.waypoints)}")
    times = [-1.0] * MAX_IMPACTS
    dirs = [0.0] * MAX_IMPACTS
    for i, imp in enumerate(pen.impacts):
        times[i], dirs[i] = imp.time, float(DIRECTIONS.index(imp.direction))
    w = [0.0] * (2 * MAX_WAYPOINTS)
    for i, (x, y) in enumerate(ml.waypoints):
        w[2 * i], w[2 * i + 1] = x, y
    return {
        "plant_params": plant_params_vector(cfg.plant, cfg.seed,
                                            cfg.robot.variant == "prototype", torque_input),
        "payload": PAYLOAD.pack(dict(mass=pay.mass, position=pay.position,
                                     load_time=pay.load_time, unload_time=pay.unload_time)),
        "pendulum": PENDULUM.pack(dict(mass=pen.mass, length=pen.length, impact_time=times,
                                       impact_direction=dirs)),
        "moving_load": MOVING_LOAD.pack(dict(
            mass=ml.mass, height=ml.height, dwell=ml.dwell, move_time=ml.move_time,
            n_waypoints=float(len(ml.waypoints)), waypoints=w)),
        "noise": NOISE.pack(dict(position_std=noise.position_std, force_mean=noise.force_mean,
                                 force_std=noise.force_std)),
        "plant_actuators": PLANT_ACTUATORS.pack({f.name: getattr(a, f.name)
                                                 for f in PLANT_ACTUATORS.fields}),
        "plant_sensors": PLANT_SENSORS.pack({f.name: float(getattr(s, f.name))
                                             for f in PLANT_SENSORS.fields}),
    }


def plant_parameter_values(cfg, torque_input: bool = False) -> dict[str, float]:
    """Every plant-FMU parameter of the scenario ``cfg`` as {FMI variable name: value} (the
    ``ParameterSet`` of ``scalf ssp``, the start values a master sets; ``torque_input``: behind
    an actuator FMU)."""
    table = plant_table(plant_parameters(cfg, torque_input))
    return {v.name: float(v.start) for v in table.variables() if v.causality == "parameter"}


ACTUATOR_PARAMS_BLOCK = "actuator_params"
"""Name of the actuator FMU's parameter block (the model's parameter layout, renamed)."""


def actuator_table(identifier: str, description: str, params: Layout, param_start: np.ndarray,
                   step_size: float, param_ranges: Mapping[str, Range] | None = None
                   ) -> VariableTable:
    """Variables of an actuator FMU: the model's parameters (block ``actuator_params``, none if
    its layout is empty), the Jacobi remedy's :data:`ACTUATOR_COUPLING` (off),
    :data:`ACTUATOR_INPUT` in, :data:`ACTUATOR_OUTPUT` out.

    Args:
        identifier: model identifier.
        description: one line.
        params: the model's parameter layout (its fields become ``actuator_params.<field>``).
        param_start: start values (layout ``params``).
        step_size: the model's fixed step, s.
        param_ranges: inclusive ranges per field of ``params``.
    """
    blocks = []
    if params.size:
        blocks.append(Block(Layout(ACTUATOR_PARAMS_BLOCK, params.fields), "parameter",
                            param_start, param_ranges or {}))
    blocks += [Block(ACTUATOR_COUPLING, "parameter", np.zeros(ACTUATOR_COUPLING.size),
                     ACTUATOR_COUPLING_RANGES),
               Block(ACTUATOR_INPUT, "input", np.zeros(ACTUATOR_INPUT.size)),
               Block(ACTUATOR_OUTPUT, "output", np.zeros(ACTUATOR_OUTPUT.size))]
    return VariableTable(identifier=identifier, description=description, blocks=tuple(blocks),
                         step_size=float(step_size))
