"""A load driven over the trunk through waypoints (the onboard manipulator of Sec. V-D, Fig. 9).

The manipulator is modelled as what it does to the trunk: a point-like load (``moving_load.mass``,
inertia of a uniform 0.2 m cube) on a planar stage, i.e. a body under the trunk with two slide
joints along x and y of B, its CoM ``moving_load.height`` above the trunk's top face. Two stiff
position servos (internal forces between trunk and load, so momentum is conserved) drive it::

    F = k_p (x_ref + (k_v / k_p) v_ref - x) - k_v v,    k_p = 2e5 N/m, k_v = 2 sqrt(k_p m)

(critically damped, 10 Hz with 50 kg; the velocity feed-forward removes the lag of a constant
velocity; a 1 m/s^2 trunk acceleration leaves a static error of m a / k_p = 0.25 mm). The reference
rests ``dwell`` s at each waypoint (the first from t = 0), then moves to the next one in
``move_time`` s along a minimum-jerk profile ``s(u) = 10 u^3 - 15 u^4 + 6 u^5``, and stays at the
last one. The stage's dynamics are not in the controller (as in the paper).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from scalf_casadi.config import MovingLoadConfig

BODY = "moving_load"
JOINTS = ("moving_load_x", "moving_load_y")
KP = 2e5
"""Stage servo stiffness, N/m."""
CUBE_SIDE_M = 0.2
"""Edge of the uniform cube whose inertia the load gets, m."""


def add_moving_load(spec: mujoco.MjSpec, cfg: MovingLoadConfig, z_top: float) -> None:
    """Add the stage body, its two slide joints and their servos to ``spec``.

    Args:
        spec: the scene being assembled.
        cfg: moving-load section (enabled).
        z_top: height of the trunk's top face above the trunk centre, B, m.
    """
    body = spec.body("trunk").add_body(name=BODY, pos=[0.0, 0.0, z_top + cfg.height])
    body.explicitinertial = True
    body.mass = cfg.mass
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.inertia = [cfg.mass * CUBE_SIDE_M ** 2 / 6.0] * 3
    kv = 2.0 * math.sqrt(KP * cfg.mass)
    for name, axis in zip(JOINTS, ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])):
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, damping=0.0,
                       armature=0.0, frictionloss=0.0, limited=mujoco.mjtLimited.mjLIMITED_FALSE)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=KP, kv=kv)
    h = CUBE_SIDE_M / 2
    body.add_geom(name=BODY, type=mujoco.mjtGeom.mjGEOM_BOX, size=[h, h, h], contype=0,
                  conaffinity=0, density=0.0, group=2, rgba=[0.2, 0.3, 0.8, 0.8])


def min_jerk(u: float) -> tuple[float, float]:
    """Minimum-jerk profile s(u) and ds/du for u in [0, 1] (clipped outside)."""
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    return u ** 3 * (10 - 15 * u + 6 * u * u), 30 * u * u * (1 - u) ** 2


def reference(cfg: MovingLoadConfig, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Stage reference at time ``t``: position (2,) in B, m, and velocity (2,), m/s."""
    w = np.asarray(cfg.waypoints, dtype=float)
    period = cfg.dwell + cfg.move_time
    k = int(t // period) if t > 0 else 0
    if k >= len(w) - 1:
        return w[-1].copy(), np.zeros(2)
    u = (t - k * period - cfg.dwell) / cfg.move_time
    s, ds = min_jerk(u)
    d = w[k + 1] - w[k]
    return w[k] + s * d, (ds / cfg.move_time) * d


class MovingLoad:
    """Run-time drive of the stage.

    Args:
        cfg: moving-load section (enabled).
        model: the compiled model holding the stage.
    """

    def __init__(self, cfg: MovingLoadConfig, model: mujoco.MjModel) -> None:
        self.cfg = cfg
        self.body = model.body(BODY).id
        self.mass = float(model.body_mass[self.body])
        self.p0_B = model.body_pos[self.body].copy()
        joints = [model.joint(n).id for n in JOINTS]
        self.qadr = np.array([model.jnt_qposadr[j] for j in joints])
        self.vadr = np.array([model.jnt_dofadr[j] for j in joints])
        self.act = np.array([model.actuator(n).id for n in JOINTS])
        self._ff = model.actuator_biasprm[self.act, 2] / model.actuator_biasprm[self.act, 1]

    def com_B(self, data: mujoco.MjData) -> np.ndarray:
        """Load CoM (3,) in B relative to the trunk centre, m (from the stage joints)."""
        p = self.p0_B.copy()
        p[:2] += data.qpos[self.qadr]
        return p

    def update(self, data: mujoco.MjData) -> None:
        """Set the servo targets for ``data.time`` (before each physics step)."""
        x, v = reference(self.cfg, float(data.time))
        data.ctrl[self.act] = x + self._ff * v  # kv / kp: biasprm = [0, -kp, -kv]

    def reset(self, data: mujoco.MjData) -> None:
        """Put the load at rest on its first waypoint."""
        data.qpos[self.qadr] = self.cfg.waypoints[0]
        data.qvel[self.vadr] = 0.0
        self.update(data)
