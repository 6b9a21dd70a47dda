"""Figures of a run on inclined terrain, for ``metrics.json``'s ``terrain`` section.

The truth terrain under the robot at each tick is the least-squares plane through the ground
under the four hips (true trunk position and yaw; ``plant/terrain.py``,
:meth:`TerrainGeometry.plane_under`): on a slope the slope itself, on a ramp the blend a plane
through four feet has while the robot crosses a kink (the controller's feet are not under the
hips, so there the two planes differ by up to ~1 deg whatever the estimator;
``slope_error_deg`` gives ``rms_sections`` too: only the ticks whose four hips stand on one
piece of the ground). Against it (its frame T: z along its normal, no yaw,
R_WT = Ry(beta) Rx(alpha)):

* ``roll_deg`` / ``pitch_deg`` about the terrain: roll and pitch of R_WT^T R_WB (truth), from
  the attitude window (1 s) on ({rms, max_abs}, deg);
* ``slope_error_deg``: angle between the controller's normal (``est_terrain_n``) and the truth's
  ({rms, max}, deg) and the mean inclination of each (``slope_deg`` {truth, estimate});
* ``velocity_mps``: the trunk velocity along the terrain in the terrain heading frame (T turned
  by the trunk's yaw in T, the frame the command is given in on terrain) from
  the velocity window (2 s) on ({mean: [vx, vy], command: [vx, vy],
  error_ratio: |mean - command| / |command|, NaN for a zero command});
* ``height_m``: truth height along the normal ({mean, rms_error} against the nominal).
"""

from __future__ import annotations

import numpy as np

from scalf_casadi.config import ScenarioConfig
from scalf_casadi.plant.terrain import TerrainGeometry, rot_to_rpy, rpy_to_rot
from scalf_casadi.sim.log import RunLog

NAN = float("nan")


def tilt_rotations(n: np.ndarray) -> np.ndarray:
    """R_WT (N, 3, 3) of unit normals (N, 3) (Ry(beta) Rx(alpha))."""
    a = np.arctan2(-n[:, 1], np.hypot(n[:, 0], n[:, 2]))
    b = np.arctan2(n[:, 0], n[:, 2])
    return rpy_to_rot(np.stack([a, b, np.zeros_like(a)], axis=-1))


def truth_normals(log: RunLog, cfg: ScenarioConfig) -> np.ndarray:
    """(N, 3) unit normal of the truth plane under the four hips, W (see the module doc)."""
    return TerrainGeometry(cfg.terrain).plane_under(log["truth_p_W"], log["truth_rpy"][:, 2])


def _stat(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"rms": NAN, "max_abs": NAN}
    return {"rms": float(np.sqrt(np.mean(x ** 2))), "max_abs": float(np.max(np.abs(x)))}


def terrain_metrics(log: RunLog, cfg: ScenarioConfig, attitude_window_s: float = 1.0,
                    velocity_window_s: float = 2.0) -> dict:
    """The ``terrain`` section of ``metrics.json`` (see the module doc); the windows (start
    times, s) are ``sim/metrics.py``'s ATTITUDE_WINDOW_S and VELOCITY_WINDOW_S."""
    t = log["t"]
    n_true = truth_normals(log, cfg)
    rpy = log["truth_rpy"]
    R_WT = tilt_rotations(n_true)
    R_WB = rpy_to_rot(rpy)
    rpy_T = rot_to_rpy(np.einsum("nji,njk->nik", R_WT, R_WB))
    w = t >= attitude_window_s
    att = np.degrees(rpy_T[w])
    n_est = log["est_terrain_n"]
    n_est = n_est / np.linalg.norm(n_est, axis=1, keepdims=True)
    err = np.degrees(np.arccos(np.clip(np.sum(n_true * n_est, axis=1), -1.0, 1.0)))
    slope_true = np.degrees(np.arccos(np.clip(n_true[:, 2], -1.0, 1.0)))
    slope_est = np.degrees(np.arccos(np.clip(n_est[:, 2], -1.0, 1.0)))
    # Velocity along the terrain, terrain heading frame.
    yaw = rpy[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    v_H = log["truth_v_H"]
    v_W = np.stack([c * v_H[:, 0] - s * v_H[:, 1], s * v_H[:, 0] + c * v_H[:, 1], v_H[:, 2]], 1)
    v_T = np.einsum("nji,nj->ni", R_WT, v_W)
    cy, sy = np.cos(rpy_T[:, 2]), np.sin(rpy_T[:, 2])
    v_Ht = np.stack([cy * v_T[:, 0] + sy * v_T[:, 1], -sy * v_T[:, 0] + cy * v_T[:, 1]], 1)
    wv = t >= velocity_window_s
    v_mean = v_Ht[wv].mean(axis=0) if wv.any() else np.full(2, NAN)
    cmd = log["command"][wv][:, 0:2].mean(axis=0) if wv.any() else np.full(2, NAN)
    speed = float(np.linalg.norm(cmd))
    ratio = float(np.linalg.norm(v_mean - cmd) / speed) if speed > 1e-9 else NAN
    h = log["truth_height"][w]
    nominal = cfg.controller.height
    we = w & np.all(np.isfinite(n_est), axis=1)
    ws = we & TerrainGeometry(cfg.terrain).on_one_piece(log["truth_p_W"], yaw)
    return {
        "kind": cfg.terrain.kind,
        "roll_deg": _stat(att[:, 0]),
        "pitch_deg": _stat(att[:, 1]),
        "slope_error_deg": {"rms": float(np.sqrt(np.mean(err[we] ** 2))) if we.any() else NAN,
                            "max": float(err[we].max()) if we.any() else NAN,
                            "rms_sections": (float(np.sqrt(np.mean(err[ws] ** 2))) if ws.any()
                                             else NAN)},
        "slope_deg": {"truth": float(slope_true[w].mean()) if w.any() else NAN,
                      "estimate": float(slope_est[we].mean()) if we.any() else NAN},
        "velocity_mps": {"mean": [float(x) for x in v_mean], "command": [float(x) for x in cmd],
                         "error_ratio": ratio},
        "height_m": {"mean": float(h.mean()) if h.size else NAN,
                     "rms_error": float(np.sqrt(np.mean((h - nominal) ** 2))) if h.size else NAN},
    }
