"""Scalar figures of one run, computed from its :class:`~scalf_casadi.sim.log.RunLog`.

Every figure is a plain ``float`` (or a list of floats, or a bool) so the result goes straight to
``metrics.json``. A statistic over an empty window (a run shorter than the window start, or a run
that fell before it) is NaN, and :func:`metrics_json` writes NaN as JSON ``null``.

Windows (start times, s; each window runs to the end of the log). The first second holds the
stand and the first steps; the command ramps in over ``command.ramp_time`` (1 s by default) after
the trot starts, so velocity tracking is judged from 2 s on:

* :data:`ATTITUDE_WINDOW_S` roll and pitch (truth),
* :data:`HEIGHT_WINDOW_S` trunk height (truth),
* :data:`VELOCITY_WINDOW_S` planar velocity and yaw rate (truth against the applied command),
* :data:`ESTIMATION_WINDOW_S` estimate against truth.

Timings (``mpc_solve_us``, ``controller_tick_us``, ``plant_step_us``) cover the whole run and are
given as median and 99th percentile (linear interpolation), microseconds of wall time.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from scalf_casadi.config import ScenarioConfig
from scalf_casadi.sim.log import RunLog
from scalf_casadi.sim.terrain_metrics import terrain_metrics

ATTITUDE_WINDOW_S = 1.0
"""Roll and pitch statistics use ticks with ``t >= 1 s``."""
HEIGHT_WINDOW_S = 1.0
"""Height statistics use ticks with ``t >= 1 s``."""
VELOCITY_WINDOW_S = 2.0
"""Velocity and yaw-rate tracking use ticks with ``t >= 2 s`` (after the command ramp)."""
ESTIMATION_WINDOW_S = 1.0
"""Estimation errors use ticks with ``t >= 1 s``."""

NAN = float("nan")


def _rms(x: np.ndarray, axis: int | None = None) -> Any:
    """Root mean square along ``axis``; NaN for an empty array."""
    if x.size == 0:
        return NAN if axis is None else [NAN] * int(x.shape[1])
    return np.sqrt(np.mean(np.square(x), axis=axis))


def _mean(x: np.ndarray, axis: int | None = None) -> Any:
    if x.size == 0:
        return NAN if axis is None else [NAN] * int(x.shape[1])
    return np.mean(x, axis=axis)


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else NAN


def _timing(x: np.ndarray) -> dict[str, float]:
    """Median and 99th percentile of the measured (finite) samples, us."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"median": NAN, "p99": NAN}
    return {"median": float(np.median(x)), "p99": float(np.percentile(x, 99.0))}


def _floats(v: Any) -> Any:
    """numpy scalars and arrays as plain floats and lists."""
    if isinstance(v, np.ndarray):
        return [float(a) for a in v.ravel()]
    if isinstance(v, (list, tuple)):
        return [float(a) for a in v]
    return float(v)


def _meta_float(meta: dict, key: str, default: float = NAN) -> float:
    v = meta.get(key, default)
    try:
        return float(v) if v is not None else NAN
    except (TypeError, ValueError):
        return NAN


def compute_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """The figures of one run.

    Args:
        log: the run's log (``log.n`` valid ticks; channels and meta as in ``sim/log.py``).
        cfg: the run's resolved configuration (for its name and the nominal-height fallback).

    Returns:
        A JSON-ready dict: ``scenario``, ``fell``, ``fall_time_s``, ``completed``, ``reason`` (why
        the run ended: ``duration reached``, ``fell``, ``interrupted (SIGINT)``, ``terminated
        (SIGTERM)``, or the exception), ``sim_time_s``,
        ``wall_time_s``, ``real_time_factor`` (sim / wall), ``roll_deg`` and ``pitch_deg``
        ({rms, max_abs}, deg), ``height_m`` ({mean, nominal, max_abs_error}, m),
        ``velocity_mps`` ({mean: [vx, vy], rms_error: [ex, ey]}, heading frame H, m/s),
        ``yaw_rate_radps`` ({mean, command}, rad/s), ``mpc_solve_us``, ``controller_tick_us``
        and ``plant_step_us`` ({median, p99}, us), ``estimation_error``
        ({velocity_rms_mps: [ex, ey], height_rms_m}), ``faults``, ``com`` (:func:`com_metrics`,
        :func:`wrench_com_metrics`, and ``calibration``, ``within_1sigma`` and
        ``within_2sigma`` [x, y] of :func:`calibration_metrics`), ``payload``
        (:func:`payload_metrics`, :func:`payload_position_metrics`,
        :func:`event_latency_metrics`, ``mass_calibration``, ``mass_within_1sigma`` and
        ``mass_within_2sigma``), ``events`` and
        ``false_events`` (:func:`event_metrics`), ``estimators`` (both estimators' errors side
        by side, :func:`estimator_metrics`), for a moving load ``moving_load``
        (:func:`moving_load_metrics`), ``impacts`` (:func:`impact_metrics`), and
        for a controller in its own process ``controller_process``
        (:func:`scalf_casadi.sim.c_process.summarise`). NaN where a window is empty.
    """
    meta = log.meta
    t = log["t"]

    def window(start: float) -> np.ndarray:
        return t >= start

    # Run outcome.
    sim_time = _meta_float(meta, "sim_time_s", float(t[-1]) if t.size else NAN)
    wall_time = _meta_float(meta, "wall_time_s")
    rtf = sim_time / wall_time if wall_time > 0.0 else NAN
    nominal = _meta_float(meta, "nominal_height", cfg.controller.height)

    # Attitude (truth), degrees.
    w = window(ATTITUDE_WINDOW_S)
    rpy_deg = np.degrees(log["truth_rpy"][w])
    roll, pitch = rpy_deg[:, 0], rpy_deg[:, 1]

    # Height (truth).
    w = window(HEIGHT_WINDOW_S)
    h = log["truth_height"][w]

    # Velocity and yaw-rate tracking (truth against the applied command).
    w = window(VELOCITY_WINDOW_S)
    v_xy = log["truth_v_H"][w][:, :2]
    cmd = log["command"][w]
    yaw_rate = log["truth_yaw_rate"][w]

    # Estimation error.
    w = window(ESTIMATION_WINDOW_S)
    ev_xy = log["est_v_H"][w][:, :2] - log["truth_v_H"][w][:, :2]
    eh = log["est_height"][w] - log["truth_height"][w]
    calib = calibration_metrics(log, cfg)

    return {
        "scenario": cfg.name,
        "fell": bool(meta.get("fell", False)),
        "fall_time_s": _meta_float(meta, "fall_time_s"),
        "completed": bool(meta.get("completed", False)),
        "reason": str(meta.get("reason", "unknown")),
        "sim_time_s": sim_time,
        "wall_time_s": wall_time,
        "real_time_factor": float(rtf),
        "roll_deg": {"rms": _floats(_rms(roll)), "max_abs": _max_abs(roll)},
        "pitch_deg": {"rms": _floats(_rms(pitch)), "max_abs": _max_abs(pitch)},
        "height_m": {"mean": _floats(_mean(h)), "nominal": nominal,
                     "max_abs_error": _max_abs(h - nominal)},
        "velocity_mps": {"mean": _floats(_mean(v_xy, axis=0)),
                         "rms_error": _floats(_rms(v_xy - cmd[:, :2], axis=0))},
        "yaw_rate_radps": {"mean": _floats(_mean(yaw_rate)),
                           "command": _floats(_mean(cmd[:, 2]))},
        "mpc_solve_us": _timing(log["mpc_solve_us"]),
        "controller_tick_us": _timing(log["tick_us"]),
        "plant_step_us": _timing(log["plant_us"]),
        "estimation_error": {"velocity_rms_mps": _floats(_rms(ev_xy, axis=0)),
                             "height_rms_m": _floats(_rms(eh))},
        "faults": fault_metrics(log),
        "com": {**com_metrics(log), **wrench_com_metrics(log, cfg),
                "calibration": calib["com_calibration"],
                "within_1sigma": calib["com_within_1sigma"],
                "within_2sigma": calib["com_within_2sigma"]},
        "payload": {**payload_metrics(log), **payload_position_metrics(log, cfg),
                    **event_latency_metrics(log, cfg),
                    "mass_calibration": calib["mass_calibration"],
                    "mass_within_1sigma": calib["mass_within_1sigma"],
                    "mass_within_2sigma": calib["mass_within_2sigma"]},
        "estimators": estimator_metrics(log, cfg),
        **moving_load_metrics(log, cfg),
        **event_metrics(log, cfg),
        "impacts": impact_metrics(log, cfg),
        # Runs on inclined terrain also get sim/terrain_metrics.py's figures.
        **({"terrain": terrain_metrics(log, cfg, ATTITUDE_WINDOW_S, VELOCITY_WINDOW_S)}
           if cfg.terrain.kind != "flat" else {}),
        **({"hydraulic": hydraulic_metrics(meta["hydraulic"], v_xy)}
           if "hydraulic" in meta else {}),
        # The controller as its own process (sim/c_process.py): packets, round trip, deadlines.
        **({"controller_process": meta["controller_process"]}
           if "controller_process" in meta else {}),
    }


COT_MIN_SPEED_MPS = 0.05
"""Below this mean planar speed (trot in place) the cost of transport is not given (None)."""


def hydraulic_metrics(summary: dict, v_xy: np.ndarray) -> dict:
    """Hydraulic power of a run (``plant.actuators.model = "hydraulic"``): the plant's
    ``summary`` (pump power ``power_W`` {mean, peak, mean_after_t0}, ``energy_J``,
    ``p_supply_MPa`` {min, mean}, ``mass_kg``) and the cost of transport
    ``P / (m g v)`` of the velocity window (``v``: the mean planar speed there, ``P`` the mean
    pump power from the same time on); None when ``v`` < :data:`COT_MIN_SPEED_MPS`."""
    speed = float(np.linalg.norm(np.mean(v_xy, axis=0))) if v_xy.size else NAN
    power = summary.get("power_W", {}).get("mean_after_t0", NAN)
    mass = summary.get("mass_kg", NAN)
    cot = (power / (mass * 9.81 * speed) if speed >= COT_MIN_SPEED_MPS else None)
    return {**summary, "speed_mps": speed, "cost_of_transport": cot}


def fault_metrics(log: RunLog) -> dict:
    """``faults`` = {kind: count} of the controller's fault counters at the end of the run
    (ticks for sensor/torque/attitude faults, solves for qp_failed) and ``safe_stop``."""
    from scalf_casadi.control.controller import FAULT_KINDS

    if log.n == 0 or "faults" not in log.data:
        return {k: 0 for k in FAULT_KINDS}
    last = log["faults"][-1]
    out = {k: int(v) if np.isfinite(v) else 0 for k, v in zip(FAULT_KINDS, last)}
    out["safe_stop"] = bool(log["safe_stop"][-1] > 0.5)
    return out


COM_WINDOW_S = 2.0
"""The CoM error is the median |error| per axis over the last 2 s of the run."""
COM_BAND_M = (0.006, 0.005)
"""Convergence band of the paper (Sec. V-A: errors below 0.6 cm in x and 0.5 cm in y), m."""
COM_TOLERANCE_M = 0.01
"""The looser 1 cm band of ``convergence_1cm_s`` (kept beside the paper's for comparison)."""
COM_CHANGE_M = 1e-4
"""A move of the true CoM beyond this between ticks restarts the convergence clock."""


def _settled_since(t: np.ndarray, err: np.ndarray, band, t_change: float) -> float:
    """Time (from ``t_change``) after which every axis of ``err`` (N, 2) stays within ``band``
    to the end; 0 if always, NaN if not at the end."""
    outside = np.flatnonzero(np.any(err > np.asarray(band), axis=1))
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return NAN
    return max(float(t[outside[-1] + 1]) - t_change, 0.0)


def _first_entry(t: np.ndarray, err: np.ndarray, band, t_change: float) -> float:
    """Time (from ``t_change``) of the first tick at or after ``t_change`` at which every axis of
    ``err`` (N, k) is within ``band``; NaN if none."""
    w = t >= t_change
    inside = np.flatnonzero(np.all(err[w] <= np.asarray(band), axis=1))
    return float(t[w][inside[0]]) - t_change if inside.size else NAN


def com_metrics(log: RunLog, channel: str = "est_com") -> dict:
    """``com`` = {true_m, estimate_m, error_cm, convergence_time_s, convergence_1cm_s,
    first_entry_s, convergence_axes_s, first_entry_axes_s} of the estimate in ``channel``
    (``est_com``: the estimator that drives the controller).

    The paper's "converges within three seconds" read two ways, both at :data:`COM_BAND_M`
    (0.6 / 0.5 cm): ``convergence_time_s`` is the time after which both axes stay within the
    band to the end (NaN if never); ``first_entry_s`` the first time both axes are within it
    (NaN if never). ``convergence_axes_s`` and ``first_entry_axes_s`` are the same per axis
    [x, y] (x against 0.6 cm, y against 0.5 cm); ``convergence_1cm_s`` is ``convergence_time_s``
    with 1 cm on both axes. All count from the start of the run (the estimator starts with the
    trot, ``controller.gait.stand_time`` later), or from the last change of the true CoM.
    """
    t = log["t"]
    if t.size == 0 or channel not in log.data:
        return {"true_m": [NAN, NAN], "estimate_m": [NAN, NAN], "error_cm": [NAN, NAN],
                "convergence_time_s": NAN, "convergence_1cm_s": NAN, "first_entry_s": NAN,
                "convergence_axes_s": [NAN, NAN], "first_entry_axes_s": [NAN, NAN]}
    est, true = log[channel], log["truth_com"]
    late = t >= t[-1] - COM_WINDOW_S
    err = np.abs(est - true)
    moved = np.flatnonzero(np.any(np.abs(np.diff(true, axis=0)) > COM_CHANGE_M, axis=1))
    t_change = float(t[moved[-1] + 1]) if moved.size else 0.0
    return {"true_m": _floats(true[-1]), "estimate_m": _floats(np.median(est[late], axis=0)),
            "error_cm": _floats(100.0 * np.median(err[late], axis=0)),
            "convergence_time_s": _settled_since(t, err, COM_BAND_M, t_change),
            "convergence_1cm_s": _settled_since(t, err, (COM_TOLERANCE_M,) * 2, t_change),
            "first_entry_s": _first_entry(t, err, COM_BAND_M, t_change),
            "convergence_axes_s": [_settled_since(t, err[:, k:k + 1], COM_BAND_M[k:k + 1],
                                                  t_change) for k in range(2)],
            "first_entry_axes_s": [_first_entry(t, err[:, k:k + 1], COM_BAND_M[k:k + 1],
                                                t_change) for k in range(2)]}


def payload_metrics(log: RunLog, estimate: np.ndarray | None = None) -> dict:
    """``payload`` = {true_kg, estimate_kg, error_pct, detected_at_s} at the end of the run, of
    ``estimate`` (N,) kg (None: ``est_m_pyl``, the estimator that drives the controller)."""
    t = log["t"]
    if t.size == 0 or "est_m_pyl" not in log.data:
        return {"true_kg": NAN, "estimate_kg": NAN, "error_pct": NAN, "detected_at_s": NAN}
    est_series = log["est_m_pyl"] if estimate is None else estimate
    true, est = float(log["truth_m_pyl"][-1]), float(est_series[-1])
    detected = log["pyl_detected_at"][-1] if "pyl_detected_at" in log.data else NAN
    return {"true_kg": true, "estimate_kg": est,
            "error_pct": 100.0 * abs(est - true) / true if true > 0 else NAN,
            "detected_at_s": float(detected) if detected >= 0 else NAN}


def nan_to_none(v: Any) -> Any:
    """Copy of a metrics dict with NaN and inf replaced by ``None`` (JSON ``null``)."""
    if isinstance(v, dict):
        return {k: nan_to_none(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [nan_to_none(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def metrics_json(metrics: dict) -> str:
    """Strict JSON text of :func:`compute_metrics`' result (NaN and inf as ``null``)."""
    return json.dumps(nan_to_none(metrics), indent=2, allow_nan=False) + "\n"


def write_metrics(metrics: dict, path: Path) -> None:
    """Write :func:`metrics_json` to ``path``."""
    Path(path).write_text(metrics_json(metrics))


# --------------------------------------------------------------------------------------------
# The wrench estimator (controller.com.method), its sigmas and events

EVENT_MATCH_S = {"load": (-0.2, 1.0), "unload": (-0.2, 1.0), "impact": (0.2, 1.2)}
"""An event matches a disturbance when its time minus the disturbance's (load/unload start,
pendulum release) lies in this window, s: load/unload onsets are estimated from the start of the
0.2 s ramp; a released bob strikes about 0.5 s later."""


def _event_list(log: RunLog) -> list[dict]:
    """Events of the wrench estimator, [{kind, time_s, confirmed_s}] (time_s: the estimated
    onset; confirmed_s: the tick it was confirmed, i.e. when the controller acts on it)."""
    from scalf_casadi.estimation.events import EVENT_KINDS

    if log.n == 0 or "wrench_event" not in log.data:
        return []
    code, when = log["wrench_event"], log["wrench_event_time"]
    idx = np.flatnonzero(np.isfinite(code) & (code > 0.5))
    return [{"kind": EVENT_KINDS.get(int(round(code[i])), "unknown"),
             "time_s": float(when[i]) if when[i] >= 0 else float(log["t"][i]),
             "confirmed_s": float(log["t"][i])} for i in idx]


def _disturbances(cfg: ScenarioConfig) -> list[tuple[str, float]]:
    """(kind, time) of the scenario's disturbances the estimator should report."""
    out = []
    if cfg.payload.mass > 0 and cfg.payload.load_time > 0:
        out.append(("load", cfg.payload.load_time))
    if cfg.payload.mass > 0 and cfg.payload.unload_time >= 0:
        out.append(("unload", cfg.payload.unload_time))
    out += [("impact", imp.time) for imp in cfg.pendulum.impacts]
    return out


def event_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """``events`` (a list of {kind, time_s}) and ``false_events`` (those with no matching
    disturbance of their kind within :data:`EVENT_MATCH_S`) of the wrench estimator; only with
    ``controller.com.method = "wrench"`` (empty lists otherwise)."""
    if cfg.controller.com.method != "wrench":
        return {"events": [], "false_events": []}
    events = _event_list(log)
    dist = _disturbances(cfg)
    false = []
    for e in events:
        lo, hi = EVENT_MATCH_S.get(e["kind"], (0.0, 0.0))
        if not any(k == e["kind"] and lo <= e["time_s"] - t0 <= hi for k, t0 in dist):
            false.append(e)
    return {"events": events, "false_events": false}


def wrench_com_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """``com.method`` and ``com.sigma_cm`` [x, y] (final; NaN with the paper's method, which has
    none). The convergence at the paper's band is ``com.convergence_time_s`` (:func:`com_metrics`)."""
    method = cfg.controller.com.method
    sigma = [NAN, NAN]
    if method == "wrench" and log["t"].size and "wrench_sigma_com" in log.data:
        sigma = _floats(100.0 * log["wrench_sigma_com"][-1])
    return {"method": method, "sigma_cm": sigma}


def payload_position_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """``payload.position_estimate_m`` [x, y] (B; the wrench estimator's last payload change)
    and ``payload.position_error_m`` (its distance to ``payload.position``) where a payload was
    loaded and the wrench method is used; NaN otherwise (the paper's method is told the cabin
    position). With the wrench method ``payload.detected_at_s`` is the confirmation of its
    first load event (NaN if none)."""
    nan2 = {"position_estimate_m": [NAN, NAN], "position_error_m": NAN}
    if cfg.controller.com.method != "wrench":
        return nan2
    loads = [e for e in _event_list(log) if e["kind"] == "load"]
    nan2["detected_at_s"] = loads[0]["confirmed_s"] if loads else NAN
    if cfg.payload.mass <= 0 or log.n == 0:
        return nan2
    if "wrench_p_pyl" not in log.data or not np.all(np.isfinite(log["wrench_p_pyl"][-1])):
        return nan2
    p = log["wrench_p_pyl"][-1]
    if not np.any(p != 0):
        return nan2
    return {**nan2, "position_estimate_m": _floats(p),
            "position_error_m": float(np.linalg.norm(p - np.asarray(cfg.payload.position)))}


# --------------------------------------------------------------------------------------------
# What the wrench estimator must show (detection latency, impacts, calibration)

GRAVITY_MPS2 = 9.81
K_HALF = 1.8540746773013719
"""K(1/sqrt 2): a pendulum released from horizontal reaches the bottom after K sqrt(L / g)."""
CALIBRATION_SIGMAS = 2.0
"""The calibration counts the samples with |error| < 2 sigma."""
SHARE_SIGMAS = (1.0, 2.0)
"""metrics.json reports the shares within 1 and 2 sigma (``within_1sigma``, ``within_2sigma``)."""
MASS_SETTLE_S = 1.0
"""The mass calibration starts this long after the last change of the true payload mass, s."""


def event_latency_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """``load_latency_s`` and ``unload_latency_s``: the confirmation time of the first event of
    that kind matching the scenario's load (unload) within :data:`EVENT_MATCH_S`, minus the true
    load (unload) start, s (the delay until the controller acts on it); NaN when there is no such
    disturbance, the method is not ``wrench``, or the event was missed."""
    out = {"load_latency_s": NAN, "unload_latency_s": NAN}
    if cfg.controller.com.method != "wrench":
        return out
    events = _event_list(log)
    for kind, t0 in _disturbances(cfg):
        if kind not in ("load", "unload"):
            continue
        lo, hi = EVENT_MATCH_S[kind]
        hits = [e for e in events if e["kind"] == kind and lo <= e["time_s"] - t0 <= hi]
        if hits:
            out[f"{kind}_latency_s"] = float(hits[0]["confirmed_s"] - t0)
    return out


def strike_time(release_s: float, length_m: float) -> float:
    """Time the bob released from horizontal at ``release_s`` strikes the trunk, s."""
    return release_s + K_HALF * math.sqrt(length_m / GRAVITY_MPS2)


def impact_metrics(log: RunLog, cfg: ScenarioConfig) -> list[dict]:
    """``impacts``: per pendulum impact {release_s, strike_s, direction, recovery_s,
    mass_events}: ``recovery_s`` the time from the strike until both CoM axes are back within
    :data:`COM_BAND_M` (0.6 / 0.5 cm) and stay there up to the next strike (or the end of the
    run): 0 if they never leave it, NaN if not back; ``mass_events`` the load and unload events
    (the wrench method's) confirmed from the release to that window's end (should be 0)."""
    t = log["t"]
    imps = list(cfg.pendulum.impacts)
    if not imps or t.size == 0 or "est_com" not in log.data:
        return []
    err = np.abs(log["est_com"] - log["truth_com"])
    outside = np.any(err > np.asarray(COM_BAND_M), axis=1)
    strikes = [strike_time(i.time, cfg.pendulum.length) for i in imps]
    events = _event_list(log) if cfg.controller.com.method == "wrench" else []
    out = []
    for k, (imp, ts) in enumerate(zip(imps, strikes)):
        end = strikes[k + 1] if k + 1 < len(strikes) else float(t[-1])
        w = (t >= ts) & (t <= end)
        rec = NAN
        if np.any(w):
            bad = np.flatnonzero(outside & w)
            if bad.size == 0:
                rec = 0.0
            elif t[bad[-1]] < end and bad[-1] + 1 < t.size:
                rec = float(t[bad[-1] + 1] - ts)
        n_mass = sum(1 for e in events if e["kind"] in ("load", "unload")
                     and imp.time <= e["confirmed_s"] <= end)
        out.append({"release_s": float(imp.time), "strike_s": float(ts),
                    "direction": str(imp.direction), "recovery_s": rec, "mass_events": n_mass})
    return out


def payload_sigma(log: RunLog) -> np.ndarray:
    """The wrench estimator's standard deviation of its payload m - m_base per tick (N,) kg:
    ``wrench_sigma_pyl`` (the base's error included), or ``wrench_sigma_m`` in a log made
    before it was logged (NaN there)."""
    sig = log["wrench_sigma_pyl"] if "wrench_sigma_pyl" in log.data else None
    return sig if sig is not None and np.any(np.isfinite(sig)) else log["wrench_sigma_m"]


def calibration_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """Calibration of the wrench estimator's standard deviations (NaN with the paper's method):
    the share of the judged samples with |error| < k sigma for k = 1 and 2 (a Gaussian error
    with the reported sigma: 68 % and 95 %; all samples within 1 sigma says the sigma is too
    wide, not that the estimate is good).

    * ``com_within_1sigma``, ``com_within_2sigma`` [x, y] (``com_calibration`` is the 2 sigma
      one): samples after the CoM estimate's final convergence (``com.convergence_time_s`` from
      the last change of the true CoM, the paper's band), per axis; NaN if it never converged;
    * ``mass_within_1sigma``, ``mass_within_2sigma`` (``mass_calibration`` the 2 sigma one):
      samples from :data:`MASS_SETTLE_S` after the last change of the true payload mass,
      |m_pyl_est - m_pyl_true| against the payload's sigma (:func:`payload_sigma`; runs with
      a payload only).
    """
    out = {"com_calibration": [NAN, NAN], "mass_calibration": NAN,
           "com_within_1sigma": [NAN, NAN], "com_within_2sigma": [NAN, NAN],
           "mass_within_1sigma": NAN, "mass_within_2sigma": NAN}
    t = log["t"]
    if (cfg.controller.com.method != "wrench" or t.size == 0
            or "wrench_sigma_com" not in log.data):
        return out
    est, true = log["est_com"], log["truth_com"]
    err = np.abs(est - true)
    moved = np.flatnonzero(np.any(np.abs(np.diff(true, axis=0)) > COM_CHANGE_M, axis=1))
    t_change = float(t[moved[-1] + 1]) if moved.size else 0.0
    conv = _settled_since(t, err, COM_BAND_M, t_change)
    if math.isfinite(conv):
        w = t >= t_change + conv
        sig = log["wrench_sigma_com"][w]
        for k in SHARE_SIGMAS:
            out[f"com_within_{k:g}sigma"] = _floats(np.mean(err[w] < k * sig, axis=0))
    if cfg.payload.mass > 0 and "wrench_sigma_m" in log.data:
        sig_m = payload_sigma(log)
        m_true = log["truth_m_pyl"]
        changed = np.flatnonzero(np.abs(np.diff(m_true)) > 1e-6)
        t_m = float(t[changed[-1] + 1]) if changed.size else 0.0
        w = t >= t_m + MASS_SETTLE_S
        if np.any(w):
            e_m = np.abs(log["est_m_pyl"][w] - m_true[w])
            for k in SHARE_SIGMAS:
                out[f"mass_within_{k:g}sigma"] = float(np.mean(e_m < k * sig_m[w]))
    out["com_calibration"] = out[f"com_within_{CALIBRATION_SIGMAS:g}sigma"]
    out["mass_calibration"] = out[f"mass_within_{CALIBRATION_SIGMAS:g}sigma"]
    return out


# --------------------------------------------------------------------------------------------
# Both estimators side by side

ESTIMATOR_NAMES = ("paper", "wrench")
"""The CoM and mass estimators of the controller (``controller.com.method``)."""


def driving_method(log: RunLog, cfg: ScenarioConfig | None = None) -> str:
    """The estimator whose values the log's ``est_com`` / ``est_m_pyl`` hold: ``cfg``'s
    ``controller.com.method``, else ``log.meta['com_method']``, else (an older log) ``wrench``
    where ``est_com`` equals ``wrench_com`` on every tick and ``paper`` otherwise."""
    if cfg is not None:
        return cfg.controller.com.method
    if log.meta.get("com_method") in ESTIMATOR_NAMES:
        return str(log.meta["com_method"])
    if log.n and "wrench_com" in log.data:
        est, wr = log["est_com"], log["wrench_com"]
        if np.all(np.isfinite(est)) and np.array_equal(est, wr):
            return "wrench"
    return "paper"


def wrench_payload(log: RunLog, method: str) -> np.ndarray:
    """The wrench estimator's payload estimate per tick (N,) kg.

    Where the wrench estimator drives (``method``), ``est_m_pyl`` (its m - m_r, exact). Where the
    paper's drives, the log holds only the wrench estimator's total mass m, and its payload is
    rebuilt as m minus m at the estimated onset of its first load/unload event (the value the
    estimate was rolled back to; estimation/wrench.py refines its m_r later, so this is within a
    fraction of a kilogram of it), 0 before that event.
    """
    if method == "wrench" or log.n == 0 or "wrench_m" not in log.data:
        return log["est_m_pyl"]
    t, m = log["t"], log["wrench_m"]
    out = np.zeros_like(m)
    changes = [e for e in _event_list(log) if e["kind"] in ("load", "unload")]
    if changes:
        i0 = int(min(np.searchsorted(t, changes[0]["time_s"]), t.size - 1))
        i1 = int(np.searchsorted(t, changes[0]["confirmed_s"]))
        out[i1:] = m[i1:] - m[i0]
    return out


def estimator_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """``estimators``: the figures of each estimator the log holds, side by side (the same
    plant, seed and run): {name: {com_error_cm [x, y], com_convergence_time_s,
    payload_estimate_kg, payload_error_pct}} as :func:`com_metrics` and :func:`payload_metrics`
    compute them. The wrench estimator runs every tick whatever ``controller.com.method``, so
    its entry is always there; the paper's only when it drives (the log holds its estimate
    then only)."""
    method = cfg.controller.com.method
    series = {"wrench": ("wrench_com", wrench_payload(log, method))}
    if method == "paper":
        series["paper"] = ("est_com", log["est_m_pyl"])
    out = {}
    for name in ESTIMATOR_NAMES:
        if name not in series:
            continue
        channel, m_pyl = series[name]
        c, p = com_metrics(log, channel), payload_metrics(log, m_pyl)
        out[name] = {"com_error_cm": c["error_cm"],
                     "com_convergence_time_s": c["convergence_time_s"],
                     "payload_estimate_kg": p["estimate_kg"], "payload_error_pct": p["error_pct"]}
    return out


# --------------------------------------------------------------------------------------------
# The moving load (Sec. V-D): the CoM estimate at each waypoint

WAYPOINT_WINDOW_S = 1.0
"""The estimate at a waypoint is the median over the last second of its dwell."""
PCT_MIN_TRUTH_M = 0.005
"""Below this |true coordinate| a % error is not defined (reported as None)."""
WAYPOINT_NAMES = ("O", "1", "2", "3", "4", "O")
"""The waypoints of Fig. 9 (the default six); other counts are numbered from 0."""


def waypoint_windows(cfg: ScenarioConfig) -> list[tuple[float, float]]:
    """[start, end] of the last :data:`WAYPOINT_WINDOW_S` of each dwell (s), one per waypoint."""
    ml = cfg.moving_load
    period = ml.dwell + ml.move_time
    out = []
    for k in range(len(ml.waypoints)):
        end = k * period + ml.dwell
        if k == len(ml.waypoints) - 1:
            end = max(end, cfg.duration)
        out.append((max(k * period, end - WAYPOINT_WINDOW_S), end))
    return out


def waypoint_errors(t: np.ndarray, est: np.ndarray, true: np.ndarray,
                    cfg: ScenarioConfig) -> list[dict]:
    """The CoM estimate at each waypoint of a moving-load run, as V-D reports it (Fig. 10).

    Args:
        t: sample times (N,), s; est, true: the CoM estimate and the truth (N, 2), m, B.
        cfg: the run's configuration (its ``moving_load`` waypoints, dwell and move time).

    Returns:
        Per waypoint {waypoint, window_s, load_position_cm, estimate_cm, truth_cm, error_cm,
        error_pct}: medians over :func:`waypoint_windows`; ``error_pct`` [x, y] is
        100 |estimate - truth| / |truth| of the medians (None where |truth| <
        :data:`PCT_MIN_TRUTH_M`); a waypoint the run did not reach has ``estimate_cm`` None.
    """
    n = len(cfg.moving_load.waypoints)
    names = list(WAYPOINT_NAMES) if n == len(WAYPOINT_NAMES) else [str(k) for k in range(n)]
    wps = []
    for k, (a, b) in enumerate(waypoint_windows(cfg)):
        w = (t >= a) & (t <= b)
        if not np.any(w):
            wps.append({"waypoint": names[k], "window_s": [a, b], "estimate_cm": None})
            continue
        e_, tr = np.median(est[w], axis=0), np.median(true[w], axis=0)
        pct = [100.0 * abs(e_[i] - tr[i]) / abs(tr[i]) if abs(tr[i]) >= PCT_MIN_TRUTH_M
               else None for i in range(2)]
        wps.append({"waypoint": names[k], "window_s": [a, b],
                    "load_position_cm": [100.0 * v for v in cfg.moving_load.waypoints[k]],
                    "estimate_cm": [100.0 * float(v) for v in e_],
                    "truth_cm": [100.0 * float(v) for v in tr],
                    "error_cm": [100.0 * float(abs(e_[i] - tr[i])) for i in range(2)],
                    "error_pct": [None if p is None else float(p) for p in pct]})
    return wps


def largest_waypoint_error(wps: list[dict] | None) -> list[float | None]:
    """[x, y]: the largest ``error_pct`` over the waypoints of :func:`waypoint_errors` (None for
    an axis with no defined % error, and for both when a waypoint was not reached)."""
    if not wps or not all(w.get("estimate_cm") is not None for w in wps):
        return [None, None]
    out: list[float | None] = []
    for i in range(2):
        p = [w["error_pct"][i] for w in wps if w["error_pct"][i] is not None]
        out.append(max(p) if p else None)
    return out


def moving_load_metrics(log: RunLog, cfg: ScenarioConfig) -> dict:
    """``moving_load`` (runs with ``moving_load.enabled`` only): ``waypoints``
    (:func:`waypoint_errors` of the estimate that drives the controller) and
    ``waypoint_error_pct`` [x, y] (:func:`largest_waypoint_error`, NaN where undefined): the
    figure V-D judges (the paper's 15 % / 10 %)."""
    if not cfg.moving_load.enabled:
        return {}
    t = log["t"]
    wps = waypoint_errors(t, log["est_com"], log["truth_com"], cfg) if t.size else []
    worst = largest_waypoint_error(wps)
    return {"moving_load": {"waypoints": wps,
                            "waypoint_error_pct": [NAN if v is None else v for v in worst]}}
