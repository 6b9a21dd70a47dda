"""From the task results of ``scalf reproduce`` to the numbers of the report (``summary.json``).

:func:`analyze` turns the results (one dict per experiment, see
:func:`scalf_casadi.report.reproduce.extract`) into one section per Sec. V subsection, each with its
measured numbers next to the paper's (:mod:`scalf_casadi.report.paper`) and a list of *checks*: a
claim, the paper's figure, ours, and whether we match (True, False, or None where the paper gives
no legible number or the run is missing). Lengths are reported in cm, masses in kg.

Definitions (beyond ``sim/metrics.py``):

* V-A convergence: ``metrics.com.convergence_time_s`` (both axes within 1 cm to the end), from
  t = 0 and from the trot start; error: ``metrics.com.error_cm`` (median |error| over the last 2 s).
* V-A impacts: the bob strikes at release + ``K(1/sqrt 2) sqrt(L / g)`` (0.495 s for 0.7 m); the
  recovery is the time from the strike until both axes are within 1 cm of the truth up to the
  next strike (or the end), from the 100 Hz series (:func:`stats.recovery_time`); beside it, the
  time until both axes are back within 1 cm of their median over the second before the strike.
* V-B, V-C: five-number summaries of the estimate over the convergence horizon (1 kHz), eq. 25
  and 26 (:mod:`scalf_casadi.report.stats`); V-B's median error in % of the reference per axis.
* V-D waypoints: median estimate and truth over the last second of each dwell; the % error is
  |error| / |truth| per axis, not defined where the true coordinate is below 0.5 cm.
* V-D forces (Fig. 12): FR and RL vertical forces (MuJoCo) while both are scheduled in stance;
  mean and rms of f_FR - f_RL in the paper's window [2, 6] s and in the window where our c_x
  rises from zero ([dwell, dwell + move + 1] s = [5, 9] s with the defaults).
* V-E: identified mass = ``metrics.payload.estimate_kg`` at the end of the run; estimated CoM =
  median estimate over the 2 s before loading; detection delay = detection time - load time.
  The grid is given for the default ``controller.payload_id.method`` and for the paper's eq. 24
  (``"com-shift"``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from scalf_casadi.report import paper
from scalf_casadi.report.experiments import (
    VA_ADAPT,
    VA_NO_ADAPT,
    VA_PENDULUM,
    VB,
    VC_FORCE,
    VC_POSITION,
    VD_ADAPT,
    VD_NO_ADAPT,
    VE,
    VE_COMS,
    VE_MASSES_KG,
    VE_PAPER,
    Experiment,
)
from scalf_casadi.report.stats import (
    FiveNumber,
    convergence_error,
    percent_error,
    recovery_time,
    whisker_error,
)

GRAVITY = 9.81
K_HALF = 1.8540746773013719
"""K(1/sqrt 2): a pendulum released from horizontal reaches the bottom after K sqrt(L / g)."""
RECOVERY_TOLERANCE_M = 0.01
WAYPOINT_WINDOW_S = 1.0
"""Waypoint statistics use the last second of each dwell."""
PCT_MIN_TRUTH_M = 0.005
"""Below this |true coordinate| a % error is not defined (reported as None)."""
PRE_LOAD_WINDOW_S = 2.0
CM = 100.0


def _nan(x: Any) -> float:
    return float("nan") if x is None else float(x)


def _fin(x: Any) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def _ok(r: dict | None) -> bool:
    return r is not None and bool(r.get("metrics"))


def _check(section: str, claim: str, paper_text: str, ours: str, ok: bool | None) -> dict:
    return {"section": section, "claim": claim, "paper": paper_text, "ours": ours, "ok": ok}


def _fmt(x: Any, spec: str = ".2f", unit: str = "") -> str:
    return "n/a" if not _fin(x) else f"{format(float(x), spec)}{unit}"


def _summary(d: dict | None) -> FiveNumber | None:
    return FiveNumber(**d) if d else None


def _run_status(r: dict | None) -> dict:
    if r is None:
        return {"present": False, "ok": False, "fell": None, "error": "not run"}
    m = r.get("metrics") or {}
    return {"present": True, "ok": bool(r.get("ok")), "fell": m.get("fell", r.get("fell")),
            "completed": m.get("completed"), "error": r.get("error"),
            "wall_time_s": r.get("wall_time_s"), "sim_time_s": m.get("sim_time_s")}


def _horizon_errors(r: dict) -> dict:
    """eq. 25 and 26 per axis (cm), the five-number summaries (cm) and the reference (cm)."""
    h = r.get("horizon")
    if not h:
        return {}
    truth = [_nan(v) for v in h["truth"]]
    out: dict[str, Any] = {"start_s": h["start"], "truth_cm": [CM * v for v in truth]}
    for k, axis in enumerate("xy"):
        s = _summary(h[axis])
        out[f"summary_{axis}_cm"] = s.scaled(CM).to_dict()
        out[f"convergence_error_{axis}_cm"] = CM * convergence_error(s, truth[k])
        out[f"whisker_error_{axis}_cm"] = CM * whisker_error(s, truth[k])
        out[f"median_error_{axis}_pct"] = percent_error(s.median, truth[k])
    return out


def _series(r: dict, name: str) -> np.ndarray:
    return np.asarray(r["series"][name], dtype=float)


# --------------------------------------------------------------------------------------------
# V-A


def _strike_time(release: float, length: float) -> float:
    return release + K_HALF * math.sqrt(length / GRAVITY)


def analyze_va(results: dict, cfgs: dict) -> dict:
    ra, rn, rp = (results.get(e.id) for e in (VA_ADAPT, VA_NO_ADAPT, VA_PENDULUM))
    out: dict[str, Any] = {"runs": {e.id: _run_status(results.get(e.id))
                                    for e in (VA_ADAPT, VA_NO_ADAPT, VA_PENDULUM)}}
    checks = []
    if _ok(ra):
        cfg = cfgs[VA_ADAPT.id]
        com = ra["metrics"]["com"]
        conv = com["convergence_time_s"]
        trot = cfg.controller.gait.stand_time
        t, e5 = _series(ra, "t"), _series(ra, "est_com") - _series(ra, "truth_com")
        inside = np.flatnonzero(np.all(np.abs(e5) <= RECOVERY_TOLERANCE_M, axis=1))
        fig5 = {"first_within_1cm_s": float(t[inside[0]]) if inside.size else None,
                "true_cm": [CM * _nan(v) for v in com["true_m"]],
                "estimate_cm": [CM * _nan(v) for v in com["estimate_m"]],
                "error_cm": com["error_cm"], "convergence_time_s": conv,
                "convergence_after_trot_start_s": conv - trot if _fin(conv) else None,
                "trot_start_s": trot, "horizon": _horizon_errors(ra)}
        out["fig5"] = fig5
        checks.append(_check("V-A", "CoM found within 3 s (both axes within 1 cm to the end)",
                             "< 3 s", _fmt(conv, ".2f", " s") + " from t = 0",
                             _fin(conv) and conv <= paper.VA_CONVERGENCE_TIME_S))
        ex, ey = (_nan(v) for v in com["error_cm"])
        checks.append(_check("V-A", "error x (median abs error, last 2 s)", "< 0.6 cm",
                             _fmt(ex, ".2f", " cm"), ex < paper.VA_ERROR_CM[0]))
        checks.append(_check("V-A", "error y (median abs error, last 2 s)", "< 0.5 cm",
                             _fmt(ey, ".2f", " cm"), ey < paper.VA_ERROR_CM[1]))
    if _ok(ra) and _ok(rn):
        fig6 = {}
        for key, name in (("roll_deg", "roll"), ("pitch_deg", "pitch")):
            w, wo = _nan(ra["metrics"][key]["rms"]), _nan(rn["metrics"][key]["rms"])
            fig6[f"{name}_rms_deg"] = {"with": w, "without": wo,
                                       "ratio_with_over_without": w / wo if wo else None}
        ve_w = ra["metrics"]["velocity_mps"]["rms_error"]
        ve_wo = rn["metrics"]["velocity_mps"]["rms_error"]
        fig6["velocity_rms_error_mps"] = {"with": ve_w, "without": ve_wo}
        fig6["drift_m"] = {"with": _drift(ra, cfgs[VA_ADAPT.id]),
                           "without": _drift(rn, cfgs[VA_NO_ADAPT.id])}
        out["fig6"] = fig6
        for name in ("roll", "pitch"):
            d = fig6[f"{name}_rms_deg"]
            ratio = d["ratio_with_over_without"]
            checks.append(_check(
                "V-A", f"{name} oscillation drops with adaptation (rms with / without)",
                "'remarkably decreased' (Fig. 6, no number)",
                f"{_fmt(d['with'], '.3f')} / {_fmt(d['without'], '.3f')} deg = "
                f"{_fmt(ratio, '.2f')}", _fin(ratio) and ratio < 1.0))
        dw, dwo = fig6["drift_m"]["with"], fig6["drift_m"]["without"]
        checks.append(_check("V-A", "velocity drift drops with adaptation (distance drifted "
                             "while trotting in place)", "(issue: drops clearly)",
                             f"{_fmt(dw, '.2f')} m with, {_fmt(dwo, '.2f')} m without",
                             _fin(dw) and _fin(dwo) and dw < dwo))
    if _ok(rp):
        cfg = cfgs[VA_PENDULUM.id]
        t = _series(rp, "t")
        err = np.max(np.abs(_series(rp, "est_com") - _series(rp, "truth_com")), axis=1)
        speed = np.linalg.norm(_series(rp, "truth_v_H"), axis=1)
        strikes = [_strike_time(i.time, cfg.pendulum.length) for i in cfg.pendulum.impacts]
        impacts = []
        for k, (imp, ts) in enumerate(zip(cfg.pendulum.impacts, strikes)):
            end = strikes[k + 1] if k + 1 < len(strikes) else float(t[-1]) if t.size else ts
            w = (t >= ts) & (t <= end)
            before = (t >= ts - 1.0) & (t < ts)
            after = (t >= ts) & (t <= ts + 0.5)
            rec = recovery_time(t, err, ts, end, RECOVERY_TOLERANCE_M) if t.size else None
            # Beside the check: back within 1 cm of where the estimate was before the strike
            # (separates the recovery from the impact from a standing bias of the estimate).
            est = _series(rp, "est_com")
            pre = np.median(est[before], axis=0) if np.any(before) else None
            rec_pre = (recovery_time(t, np.max(np.abs(est - pre), axis=1), ts, end,
                                     RECOVERY_TOLERANCE_M) if pre is not None else None)
            impacts.append({
                "release_s": imp.time, "strike_s": ts, "direction": imp.direction,
                "peak_error_cm": CM * float(np.max(err[w])) if np.any(w) else None,
                "recovery_s": rec,
                "pre_impact_error_cm": (CM * float(np.median(err[before])) if np.any(before)
                                        else None),
                "recovery_to_pre_impact_s": rec_pre,
                "peak_speed_after_mps": float(np.max(speed[after])) if np.any(after) else None,
                "peak_speed_before_mps": float(np.max(speed[before])) if np.any(before) else None,
            })
        fell = rp["metrics"]["fell"]
        out["pendulum"] = {"impacts": impacts, "fell": fell,
                           "error_cm": rp["metrics"]["com"]["error_cm"]}
        for imp in impacts:
            rec = imp["recovery_s"]
            checks.append(_check(
                "V-A", f"back within 1 cm after the impact from the {imp['direction']} "
                f"(strike {imp['strike_s']:.2f} s)", "< 3 s",
                _fmt(rec, ".2f", " s") + f" (peak error {_fmt(imp['peak_error_cm'], '.1f')} cm)",
                _fin(rec) and rec <= paper.VA_RECOVERY_TIME_S))
        checks.append(_check("V-A", "no fall under the impacts", "no fall",
                             "fell" if fell else "no fall", not fell))
    out["checks"] = checks
    return out


def _drift(r: dict, cfg: Any) -> float | None:
    """Horizontal distance the trunk moved from the trot start to the end, m."""
    t, p = _series(r, "t"), _series(r, "truth_p_W")
    w = t >= cfg.controller.gait.stand_time
    if not np.any(w):
        return None
    p = p[w]
    return float(np.linalg.norm(p[-1] - p[0]))


# --------------------------------------------------------------------------------------------
# V-B, V-C


def analyze_vb(results: dict, cfgs: dict) -> dict:
    cases, checks = [], []
    for i, e in enumerate(VB, start=1):
        r = results.get(e.id)
        case = {"id": e.id, "case": i, "reference_cm": [CM * v for v in
                                                        cfgs[e.id].plant.com_offset[:2]],
                "run": _run_status(r)}
        if _ok(r) and r.get("horizon"):
            case.update(_horizon_errors(r))
            px, py = case["median_error_x_pct"], case["median_error_y_pct"]
            checks.append(_check(
                "V-B", f"case {i} {_xy(case['reference_cm'], '.0f')} cm: median error within 10 % "
                "of the reference", "< 10 %", f"x {_fmt(px, '.1f')} %, y {_fmt(py, '.1f')} %",
                _fin(px) and _fin(py) and px < paper.VB_MEDIAN_ERROR_PCT
                and py < paper.VB_MEDIAN_ERROR_PCT))
        else:
            checks.append(_check("V-B", f"case {i}: median error within 10 %", "< 10 %",
                                 "run missing or failed", None))
        cases.append(case)
    return {"cases": cases, "checks": checks}


def _xy(v: list, spec: str = ".2f") -> str:
    return f"[{_fmt(v[0], spec)}, {_fmt(v[1], spec)}]"


def analyze_vc(results: dict, cfgs: dict) -> dict:
    rows, checks = [], []
    for kind, exps in (("force", VC_FORCE), ("position", VC_POSITION)):
        for k, e in enumerate(exps):
            r, cfg = results.get(e.id), cfgs[e.id]
            row: dict[str, Any] = {
                "id": e.id, "kind": kind, "force_mean_n": cfg.noise.force_mean,
                "force_std_n": cfg.noise.force_std, "position_std_mm": 1e3 * cfg.noise.position_std,
                "run": _run_status(r)}
            if kind == "force":
                row["paper_error_cm"] = list(paper.TABLE2_FORCE_ERROR_CM[k])
                row["paper_whisker_cm"] = list(paper.TABLE2_FORCE_WHISKER_CM[k])
            else:
                row["paper_error_cm"] = row["paper_whisker_cm"] = None
            label = (f"force sigma {cfg.noise.force_std:g} N" if kind == "force" else
                     f"position sigma {1e3 * cfg.noise.position_std:g} mm")
            if _ok(r) and r.get("horizon"):
                row.update(_horizon_errors(r))
                row["force_residual_n"] = r.get("force_residual")
                ours = [row["convergence_error_x_cm"], row["convergence_error_y_cm"]]
                wsk = [row["whisker_error_x_cm"], row["whisker_error_y_cm"]]
                if kind == "force":
                    pe, pw = row["paper_error_cm"], row["paper_whisker_cm"]
                    checks.append(_check(
                        "V-C", f"{label}: convergence error (eq. 25) no worse than the paper",
                        _xy(pe) + " cm", _xy(ours) + " cm",
                        all(_fin(o) and o <= p for o, p in zip(ours, pe))))
                    checks.append(_check(
                        "V-C", f"{label}: whisker error (eq. 26) no worse than the paper",
                        _xy(pw) + " cm", _xy(wsk) + " cm",
                        all(_fin(o) and o <= p for o, p in zip(wsk, pw))))
                else:
                    checks.append(_check("V-C", f"{label}: convergence error (eq. 25)",
                                         "not legible in our copy", _xy(ours) + " cm", None))
            else:
                checks.append(_check("V-C", f"{label}: errors", "", "run missing or failed",
                                     None))
            rows.append(row)
    return {"rows": rows, "checks": checks}


# --------------------------------------------------------------------------------------------
# V-D


def waypoint_windows(cfg: Any) -> list[tuple[float, float]]:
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


def _force_stats(forces: dict, window: tuple[float, float]) -> dict:
    t = np.asarray(forces["t"])
    a, b = (np.asarray(forces[k][leg]) for k, leg in (("fz", "FR"), ("fz", "RL")))
    both = (np.asarray(forces["stance"]["FR"]) > 0.5) & (np.asarray(forces["stance"]["RL"]) > 0.5)
    w = both & (t >= window[0]) & (t <= window[1])
    if not np.any(w):
        return {"window_s": list(window), "mean_diff_n": None, "rms_diff_n": None,
                "mean_fr_n": None, "mean_rl_n": None}
    d = a[w] - b[w]
    return {"window_s": list(window), "mean_diff_n": float(np.mean(d)),
            "rms_diff_n": float(np.sqrt(np.mean(d * d))), "mean_fr_n": float(np.mean(a[w])),
            "mean_rl_n": float(np.mean(b[w]))}


def rising_window(cfg: Any) -> tuple[float, float]:
    """The window in which our c_x rises from zero (the first move, plus 1 s), s."""
    ml = cfg.moving_load
    return (ml.dwell, ml.dwell + ml.move_time + 1.0)


def analyze_vd(results: dict, cfgs: dict) -> dict:
    rw, rn = results.get(VD_ADAPT.id), results.get(VD_NO_ADAPT.id)
    cfg = cfgs[VD_ADAPT.id]
    out: dict[str, Any] = {"runs": {e.id: _run_status(results.get(e.id))
                                    for e in (VD_ADAPT, VD_NO_ADAPT)}}
    checks = []
    if _ok(rw):
        t, est, true = _series(rw, "t"), _series(rw, "est_com"), _series(rw, "truth_com")
        names = ["O", "1", "2", "3", "4", "O"] if len(cfg.moving_load.waypoints) == 6 else [
            str(k) for k in range(len(cfg.moving_load.waypoints))]
        wps = []
        for k, (a, b) in enumerate(waypoint_windows(cfg)):
            w = (t >= a) & (t <= b)
            if not np.any(w):
                wps.append({"waypoint": names[k], "window_s": [a, b], "estimate_cm": None})
                continue
            e_, tr = np.median(est[w], axis=0), np.median(true[w], axis=0)
            pct = [percent_error(e_[i], tr[i]) if abs(tr[i]) >= PCT_MIN_TRUTH_M else None
                   for i in range(2)]
            wps.append({"waypoint": names[k], "window_s": [a, b],
                        "load_position_cm": [CM * v for v in cfg.moving_load.waypoints[k]],
                        "estimate_cm": [CM * v for v in e_], "truth_cm": [CM * v for v in tr],
                        "error_cm": [CM * abs(e_[i] - tr[i]) for i in range(2)],
                        "error_pct": pct})
        out["waypoints"] = wps
        span = float(np.ptp(true[:, 0])) if true.size else 0.0
        out["truth_com_range_x_cm"] = CM * span
        for wp in wps:
            if wp.get("estimate_cm") is None:
                checks.append(_check("V-D", f"waypoint {wp['waypoint']}", "", "not reached", None))
                continue
            px, py = wp["error_pct"]
            okx = px is None or px < paper.VD_ERROR_PCT[0]
            oky = py is None or py < paper.VD_ERROR_PCT[1]
            checks.append(_check(
                "V-D", f"waypoint {wp['waypoint']} (truth {_xy(wp['truth_cm'])} cm): estimate "
                "within 15 % x, 10 % y", "< 15 % x, < 10 % y",
                f"x {_fmt(px, '.1f', ' %') if px is not None else 'n/a (truth ~0)'}, "
                f"y {_fmt(py, '.1f', ' %') if py is not None else 'n/a (truth ~0)'}; "
                f"abs error {_xy(wp['error_cm'])} cm",
                None if px is None and py is None else bool(okx and oky)))
    if _ok(rw) and _ok(rn):
        fig11 = {}
        for key, name in (("roll_deg", "roll"), ("pitch_deg", "pitch")):
            w, wo = _nan(rw["metrics"][key]["rms"]), _nan(rn["metrics"][key]["rms"])
            fig11[f"{name}_rms_deg"] = {"with": w, "without": wo,
                                        "ratio_with_over_without": w / wo if wo else None}
        vw = [_nan(v) for v in rw["metrics"]["velocity_mps"]["rms_error"]]
        vwo = [_nan(v) for v in rn["metrics"]["velocity_mps"]["rms_error"]]
        for i, name in enumerate(("vx", "vy")):
            fig11[f"{name}_rms_error_mps"] = {"with": vw[i], "without": vwo[i],
                                              "ratio_with_over_without":
                                              vw[i] / vwo[i] if vwo[i] else None}
        out["fig11"] = fig11
        for name, unit in (("roll", "deg"), ("pitch", "deg"), ("vx", "m/s"), ("vy", "m/s")):
            d = fig11[f"{name}_rms_deg" if unit == "deg" else f"{name}_rms_error_mps"]
            ratio = d["ratio_with_over_without"]
            checks.append(_check(
                "V-D", f"{name} {'oscillation' if unit == 'deg' else 'tracking error'} drops "
                "with adaptation (rms with / without)", "'significantly reduced' (Fig. 11)",
                f"{_fmt(d['with'], '.3f')} / {_fmt(d['without'], '.3f')} {unit} = "
                f"{_fmt(ratio, '.2f')}", _fin(ratio) and ratio < 1.0))
        if rw.get("forces") and rn.get("forces"):
            windows = {"paper": paper.VD_FORCE_WINDOW_S, "rising": rising_window(cfg)}
            fig12 = {name: {"with": _force_stats(rw["forces"], win),
                            "without": _force_stats(rn["forces"], win)}
                     for name, win in windows.items()}
            out["fig12"] = fig12
            d = fig12["rising"]
            w, wo = d["with"]["rms_diff_n"], d["without"]["rms_diff_n"]
            checks.append(_check(
                "V-D", f"FR vs RL force discrepancy drops with adaptation (rms f_FR - f_RL in "
                f"common stance, {d['with']['window_s'][0]:g}-{d['with']['window_s'][1]:g} s)",
                "'remarkably decreased' (Fig. 12)",
                f"{_fmt(w, '.0f')} N with, {_fmt(wo, '.0f')} N without",
                _fin(w) and _fin(wo) and w < wo))
    out["checks"] = checks
    return out


# --------------------------------------------------------------------------------------------
# V-E


def analyze_ve(results: dict, cfgs: dict) -> dict:
    """Table 3 twice: the default identification method and the paper's eq. 24."""
    out: dict[str, Any] = {}
    checks: list[dict] = []
    for key, exps in (("default", VE), ("eq24", VE_PAPER)):
        method = cfgs[exps[0].id].controller.payload_id.method
        grid = _payload_grid(results, cfgs, exps)
        counts, grid_checks = _payload_checks(grid, f"{method}" + (
            ", the paper's eq. 24" if key == "eq24" else ", default"))
        out[key] = {"method": method, "grid": grid, "counts": counts}
        checks += grid_checks
    out["checks"] = checks
    return out


def _payload_grid(results: dict, cfgs: dict, exps: tuple[Experiment, ...]) -> list[dict]:
    by_case = {(tuple(cfgs[e.id].plant.com_offset[:2]), cfgs[e.id].payload.mass): e
               for e in exps}
    grid = []
    for i, (cx, cy) in enumerate(VE_COMS, start=1):
        row = {"reference_cm": [CM * cx, CM * cy],
               "paper_estimate_cm": list(paper.TABLE3_EST_COMS_CM[i - 1]), "cases": []}
        pre = []
        for j, m in enumerate(VE_MASSES_KG):
            e = by_case[((cx, cy), m)]
            r, cfg = results.get(e.id), cfgs[e.id]
            case = {"id": e.id, "mass_kg": m, "paper_kg": paper.TABLE3_IDENTIFIED_KG[i - 1][j],
                    "paper_error_pct": paper.table3_error_pct()[i - 1][j],
                    "run": _run_status(r)}
            if _ok(r):
                p = r["metrics"]["payload"]
                est = p["estimate_kg"]
                identified = _fin(est) and est > 0
                case["identified_kg"] = est if identified else None
                case["error_pct"] = percent_error(est, m) if identified else None
                det = p["detected_at_s"]
                load = cfg.payload.load_time
                case["detected_at_s"] = det
                case["detection_delay_s"] = det - load if _fin(det) else None
                case["fell"] = r["metrics"]["fell"]
                case["payload_applied"] = bool(np.nanmax(_series(r, "truth_m_pyl")) > 0.0)
                t, c = _series(r, "t"), _series(r, "est_com")
                w = (t >= load - PRE_LOAD_WINDOW_S) & (t < load)
                if np.any(w):
                    pre.append(np.median(c[w], axis=0))
            row["cases"].append(case)
        row["estimate_cm"] = ([CM * float(v) for v in np.median(pre, axis=0)] if pre else None)
        grid.append(row)
    return grid


def _payload_checks(grid: list[dict], label: str) -> tuple[dict, list[dict]]:
    cases = [c for row in grid for c in row["cases"]]
    run = [c for c in cases if "identified_kg" in c]
    n, n_run = len(cases), len(run)
    errors = [c["error_pct"] for c in run]
    ok_err = [e for e in errors if _fin(e)]
    within_bound = sum(1 for e in ok_err if e <= paper.TABLE3_BOUND_PCT)
    within_most = sum(1 for e in ok_err if e <= paper.TABLE3_MOST_PCT)
    delays = [c["detection_delay_s"] for c in run]
    ok_delay = [d for d in delays if _fin(d)]
    falls = [bool(c["fell"]) for c in run]
    counts = {"cases": n, "run": n_run, "identified": len(ok_err),
              "within_12_pct": within_bound, "within_8_pct": within_most,
              "max_error_pct": max(ok_err) if ok_err else None,
              "detected": len(ok_delay),
              "max_detection_delay_s": max(ok_delay) if ok_delay else None,
              "fell": sum(falls)}

    def verdict(all_good: bool) -> bool | None:
        """False as soon as a run case fails; None while cases are missing; else True."""
        if not n_run:
            return None
        if not all_good:
            return False
        return True if n_run == n else None

    missing = "" if n_run == n else f" ({n - n_run} of {n} cases not run)"
    paper_most = sum(1 for r in paper.table3_error_pct() for e in r if e <= paper.TABLE3_MOST_PCT)
    checks = [
        _check("V-E", f"[{label}] every payload case identified within 12 %",
               "max 12.23 % (20 cases)",
               f"{within_bound} of {n_run} within 12 % (max "
               f"{_fmt(counts['max_error_pct'], '.1f')} %){missing}",
               verdict(within_bound == n_run)),
        _check("V-E", f"[{label}] most payload cases within 8 %",
               f"'mostly within 8 %' ({paper_most} of 20)", f"{within_most} of {n_run}{missing}",
               (within_most > n / 2) if n_run == n else None),
        _check("V-E", f"[{label}] load detected within 1 s of loading (issue)", "(no number)",
               f"{len(ok_delay)} of {n_run} detected, max delay "
               f"{_fmt(counts['max_detection_delay_s'], '.2f', ' s')}{missing}",
               verdict(len(ok_delay) == n_run
                       and all(d <= paper.DETECTION_DELAY_S for d in ok_delay))),
        _check("V-E", f"[{label}] the gait never stops (no fall)", "uninterrupted",
               f"{sum(falls)} of {n_run} runs fell{missing}", verdict(not any(falls))),
    ]
    return counts, checks


# --------------------------------------------------------------------------------------------


def analyze(results: dict[str, dict], exps: tuple[Experiment, ...],
            duration_scale: float = 1.0) -> dict:
    """The report's numbers by section, the checks, and the failed runs.

    Args:
        results: task results by experiment id (missing ids are reported as not run).
        exps: the experiments that were run.
        duration_scale: the factor the durations were scaled by.
    """
    from scalf_casadi.report.experiments import EXPERIMENTS

    cfgs = {e.id: e.config(duration_scale) for e in EXPERIMENTS}
    ran = {e.id for e in exps}
    results = {k: v for k, v in results.items() if k in ran}
    sections = {"V-A": analyze_va(results, cfgs), "V-B": analyze_vb(results, cfgs),
                "V-C": analyze_vc(results, cfgs), "V-D": analyze_vd(results, cfgs),
                "V-E": analyze_ve(results, cfgs)}
    failed = [{"id": k, "error": r.get("error")} for k, r in results.items() if not r.get("ok")]
    fell = [k for k, r in results.items() if (r.get("metrics") or {}).get("fell")]
    checks = [c for s in sections.values() for c in s["checks"]]
    return {"sections": sections, "checks": checks, "failed": failed, "fell": fell,
            "not_run": sorted({e.id for e in EXPERIMENTS} - ran),
            "runs": {k: {"ok": r.get("ok"), "error": r.get("error"),
                         "wall_time_s": r.get("wall_time_s"), "metrics": r.get("metrics"),
                         "horizon": r.get("horizon"),
                         "force_residual": r.get("force_residual")}
                     for k, r in results.items()}}
