"""PNG plots of one run from its :class:`~scalf_casadi.sim.log.RunLog` (matplotlib, Agg canvas).

One figure per file, each titled, axes labelled with units:

=================  ============================================================================
file               content
=================  ============================================================================
attitude.png       truth roll and pitch, deg
velocity.png       truth vx, vy (heading frame H) and yaw rate, each with the applied command
height.png         truth trunk-centre height with the nominal height, m
forces.png         per leg: truth vertical contact force (solid), commanded f_z in W (dashed), N
overview.png       the four above stacked on one time axis
estimate.png       the CoM estimate c_x, c_y (cm) and the payload estimate (kg) against the truth:
                   the wrench estimator's with its +-2 sigma band, the paper's (only logged
                   when it drives the controller) without one (it reports no sigma); on the
                   mass axis the load/unload detections of both and the truth's load starts
sensing.png        only for runs with realistic sensing or actuation (``meta['plant_realism']``):
                   FL joint torques commanded, true at the joint (actuator output) and measured,
                   N m; the IMU's true gyro (rad/s) and accelerometer (m/s^2) biases
=================  ============================================================================

Long logs are decimated to at most :data:`MAX_POINTS` samples per line (a 20 s run at 1 kHz plots
in well under 3 s). The figures are built with :class:`matplotlib.figure.Figure` on an Agg canvas,
so no pyplot state and no display are involved.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from scalf_casadi.conventions import LEGS
from scalf_casadi.sim.log import RunLog
from scalf_casadi.sim.metrics import _event_list, driving_method, payload_sigma, wrench_payload

MAX_POINTS = 4000
"""Most samples drawn per line."""
DPI = 110
PLOT_FILES = ("attitude.png", "velocity.png", "height.png", "forces.png", "overview.png",
              "estimate.png")
"""The files :func:`plot_run` writes."""
REALISM_PLOT_FILES = ("sensing.png",)
"""Written in addition when the run had realistic sensing or actuation."""

_LEG_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


class _Series:
    """Decimated view of the log's channels."""

    def __init__(self, log: RunLog) -> None:
        n = log.n
        self.step = max(1, int(np.ceil(n / MAX_POINTS))) if n else 1
        self._log = log
        self.t = self["t"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self._log[name][:: self.step]


def _new_figure(rows: int, height_per_row: float = 2.2, cols: int = 1) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(9.0, 0.8 + height_per_row * rows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    return fig, axes.ravel()


def _attitude(ax, s: _Series) -> None:
    rpy = np.degrees(s["truth_rpy"])
    ax.plot(s.t, rpy[:, 0], label="roll", lw=0.9)
    ax.plot(s.t, rpy[:, 1], label="pitch", lw=0.9)
    ax.set_ylabel("angle [deg]")
    ax.set_title("Trunk roll and pitch (truth)")
    ax.legend(loc="upper right", fontsize="small")


def _velocity_axis(ax, s: _Series, i: int, label: str, unit: str) -> None:
    ax.plot(s.t, s["truth_v_H"][:, i] if i < 2 else s["truth_yaw_rate"], lw=0.9,
            label=f"{label} (truth)")
    ax.plot(s.t, s["command"][:, i], "k--", lw=1.0, label=f"{label} command")
    ax.set_ylabel(f"{label} [{unit}]")
    ax.legend(loc="upper right", fontsize="small")


def _height(ax, s: _Series, nominal: float | None) -> None:
    ax.plot(s.t, s["truth_height"], lw=0.9, label="height (truth)")
    if nominal is not None and np.isfinite(nominal):
        ax.axhline(nominal, color="k", ls="--", lw=1.0, label=f"nominal {nominal:.3f} m")
    ax.set_ylabel("height [m]")
    ax.set_title("Trunk-centre height above the floor")
    ax.legend(loc="upper right", fontsize="small")


def _forces(ax, s: _Series, leg: int, commanded: bool = True) -> None:
    c = _LEG_COLOURS[leg]
    ax.plot(s.t, s["truth_fz"][:, leg], color=c, lw=0.8, label=f"{LEGS[leg]} truth")
    if commanded:
        ax.plot(s.t, s["force_cmd_W"][:, leg, 2], color=c, ls="--", lw=0.8,
                label=f"{LEGS[leg]} command")


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path)
    return path


def _sensing(fig: Figure, s: _Series, leg: int = 0) -> None:
    """Commanded, true and measured torques of one leg's joints; the IMU biases."""
    axes = fig.subplots(5, 1, sharex=True)
    names = ("hip", "thigh", "calf")
    for j, ax in enumerate(axes[:3]):
        i = 3 * leg + j
        ax.plot(s.t, s["tau_measured"][:, i], color="tab:orange", lw=0.5, alpha=0.6,
                label="measured")
        ax.plot(s.t, s["tau"][:, i], "k--", lw=0.8, label="commanded")
        ax.plot(s.t, s["tau_actuator"][:, i], color="tab:blue", lw=1.0,
                label="true (actuator output)")
        ax.set_ylabel(f"{LEGS[leg]} {names[j]} [N m]")
        ax.legend(loc="upper right", fontsize="small", ncol=3)
    axes[0].set_title(f"{LEGS[leg]} joint torques: commanded, true at the joint, measured")
    for ax, key, unit, label in ((axes[3], "imu_gyro_bias", "rad/s", "gyro bias"),
                                 (axes[4], "imu_accel_bias", "m/s^2", "accel bias")):
        b = s[key]
        for k, axis in enumerate("xyz"):
            ax.plot(s.t, b[:, k], lw=0.9, label=f"{axis}")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(loc="upper right", fontsize="small", ncol=3)
    axes[3].set_title("IMU biases (truth, B axes)")
    axes[-1].set_xlabel("time [s]")


_EST_COLOURS = {"wrench": "tab:blue", "paper": "tab:orange"}
BAND_SIGMAS = 2.0
"""The wrench estimator's band is +- this many standard deviations."""
CM = 100.0


def _truth_changes(t: np.ndarray, m_true: np.ndarray) -> list[tuple[float, str]]:
    """(start time, "load" or "unload") of each change of the true payload mass (its ramps)."""
    d = np.diff(m_true)
    moving = np.abs(d) > 1e-9
    starts = np.flatnonzero(moving & ~np.concatenate(([False], moving[:-1])))
    return [(float(t[i]), "load" if d[i] > 0 else "unload") for i in starts]


def _paper_detections(t: np.ndarray, detected_at: np.ndarray) -> list[float]:
    """Times of the paper's load/unload detections (each new value of ``detected_at``)."""
    ok = np.isfinite(detected_at) & (detected_at >= 0)
    new = ok & np.concatenate(([True], detected_at[1:] != detected_at[:-1]))
    return [float(detected_at[i]) for i in np.flatnonzero(new)]


def _limits(ax, lines: list[np.ndarray], pad: float) -> None:
    """y range of ``lines`` (finite values) plus 20 % and at least ``pad``: the bands, wide
    while an estimator starts from its prior, are clipped rather than squeezing the lines."""
    v = np.concatenate([np.ravel(x) for x in lines]) if lines else np.zeros(0)
    v = v[np.isfinite(v)]
    if v.size:
        lo, hi = float(v.min()), float(v.max())
        d = max(0.2 * (hi - lo), pad)
        ax.set_ylim(lo - d, hi + d)


def _estimate(fig: Figure, log: RunLog, s: _Series, method: str) -> None:
    """c_x, c_y and the payload of both estimators against the truth (see the module table)."""
    axes = fig.subplots(3, 1, sharex=True)
    wrench_drives = method == "wrench"
    band = f"+-{BAND_SIGMAS:g} sigma"
    wr_label = "wrench estimator" + (" (drives)" if wrench_drives else "")
    paper_label = "paper's estimator (drives; reports no sigma: no band)"
    for k, (ax, axis) in enumerate(zip(axes[:2], ("x", "y"))):
        lines = [CM * s["truth_com"][:, k]]
        ax.plot(s.t, lines[0], "k", lw=1.2, label="truth")
        if "wrench_com" in log.data:
            c, sig = CM * s["wrench_com"][:, k], CM * s["wrench_sigma_com"][:, k]
            col = _EST_COLOURS["wrench"]
            ax.fill_between(s.t, c - BAND_SIGMAS * sig, c + BAND_SIGMAS * sig, color=col,
                            alpha=0.2, lw=0, label=f"wrench {band}")
            ax.plot(s.t, c, color=col, lw=0.9, label=wr_label)
            lines.append(c)
        if not wrench_drives:
            lines.append(CM * s["est_com"][:, k])
            ax.plot(s.t, lines[-1], color=_EST_COLOURS["paper"], lw=0.9, label=paper_label)
        _limits(ax, lines, 0.5)
        ax.set_ylabel(f"c_{axis} [cm]")
        ax.legend(loc="upper right", fontsize="small", ncol=2)
    axes[0].set_title("CoM offset of the trunk, B (estimates and truth)")
    ax = axes[2]
    ax.plot(s.t, s["truth_m_pyl"], "k", lw=1.2, label="truth")
    m_w = wrench_payload(log, method)[:: s.step]
    if "wrench_sigma_m" in log.data:
        sig = payload_sigma(log)[:: s.step]
        col = _EST_COLOURS["wrench"]
        ax.fill_between(s.t, m_w - BAND_SIGMAS * sig, m_w + BAND_SIGMAS * sig, color=col,
                        alpha=0.2, lw=0, label=f"wrench {band}")
        ax.plot(s.t, m_w, color=col, lw=0.9, label=wr_label)
    lines = [s["truth_m_pyl"], m_w]
    if not wrench_drives:
        ax.plot(s.t, s["est_m_pyl"], color=_EST_COLOURS["paper"], lw=0.9, label=paper_label)
        lines.append(s["est_m_pyl"])
    _limits(ax, lines, 5.0)
    t = log["t"]
    for k, (t0, kind) in enumerate(_truth_changes(t, log["truth_m_pyl"])):
        ax.axvline(t0, color="k", ls="--", lw=0.8, label="truth: load/unload starts" if k == 0
                   else None)
    marks = {"load": "^", "unload": "v"}
    for kind, marker in marks.items():
        times = [e["confirmed_s"] for e in _event_list(log) if e["kind"] == kind]
        if times:
            y = np.interp(times, t, wrench_payload(log, method))
            ax.plot(times, y, marker, color=_EST_COLOURS["wrench"], ms=8, ls="none",
                    label=f"wrench: {kind} confirmed")
    if not wrench_drives and "pyl_detected_at" in log.data:
        for k, td in enumerate(_paper_detections(t, log["pyl_detected_at"])):
            ax.axvline(td, color=_EST_COLOURS["paper"], ls=":", lw=1.2,
                       label="paper's: load/unload detected" if k == 0 else None)
    ax.set_ylabel("payload [kg]")
    ax.set_title("Payload mass (estimates and truth) and the load/unload events")
    ax.legend(loc="upper left", fontsize="small", ncol=2)
    ax.set_xlabel("time [s]")


def plot_run(log: RunLog, out_dir: Path, name: str | None = None) -> list[Path]:
    """Write the PNGs of :data:`PLOT_FILES` into ``out_dir`` (and :data:`REALISM_PLOT_FILES`
    when ``log.meta['plant_realism']`` is set).

    Args:
        log: the run's log.
        out_dir: destination folder (created if missing).
        name: scenario name for the titles.

    Returns:
        The paths written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    s = _Series(log)
    nominal = log.meta.get("nominal_height")
    nominal = float(nominal) if nominal is not None else None
    prefix = f"{name}: " if name else ""
    written = []

    fig, (ax,) = _new_figure(1, 3.0)
    _attitude(ax, s)
    ax.set_xlabel("time [s]")
    fig.suptitle(f"{prefix}attitude")
    written.append(_save(fig, out_dir / "attitude.png"))

    fig, axes = _new_figure(3)
    for i, (label, unit) in enumerate([("vx", "m/s"), ("vy", "m/s"), ("yaw rate", "rad/s")]):
        _velocity_axis(axes[i], s, i, label, unit)
    axes[0].set_title("Trunk velocity in the heading frame H (truth) and command")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{prefix}velocity")
    written.append(_save(fig, out_dir / "velocity.png"))

    fig, (ax,) = _new_figure(1, 3.0)
    _height(ax, s, nominal)
    ax.set_xlabel("time [s]")
    fig.suptitle(f"{prefix}height")
    written.append(_save(fig, out_dir / "height.png"))

    fig, axes = _new_figure(2, 2.4, cols=2)
    for leg, ax in enumerate(axes):
        _forces(ax, s, leg)
        ax.set_title(f"{LEGS[leg]} foot")
        ax.set_ylabel("f_z [N]")
        ax.legend(loc="upper right", fontsize="small")
    for ax in axes[2:]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{prefix}vertical foot forces: truth (solid), commanded in W (dashed)")
    written.append(_save(fig, out_dir / "forces.png"))

    fig, axes = _new_figure(5, 1.9)
    _attitude(axes[0], s)
    _velocity_axis(axes[1], s, 0, "vx", "m/s")
    axes[1].plot(s.t, s["truth_v_H"][:, 1], lw=0.9, label="vy (truth)")
    axes[1].plot(s.t, s["command"][:, 1], "k:", lw=1.0, label="vy command")
    axes[1].set_ylabel("velocity [m/s]")
    axes[1].legend(loc="upper right", fontsize="small", ncol=2)
    axes[1].set_title("Velocity (H) and command")
    _velocity_axis(axes[2], s, 2, "yaw rate", "rad/s")
    axes[2].set_title("Yaw rate and command")
    _height(axes[3], s, nominal)
    for leg in range(len(LEGS)):
        _forces(axes[4], s, leg, commanded=False)
    axes[4].set_ylabel("f_z [N]")
    axes[4].set_title("Vertical foot forces (truth)")
    axes[4].legend(loc="upper right", fontsize="small", ncol=4)
    axes[4].set_xlabel("time [s]")
    fig.suptitle(f"{prefix}overview")
    written.append(_save(fig, out_dir / "overview.png"))

    fig = Figure(figsize=(9.0, 8.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    method = driving_method(log)
    _estimate(fig, log, s, method)
    fig.suptitle(f"{prefix}CoM and payload estimates (controller.com.method = {method})")
    written.append(_save(fig, out_dir / "estimate.png"))

    if log.meta.get("plant_realism") and "tau_actuator" in log.data:
        fig = Figure(figsize=(9.0, 10.5), dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        _sensing(fig, s)
        fig.suptitle(f"{prefix}realistic sensing and actuation")
        written.append(_save(fig, out_dir / "sensing.png"))
    return written
