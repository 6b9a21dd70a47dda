"""Inclined ground: the scene's terrain from ``terrain.*`` and its ground truth.

Geometry (``config.TerrainConfig``): the uphill direction of the fall line is
u = [cos h, sin h, 0] (h = ``heading_deg``, W), s = u . [x, y] the horizontal distance along it,
theta = ``slope_deg``:

* ``flat``: z = 0 (the scene is compiled unchanged).
* ``slope``: z = s tan(theta); the scene's floor plane is turned about the horizontal axis
  perpendicular to u (it stays an infinite plane through the world origin: no edges).
* ``ramp``: z = 0 for s < s0 = ``ramp_start_m``; z = (s - s0) tan(theta) for s0 <= s <= s1 =
  s0 + ``ramp_length_m``; z = (s1 - s0) tan(theta) beyond. The floor plane stays; two static
  boxes are added: ``terrain_ramp`` (its top face is the inclined part, exactly from kink to kink;
  its ends lie below the ground surface) and ``terrain_top`` (the upper flat part; its face at
  s1 is vertical below the kink, so hidden under the ramp's surface). At each kink the surfaces
  meet along one line: a foot sphere there touches the edge and the neighbouring face, both
  with their own normals, and no step or gap exists.

The terrain frame T of a unit normal n (W) is R_WT = Ry(beta) Rx(alpha) (``conventions``' roll
-pitch-yaw order with yaw 0), alpha = atan2(-n_y, sqrt(n_x^2 + n_z^2)), beta = atan2(n_x, n_z):
the absolute roll and pitch of eq. 1's G(alpha, beta) (``estimation/terrain.py`` uses the same
formulas on its estimate). Uphill along +x by theta gives beta = -theta (nose up), uphill along
+y gives alpha = +theta.

The robot starts at the world origin: the ``home`` keyframe is rotated by R_WT of the terrain
there and its trunk placed at the home height along the normal (feet on the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from scalf_casadi.config import TerrainConfig

TERRAIN_GEOMS = ("terrain_ramp", "terrain_top")
"""Names of the geoms a ramp adds (static, in the world body)."""
BOX_WIDTH_M = 20.0
"""Width of the ramp's boxes across the fall line, m."""
BOX_DEPTH_M = 0.5
"""Thickness of the inclined box, m (its bottom lies below the floor)."""
TOP_LENGTH_M = 20.0
"""Length of the upper flat box along the fall line, m."""
NOSLIP_ITERATIONS = 10
"""MuJoCo ``opt.noslip_iterations`` of an inclined scene (see :func:`add_terrain`)."""
HIP_FOOTPRINT_M = (0.6, 0.265)
"""Half length and half width of the hip rectangle (models/scalf3: hips at x = +-0.6, the
thighs at y = +-0.265), m: where the truth plane under the robot is sampled."""


def tilt_rotation(normal: np.ndarray) -> np.ndarray:
    """R_WT (3, 3) = Ry(beta) Rx(alpha) of a unit normal n (W): T's z axis is n, T has no yaw."""
    a, b = terrain_angles(normal)
    ca_, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    rx = np.array([[1, 0, 0], [0, ca_, -sa], [0, sa, ca_]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    return ry @ rx


def terrain_angles(normal: np.ndarray) -> tuple[float, float]:
    """(alpha, beta) of eq. 1, rad, of a unit normal n (W) (see the module doc)."""
    n = np.asarray(normal, dtype=float)
    return (math.atan2(-n[1], math.hypot(n[0], n[2])), math.atan2(n[0], n[2]))


def rot_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (3,) of R = Rz Ry Rx, rad (batched: (..., 3, 3) -> (..., 3))."""
    R = np.asarray(R)
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def rpy_to_rot(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), batched (..., 3) -> (..., 3, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


@dataclass(frozen=True)
class TerrainGeometry:
    """The ground of a ``TerrainConfig`` as functions of the horizontal position (numpy)."""

    cfg: TerrainConfig

    @property
    def flat(self) -> bool:
        return self.cfg.kind == "flat" or self.cfg.slope_deg == 0.0

    @property
    def uphill(self) -> np.ndarray:
        """u (2,): horizontal unit vector of the fall line's uphill direction, W."""
        h = math.radians(self.cfg.heading_deg)
        return np.array([math.cos(h), math.sin(h)])

    @property
    def tan(self) -> float:
        return math.tan(math.radians(self.cfg.slope_deg)) if self.cfg.kind != "flat" else 0.0

    def _s(self, xy: np.ndarray) -> np.ndarray:
        return np.asarray(xy, dtype=float)[..., 0:2] @ self.uphill

    def height(self, xy: np.ndarray) -> np.ndarray:
        """Ground height z (...,) under horizontal positions ``xy`` (..., 2), m, W."""
        s, c = self._s(xy), self.cfg
        if c.kind == "slope":
            return s * self.tan
        if c.kind == "ramp":
            return np.clip(s - c.ramp_start_m, 0.0, c.ramp_length_m) * self.tan
        return np.zeros_like(s)

    def grade(self, xy: np.ndarray) -> np.ndarray:
        """dz/ds (...,) of the piece under ``xy`` (the lower piece at a kink)."""
        s, c = self._s(xy), self.cfg
        if c.kind == "slope":
            return np.full_like(s, self.tan)
        if c.kind == "ramp":
            on = (s > c.ramp_start_m) & (s <= c.ramp_start_m + c.ramp_length_m)
            return np.where(on, self.tan, 0.0)
        return np.zeros_like(s)

    def normal(self, xy: np.ndarray) -> np.ndarray:
        """Unit ground normal (..., 3) of the piece under ``xy``, W."""
        g = self.grade(xy)[..., None]
        u = self.uphill
        n = np.concatenate([-g * u, np.ones_like(g)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def height_above(self, p: np.ndarray) -> np.ndarray:
        """Distance (...,) of points p (..., 3) from the ground piece under them, along its
        normal, m (the trunk-centre height of a tilted robot)."""
        p = np.asarray(p, dtype=float)
        ground = np.concatenate([p[..., 0:2], self.height(p)[..., None]], axis=-1)
        return np.sum((p - ground) * self.normal(p), axis=-1)

    def plane_under(self, p_W: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Normal (..., 3) of the least-squares plane through the ground under the four hips.

        The truth the controller's estimate (a plane through its stance feet) is judged
        against: on a slope it is the slope's normal; on a ramp it blends the two pieces while
        the robot crosses a kink, as any plane through four feet does.

        Args:
            p_W: (..., 3) trunk-centre positions, W, m. yaw: (...,) trunk yaw, rad.
        """
        p_W, yaw = np.asarray(p_W, dtype=float), np.asarray(yaw, dtype=float)
        lx, ly = HIP_FOOTPRINT_M
        corners = np.array([[lx, ly], [lx, -ly], [-lx, ly], [-lx, -ly]])
        c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
        xs = p_W[..., None, 0] + c * corners[:, 0] - s * corners[:, 1]
        ys = p_W[..., None, 1] + s * corners[:, 0] + c * corners[:, 1]
        return self.plane_through(np.stack([xs, ys], axis=-1))

    def on_one_piece(self, p_W: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Whether (...,) the four hips stand over one piece of the ground (no kink between
        them; always on a slope)."""
        p_W, yaw = np.asarray(p_W, dtype=float), np.asarray(yaw, dtype=float)
        lx, ly = HIP_FOOTPRINT_M
        corners = np.array([[lx, ly], [lx, -ly], [-lx, ly], [-lx, -ly]])
        c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
        xs = p_W[..., None, 0] + c * corners[:, 0] - s * corners[:, 1]
        ys = p_W[..., None, 1] + s * corners[:, 0] + c * corners[:, 1]
        g = self.grade(np.stack([xs, ys], axis=-1))
        return np.all(g == g[..., 0:1], axis=-1)

    def plane_through(self, xy: np.ndarray) -> np.ndarray:
        """Normal (..., 3) of the least-squares plane through the ground under the horizontal
        points ``xy`` (..., K, 2) (K >= 3, not on one line), W."""
        xy = np.asarray(xy, dtype=float)
        xs, ys = xy[..., 0], xy[..., 1]
        zs = self.height(xy)
        dx, dy = xs - xs.mean(-1, keepdims=True), ys - ys.mean(-1, keepdims=True)
        dz = zs - zs.mean(-1, keepdims=True)
        sxx, sxy, syy = (dx * dx).sum(-1), (dx * dy).sum(-1), (dy * dy).sum(-1)
        sxz, syz = (dx * dz).sum(-1), (dy * dz).sum(-1)
        det = sxx * syy - sxy * sxy
        gx, gy = (syy * sxz - sxy * syz) / det, (sxx * syz - sxy * sxz) / det
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _quat_of(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def add_terrain(spec: mujoco.MjSpec, cfg: TerrainConfig) -> None:
    """Edit a scene spec for ``cfg`` (see the module doc); ``flat`` leaves it alone.

    The floor geom is named ``floor``; the ``home`` keyframe's free joint (qpos[0:7]) is moved
    onto the ground at the origin, the rest of the keyframe (joint angles) kept.
    """
    geo = TerrainGeometry(cfg)
    if geo.flat:
        return
    theta = math.radians(cfg.slope_deg)
    u = np.array([*geo.uphill, 0.0])
    lateral = np.array([-u[1], u[0], 0.0])
    floor = spec.geom("floor")
    if cfg.kind == "slope":
        R = tilt_rotation(geo.normal(np.zeros(2)))
        floor.quat = _quat_of(R)
    else:
        s0, length = cfg.ramp_start_m, cfg.ramp_length_m
        rise = length * math.tan(theta)
        along = math.cos(theta) * u + math.sin(theta) * np.array([0, 0, 1.0])
        n_box = np.cross(along, lateral)
        R_box = np.column_stack([along, lateral, n_box])
        half_len = 0.5 * length / math.cos(theta)
        top_mid = (s0 + 0.5 * length) * u + np.array([0, 0, 0.5 * rise])
        world = spec.worldbody
        for name, size, pos, R in (
                ("terrain_ramp", [half_len, 0.5 * BOX_WIDTH_M, 0.5 * BOX_DEPTH_M],
                 top_mid - 0.5 * BOX_DEPTH_M * n_box, R_box),
                ("terrain_top", [0.5 * TOP_LENGTH_M, 0.5 * BOX_WIDTH_M,
                                 0.5 * (abs(rise) + BOX_DEPTH_M)],
                 (s0 + length + 0.5 * TOP_LENGTH_M) * u
                 + np.array([0, 0, rise - 0.5 * (abs(rise) + BOX_DEPTH_M)]),
                 np.column_stack([u, lateral, [0, 0, 1.0]]))):
            g = world.add_geom()
            g.name = name
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = size
            g.pos = pos
            g.quat = _quat_of(R)
            g.friction = floor.friction
            g.material = floor.material
    # MuJoCo's soft friction lets a loaded foot creep under a sustained tangential force (the
    # support along a slope: measured 0.04 m/s at 25-50 % of the cone, standing on 15 deg); the
    # no-slip post-solver removes that creep. Flat scenes keep the scene's solver as it is.
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    _place_home(spec, geo)


def _place_home(spec: mujoco.MjSpec, geo: TerrainGeometry) -> None:
    """Put the ``home`` keyframe's trunk on the ground at the origin, parallel to it."""
    n = geo.normal(np.zeros(2))
    R = tilt_rotation(n)
    for key in spec.keys:
        if key.name != "home" or not len(key.qpos):
            continue
        qpos = list(key.qpos)
        height = float(qpos[2])   # the flat scene's trunk height above the floor
        p = np.array([0.0, 0.0, float(geo.height(np.zeros(2)))]) + height * n
        qpos[0:3] = p.tolist()
        qpos[3:7] = _quat_of(R).tolist()
        key.qpos = qpos


def contact_stats(model: mujoco.MjModel, data: mujoco.MjData, foot_geoms: np.ndarray,
                  friction: float, min_force: float = 1.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per foot (truth, for the terrain experiments): normal force (4,) N, friction-cone use
    |F_t| / (mu F_n) (4,) and the tangential speed of the foot sphere's material point at the
    contact (4,) m/s (slip; rolling is not slip), both 0 for a foot whose contact carries less
    than ``min_force`` N (in the air, or touching down)."""
    fn, use, slip = np.zeros(4), np.zeros(4), np.zeros(4)
    wrench = np.zeros(6)
    vel = np.zeros(6)
    legs = {int(g): i for i, g in enumerate(foot_geoms)}
    for k in range(data.ncon):
        c = data.contact[k]
        leg = legs.get(int(c.geom[0]), legs.get(int(c.geom[1])))
        if leg is None:
            continue
        mujoco.mj_contactForce(model, data, k, wrench)
        if wrench[0] <= min_force:
            continue
        fn[leg] += wrench[0]
        use[leg] = max(use[leg], math.hypot(wrench[1], wrench[2]) / (friction * wrench[0]))
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, int(foot_geoms[leg]),
                                 vel, 0)
        frame = c.frame.reshape(3, 3)
        # velocity of the sphere's material point at the contact (rolling is not slip)
        v = vel[3:6] + np.cross(vel[0:3], c.pos - data.geom_xpos[int(foot_geoms[leg])])
        slip[leg] = max(slip[leg], math.hypot(v @ frame[1], v @ frame[2]))
    return fn, use, slip


def height_along_normal(cfg: TerrainConfig):
    """For a plant FMU's truth (its ``height`` is the trunk centre's z): a function that puts the
    height along the ground's normal into a TRUTH frame in place, as the Python plant's
    ``Scalf3Plant.truth`` does, or None on flat ground (z is the height there)."""
    from scalf_casadi.signals import TRUTH

    ground = TerrainGeometry(cfg)
    if ground.flat:
        return None
    p, h = TRUTH.slice("p_W"), TRUTH.slice("height").start

    def correct(truth: np.ndarray) -> np.ndarray:
        truth[h] = float(ground.height_above(truth[p]))
        return truth

    return correct
