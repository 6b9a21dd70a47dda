"""The time series of one run: named channels, one row per controller tick, saved as npz.

Channels (N = ticks, M = MPC solves); frames per ``conventions.py``:

=================  ========  ======  =======================================================
name               shape     unit    meaning
=================  ========  ======  =======================================================
t                  (N,)      s       simulated time at the tick
truth_rpy          (N, 3)    rad     roll, pitch, yaw of B in W (MuJoCo; metrics only)
truth_p_W          (N, 3)    m       trunk-centre position in W (MuJoCo)
truth_v_H          (N, 3)    m/s     trunk-centre velocity in the heading frame H (MuJoCo)
truth_yaw_rate     (N,)      rad/s   yaw rate (MuJoCo)
truth_height       (N,)      m       trunk-centre height above the floor (MuJoCo)
truth_fz           (N, 4)    N       vertical contact force on each foot (MuJoCo)
est_rpy            (N, 3)    rad     controller's attitude estimate
est_v_H            (N, 3)    m/s     controller's velocity estimate, H
est_height         (N,)      m       controller's height estimate
command            (N, 3)    m/s     applied command [vx, vy, yaw_rate] (after the ramp)
stance             (N, 4)    1       scheduled stance of each leg (1 = stance)
force_cmd_W        (N, 4, 3) N       ground force the controller asks of each foot, W
tau                (N, 12)   N m     joint torque command
est_com            (N, 2)    m       controller's CoM estimate [c_x, c_y], B
truth_com          (N, 2)    m       true CoM of trunk + payload + moved load, B (MuJoCo)
est_m_r            (N,)      kg      controller's robot-mass estimate m_r
est_m_pyl          (N,)      kg      controller's payload estimate
truth_m_pyl        (N,)      kg      payload on the robot (MuJoCo)
est_fz             (N, 4)    N       vertical foot forces the controller senses (J^-T tau)
s_flag             (N,)      1       S_flag of eq. 19
force_mass         (N,)      kg      half-cycle mean vertical force / g (load detection)
pyl_detected_at    (N,)      s       time of the controller's last load/unload detection (-1)
tick_us            (N,)      us      wall time of the controller tick (MPC included)
plant_us           (N,)      us      wall time of the plant step
mpc_t              (M,)      s       time of each MPC solve
mpc_solve_us       (M,)      us      wall time of each MPC solve
=================  ========  ======  =======================================================

``meta`` holds scalars: ``nominal_height`` (m), ``sim_time_s``, ``wall_time_s``, ``fell`` (bool),
``fall_time_s`` (or NaN), ``completed`` (bool), ``reason`` (str).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CHANNELS: dict[str, tuple[int, ...]] = {
    "t": (), "truth_rpy": (3,), "truth_p_W": (3,), "truth_v_H": (3,), "truth_yaw_rate": (),
    "truth_height": (), "truth_fz": (4,), "est_rpy": (3,), "est_v_H": (3,), "est_height": (),
    "command": (3,), "stance": (4,), "force_cmd_W": (4, 3), "tau": (12,), "est_com": (2,),
    "truth_com": (2,), "est_m_r": (), "est_m_pyl": (), "truth_m_pyl": (), "est_fz": (4,),
    "s_flag": (), "force_mass": (), "pyl_detected_at": (), "tick_us": (),
    "plant_us": (),
}
"""Per-tick channels and the shape of one row."""

SOLVE_CHANNELS = ("mpc_t", "mpc_solve_us")


@dataclass
class RunLog:
    """Preallocated per-tick channels; ``n`` rows are valid."""

    capacity: int
    data: dict[str, np.ndarray] = field(default_factory=dict)
    solves: dict[str, list] = field(default_factory=lambda: {k: [] for k in SOLVE_CHANNELS})
    meta: dict = field(default_factory=dict)
    n: int = 0

    def __post_init__(self) -> None:
        if not self.data:
            self.data = {k: np.full((self.capacity, *s), np.nan) for k, s in CHANNELS.items()}

    def row(self) -> int:
        """Index of the next row to fill (advance with :meth:`commit`)."""
        return self.n

    def commit(self) -> None:
        self.n += 1

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.solves:
            return np.asarray(self.solves[name], dtype=float)
        return self.data[name][: self.n]

    def save(self, path: Path) -> None:
        """Write all valid rows and the metadata to ``path`` (npz; no pickles)."""
        arrays = {k: v[: self.n] for k, v in self.data.items()}
        arrays.update({k: np.asarray(v, dtype=float) for k, v in self.solves.items()})
        arrays["meta_json"] = np.frombuffer(json.dumps(self.meta).encode(), dtype=np.uint8)
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: Path) -> "RunLog":
        """Read a log written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta_json"]).decode())
            data = {k: z[k] for k in CHANNELS if k in z}
            solves = {k: list(z[k]) for k in SOLVE_CHANNELS if k in z}
        n = len(data["t"])
        log = cls(capacity=n, data=data, solves=solves, meta=meta, n=n)
        return log
