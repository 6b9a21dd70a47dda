"""Pendulum-bob impacts on the trunk (Sec. V-A: a 50 kg bob on a 0.7 m string, from horizontal).

One bob per configured impact, added to the scene only when impacts are configured. Each bob is a
0.1 m sphere (the size of a 50 kg steel ball is 0.115 m) with point-like inertia (1e-3 kg m^2,
against m L^2 = 24.5 kg m^2 about the pivot), hanging from a massless rigid rod (a hinge at
distance L = ``pendulum.length``) from a mocap pivot. Until its release the pivot is parked 1 km
away (bob at rest, collisions off).

At ``impact.time`` the pivot is placed relative to the trunk as it is then: in the trunk's heading
frame H (yaw only), at the trunk centre's height plus L, on the ``direction`` side, such that at
the bottom of its swing the bob centre is at the trunk's side face plus the bob radius minus
2 cm (so the bob touches the side 1.6 deg before the bottom, at 99.96 % of the bottom speed). The
pivot is shifted by the trunk's horizontal velocity times the fall time, so a walking robot is
met where it will be. The bob is released at rest with the rod horizontal and strikes at
``sqrt(2 g L)`` (3.71 m/s for 0.7 m) after the fall time from horizontal,
``sqrt(L / g) K(1 / sqrt 2) = 0.495 s`` for 0.7 m. ``REMOVE_AFTER_S`` = 0.3 s after its first
contact with the trunk (or 1.5 s after release if it never touches) the bob is parked again, so
it cannot keep pushing. Contacts bob/trunk use ``solref = 0.01 1`` (10 ms, critically damped).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from scalf_casadi.config import PendulumConfig

BOB_RADIUS_M = 0.1
OVERLAP_M = 0.02
"""The bob's bottom position lies this far inside the side face, m."""
REMOVE_AFTER_S = 0.3
"""Time from the first contact until the bob is removed, s."""
MISS_AFTER_S = 1.5
"""A bob that has not touched the trunk this long after its release is removed, s."""
PARK_M = 1000.0
K_HALF = 1.8540746773013719
"""Complete elliptic integral K(k = 1/sqrt 2): fall time from horizontal = K sqrt(L / g)."""
_FROM_YAW = {"left": 0.0, "right": math.pi, "front": -math.pi / 2, "back": math.pi / 2}
"""Yaw (in H) turning the pivot frame's +y axis to the side the bob comes from."""


def _names(i: int) -> tuple[str, str, str]:
    return f"pendulum{i}_pivot", f"pendulum{i}_bob", f"pendulum{i}_joint"


def _park(i: int) -> list[float]:
    return [PARK_M, 10.0 * i, 10.0]


def add_pendulums(spec: mujoco.MjSpec, cfg: PendulumConfig) -> None:
    """Add one mocap pivot, hinge and bob per impact to ``spec`` (only if impacts exist)."""
    for i, _ in enumerate(cfg.impacts):
        pivot_name, bob_name, joint_name = _names(i)
        pivot = spec.worldbody.add_body(name=pivot_name, mocap=True, pos=_park(i))
        bob = pivot.add_body(name=bob_name)
        bob.add_joint(name=joint_name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1.0, 0.0, 0.0],
                      damping=0.0, armature=0.0, frictionloss=0.0)
        bob.explicitinertial = True
        bob.mass = cfg.mass
        bob.ipos = [0.0, 0.0, -cfg.length]
        bob.iquat = [1.0, 0.0, 0.0, 0.0]
        bob.inertia = [1e-3] * 3
        bob.add_geom(name=bob_name, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                     size=[BOB_RADIUS_M, 0, 0], pos=[0, 0, -cfg.length], density=0.0,
                     contype=1, conaffinity=1, solref=[0.01, 1.0], rgba=[0.6, 0.6, 0.6, 1])
        bob.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.005, 0, 0],
                     fromto=[0, 0, 0, 0, 0, -cfg.length], density=0.0, contype=0,
                     conaffinity=0, group=2)


@dataclass
class ImpactRecord:
    """What happened to one bob (times in s, speed in m/s; NaN until it happens)."""

    direction: str
    release_time: float = math.nan
    hit_time: float = math.nan
    hit_speed: float = math.nan
    removed_time: float = math.nan


class Pendulum:
    """Run-time release, hit detection and removal of the bobs.

    Args:
        cfg: pendulum section (at least one impact).
        model: the compiled model holding the bobs.
        trunk: body id of the trunk.
    """

    def __init__(self, cfg: PendulumConfig, model: mujoco.MjModel, trunk: int) -> None:
        self.cfg = cfg
        self.model = model
        self.trunk = trunk
        self.trunk_geom = model.geom("trunk").id
        half = model.geom_size[self.trunk_geom]
        self._half_extent = {"left": half[1], "right": half[1], "front": half[0],
                             "back": half[0]}
        self.mocap, self.geom, self.qadr, self.vadr = [], [], [], []
        for i, _ in enumerate(cfg.impacts):
            pivot, bob, joint = _names(i)
            self.mocap.append(int(model.body_mocapid[model.body(pivot).id]))
            self.geom.append(model.geom(bob).id)
            self.qadr.append(int(model.jnt_qposadr[model.joint(joint).id]))
            self.vadr.append(int(model.jnt_dofadr[model.joint(joint).id]))
        g = -float(model.opt.gravity[2])
        self.fall_time = K_HALF * math.sqrt(cfg.length / g)
        self.records: list[ImpactRecord] = []

    def _set_collisions(self, i: int, on: bool) -> None:
        # The broad phase also filters on body_contype / body_conaffinity (the OR over the
        # body's geoms, recomputed by mj_setConst, e.g. when a payload loads while the bob is
        # parked): switch both.
        m, g = self.model, self.geom[i]
        m.geom_contype[g] = m.geom_conaffinity[g] = int(on)
        b = m.geom_bodyid[g]
        m.body_contype[b] = m.body_conaffinity[b] = int(on)

    def _park(self, data: mujoco.MjData, i: int) -> None:
        self._set_collisions(i, False)
        data.mocap_pos[self.mocap[i]] = _park(i)
        data.mocap_quat[self.mocap[i]] = [1.0, 0.0, 0.0, 0.0]
        data.qpos[self.qadr[i]] = 0.0
        data.qvel[self.vadr[i]] = 0.0

    def _release(self, data: mujoco.MjData, i: int) -> None:
        direction = self.cfg.impacts[i].direction
        w, x, y, z = data.xquat[self.trunk]
        heading = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        yaw = heading + _FROM_YAW[direction]
        out = np.array([-math.sin(yaw), math.cos(yaw), 0.0])  # pivot frame +y, in W
        p = data.xpos[self.trunk].copy()
        v6 = np.zeros(6)  # [angular, linear] of the trunk frame, W axes
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY, self.trunk, v6, 0)
        v = np.array([v6[3], v6[4], 0.0])
        offset = self._half_extent[direction] + BOB_RADIUS_M - OVERLAP_M
        pivot = p + self.fall_time * v + offset * out + [0.0, 0.0, self.cfg.length]
        data.mocap_pos[self.mocap[i]] = pivot
        data.mocap_quat[self.mocap[i]] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        data.qpos[self.qadr[i]] = math.pi / 2  # rod horizontal, bob on the +y (outer) side
        data.qvel[self.vadr[i]] = 0.0
        self._set_collisions(i, True)
        self.records[i].release_time = float(data.time)

    def _touches(self, data: mujoco.MjData, i: int) -> bool:
        n = data.ncon
        if n == 0:
            return False
        pairs = data.contact.geom[:n]
        g = self.geom[i]
        return bool(np.any(((pairs[:, 0] == g) & (pairs[:, 1] == self.trunk_geom))
                           | ((pairs[:, 1] == g) & (pairs[:, 0] == self.trunk_geom))))

    def update(self, data: mujoco.MjData) -> None:
        """Release, watch and remove the bobs at ``data.time`` (before each physics step)."""
        t = float(data.time)
        for i, impact in enumerate(self.cfg.impacts):
            rec = self.records[i]
            if math.isnan(rec.release_time):
                if t >= impact.time:
                    self._release(data, i)
                continue
            if not math.isnan(rec.removed_time):
                continue
            speed = abs(float(data.qvel[self.vadr[i]])) * self.cfg.length
            if math.isnan(rec.hit_time) and self._touches(data, i):
                # data.contact is from the forward pass of the last step, i.e. at the state of
                # the previous update: its speed is the speed at the onset of contact
                rec.hit_time = t
                rec.hit_speed = self._speed[i]
            self._speed[i] = speed
            done = (t >= rec.hit_time + REMOVE_AFTER_S if not math.isnan(rec.hit_time)
                    else t >= rec.release_time + MISS_AFTER_S)
            if done:
                self._park(data, i)
                rec.removed_time = t

    def reset(self, data: mujoco.MjData) -> None:
        """Park every bob and forget what happened."""
        self.records = [ImpactRecord(direction=imp.direction) for imp in self.cfg.impacts]
        self._speed = [0.0] * len(self.cfg.impacts)
        for i in range(len(self.cfg.impacts)):
            self._park(data, i)
        self.update(data)
