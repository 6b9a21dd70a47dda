"""Robot description read with Pinocchio: Scalf-III's MJCF, or the URDF of another quadruped.

:func:`load_robot` builds the Pinocchio model of ``models/scalf3/scalf3.xml`` (the default) and
reads from it, by name, everything the controller needs: trunk mass and inertia (Table 1: 300 kg,
1.36 x 0.57 m), leg masses (Table 1: 1 kg), the constant offsets of each leg chain (Table 1: links
0.045, 0.451 and 0.405 m), the joint axes and ranges, and the foot-sphere radius. Nothing here is
hard-coded. With a :class:`RobotSpec` (``models/<name>/robot.toml``, :func:`load_robot_spec`) it
reads a quadruped of example-robot-data from its URDF instead: the spec maps the URDF's link and
joint names to ``conventions`` and gives the few values a URDF lacks, each with its source.

URDF legs may carry fixed rotations between their joints (HyQ's joints all turn about their
own z). They are folded into trunk-parallel frames: with ``C_j`` the rotation of joint ``j``'s
frame at ``q = 0`` relative to B, ``C_j Rz(q) = R(C_j z, q) C_j``, so the chain below holds with
axis ``a_j = C_j z_j`` and offsets rotated by ``C_j`` (exact; the MJCF of Scalf-III has
``C_j = I``).

Each leg is the chain (B = trunk frame, conventions.py)::

    p_foot_B = p_hip_B + R(a_hip, q_hip) (d_hip_thigh + R(a_thigh, q_thigh) (d_thigh_calf
               + R(a_calf, q_calf) d_calf_foot))

with ``R(a, q)`` the rotation by ``q`` about the unit axis ``a`` (expressed in the joint frame,
which is parallel to its parent link's frame: the model is checked to have no fixed rotations in
the legs). ``p_foot_B`` is the centre of the foot sphere (site ``<leg>_foot``).

The numeric helpers (:meth:`RobotDescription.foot_positions_B`,
:meth:`RobotDescription.foot_jacobians_B`) evaluate the legs with Pinocchio with the trunk at the
identity pose (a fixed-base view: W = B); the CasADi expressions of the same chain are in
:mod:`scalf_casadi.kinematics.leg` and are tested against these.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from scalf_casadi import conventions
from scalf_casadi.config.paths import MODEL_DIR

if TYPE_CHECKING:
    from scalf_casadi.config.scenario import ScenarioConfig

DEFAULT_MJCF = MODEL_DIR / "scalf3" / "scalf3.xml"
"""The Scalf-III robot MJCF (no floor; ``scene.xml`` includes it)."""

_ROOT_JOINT = "root"
_TRUNK_BODY = "trunk"
_ATOL_STRUCTURE = 1e-12


def _readonly(a, dtype=float) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


ROBOTS_DIR_NAME = "cmeel.prefix/share/example-robot-data/robots"
"""The robots folder inside the example-robot-data distribution (it ships data only)."""


def example_robot_data_dir() -> Path:
    """The example-robot-data robots folder (``import example_robot_data`` fails: data only)."""
    import importlib.metadata

    return Path(str(importlib.metadata.distribution("example-robot-data").locate_file(
        ROBOTS_DIR_NAME)))


def _value(table: dict, key: str, path: Path):
    """``table[key]`` written as ``{value = ..., source = "..."}`` (a source is required)."""
    entry = table.get(key)
    if not isinstance(entry, dict) or "value" not in entry or not entry.get("source"):
        raise ValueError(f"{path}: [values] {key} must be {{value = ..., source = \"...\"}}")
    return entry["value"]


@dataclass(frozen=True)
class RobotSpec:
    """What ``models/<name>/robot.toml`` says of a URDF quadruped (see that file's comments).

    Attributes:
        name: the robot's name (``robot.name``), the folder under ``models/``.
        urdf: absolute path of the URDF (in example-robot-data).
        trunk_link: the URDF link of the trunk (the frame B).
        leg_prefix: URDF prefix of each leg, ``conventions.LEGS`` order.
        joint_patterns: three joint-name patterns with ``{leg}`` (hip ab/ad, thigh, calf).
        foot_pattern: the foot link's name pattern with ``{leg}`` (a sphere centred on it).
        locked_joints: URDF joints locked at 0 (an arm carried as a rigid load).
        torque_limits: (3,) hip, thigh, calf torque limit, N m (None: the URDF's effort).
        armature: (3,) reflected rotor inertia of hip, thigh, calf, kg m^2.
        damping: (3,) joint damping of hip, thigh, calf in the MuJoCo model, N m s/rad.
        trunk_box: (3,) full size of the trunk collision box, B axes, m (None: the largest
            collision box of the URDF's links fixed to the trunk).
        foot_radius: radius of the foot spheres, m (None: the URDF's foot collision sphere).
        actuation: ``[actuation] kind``: ``"hydraulic"`` or ``"electric"`` (which realistic
            preset, :func:`scalf_casadi.config.realism_preset`).
        realistic: ``[realistic]``: the ``plant.actuators`` / ``plant.sensors`` values of
            ``plant.realism = "realistic"`` (data sheets), by key.
        realistic_controller: ``[realistic_controller]``: controller settings of
            ``plant.realism = "realistic"`` for this robot beyond Scalf-III's scaled ones, by
            dotted key under ``controller`` (e.g. ``"friction.swing"``), each with the case it
            was chosen on.
        values: every ``[values]`` entry's value by key (what no URDF says).
        sources: the source of every ``[values]`` entry and (as ``realistic.<key>`` /
            ``realistic_controller.<key>``) of every ``[realistic]`` /
            ``[realistic_controller]`` entry.
    """

    name: str
    urdf: Path
    trunk_link: str
    leg_prefix: tuple[str, ...]
    joint_patterns: tuple[str, ...]
    foot_pattern: str
    locked_joints: tuple[str, ...]
    torque_limits: tuple[float, ...] | None
    armature: tuple[float, ...]
    damping: tuple[float, ...]
    trunk_box: tuple[float, ...] | None
    foot_radius: float | None
    actuation: str
    realistic: dict = field(compare=False, hash=False)
    realistic_controller: dict = field(compare=False, hash=False)
    values: dict = field(compare=False, hash=False)
    sources: dict = field(compare=False, hash=False)

    def joint_name(self, leg: int, joint: int) -> str:
        """URDF name of joint ``joint`` (0 hip, 1 thigh, 2 calf) of leg ``leg``."""
        return self.joint_patterns[joint].format(leg=self.leg_prefix[leg])

    def foot_link(self, leg: int) -> str:
        """URDF name of the foot link of leg ``leg``."""
        return self.foot_pattern.format(leg=self.leg_prefix[leg])


ACTUATION_KINDS = ("hydraulic", "electric")
"""``[actuation] kind`` of a ``robot.toml``: which realistic preset the robot's actuators get."""


def robot_names() -> tuple[str, ...]:
    """Robots with a ``models/<name>/robot.toml`` (besides ``scalf3``, which has its MJCF)."""
    return tuple(sorted(p.parent.name for p in MODEL_DIR.glob("*/robot.toml")))


@functools.lru_cache(maxsize=16)
def load_robot_spec(name: str) -> RobotSpec:
    """Read ``models/<name>/robot.toml``.

    Raises:
        ValueError: no such robot, or an entry is missing or has no source.
    """
    import tomllib

    path = MODEL_DIR / name / "robot.toml"
    if not path.is_file():
        raise ValueError(f"robot {name!r}: no {path} (robots: {', '.join(robot_names())})")
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    names, values = data["names"], data["values"]
    kind = data.get("actuation", {}).get("kind")
    realistic = data.get("realistic", {})
    realistic_controller = data.get("realistic_controller", {})
    if kind not in ACTUATION_KINDS:
        raise ValueError(f"{path}: [actuation] kind must be one of {ACTUATION_KINDS}")
    limits = values.get("torque_limits")
    return RobotSpec(
        name=name,
        urdf=example_robot_data_dir() / data["urdf"],
        trunk_link=names["trunk"],
        leg_prefix=tuple(names["legs"][leg] for leg in conventions.LEGS),
        joint_patterns=tuple(names["joints"]),
        foot_pattern=names["foot"],
        locked_joints=tuple(names.get("locked", ())),
        torque_limits=None if limits is None else tuple(_value(values, "torque_limits", path)),
        armature=tuple(_value(values, "armature", path)),
        damping=tuple(_value(values, "damping", path)),
        trunk_box=(tuple(_value(values, "trunk_box", path)) if "trunk_box" in values
                   else None),
        foot_radius=(float(_value(values, "foot_radius", path)) if "foot_radius" in values
                     else None),
        actuation=kind,
        realistic={k: _value(realistic, k, path) for k in realistic},
        realistic_controller={k: _value(realistic_controller, k, path)
                              for k in realistic_controller},
        values={k: _value(values, k, path) for k in values},
        sources={**{k: values[k]["source"] for k in values},
                 **{f"realistic.{k}": realistic[k]["source"] for k in realistic},
                 **{f"realistic_controller.{k}": realistic_controller[k]["source"]
                    for k in realistic_controller}},
    )


@dataclass(frozen=True, eq=False)
class RobotDescription:
    """Numbers of the robot read from the MJCF, legs in ``conventions.LEGS`` order.

    Equality and hash use the numeric fields (not the Pinocchio model), so two loads of the same
    file compare equal. All arrays are read-only.

    Attributes:
        mjcf_path: the MJCF file the description was read from.
        model: the Pinocchio model (floating base, free joint ``root``), not compared.
        trunk_mass: trunk mass m_r, kg.
        trunk_com_B: (3,) trunk centre of mass in B as written in the MJCF, m.
        trunk_inertia: (3, 3) trunk inertia about its CoM, B axes, kg m^2.
        trunk_inertia_diag: (3,) diagonal of ``trunk_inertia``, kg m^2.
        leg_masses: (4,) mass of each leg (hip, thigh and calf links), kg.
        total_mass: trunk plus legs, kg.
        foot_radius: radius of the foot collision sphere, m.
        torque_limits: (12,) actuator torque limit of each joint (MJCF ``ctrlrange``), N m.
        hip_positions_B: (4, 3) position of each leg's first (hip ab/adduction) joint in B, m.
        hip_to_thigh: (4, 3) thigh joint in the hip-joint frame, m (Table 1's 0.045 m link).
        thigh_to_calf: (4, 3) calf (knee) joint in the thigh-joint frame, m (0.451 m link).
        calf_to_foot: (4, 3) foot-sphere centre in the calf-joint frame, m (0.405 m link).
        joint_axes: (4, 3, 3) unit axis ``[leg, joint, xyz]`` of each joint in its own frame.
        joint_lower: (4, 3) lower joint limits, rad.
        joint_upper: (4, 3) upper joint limits, rad.
        q_index: (4, 3) index of each leg joint in Pinocchio's configuration vector.
        v_index: (4, 3) index of each leg joint in Pinocchio's velocity vector.
        link_masses: (4, 3) mass of each leg's hip, thigh and calf body, kg.
        link_coms: (4, 3, 3) ``[leg, link, xyz]`` CoM of each link in its joint frame, m.
        link_inertias: (4, 3, 3, 3) ``[leg, link]`` inertia of each link about its CoM, joint
            frame axes, kg m^2 (the leg dynamics of :mod:`scalf_casadi.kinematics.leg_dynamics`).
        armature: (4, 3) reflected actuator inertia of each leg joint (MJCF ``armature``), kg m^2.
    """

    mjcf_path: Path
    model: pin.Model = field(repr=False)
    trunk_mass: float
    trunk_com_B: np.ndarray
    trunk_inertia: np.ndarray
    trunk_inertia_diag: np.ndarray
    leg_masses: np.ndarray
    total_mass: float
    foot_radius: float
    torque_limits: np.ndarray
    hip_positions_B: np.ndarray
    hip_to_thigh: np.ndarray
    thigh_to_calf: np.ndarray
    calf_to_foot: np.ndarray
    joint_axes: np.ndarray
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    q_index: np.ndarray
    v_index: np.ndarray
    link_masses: np.ndarray
    link_coms: np.ndarray
    link_inertias: np.ndarray
    armature: np.ndarray
    _data: pin.Data = field(repr=False)
    _foot_frames: tuple[int, ...] = field(repr=False)

    # ----------------------------------------------------------------------------------------
    # equality and hash over the numbers only

    def _key(self) -> tuple:
        out = []
        for f in dataclasses.fields(self):
            if f.name in ("model", "_data", "mjcf_path"):
                continue
            v = getattr(self, f.name)
            out.append(v.tobytes() if isinstance(v, np.ndarray) else v)
        return tuple(out)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RobotDescription):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    # ----------------------------------------------------------------------------------------

    @property
    def foot_frame_ids(self) -> tuple[int, ...]:
        """Pinocchio frame of each foot-sphere centre, ``conventions.LEGS`` order."""
        return self._foot_frames

    @property
    def leg_mass(self) -> float:
        """Mean mass of one leg, kg (Table 1, simulation column: 1 kg)."""
        return float(np.mean(self.leg_masses))

    @staticmethod
    def leg_index(leg: int | str) -> int:
        """Index 0..3 of a leg given as an index or a name of ``conventions.LEGS``."""
        if isinstance(leg, str):
            return conventions.LEGS.index(leg)
        if not 0 <= int(leg) < conventions.N_LEGS:
            raise IndexError(f"leg index {leg} is not in 0..{conventions.N_LEGS - 1}")
        return int(leg)

    def _q_full(self, q12) -> np.ndarray:
        """Pinocchio configuration with the trunk at the identity pose and the given legs."""
        q12 = np.asarray(q12, dtype=float).reshape(conventions.N_JOINTS)
        q = pin.neutral(self.model)
        q[self.q_index.reshape(-1)] = q12
        return q

    def foot_positions_B(self, q12) -> np.ndarray:
        """Foot-sphere centres in B (Pinocchio, trunk at identity).

        Args:
            q12: (12,) joint angles, ``conventions.JOINT_NAMES`` order, rad.

        Returns:
            (4, 3) foot positions ``p_foot_B`` per leg, m.
        """
        pin.framesForwardKinematics(self.model, self._data, self._q_full(q12))
        return np.array([self._data.oMf[f].translation for f in self._foot_frames])

    def composite_inertia_B(self, q12) -> np.ndarray:
        """Inertia of the whole robot (trunk and legs) about its common CoM, B axes
        (Pinocchio's composite rigid-body inertia, trunk at identity).

        Args:
            q12: (12,) joint angles, ``conventions.JOINT_NAMES`` order, rad.

        Returns:
            (3, 3) inertia, kg m^2.
        """
        pin.ccrba(self.model, self._data, self._q_full(q12), np.zeros(self.model.nv))
        return np.array(self._data.Ig.inertia)

    def foot_jacobians_B(self, q12) -> np.ndarray:
        """Leg Jacobians d p_foot_B / d q_leg (Pinocchio, trunk at identity).

        Args:
            q12: (12,) joint angles, ``conventions.JOINT_NAMES`` order, rad.

        Returns:
            (4, 3, 3) array ``J[leg]`` with rows x, y, z of the foot velocity in B (m/s) and
            columns the leg's hip, thigh and calf joint rates (rad/s).
        """
        q = self._q_full(q12)
        pin.computeJointJacobians(self.model, self._data, q)
        pin.updateFramePlacements(self.model, self._data)
        out = np.empty((conventions.N_LEGS, 3, 3))
        for k, f in enumerate(self._foot_frames):
            J = pin.getFrameJacobian(self.model, self._data, f, pin.LOCAL_WORLD_ALIGNED)
            out[k] = J[:3, self.v_index[k]]
        return out

    def leg_ik(self, leg: int | str, p_foot_B) -> np.ndarray:
        """Analytic inverse kinematics of one leg (numpy).

        Valid for the Scalf-III topology, checked here: hip axis +-x, thigh and calf axes +-y.
        There are up to four solutions: two for the hip (foot below or above the hip axis in the
        plane rotated by the hip joint) times two knee branches. The knee branch is the one whose
        angle lies in (or, if neither does, is nearest to the middle of) the calf joint range; the
        hip branch is "foot below" unless only the "foot above" solution is within all joint
        limits.

        Args:
            leg: leg index or name (``conventions.LEGS``).
            p_foot_B: (3,) foot-sphere centre in B, m.

        Returns:
            (3,) joint angles ``[q_hip, q_thigh, q_calf]``, rad, in (-pi, pi].

        Raises:
            ValueError: the point is out of reach of the leg.
            NotImplementedError: the leg is not of the hip-x / thigh-y / calf-y kind.
        """
        k = self.leg_index(leg)
        below = self._leg_ik_branch(k, p_foot_B, below=True)
        if self._within_limits(k, below):
            return below
        above = self._leg_ik_branch(k, p_foot_B, below=False)
        return above if self._within_limits(k, above) else below

    def _within_limits(self, k: int, q3: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q3 >= self.joint_lower[k] - tol)
                    and np.all(q3 <= self.joint_upper[k] + tol))

    def _leg_ik_branch(self, k: int, p_foot_B, below: bool) -> np.ndarray:
        """One hip branch of :meth:`leg_ik` (see there)."""
        ax = self.joint_axes[k]
        s0, s1, s2 = ax[0, 0], ax[1, 1], ax[2, 1]
        if not (abs(abs(s0) - 1) < 1e-9 and abs(abs(s1) - 1) < 1e-9 and abs(abs(s2) - 1) < 1e-9):
            raise NotImplementedError(f"leg_ik needs hip axis +-x, thigh/calf axes +-y; got {ax}")
        d0, d1, d2 = self.hip_to_thigh[k], self.thigh_to_calf[k], self.calf_to_foot[k]
        p = np.asarray(p_foot_B, dtype=float).reshape(3) - self.hip_positions_B[k]

        # 1) Hip ab/adduction: in the hip-rotated frame the lateral (y) coordinate of the foot is
        #    the constant w (rotations about y keep y); z' < 0 is the "foot below" branch.
        w = d0[1] + d1[1] + d2[1]
        r = np.hypot(p[1], p[2])
        if r < abs(w):
            raise ValueError(f"leg {conventions.LEGS[k]}: foot {p_foot_B} is closer to the hip "
                             f"axis ({r:.4f} m) than the lateral offset {abs(w):.4f} m")
        phi = np.arctan2(p[2], p[1])
        alpha = np.arccos(np.clip(w / r, -1.0, 1.0))
        th0 = phi + alpha if below else phi - alpha
        c, s = np.cos(th0), np.sin(th0)
        ph = np.array([p[0], c * p[1] + s * p[2], -s * p[1] + c * p[2]])  # Rx(th0)^T p

        # 2) Planar 2R about y. With c = x + i z, a rotation by t about +y is c -> c exp(-i t).
        v = complex(ph[0] - d0[0], ph[2] - d0[2])
        l1, l2 = complex(d1[0], d1[2]), complex(d2[0], d2[2])
        a1, a2 = abs(l1), abs(l2)
        cos_t = (abs(v) ** 2 - a1 ** 2 - a2 ** 2) / (2 * a1 * a2)
        if abs(cos_t) > 1 + 1e-12:
            raise ValueError(f"leg {conventions.LEGS[k]}: foot {p_foot_B} is out of reach "
                             f"(distance {abs(v):.4f} m, links {a1:.4f} + {a2:.4f} m)")
        beta = np.arccos(np.clip(cos_t, -1.0, 1.0))
        lo, hi = self.joint_lower[k, 2], self.joint_upper[k, 2]
        candidates = []
        for sign in (1.0, -1.0):
            th2 = np.angle(l2) - np.angle(l1) - sign * beta
            q2 = _wrap(th2 / s2)
            inside = lo - 1e-9 <= q2 <= hi + 1e-9
            candidates.append((not inside, abs(q2 - 0.5 * (lo + hi)), th2, q2))
        _, _, th2, q2 = min(candidates)
        u = l1 + l2 * np.exp(-1j * th2)
        th1 = np.angle(u) - np.angle(v)
        return np.array([_wrap(th0 / s0), _wrap(th1 / s1), q2])

    def home_foot_positions_B(self, height: float) -> np.ndarray:
        """Foot-sphere centres of the home stance, B, for a level trunk on flat ground.

        Each foot is directly under its thigh joint (taken at zero ab/adduction; laterally
        offset by the thigh's and calf's own lateral offsets), with the sphere touching the ground: ``z = -(height - foot_radius)``.

        Args:
            height: trunk-centre height above the ground, m.

        Returns:
            (4, 3) foot positions, m.
        """
        out = self.hip_positions_B + self.hip_to_thigh
        out = out.copy()
        # laterally where the leg's own offsets put the foot at zero ab/adduction (ANYmal's
        # and Solo's thigh and calf links step outwards; Scalf-III's do not)
        out[:, 1] += self.thigh_to_calf[:, 1] + self.calf_to_foot[:, 1]
        out[:, 2] = -(height - self.foot_radius)
        return out

    def home_joint_angles(self, height: float) -> np.ndarray:
        """Joint angles of the home stance (see :meth:`home_foot_positions_B`), by IK.

        Args:
            height: trunk-centre height above the ground, m (0.70 m in ``scene.xml``).

        Returns:
            (12,) joint angles, ``conventions.JOINT_NAMES`` order, rad.
        """
        p = self.home_foot_positions_B(height)
        return np.concatenate([self.leg_ik(k, p[k]) for k in range(conventions.N_LEGS)])


def _wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return float(-((-a + np.pi) % (2 * np.pi) - np.pi)) + 0.0  # + 0.0: no -0.0


def _joint_id(model: pin.Model, name: str) -> int:
    if not model.existJointName(name):
        raise ValueError(f"the MJCF has no joint {name!r} (joints: {list(model.names)})")
    return model.getJointId(name)


def _frame_id(model: pin.Model, name: str, kind) -> int:
    for i, f in enumerate(model.frames):
        if f.name == name and f.type == kind:
            return i
    raise ValueError(f"the MJCF has no {kind} frame {name!r}")


def _foot_radius(model: pin.Model, mjcf_path: Path, foot_frames: list[int]) -> float:
    """Radius of the foot collision spheres (geoms named like the foot sites), all equal."""
    geom = pin.buildGeomFromMJCF(model, str(mjcf_path), pin.GeometryType.COLLISION)
    radii = []
    for name, fid in zip(conventions.FOOT_NAMES, foot_frames):
        obj = [o for o in geom.geometryObjects if o.name == name]
        if len(obj) != 1 or not hasattr(obj[0].geometry, "radius"):
            raise ValueError(f"the MJCF needs one collision sphere named {name!r}")
        o = obj[0]
        site = model.frames[fid]
        if o.parentJoint != site.parentJoint or not np.allclose(
                o.placement.translation, site.placement.translation, atol=_ATOL_STRUCTURE):
            raise ValueError(f"foot sphere {name!r} is not centred on the site {name!r}")
        radii.append(float(o.geometry.radius))
    if max(radii) - min(radii) > _ATOL_STRUCTURE:
        raise ValueError(f"foot spheres have different radii {radii}")
    return radii[0]


def _torque_limits(mjcf_path: Path) -> np.ndarray:
    """Symmetric torque limit (12,) of the motor driving each joint, from the MJCF ``ctrlrange``
    of the motor or of its default class (Pinocchio's parser does not read actuators)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(mjcf_path).getroot()
    class_range = {}
    for d in root.iter("default"):
        motor = d.find("motor")
        if d.get("class") and motor is not None and motor.get("ctrlrange"):
            class_range[d.get("class")] = motor.get("ctrlrange")
    by_joint = {}
    for motor in root.iter("motor"):
        if motor.get("joint") is None:
            continue
        text = motor.get("ctrlrange") or class_range.get(motor.get("class", ""))
        if text is None:
            raise ValueError(f"{mjcf_path}: motor {motor.get('name')} has no ctrlrange")
        lo, hi = (float(v) for v in text.split())
        by_joint[motor.get("joint")] = min(-lo, hi)
    missing = [j for j in conventions.JOINT_NAMES if j not in by_joint]
    if missing:
        raise ValueError(f"{mjcf_path}: no motor drives {missing}")
    return np.array([by_joint[j] for j in conventions.JOINT_NAMES])


def load_robot(mjcf_path: str | Path | None = None,
               spec: RobotSpec | None = None) -> RobotDescription:
    """Build the Pinocchio model of the robot and read its description.

    Args:
        mjcf_path: MJCF file of the robot (no floor needed); default ``models/scalf3/scalf3.xml``.
        spec: a URDF quadruped instead (``models/<name>/robot.toml``); ``mjcf_path`` is then
            ignored.

    Returns:
        The :class:`RobotDescription`.

    Raises:
        ValueError: a joint, body or site named in ``conventions`` (or the spec) is missing.
        NotImplementedError: a leg has a non-revolute joint or joints beyond three.
    """
    if spec is not None:
        return _load_urdf(spec)
    path = Path(mjcf_path) if mjcf_path is not None else DEFAULT_MJCF
    model = pin.buildModelFromMJCF(str(path))
    root = _joint_id(model, _ROOT_JOINT)
    trunk_frame = model.frames[_frame_id(model, _TRUNK_BODY, pin.FrameType.BODY)]
    if trunk_frame.parentJoint != root:
        raise ValueError("the trunk body must carry the free joint 'root'")
    L, n = conventions.N_LEGS, len(conventions.JOINTS_PER_LEG)
    jids = [[_joint_id(model, name) for name in conventions.JOINT_NAMES[n * k:n * (k + 1)]]
            for k in range(L)]
    foot_frames = [_frame_id(model, n, pin.FrameType.OP_FRAME) for n in conventions.FOOT_NAMES]
    return _describe(model, path, root, jids, foot_frames,
                     foot_radius=lambda: _foot_radius(model, path, foot_frames),
                     torque_limits=_torque_limits(path), armature=None)


def _load_urdf(spec: RobotSpec) -> RobotDescription:
    """:func:`load_robot` of a URDF quadruped (free-flyer ``root_joint``, arm joints locked)."""
    full = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
    if spec.locked_joints:
        locked = [_joint_id(full, j) for j in spec.locked_joints]
        model = pin.buildReducedModel(full, locked, pin.neutral(full))
    else:
        model = full
    root = _joint_id(model, "root_joint")
    trunk = _frame_id(model, spec.trunk_link, pin.FrameType.BODY)
    if model.frames[trunk].parentJoint != root or not np.allclose(
            model.frames[trunk].placement.homogeneous, np.eye(4), atol=_ATOL_STRUCTURE):
        raise ValueError(f"{spec.urdf}: the trunk link {spec.trunk_link!r} must be the root "
                         "joint's frame")
    L = conventions.N_LEGS
    jids = [[_joint_id(model, spec.joint_name(k, j)) for j in range(3)] for k in range(L)]
    foot_frames = [_foot_centre_frame(model, spec, k) for k in range(L)]
    if spec.torque_limits is not None:
        limits = np.tile(np.asarray(spec.torque_limits, dtype=float), L)
    else:
        limits = np.array([model.effortLimit[model.idx_vs[j]] for row in jids for j in row])
    armature = np.tile(np.asarray(spec.armature, dtype=float), (L, 1))
    return _describe(model, spec.urdf, root, jids, foot_frames,
                     foot_radius=lambda: (spec.foot_radius if spec.foot_radius is not None
                                          else _urdf_foot_sphere(spec)[0]), torque_limits=limits,
                     armature=armature)


def _urdf_foot_sphere(spec: RobotSpec) -> tuple[float, np.ndarray]:
    """Radius of the URDF's foot collision spheres (all equal) and their centre in the foot
    link's frame, m (ANYmal's sit 2.3 cm above the foot link; a URDF foot of mesh only needs
    ``foot_radius`` in robot.toml, its centre is then the link's origin)."""
    import xml.etree.ElementTree as ET

    links = {l.get("name"): l for l in ET.parse(spec.urdf).getroot().iter("link")}
    radii, centres = [], []
    for k in range(conventions.N_LEGS):
        name = spec.foot_link(k)
        spheres = [c for c in links[name].findall("collision")
                   if c.find("geometry/sphere") is not None]
        if not spheres and spec.foot_radius is not None:
            return spec.foot_radius, np.zeros(3)
        if len(spheres) != 1:
            raise ValueError(f"{spec.urdf}: link {name} needs one collision sphere")
        origin = spheres[0].find("origin")
        xyz = [float(v) for v in (origin.get("xyz", "0 0 0").split() if origin is not None
                                  else [0, 0, 0])]
        radii.append(float(spheres[0].find("geometry/sphere").get("radius")))
        centres.append(xyz)
    if max(radii) - min(radii) > _ATOL_STRUCTURE or np.ptp(centres, axis=0).max() > 1e-12:
        raise ValueError(f"{spec.urdf}: foot spheres differ: radii {radii}, centres {centres}")
    return radii[0], np.array(centres[0])


def _foot_centre_frame(model: pin.Model, spec: RobotSpec, leg: int) -> int:
    """The frame at the centre of leg ``leg``'s foot sphere: the foot link's own frame, or an
    operational frame ``<foot link>_centre`` added to ``model`` where the sphere is offset."""
    link = _frame_id(model, spec.foot_link(leg), pin.FrameType.BODY)
    offset = _urdf_foot_sphere(spec)[1]
    if not np.any(offset):
        return link
    f = model.frames[link]
    placement = f.placement * pin.SE3(np.eye(3), offset)
    return model.addFrame(pin.Frame(f"{f.name}_centre", f.parentJoint, link, placement,
                                    pin.FrameType.OP_FRAME))


def _describe(model: pin.Model, path: Path, root: int, jids: list[list[int]],
              foot_frames: list[int], foot_radius, torque_limits: np.ndarray,
              armature: np.ndarray | None) -> RobotDescription:
    """The :class:`RobotDescription` of a loaded model (legs ``jids`` in ``conventions`` order),
    fixed rotations folded into trunk-parallel frames (module docstring)."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    trunk = model.inertias[root]
    L = conventions.N_LEGS
    hip = np.zeros((L, 3))
    offsets = np.zeros((3, L, 3))  # hip->thigh, thigh->calf, calf->foot
    axes = np.zeros((L, 3, 3))
    leg_masses = np.zeros(L)
    link_coms = np.zeros((L, 3, 3))
    link_inertias = np.zeros((L, 3, 3, 3))
    for k in range(L):
        leg = conventions.LEGS[k]
        chain = list(jids[k])
        parents = [root] + chain[:2]
        C = np.eye(3)  # rotation of the current joint frame (at q = 0) relative to B
        for j, (jid, parent) in enumerate(zip(chain, parents)):
            name = model.names[jid]
            if model.parents[jid] != parent:
                raise ValueError(f"joint {name} is not a child of {model.names[parent]}")
            if model.nqs[jid] != 1 or model.nvs[jid] != 1:
                raise NotImplementedError(f"joint {name} is not a 1-DoF joint")
            S = np.array(data.joints[jid].S).reshape(6)  # [linear; angular]
            if np.linalg.norm(S[:3]) > _ATOL_STRUCTURE or abs(np.linalg.norm(S[3:]) - 1) > 1e-12:
                raise NotImplementedError(f"joint {name} is not a revolute joint")
            t, C_next = _placement_folded(model.jointPlacements[jid], C)
            if j == 0:
                hip[k] = t
            else:
                offsets[j - 1, k] = t
            C = C_next
            axes[k, j] = _rotate(C, S[3:])
            inertia = model.inertias[jid]
            link_coms[k, j] = _rotate(C, np.array(inertia.lever))
            link_inertias[k, j] = _rotate_inertia(C, np.array(inertia.inertia))
        foot = model.frames[foot_frames[k]]
        if foot.parentJoint != chain[2]:
            raise ValueError(f"the foot of leg {leg} is not on its calf")
        offsets[2, k], _ = _placement_folded(foot.placement, C)
        # mass of every joint subtree of the leg (its links and anything fixed to them)
        leg_joints = [i for i in range(1, model.njoints) if _is_in_subtree(model, i, chain[0])]
        if set(leg_joints) != set(chain):
            raise NotImplementedError(f"leg {leg} has joints beyond hip, thigh and calf")
        leg_masses[k] = sum(model.inertias[i].mass for i in chain)

    qi = [[model.idx_qs[j] for j in row] for row in jids]
    vi = [[model.idx_vs[j] for j in row] for row in jids]
    lower = np.array(model.lowerPositionLimit)[qi]
    upper = np.array(model.upperPositionLimit)[qi]
    inertia = np.array(trunk.inertia)
    total = sum(model.inertias[i].mass for i in range(1, model.njoints))
    if armature is None:
        armature = np.array(model.armature)[vi]
    return RobotDescription(
        mjcf_path=path.resolve(),
        model=model,
        trunk_mass=float(trunk.mass),
        trunk_com_B=_readonly(trunk.lever),
        trunk_inertia=_readonly(inertia),
        trunk_inertia_diag=_readonly(np.diag(inertia)),
        leg_masses=_readonly(leg_masses),
        total_mass=float(total),
        foot_radius=foot_radius(),
        torque_limits=_readonly(torque_limits),
        hip_positions_B=_readonly(hip),
        hip_to_thigh=_readonly(offsets[0]),
        thigh_to_calf=_readonly(offsets[1]),
        calf_to_foot=_readonly(offsets[2]),
        joint_axes=_readonly(axes),
        joint_lower=_readonly(lower),
        joint_upper=_readonly(upper),
        q_index=_readonly(qi, dtype=int),
        v_index=_readonly(vi, dtype=int),
        link_masses=_readonly([[model.inertias[j].mass for j in row] for row in jids]),
        link_coms=_readonly(link_coms),
        link_inertias=_readonly(link_inertias),
        armature=_readonly(armature),
        _data=data,
        _foot_frames=tuple(foot_frames),
    )


def _is_identity(C: np.ndarray) -> bool:
    return bool(np.array_equal(C, np.eye(3)))


def _rotate(C: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``C v`` (exactly ``v`` when C is the identity: Scalf-III's numbers stay bit for bit)."""
    return np.array(v, dtype=float) if _is_identity(C) else C @ v


def _rotate_inertia(C: np.ndarray, I: np.ndarray) -> np.ndarray:
    return np.array(I, dtype=float) if _is_identity(C) else C @ I @ C.T


def _placement_folded(placement: pin.SE3, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation of a fixed placement in trunk-parallel axes, and the frame rotation after it.

    Args:
        placement: the placement relative to the parent joint frame.
        C: (3, 3) rotation of the parent joint frame at q = 0 relative to B.
    Returns:
        ``(C t, C R)``; exactly ``(t, C)`` when both rotations are the identity.
    """
    t = np.array(placement.translation)
    R = np.array(placement.rotation)
    if np.allclose(R, np.eye(3), atol=_ATOL_STRUCTURE):
        return _rotate(C, t), C
    return _rotate(C, t), C @ R


def robot_mjcf_of_scene(scene: str | Path) -> Path:
    """The robot MJCF a scene includes (its one ``<include file=...>``), absolute.

    Args:
        scene: scene MJCF, relative to ``models/`` (``plant.scene``) or absolute.

    Raises:
        ValueError: the scene includes no file or more than one.
    """
    import xml.etree.ElementTree as ET

    path = Path(scene) if Path(scene).is_absolute() else MODEL_DIR / scene
    files = [e.get("file") for e in ET.parse(path).getroot().iter("include")]
    if len(files) != 1 or not files[0]:
        raise ValueError(f"{path}: expected one <include file=...> of the robot, got {files}")
    return (path.parent / files[0]).resolve()


@functools.lru_cache(maxsize=8)
def _load_robot_cached(path: Path) -> RobotDescription:
    return load_robot(path)


def robot_description(cfg: ScenarioConfig) -> RobotDescription:
    """The robot description the controller of a scenario uses. Scalf-III (``robot.name =
    "scalf3"``): the robot MJCF that the plant's scene (``plant.scene``, set by the
    ``robot.variant`` preset) includes, so plant and controller read the same file. Another
    robot: its URDF through ``models/<name>/robot.toml`` (the plant's MJCF is generated from the
    same URDF, :mod:`scalf_casadi.plant.urdf_model`). Cached per file."""
    if cfg.robot.name != "scalf3":
        return _load_spec_robot_cached(cfg.robot.name)
    return _load_robot_cached(robot_mjcf_of_scene(cfg.plant.scene))


@functools.lru_cache(maxsize=8)
def _load_spec_robot_cached(name: str) -> RobotDescription:
    return load_robot(spec=load_robot_spec(name))


def _is_in_subtree(model: pin.Model, joint: int, root: int) -> bool:
    while joint != 0:
        if joint == root:
            return True
        joint = model.parents[joint]
    return False


# ------------------------------------------------------------------------------------------------
# What a URDF quadruped's numbers give: masses, trunk box, standing height, gait timing

def _scalf3_height_and_gait() -> tuple[float, float]:
    """Scalf-III's nominal height (m) and trot frequency (Hz): the defaults of
    ``controller.height`` and ``controller.gait.frequency_hz`` (0.70 m, 1.5 Hz)."""
    from scalf_casadi.config.scenario import ScenarioConfig

    c = ScenarioConfig().controller
    return float(c.height), float(c.gait.frequency_hz)


SCALF3_NATURAL_SPEED = 1.0
"""Scalf-III's natural trot speed, m/s (its ``trot-forward`` 0.5 m/s is the half)."""
CABIN_SHARE = (0.75, 0.70)
"""Where the cabin (payload place) sits: this share of the trunk box's half length and half
width, as Scalf-III's cabin."""


def sagittal_leg_length(robot: RobotDescription) -> float:
    """Thigh plus calf length in the leg's sagittal (x-z) plane, the mean over the legs, m:
    the leg's full extension below the thigh joint."""
    return float(np.mean(np.hypot(robot.thigh_to_calf[:, 0], robot.thigh_to_calf[:, 2])
                         + np.hypot(robot.calf_to_foot[:, 0], robot.calf_to_foot[:, 2])))


def thigh_joint_depth(robot: RobotDescription) -> float:
    """How far the thigh joints sit below the trunk frame's origin at zero angles, mean, m."""
    return float(-np.mean(robot.hip_positions_B[:, 2] + robot.hip_to_thigh[:, 2])) + 0.0  # no -0


@functools.lru_cache(maxsize=1)
def extension_share() -> float:
    """Share of its leg's full extension at which Scalf-III stands at 0.70 m (0.783): read
    from ``models/scalf3/scalf3.xml``, so every robot stands as bent as Scalf-III."""
    r = load_robot()
    return (_scalf3_height_and_gait()[0] - r.foot_radius - thigh_joint_depth(r)) / sagittal_leg_length(r)


def standing_height(robot: RobotDescription) -> float:
    """Nominal trunk height from the legs' geometry, m: the thigh joints' depth, plus
    :func:`extension_share` of the thigh and calf, plus the foot radius (Scalf-III: 0.70 m)."""
    return (thigh_joint_depth(robot) + extension_share() * sagittal_leg_length(robot)
            + robot.foot_radius)


def _urdf_trunk_box(spec: RobotSpec, model: pin.Model) -> tuple[float, float, float]:
    """The largest collision box of the URDF links fixed to the trunk (full size, m)."""
    import xml.etree.ElementTree as ET

    root = model.getJointId("root_joint")
    rigid = {f.name for f in model.frames
             if f.type == pin.FrameType.BODY and f.parentJoint == root}
    boxes = []
    for link in ET.parse(spec.urdf).getroot().iter("link"):
        if link.get("name") not in rigid:
            continue
        for c in link.findall("collision"):
            box = c.find("geometry/box")
            origin = c.find("origin")
            if box is not None and (origin is None or not origin.get("rpy", "0 0 0").strip(
                    "0 .")):
                boxes.append(tuple(float(v) for v in box.get("size").split()))
    if not boxes:
        raise ValueError(f"{spec.urdf}: no collision box on the trunk; give trunk_box in "
                         f"models/{spec.name}/robot.toml")
    return max(boxes, key=lambda b: b[0] * b[1] * b[2])


@functools.lru_cache(maxsize=16)
def urdf_values(name: str) -> dict[str, tuple]:
    """What robot ``name``'s URDF gives, each as ``(value, source)``: ``trunk_mass``,
    ``leg_mass``, ``total_mass`` (kg), ``trunk_box`` (m, unless robot.toml gives it),
    ``height`` (:func:`standing_height`), ``gait_frequency`` and ``natural_speed`` (Scalf-III's
    1.5 Hz and 1.0 m/s at equal Froude number, ``f ~ sqrt(g / h)``, ``v ~ sqrt(g h)``) and
    ``cabin`` (:data:`CABIN_SHARE` of the box)."""
    spec = load_robot_spec(name)
    robot = load_robot(spec=spec)
    height = standing_height(robot)
    h3, f3 = _scalf3_height_and_gait()
    if spec.trunk_box is not None:
        box = tuple(float(x) for x in spec.trunk_box)
        box_source = spec.sources["trunk_box"]
    else:
        box = _urdf_trunk_box(spec, robot.model)
        box_source = "URDF: the largest collision box of the links fixed to the trunk"
    return {
        "trunk_mass": (robot.trunk_mass, "URDF: the trunk with every link fixed to it"),
        "leg_mass": (robot.leg_mass, "URDF: hip + thigh + calf (+ rotor and foot) links, mean"),
        "total_mass": (robot.total_mass, "URDF: every link"),
        "trunk_box": (list(box), box_source),
        "height": (height, (f"URDF legs: thigh-joint depth {thigh_joint_depth(robot):.4f} m + "
                            f"{extension_share():.4f} x leg {sagittal_leg_length(robot):.4f} m "
                            f"+ foot radius {robot.foot_radius:.4f} m (Scalf-III's bend)")),
        "gait_frequency": (f3 * float(np.sqrt(h3 / height)),
                           "Froude: 1.5 Hz x sqrt(0.70 m / height)"),
        "natural_speed": (SCALF3_NATURAL_SPEED * float(np.sqrt(height / h3)),
                          "Froude: 1.0 m/s x sqrt(height / 0.70 m)"),
        "cabin": ([CABIN_SHARE[0] * box[0] / 2, CABIN_SHARE[1] * box[1] / 2],
                  "Scalf-III's place: 75 % of the box's half length, 70 % of its half width"),
    }
