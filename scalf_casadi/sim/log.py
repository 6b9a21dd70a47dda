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
truth_height       (N,)      m       trunk-centre height above the floor (MuJoCo; inclined
                                     terrain: along the normal of the ground under it)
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
faults             (N, 4)    1       controller fault counters (control.controller.FAULT_KINDS)
safe_stop          (N,)      1       1 once the controller latched its safe stop
tau_actuator       (N, 12)   N m     true actuator torque at each joint in the tick's last
                                     plant step (after delay, lag, rate and torque limits;
                                     joint friction not included; MuJoCo)
tau_measured       (N, 12)   N m     joint torques the controller read (the torque sensors:
                                     previous step's actuator torque + noise + bias)
imu_gyro_bias      (N, 3)    rad/s   true gyro bias, B axes (0 with exact sensors)
imu_accel_bias     (N, 3)    m/s^2   true accelerometer bias, B axes (0 with exact sensors)
                                     (these four are NaN unless meta['plant_realism'])
wrench_m           (N,)      kg      wrench estimator's total mass (it runs whatever
                                     controller.com.method)
wrench_sigma_m     (N,)      kg      its standard deviation
wrench_sigma_pyl   (N,)      kg      std of its payload m - m_base (the controller's m_pyl)
wrench_com         (N, 2)    m       wrench estimator's CoM [c_x, c_y], B
wrench_sigma_com   (N, 2)    m       their standard deviations
wrench_p_pyl       (N, 2)    m       position of the last payload change, B
wrench_event       (N,)      1       event confirmed at the tick (0 none, 1 load, 2 unload,
                                     3 impact; estimation/events.py EVENT_KINDS)
wrench_event_time  (N,)      s       estimated onset of that event (-1 none)
est_terrain_n      (N, 3)    1       controller's ground-plane normal estimate, W (terrain)
tick_us            (N,)      us      wall time of the controller tick (MPC included)
plant_us           (N,)      us      wall time of the plant step
mpc_t              (M,)      s       time of each MPC solve
mpc_solve_us       (M,)      us      wall time of each MPC solve
=================  ========  ======  =======================================================

``meta`` holds scalars: ``nominal_height`` (m), ``sim_time_s``, ``wall_time_s``, ``fell`` (bool),
``fall_time_s`` (or NaN), ``completed`` (bool), ``reason`` (str), ``plant_realism`` (bool:
actuator dynamics, joint friction or sensor errors were on), ``com_method`` (str: the estimator
whose values ``est_com`` and ``est_m_pyl`` hold, ``controller.com.method``).

Nothing is lost when a run fails: :meth:`RunLog.save` writes atomically (a temporary file, then
``os.replace``), so a ``log.npz`` is either the previous complete file or the new one, never half
of one; and :class:`LogStream` writes the rows as the run goes, one part file per
:data:`~scalf_casadi.sim.loop.CHECKPOINT_S` of simulated time, into ``<log>.parts/`` beside the
log. The parts survive even a hard kill (SIGKILL, a crash in C); :meth:`RunLog.load` reads a log
file, a parts folder, or the parts of a log file that was never written, and
:func:`find_log` finds either in a run folder.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scalf_casadi.sim.channels import CHANNELS, COLUMNS, ROW  # derived from the layouts


SOLVE_CHANNELS = ("mpc_t", "mpc_solve_us")


@dataclass
class RunLog:
    """Preallocated per-tick channels; ``n`` rows are valid.

    A new log holds one (capacity, ``ROW.size``) array, :attr:`table` (layout
    :data:`~scalf_casadi.sim.channels.ROW`), and every channel of :attr:`data` is a view of its
    columns, so the loop writes a tick as a few contiguous block copies into one row. A loaded
    log has no table (``None``), only its channels.
    """

    capacity: int
    data: dict[str, np.ndarray] = field(default_factory=dict)
    solves: dict[str, list] = field(default_factory=lambda: {k: [] for k in SOLVE_CHANNELS})
    meta: dict = field(default_factory=dict)
    n: int = 0
    table: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not self.data:
            self.table = np.full((self.capacity, ROW.size), np.nan)
            self.data = {k: self.table[:, a:b].reshape(self.capacity, *CHANNELS[k]) if
                         CHANNELS[k] else self.table[:, a] for k, (a, b) in COLUMNS.items()}

    def row(self) -> int:
        """Index of the next row to fill (advance with :meth:`commit`)."""
        return self.n

    def commit(self) -> None:
        self.n += 1

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.solves:
            return np.asarray(self.solves[name], dtype=float)
        return self.data[name][: self.n]

    def save(self, path: Path, compress: bool = True) -> None:
        """Write all valid rows and the metadata to ``path`` (npz; no pickles), atomically."""
        arrays = {k: v[: self.n] for k, v in self.data.items()}
        arrays.update({k: np.asarray(v, dtype=float) for k, v in self.solves.items()})
        _save_npz_atomic(Path(path), arrays, self.meta, compress)

    @classmethod
    def load(cls, path: Path) -> RunLog:
        """Read a log written by :meth:`save`, or the parts a :class:`LogStream` wrote.

        ``path`` may be a log file, a parts folder, or a log file that does not exist while its
        ``<path>.parts/`` folder does (a run killed before it wrote its log). Channels of unequal
        length (a log cut short) are cut to the shortest.

        Raises:
            OSError, ValueError, KeyError: ``path`` is no readable log.
        """
        path = Path(path)
        if path.is_dir():
            return _load_parts(path)
        if not path.exists() and parts_dir(path).is_dir():
            return _load_parts(parts_dir(path))
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta_json"]).decode())
            data = {k: z[k] for k in CHANNELS if k in z}
            solves = {k: list(z[k]) for k in SOLVE_CHANNELS if k in z}
        return cls._from_arrays(data, solves, meta)

    @classmethod
    def _from_arrays(cls, data: dict, solves: dict, meta: dict) -> RunLog:
        if "t" not in data:
            raise KeyError("the log has no 't' channel")
        n = min(len(v) for v in data.values())
        data = {k: v[:n] for k, v in data.items()}
        for k, s in CHANNELS.items():  # a channel missing from an older log: NaN
            data.setdefault(k, np.full((n, *s), np.nan))
        return cls(capacity=n, data=data, solves=solves, meta=meta, n=n)


def _save_npz_atomic(path: Path, arrays: dict, meta: dict, compress: bool) -> None:
    """``np.savez`` to a temporary file beside ``path``, then ``os.replace`` it into place.

    The temporary file is opened like any other (its mode follows the umask).
    """
    arrays = {**arrays, "meta_json": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "xb") as f:
            (np.savez_compressed if compress else np.savez)(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def parts_dir(log_path: Path) -> Path:
    """The folder a :class:`LogStream` for ``log_path`` writes into: ``<log_path>.parts``."""
    log_path = Path(log_path)
    return log_path.with_name(log_path.name + ".parts")


def find_log(path: Path) -> Path | None:
    """The log of a run: ``path`` itself, or in a run folder its ``log.npz`` or ``log.npz.parts``.

    Returns None where there is neither a log file nor a parts folder.
    """
    path = Path(path)
    if path.is_dir() and not path.name.endswith(".parts"):
        path = path / "log.npz"
    if path.is_file() or path.is_dir() or parts_dir(path).is_dir():
        return path
    return None


class LogStream:
    """Writes a run's rows as they come: ``write(log)`` saves the rows added since the last call.

    Each call writes one part, ``<log>.parts/part-NNNNNN.npz`` (uncompressed, atomic), holding
    the new rows of every channel, the new MPC solves and the metadata of the moment. After the
    complete log is saved, :meth:`close` removes the parts. A failed write (disk full, folder
    removed) disables the stream and is kept in :attr:`error`; the run goes on.

    Args:
        log_path: the log file the run will end with (e.g. ``DIR/log.npz``).
    """

    def __init__(self, log_path: Path) -> None:
        self.dir = parts_dir(log_path)
        if self.dir.exists():
            shutil.rmtree(self.dir)
        self.dir.mkdir(parents=True)
        self.rows = 0
        self.solves = 0
        self.parts = 0
        self.error: str | None = None

    def write(self, log: RunLog) -> None:
        """Save rows ``[rows, log.n)`` and the solves since the last call as the next part."""
        if self.error is not None or (log.n == self.rows and self.parts):
            return
        n_solves = len(log.solves[SOLVE_CHANNELS[0]])
        arrays = {k: v[self.rows: log.n] for k, v in log.data.items()}
        arrays.update({k: np.asarray(v[self.solves: n_solves], dtype=float)
                       for k, v in log.solves.items()})
        try:
            _save_npz_atomic(self.dir / f"part-{self.parts:06d}.npz", arrays, log.meta,
                             compress=False)
        except OSError as e:
            self.error = f"{self.dir}: {e.strerror or e}"
            return
        self.rows, self.solves, self.parts = log.n, n_solves, self.parts + 1

    def close(self) -> None:
        """Remove the parts (call once the complete log is saved)."""
        shutil.rmtree(self.dir, ignore_errors=True)


def _load_parts(folder: Path) -> RunLog:
    """Concatenate the parts of a :class:`LogStream` (in order; a damaged last part is dropped)."""
    files = sorted(folder.glob("part-*.npz"))
    data: dict[str, list] = {k: [] for k in CHANNELS}
    solves: dict[str, list] = {k: [] for k in SOLVE_CHANNELS}
    meta: dict = {}
    read = 0
    for f in files:
        try:
            with np.load(f, allow_pickle=False) as z:
                part = {k: z[k] for k in (*CHANNELS, *SOLVE_CHANNELS) if k in z}
                part_meta = json.loads(bytes(z["meta_json"]).decode())
        except (OSError, ValueError, KeyError, EOFError):
            break  # parts are written atomically; a damaged one ends what is readable
        for k in CHANNELS:
            if k in part:
                data[k].append(part[k])
        for k in SOLVE_CHANNELS:
            solves[k] += list(part.get(k, []))
        meta = part_meta
        read += 1
    if not read:
        raise ValueError(f"no readable part in {folder}")
    arrays = {k: np.concatenate(v) for k, v in data.items() if v}
    meta = {**meta, "parts": read}
    if meta.get("reason") == "running":
        meta.update(completed=False, reason="the run ended without writing its log "
                    "(killed or crashed); read from the parts written as it ran")
    return RunLog._from_arrays(arrays, solves, meta)
