"""From the task results of ``scalf reproduce`` to the numbers of the report (``summary.json``).

:func:`analyze` groups the runs by column and case (the seeds of a case together), then turns
each column into one section per Sec. V subsection plus the held-out set, each with its numbers
next to the paper's (:mod:`scalf_casadi.report.paper`) and a list of *checks*. Lengths are in cm,
masses in kg.

**Checks.** Each check has a claim, the paper's figure, ours, whether it is met (True, False, or
None where the runs are missing), the column, the set (``"tuning"`` or ``"held-out"``) and a
*kind* (:data:`KINDS`):

* (a) the paper's number with the paper's method (``stance_window = [0, 1]``,
  ``steady_time = 0``; Table 3: eq. 24 sampled once the estimate has settled);
* (b) the paper's number with our method (the tuned stance window and wait, ``impulse``);
* (c) direction only (better with adaptation than without);
* (d) our own criteria (no fall, detection delay, unloading).

**Seeds.** A case run over several seeds is judged by its worst seed (a missing or unconverged
seed is the worst); the report gives the median and the worst. Over the held-out cases the same.

Definitions (beyond ``sim/metrics.py``):

* Convergence (the paper's band): both axes within 0.6 cm (x) and 0.5 cm (y) of the truth from
  then to the end of the run (:func:`stats.convergence_time`, 1 kHz), counted from the trot
  start (the estimator starts there; 0.5 s after t = 0). Error: median |error| over the last 2 s.
* V-A impacts: the bob strikes at release + ``K(1/sqrt 2) sqrt(L / g)`` (0.495 s for 0.7 m); the
  recovery is the time from the strike until both axes are back within the paper's band up to the
  next strike (or the end), from the 100 Hz series; beside it the recovery to within 1 cm.
* V-B, V-C: five-number summaries of the estimate over the convergence horizon (1 kHz), eq. 25
  and 26; V-B's median error in % of the reference per axis; how many distinct values c_x takes
  over the horizon and when it last changed. V-C is two-sided: each level within a factor 2 of
  the paper's, and the paper's rise of eps_x with sigma.
* V-D waypoints: median estimate and truth over the last second of each dwell; the % error is
  |error| / |truth| per axis, not defined where the true coordinate is below 0.5 cm.
* V-D forces (Fig. 12): FR and RL vertical forces while both are scheduled in stance.
* V-E: identified mass = the estimate just before unloading; after unloading, the estimate at the
  end of the run should be back within 12 % of the mass of zero; detection delays from the logged
  detection times.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np

from scalf_casadi.report import paper
from scalf_casadi.report.experiments import (
    COLUMNS,
    HO_COMS,
    HO_PAYLOADS,
    HO_PAYLOADS_FRESH,
    HO_PAYLOADS_WIDE,
    VB_COMS,
    VC_FORCE,
    VC_POSITION,
    VC_WRENCH,
    VD_SPEEDS,
    VE_COMS,
    VE_MASSES_KG,
    Experiment,
    ve_id,
    ve_wrench_id,
)
from scalf_casadi.report.stats import (
    PAPER_BAND_M,
    FiveNumber,
    convergence_error,
    percent_error,
    seed_stats,
    whisker_error,
)

KINDS = {"a": "the paper's number, the paper's method",
         "b": "the paper's number, our method",
         "c": "direction only (better with adaptation than without)",
         "d": "our own criteria"}
"""The four kinds of checks, in headline order."""
GRAVITY = 9.81
K_HALF = 1.8540746773013719
"""K(1/sqrt 2): a pendulum released from horizontal reaches the bottom after K sqrt(L / g)."""
RECOVERY_TOLERANCE_M = 0.01
WAYPOINT_WINDOW_S = 1.0
PCT_MIN_TRUTH_M = 0.005
"""Below this |true coordinate| a % error is not defined (reported as None)."""
PRE_LOAD_WINDOW_S = 2.0
VC_FACTOR = 2.0
"""V-C two-sided band: ours within [paper / 2, paper x 2]."""
UNLOAD_BOUND_PCT = 12.0
"""After unloading the estimate is back within this % of the mass of zero (our criterion)."""
CM = 100.0
METHOD_KIND = {"paper": "a", "tuned": "b", "wrench": "b"}
METHODS = ("paper", "tuned", "wrench")
"""The CoM estimators side by side: the paper's (faithful), ours on the paper's family (tuned),
and the wrench estimator."""

# The wrench estimator's own criteria (kind d).
WRENCH_BAND_TIME_S = 1.5
"""Both axes within 0.6 / 0.5 cm <= 1.5 s after the trot starts, to the end."""
WRENCH_ERROR_CM = 0.5
"""Final error per axis, cm."""
WRENCH_MASS_PCT = 3.0
"""Mass error, worst case, % of the payload."""
WRENCH_POSITION_CM = 3.0
"""Payload position error, cm."""
WRENCH_LATENCY_S = 0.3
"""Load and unload confirmed within this of the truth, s."""
WRENCH_IMPACT_RECOVERY_S = 1.0
"""The CoM back in the band within this after each strike, s."""
WRENCH_CALIBRATION = 0.9
"""After convergence |error| < 2 sigma in at least this fraction of the samples."""


def _nan(x: Any) -> float:
    return float("nan") if x is None else float(x)


def _fin(x: Any) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def _ok(r: dict | None) -> bool:
    return r is not None and bool(r.get("metrics"))


def _fmt(x: Any, spec: str = ".2f", unit: str = "") -> str:
    return "n/a" if not _fin(x) else f"{format(float(x), spec)}{unit}"


def _xy(v: Any, spec: str = ".2f") -> str:
    if v is None:
        return "n/a"
    return f"[{_fmt(v[0], spec)}, {_fmt(v[1], spec)}]"


def _ms(st: dict, spec: str = ".2f", unit: str = "") -> str:
    """'median (worst w, n seeds)' or the one value."""
    if st["n"] <= 1:
        return _fmt(st["median"], spec, unit) if st["n_missing"] == 0 else "n/a"
    w = _fmt(st["worst"], spec, unit) if st["worst"] is not None else "n/a"
    return f"{_fmt(st['median'], spec, unit)} (worst {w}, n = {st['n']})"


SECTION_SET = {"V-A": "tuning", "V-B": "paper's case", "V-C": "tuning (V-A's CoM)",
               "V-D": "paper's case", "V-E": "paper's case", "held-out": "held-out"}
"""Which set a section's cases belong to (V-E: one of its cells, the ``payload`` scenario's,
was a tuning case)."""
SEEN_SET = "held-out, seen"
"""Set of a held-out draw whose figures were looked at while an estimator was worked on (it no
longer counts in the held-out headline; a fresh draw replaces it)."""


def _check(section: str, claim: str, paper_text: str, ours: str, ok: bool | None, kind: str,
           set_: str | None = None) -> dict:
    return {"section": section, "claim": claim, "paper": paper_text, "ours": ours, "ok": ok,
            "kind": kind, "set": set_ or SECTION_SET[section]}


def _method_label(method: str) -> str:
    return {"paper": "paper's method", "tuned": "our method", "none": "no adaptation",
            "wrench": "wrench estimator (ours)"}[method]


def _series(r: dict, name: str) -> np.ndarray:
    return np.asarray(r["series"][name], dtype=float)


def _summary(d: dict | None) -> FiveNumber | None:
    return FiveNumber(**d) if d else None


def _run_status(r: dict | None) -> dict:
    if r is None:
        return {"present": False, "ok": False, "fell": None, "error": "not run"}
    m = r.get("metrics") or {}
    return {"present": True, "ok": bool(r.get("ok")), "fell": m.get("fell", r.get("fell")),
            "completed": m.get("completed"), "error": r.get("error"),
            "wall_time_s": r.get("wall_time_s"), "sim_time_s": m.get("sim_time_s")}


class Group:
    """The runs of one column by case id (seeds in order), with their configs."""

    def __init__(self, results: dict, cfgs: dict, runs: list[Experiment]) -> None:
        self.runs: dict[str, list[tuple[Experiment, dict | None, Any]]] = defaultdict(list)
        for e in sorted(runs, key=lambda e: e.seed):
            self.runs[e.base].append((e, results.get(e.id), cfgs[e.id]))

    def has(self, base: str) -> bool:
        return base in self.runs

    def all(self, base: str) -> list[tuple[Experiment, dict | None, Any]]:
        return self.runs.get(base, [])

    def results(self, base: str) -> list[dict | None]:
        return [r for _, r, _ in self.all(base)]

    def first(self, base: str) -> tuple[dict | None, Any]:
        """The first run that worked (else the first run, else (None, None))."""
        for _, r, c in self.all(base):
            if _ok(r):
                return r, c
        items = self.all(base)
        return (items[0][1], items[0][2]) if items else (None, None)

    def status(self, base: str) -> dict:
        return {e.id: _run_status(r) for e, r, _ in self.all(base)}


def _horizon_errors(r: dict) -> dict:
    """eq. 25 and 26 per axis (cm), the five-number summaries (cm), the reference (cm) and how
    the estimate moved over the horizon."""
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
        out[f"changes_{axis}"] = h.get(f"changes_{axis}")
        out[f"single_value_{axis}"] = bool(s.lo == s.hi)
    return out


def _com_run(r: dict | None) -> dict:
    """Error (cm, last 2 s) and the paper-band convergence of one run."""
    if not _ok(r):
        return {"error_cm": [None, None], "convergence_s": None, "fell": None}
    com = r["metrics"]["com"]
    band = r.get("band") or {}
    return {"error_cm": [com["error_cm"][0], com["error_cm"][1]],
            "estimate_cm": [CM * _nan(v) for v in com["estimate_m"]],
            "true_cm": [CM * _nan(v) for v in com["true_m"]],
            "convergence_s": band.get("convergence_after_trot_s"),
            "convergence_from_t0_s": band.get("convergence_s"),
            "convergence_1cm_s": com.get("convergence_1cm_s", com.get("convergence_time_s")),
            "fell": r["metrics"]["fell"], "calibration": com.get("calibration"),
            "sigma_cm": com.get("sigma_cm"),
            "false_events": len(r["metrics"].get("false_events") or [])}


# --------------------------------------------------------------------------------------------
# V-A


def _strike_time(release: float, length: float) -> float:
    return release + K_HALF * math.sqrt(length / GRAVITY)


def _band_error(est: np.ndarray, true: np.ndarray) -> np.ndarray:
    """max over axes of |error| / band (<= 1 inside the paper's band)."""
    return np.max(np.abs(est - true) / np.asarray(PAPER_BAND_M), axis=1)


def _pendulum(r: dict, cfg: Any) -> dict:
    from scalf_casadi.report.stats import recovery_time

    t = _series(r, "t")
    est, true = _series(r, "est_com"), _series(r, "truth_com")
    err = np.max(np.abs(est - true), axis=1)
    berr = _band_error(est, true)
    strikes = [_strike_time(i.time, cfg.pendulum.length) for i in cfg.pendulum.impacts]
    impacts = []
    for k, (imp, ts) in enumerate(zip(cfg.pendulum.impacts, strikes)):
        end = strikes[k + 1] if k + 1 < len(strikes) else float(t[-1]) if t.size else ts
        w = (t >= ts) & (t <= end)
        before = (t >= ts - 1.0) & (t < ts)
        impacts.append({
            "release_s": imp.time, "strike_s": ts, "direction": imp.direction,
            "peak_error_cm": CM * float(np.max(err[w])) if np.any(w) else None,
            "pre_impact_error_cm": CM * float(np.median(err[before])) if np.any(before) else None,
            "recovery_band_s": recovery_time(t, berr, ts, end, 1.0) if t.size else None,
            "recovery_1cm_s": (recovery_time(t, err, ts, end, RECOVERY_TOLERANCE_M)
                               if t.size else None)})
    return {"impacts": impacts, "fell": r["metrics"]["fell"]}


def analyze_va(g: Group) -> dict:
    out: dict[str, Any] = {"runs": {}, "methods": {}}
    checks = []
    for method, base, pend in (("paper", "va-paper", "va-pendulum-paper"),
                               ("tuned", "va-tuned", "va-pendulum-tuned"),
                               ("wrench", "va-wrench", "va-pendulum-wrench")):
        if not g.has(base):
            continue
        kind = METHOD_KIND[method]
        out["runs"].update(g.status(base))
        runs = [_com_run(r) for r in g.results(base)]
        conv = seed_stats([c["convergence_s"] for c in runs])
        ex = seed_stats([c["error_cm"][0] for c in runs])
        ey = seed_stats([c["error_cm"][1] for c in runs])
        m = {"runs": runs, "convergence_s": conv, "error_x_cm": ex, "error_y_cm": ey,
             "convergence_1cm_s": seed_stats([c.get("convergence_1cm_s") for c in runs])}
        lab = _method_label(method)
        met = _fin(conv["worst"]) and conv["worst"] <= paper.VA_CONVERGENCE_TIME_S
        checks.append(_check("V-A", f"CoM found within 3 s of the trot start (both axes within "
                             f"0.6 / 0.5 cm to the end), {lab}", "< 3 s", _ms(conv, ".2f", " s"),
                             met if runs else None, kind))
        checks.append(_check("V-A", f"error x (median abs, last 2 s), {lab}", "< 0.6 cm",
                             _ms(ex, ".2f", " cm"), _fin(ex["worst"])
                             and ex["worst"] < paper.VA_ERROR_CM[0], kind))
        checks.append(_check("V-A", f"error y (median abs, last 2 s), {lab}", "< 0.5 cm",
                             _ms(ey, ".2f", " cm"), _fin(ey["worst"])
                             and ey["worst"] < paper.VA_ERROR_CM[1], kind))
        if g.has(pend):
            out["runs"].update(g.status(pend))
            pends = [(_pendulum(r, c) if _ok(r) else None) for _, r, c in g.all(pend)]
            m["pendulum"] = pends
            good = [p for p in pends if p]
            if good:
                for k, imp in enumerate(good[0]["impacts"]):
                    rec = seed_stats([p["impacts"][k]["recovery_band_s"] for p in good]
                                     + [None] * (len(pends) - len(good)))
                    checks.append(_check(
                        "V-A", f"back within 0.6 / 0.5 cm within 3 s of the impact from the "
                        f"{imp['direction']}, {lab}", "< 3 s", _ms(rec, ".2f", " s"),
                        _fin(rec["worst"]) and rec["worst"] <= paper.VA_RECOVERY_TIME_S, kind))
                fell = sum(bool(p["fell"]) for p in good)
                checks.append(_check("V-A", f"no fall under the pendulum impacts, {lab}",
                                     "no fall", f"{fell} of {len(pends)} fell",
                                     fell == 0 and len(good) == len(pends), "d"))
        out["methods"][method] = m
        if method == "wrench":
            checks += _wrench_com_checks("V-A", runs, "V-A CoM", "tuning")
            for case in (pend, "va-push100-wrench"):
                if g.has(case):
                    out["runs"].update(g.status(case))
                    checks += _wrench_impact_checks(case, g.results(case))
    # Direction (c): the paper's method against no adaptation.
    wb = "va-paper" if g.has("va-paper") else "va-tuned"
    if g.has(wb) and g.has("va-no-adapt"):
        out["runs"].update(g.status("va-no-adapt"))
        fig6: dict[str, Any] = {"with_method": "paper" if wb == "va-paper" else "tuned"}
        rw, rn = g.results(wb), g.results("va-no-adapt")
        for key, name in (("roll_deg", "roll"), ("pitch_deg", "pitch")):
            ratios = [(_nan(a["metrics"][key]["rms"]) / _nan(b["metrics"][key]["rms"]))
                      if _ok(a) and _ok(b) else None for a, b in zip(rw, rn)]
            fig6[f"{name}_rms_deg"] = {
                "with": seed_stats([a["metrics"][key]["rms"] if _ok(a) else None for a in rw]),
                "without": seed_stats([b["metrics"][key]["rms"] if _ok(b) else None
                                       for b in rn]),
                "ratio": seed_stats(ratios)}
        fig6["drift_mps"] = {"with": seed_stats([_drift_speed(a, c) if _ok(a) else None
                                                 for _, a, c in g.all(wb)]),
                             "without": seed_stats([_drift_speed(b, c) if _ok(b) else None
                                                    for _, b, c in g.all("va-no-adapt")])}
        out["fig6"] = fig6
        for name in ("roll", "pitch"):
            ratio = fig6[f"{name}_rms_deg"]["ratio"]
            checks.append(_check("V-A", f"{name} oscillation drops with adaptation (rms with / "
                                 "without)", "'remarkably decreased' (Fig. 6)",
                                 _ms(ratio, ".2f"), _fin(ratio["worst"]) and ratio["worst"] < 1,
                                 "c"))
        dw, dwo = fig6["drift_mps"]["with"], fig6["drift_mps"]["without"]
        checks.append(_check("V-A", "velocity drift drops with adaptation (mean drift speed in "
                             "place, distance / trotting time: a run that falls counts until "
                             "its fall)", "(issue: drops clearly)",
                             f"{_ms(dw, '.3f', ' m/s')} with, {_ms(dwo, '.3f', ' m/s')} without",
                             _fin(dw["worst"]) and _fin(dwo["median"])
                             and dw["worst"] < dwo["median"], "c"))
    out["checks"] = checks
    return out


def _drift_speed(r: dict, cfg: Any) -> float | None:
    """Horizontal distance the trunk moved from the trot start to the end of the run (or its
    fall), divided by that time, m/s: a baseline that falls early is not a small drift."""
    t, p = _series(r, "t"), _series(r, "truth_p_W")
    w = t >= cfg.controller.gait.stand_time
    if np.count_nonzero(w) < 2:
        return None
    t, p = t[w], p[w]
    return float(np.linalg.norm(p[-1] - p[0]) / (t[-1] - t[0]))


# --------------------------------------------------------------------------------------------
# V-B, V-C


def analyze_vb(g: Group) -> dict:
    out: dict[str, Any] = {"methods": {}}
    checks = []
    for method in METHODS:
        cases = []
        for i, (x, y) in enumerate(VB_COMS, start=1):
            base = f"vb-{method}-com{i}"
            if not g.has(base):
                continue
            r, cfg = g.first(base)
            case: dict[str, Any] = {"id": base, "case": i, "reference_cm": [CM * x, CM * y],
                                    "runs": g.status(base)}
            if _ok(r) and r.get("horizon"):
                case.update(_horizon_errors(r))
                case["convergence_s"] = (r.get("band") or {}).get("convergence_after_trot_s")
                px, py = case["median_error_x_pct"], case["median_error_y_pct"]
                single = [a for a in "xy" if case[f"single_value_{a}"]]
                note = f"; box of {', '.join(single)} is one value" if single else ""
                checks.append(_check(
                    "V-B", f"case {i} {_xy(case['reference_cm'], '.0f')} cm: median error within "
                    f"10 % of the reference, {_method_label(method)}", "< 10 %",
                    f"x {_fmt(px, '.1f')} %, y {_fmt(py, '.1f')} %{note}",
                    _fin(px) and _fin(py) and px < paper.VB_MEDIAN_ERROR_PCT
                    and py < paper.VB_MEDIAN_ERROR_PCT, METHOD_KIND[method]))
            else:
                checks.append(_check("V-B", f"case {i}: median error within 10 %, "
                                     f"{_method_label(method)}", "< 10 %",
                                     "run missing or failed", None, METHOD_KIND[method]))
            cases.append(case)
        if cases:
            out["methods"][method] = cases
    out["checks"] = checks
    return out


def analyze_vc(g: Group) -> dict:
    rows, checks = [], []
    wrench_force = tuple(e for e in VC_WRENCH if "force" in e.tags)
    wrench_pos = tuple(e for e in VC_WRENCH if "position" in e.tags)
    for kind_, exps in (("force", VC_FORCE), ("position", VC_POSITION),
                        ("force", wrench_force), ("position", wrench_pos)):
        for k, e in enumerate(exps):
            if not g.has(e.base):
                continue
            r0, cfg = g.first(e.base)
            row: dict[str, Any] = {
                "id": e.base, "kind": kind_, "force_mean_n": cfg.noise.force_mean,
                "force_std_n": cfg.noise.force_std,
                "position_std_mm": 1e3 * cfg.noise.position_std, "runs": g.status(e.base),
                "method": e.method}
            if kind_ == "force":
                row["paper_error_cm"] = list(paper.TABLE2_FORCE_ERROR_CM[
                    paper.TABLE2_FORCE_STD_N.index(cfg.noise.force_std)])
                row["paper_whisker_cm"] = list(paper.TABLE2_FORCE_WHISKER_CM[
                    paper.TABLE2_FORCE_STD_N.index(cfg.noise.force_std)])
            else:
                row["paper_error_cm"] = row["paper_whisker_cm"] = None
            per = [_horizon_errors(r) if _ok(r) and r.get("horizon") else {}
                   for r in g.results(e.base)]
            for q in ("convergence_error", "whisker_error"):
                for a in "xy":
                    row[f"{q}_{a}_cm"] = seed_stats([p.get(f"{q}_{a}_cm") for p in per])
            row["summaries"] = [p.get("summary_x_cm") and {"x": p["summary_x_cm"],
                                                           "y": p["summary_y_cm"]}
                                for p in per]
            res = [r.get("force_residual") for r in g.results(e.base) if _ok(r)]
            row["force_residual_n"] = {
                "mean": seed_stats([x.get("mean") for x in res if x])["median"],
                "std": seed_stats([x.get("std") for x in res if x])["median"]}
            if kind_ == "force" and e.method == "wrench":
                label = f"force sigma {cfg.noise.force_std:g} N, wrench estimator"
                med = [row[f"convergence_error_{a}_cm"]["median"] for a in "xy"]
                worst = [row[f"convergence_error_{a}_cm"]["worst"] for a in "xy"]
                pv = row["paper_error_cm"]
                checks.append(_check(
                    "V-C", f"{label}: eq. 25 error no larger than the paper's (worst over "
                    f"{len(per)} seeds)", _xy(pv) + " cm", f"{_xy(med)} cm (worst {_xy(worst)})",
                    all(_fin(o) and o <= p for o, p in zip(worst, pv))
                    if all(_fin(o) for o in worst) else None, "b"))
            elif kind_ == "force":
                label = f"force sigma {cfg.noise.force_std:g} N"
                for q, pk, name in (("convergence_error", "paper_error_cm", "eq. 25"),
                                    ("whisker_error", "paper_whisker_cm", "eq. 26")):
                    med = [row[f"{q}_{a}_cm"]["median"] for a in "xy"]
                    pv = row[pk]
                    ok = all(_fin(o) and p / VC_FACTOR <= o <= p * VC_FACTOR
                             for o, p in zip(med, pv))
                    checks.append(_check(
                        "V-C", f"{label}: {name} error within a factor {VC_FACTOR:g} of the "
                        "paper's (two-sided; median over seeds)", _xy(pv) + " cm",
                        f"{_xy(med)} cm (worst "
                        f"{_xy([row[f'{q}_{a}_cm']['worst'] for a in 'xy'])})",
                        ok if all(_fin(o) for o in med) else None, "a"))
            rows.append(row)
    out: dict[str, Any] = {"rows": rows}
    force = [r for r in rows if r["kind"] == "force" and r["method"] == "paper"]
    if len(force) >= 2:
        sig = [r["force_std_n"] for r in force]
        ours = [r["convergence_error_x_cm"]["median"] for r in force]
        pap = [r["paper_error_cm"][0] for r in force]
        trend = {"sigma_n": sig, "ours_x_cm": ours, "paper_x_cm": pap}
        if all(_fin(v) for v in ours):
            slope = float(np.polyfit(sig, ours, 1)[0]) * 100.0
            ratio = ours[-1] / ours[0] if ours[0] > 0 else None
            trend.update(slope_cm_per_100n=slope, ratio_last_first=ratio,
                         paper_slope_cm_per_100n=float(np.polyfit(sig, pap, 1)[0]) * 100.0,
                         paper_ratio_last_first=pap[-1] / pap[0])
            ok = _fin(ratio) and ratio >= 0.5 * trend["paper_ratio_last_first"] and slope > 0
            checks.append(_check(
                "V-C", "eps_x rises with the force noise as in Table 2 (ratio "
                f"sigma {sig[-1]:g} N / {sig[0]:g} N at least half the paper's)",
                f"{pap[0]:.2f} -> {pap[-1]:.2f} cm (x {trend['paper_ratio_last_first']:.1f}; "
                f"slope {trend['paper_slope_cm_per_100n']:.2f} cm per 100 N)",
                f"{_fmt(ours[0])} -> {_fmt(ours[-1])} cm (x {_fmt(ratio, '.1f')}; slope "
                f"{slope:.2f} cm per 100 N)", bool(ok), "a"))
        out["trend"] = trend
    out["checks"] = checks
    return out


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


def _waypoints(r: dict, cfg: Any) -> list[dict]:
    t, est, true = _series(r, "t"), _series(r, "est_com"), _series(r, "truth_com")
    n = len(cfg.moving_load.waypoints)
    names = ["O", "1", "2", "3", "4", "O"] if n == 6 else [str(k) for k in range(n)]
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
                    "error_cm": [CM * abs(e_[i] - tr[i]) for i in range(2)], "error_pct": pct})
    return wps


def analyze_vd(g: Group) -> dict:
    out: dict[str, Any] = {"runs": {}, "speeds": {}}
    checks = []
    for speed, (vx, vy) in VD_SPEEDS.items():
        for method in METHODS:
            base = f"vd-{method}-{speed}"
            if not g.has(base):
                continue
            out["runs"].update(g.status(base))
            per = [(_waypoints(r, c) if _ok(r) else None) for _, r, c in g.all(base)]
            out["speeds"].setdefault(speed, {})[method] = {"command_mps": [vx, vy],
                                                           "waypoints": per}
            worst = {"x": [], "y": []}
            for wps in per:
                if wps is None:
                    worst["x"].append(None)
                    worst["y"].append(None)
                    continue
                px = [w["error_pct"][0] for w in wps if w.get("estimate_cm") is not None
                      and w["error_pct"][0] is not None]
                py = [w["error_pct"][1] for w in wps if w.get("estimate_cm") is not None
                      and w["error_pct"][1] is not None]
                reached = all(w.get("estimate_cm") is not None for w in wps)
                worst["x"].append(max(px) if px and reached else None)
                worst["y"].append(max(py) if py and reached else None)
            sx, sy = seed_stats(worst["x"]), seed_stats(worst["y"])
            checks.append(_check(
                "V-D", f"trot [{vx:g}, {vy:g}] m/s: every waypoint within 15 % x, 10 % y, "
                f"{_method_label(method)}", "< 15 % x, < 10 % y",
                f"largest x {_ms(sx, '.1f', ' %')}, y {_ms(sy, '.1f', ' %')}",
                _fin(sx["worst"]) and _fin(sy["worst"]) and sx["worst"] < paper.VD_ERROR_PCT[0]
                and sy["worst"] < paper.VD_ERROR_PCT[1], METHOD_KIND[method]))
    wb = "vd-paper-vx02" if g.has("vd-paper-vx02") else "vd-tuned-vx02"
    if g.has(wb) and g.has("vd-none-vx02"):
        out["runs"].update(g.status("vd-none-vx02"))
        rw, cfg = g.first(wb)
        rn, _ = g.first("vd-none-vx02")
        if _ok(rw) and _ok(rn):
            fig11: dict[str, Any] = {"with_method": wb.split("-")[1]}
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
                    f"{_fmt(ratio, '.2f')}", _fin(ratio) and ratio < 1.0, "c"))
            if rw.get("forces") and rn.get("forces"):
                windows = {"paper": paper.VD_FORCE_WINDOW_S, "rising": rising_window(cfg)}
                fig12 = {name: {"with": _force_stats(rw["forces"], win),
                                "without": _force_stats(rn["forces"], win)}
                         for name, win in windows.items()}
                out["fig12"] = fig12
                d = fig12["rising"]
                w, wo = d["with"]["rms_diff_n"], d["without"]["rms_diff_n"]
                checks.append(_check(
                    "V-D", "FR vs RL force discrepancy drops with adaptation (rms f_FR - f_RL in "
                    f"common stance, {d['with']['window_s'][0]:g}-{d['with']['window_s'][1]:g} s)",
                    "'remarkably decreased' (Fig. 12)",
                    f"{_fmt(w, '.0f')} N with, {_fmt(wo, '.0f')} N without",
                    _fin(w) and _fin(wo) and w < wo, "c"))
    out["checks"] = checks
    return out


# --------------------------------------------------------------------------------------------
# V-E and the held-out payloads


def payload_case(r: dict | None, cfg: Any) -> dict:
    """Identification, unloading and detection of one payload run."""
    case: dict[str, Any] = {"run": _run_status(r), "mass_kg": cfg.payload.mass}
    if not _ok(r):
        return case
    t, est = _series(r, "t"), _series(r, "est_m_pyl")
    load, unload = cfg.payload.load_time, cfg.payload.unload_time
    before_unload = t < unload if unload >= 0 else np.ones(t.size, bool)
    m_id = float(est[before_unload][-1]) if np.any(before_unload) else None
    identified = _fin(m_id) and m_id > 0
    case["identified_kg"] = m_id if identified else None
    case["error_pct"] = percent_error(m_id, cfg.payload.mass) if identified else None
    det = _series(r, "pyl_detected_at") if "pyl_detected_at" in r["series"] else np.array([])
    times = sorted({float(v) for v in det if v >= 0})
    loads = [d for d in times if d >= load and (unload < 0 or d < unload)]
    case["detection_delay_s"] = loads[0] - load if loads else None
    case["fell"] = r["metrics"]["fell"]
    wrench = cfg.controller.com.method == "wrench"
    case["method"] = cfg.controller.com.method
    if wrench:  # the wrench estimator: a missed payload is a 100 % error, not a missing one
        pm = r["metrics"]["payload"]
        m_id = m_id if _fin(m_id) else 0.0
        case["identified_kg"] = m_id
        case["error_pct"] = percent_error(m_id, cfg.payload.mass)
        case["detection_delay_s"] = pm.get("load_latency_s")
        pe = pm.get("position_error_m")
        case["position_error_cm"] = CM * pe if _fin(pe) else None
        case["mass_calibration"] = pm.get("mass_calibration")
        case["false_events"] = len(r["metrics"].get("false_events") or [])
    if _fin(case.get("identified_kg")):
        case["error_kg"] = abs(case["identified_kg"] - cfg.payload.mass)
    case["payload_applied"] = bool(np.nanmax(_series(r, "truth_m_pyl")) > 0.0)
    c = _series(r, "est_com")
    w = (t >= load - PRE_LOAD_WINDOW_S) & (t < load)
    case["pre_load_com_cm"] = [CM * float(v) for v in np.median(c[w], axis=0)] if np.any(w) \
        else None
    if unload >= 0:
        unl = [d for d in times if d >= unload]
        case["unload_detection_delay_s"] = unl[0] - unload if unl else None
        if wrench:
            case["unload_detection_delay_s"] = r["metrics"]["payload"].get("unload_latency_s")
        case["after_unload_kg"] = float(est[-1])
        case["after_unload_pct"] = 100.0 * abs(float(est[-1])) / cfg.payload.mass
    return case


def _payload_checks(cases: list[dict], label: str, kind: str, set_: str,
                    with_unload: bool) -> tuple[dict, list[dict]]:
    n = len(cases)
    run = [c for c in cases if "identified_kg" in c]
    n_run = len(run)
    errs = [c["error_pct"] for c in run]
    fin = [e for e in errs if _fin(e)]
    within_bound = sum(1 for e in fin if e <= paper.TABLE3_BOUND_PCT)
    within_most = sum(1 for e in fin if e <= paper.TABLE3_MOST_PCT)
    delays = [c["detection_delay_s"] for c in run]
    falls = sum(bool(c["fell"]) for c in run)
    counts = {"cases": n, "run": n_run, "identified": len(fin), "within_12_pct": within_bound,
              "within_8_pct": within_most,
              "error_pct": seed_stats(errs + [None] * (n - n_run)),
              "detection_delay_s": seed_stats(delays + [None] * (n - n_run)), "fell": falls}
    missing = "" if n_run == n else f" ({n - n_run} of {n} not run)"
    done = n_run == n and n > 0
    paper_most = sum(1 for r in paper.table3_error_pct() for e in r if e <= paper.TABLE3_MOST_PCT)
    checks = [
        _check("held-out" if set_ in ("held-out", SEEN_SET) else "V-E",
               f"[{label}] every payload identified within 12 %", "max 12.23 % (20 cases)",
               f"{within_bound} of {n} within 12 % (median "
               f"{_fmt(counts['error_pct']['median'], '.1f')} %, worst "
               f"{_fmt(counts['error_pct']['worst'], '.1f')} %){missing}",
               (within_bound == n) if done else None, kind, set_),
        _check("held-out" if set_ in ("held-out", SEEN_SET) else "V-E",
               f"[{label}] most payloads within 8 %", f"'mostly within 8 %' ({paper_most} of 20)",
               f"{within_most} of {n}{missing}", (within_most > n / 2) if done else None, kind,
               set_),
        _check("held-out" if set_ in ("held-out", SEEN_SET) else "V-E",
               f"[{label}] load detected within 1 s of loading", "(no number)",
               f"{sum(_fin(d) for d in delays)} of {n} detected, worst delay "
               f"{_fmt(counts['detection_delay_s']['worst'], '.2f', ' s')}{missing}",
               (all(_fin(d) and d <= paper.DETECTION_DELAY_S for d in delays) if done
                else None), "d", set_),
        _check("held-out" if set_ in ("held-out", SEEN_SET) else "V-E",
               f"[{label}] the gait never stops (no fall)", "uninterrupted",
               f"{falls} of {n_run} runs fell{missing}", (falls == 0) if done else None, "d",
               set_),
    ]
    if with_unload:
        after = [c.get("after_unload_pct") for c in run]
        udel = [c.get("unload_detection_delay_s") for c in run]
        counts["after_unload_pct"] = seed_stats(after + [None] * (n - n_run))
        counts["unload_detection_delay_s"] = seed_stats(udel + [None] * (n - n_run))
        checks += [
            _check("V-E", f"[{label}] after unloading the estimate is back within 12 % of the "
                   "mass of zero", "(method described, no number)",
                   f"{sum(1 for a in after if _fin(a) and a <= UNLOAD_BOUND_PCT)} of {n} (worst "
                   f"{_fmt(counts['after_unload_pct']['worst'], '.1f')} %){missing}",
                   (all(_fin(a) and a <= UNLOAD_BOUND_PCT for a in after) if done else None),
                   "d", set_),
            _check("V-E", f"[{label}] unload detected within 1 s", "(no number)",
                   f"{sum(_fin(d) for d in udel)} of {n} detected, worst delay "
                   f"{_fmt(counts['unload_detection_delay_s']['worst'], '.2f', ' s')}{missing}",
                   (all(_fin(d) and d <= paper.DETECTION_DELAY_S for d in udel) if done
                    else None), "d", set_)]
    return counts, checks


def analyze_ve(g: Group) -> dict:
    """Table 3 twice: the paper's eq. 24 (kind a) and our impulse method (kind b)."""
    out: dict[str, Any] = {}
    checks: list[dict] = []
    for key, eq24 in (("eq24", True), ("default", False), ("wrench", None)):
        grid, cases = [], []
        method = None
        for i, (cx, cy) in enumerate(VE_COMS, start=1):
            row: dict[str, Any] = {"reference_cm": [CM * cx, CM * cy],
                                   "paper_estimate_cm": list(paper.TABLE3_EST_COMS_CM[i - 1]),
                                   "cases": []}
            pre = []
            for j, m in enumerate(VE_MASSES_KG):
                base = ve_wrench_id(i, m) if eq24 is None else ve_id(i, m, eq24)
                if not g.has(base):
                    continue
                per = [payload_case(r, c) for _, r, c in g.all(base)]
                method = g.all(base)[0][2].controller.payload_id.method
                c0 = dict(per[0])
                c0.update(id=base, paper_kg=paper.TABLE3_IDENTIFIED_KG[i - 1][j],
                          paper_error_pct=paper.table3_error_pct()[i - 1][j], seeds=per)
                if len(per) > 1:  # the worst seed stands for the case
                    errs = seed_stats([p.get("error_pct") for p in per])
                    c0["error_pct_seeds"] = errs
                    worst = max((p for p in per if _fin(p.get("error_pct"))),
                                key=lambda p: p["error_pct"], default=None)
                    if errs["n_missing"]:
                        c0["identified_kg"] = c0["error_pct"] = None
                    elif worst is not None:
                        c0["identified_kg"], c0["error_pct"] = (worst["identified_kg"],
                                                                worst["error_pct"])
                    for k2 in ("after_unload_pct", "unload_detection_delay_s",
                               "detection_delay_s", "position_error_cm"):
                        st = seed_stats([p.get(k2) for p in per])
                        c0[k2] = st["worst"]
                    c0["fell"] = any(p.get("fell") for p in per)
                row["cases"].append(c0)
                cases.append(c0)
                if c0.get("pre_load_com_cm"):
                    pre.append(c0["pre_load_com_cm"])
            row["estimate_cm"] = [float(v) for v in np.median(pre, axis=0)] if pre else None
            if row["cases"]:
                grid.append(row)
        if not cases:
            continue
        label = {True: "com-shift, the paper's eq. 24 (settled)", False: "impulse, ours",
                 None: "wrench estimator, position not told"}[eq24]
        counts, ch = _payload_checks(cases, label, "a" if eq24 else "b", "paper's case", True)
        out[key] = {"method": method, "grid": grid, "counts": counts, "label": label}
        checks += ch
        if eq24 is None:
            flat = [p for c in cases for p in c.get("seeds", [c])]
            # The wrench estimator's event test and friction prior were tuned on these runs
            # (friction-aware balance, docs/wrench-evaluation.md): a tuning set for it.
            crit, crit_checks = _wrench_payload_checks(flat, "Table 3, 20 cases", "V-E", "tuning")
            out[key]["wrench_criteria"] = crit
            checks += crit_checks
    out["checks"] = checks
    return out


def analyze_heldout(g: Group) -> dict:
    out: dict[str, Any] = {"com": {}, "payload": {}}
    checks = []
    for method in METHODS:
        cases = []
        for k, c in enumerate(HO_COMS, start=1):
            base = f"ho-com{k}-{method}"
            if g.has(base):
                runs = [_com_run(r) for r in g.results(base)]
                cases.append({"id": base, "com_cm": [CM * c[0], CM * c[1]], "runs": runs,
                              "status": g.status(base)})
        if not cases:
            continue
        flat = [r for c in cases for r in c["runs"]]
        ex = seed_stats([r["error_cm"][0] for r in flat])
        ey = seed_stats([r["error_cm"][1] for r in flat])
        conv = seed_stats([r["convergence_s"] for r in flat])
        out["com"][method] = {"cases": cases, "error_x_cm": ex, "error_y_cm": ey,
                              "convergence_s": conv,
                              "fell": sum(bool(r["fell"]) for r in flat)}
        kind, lab = METHOD_KIND[method], _method_label(method)
        n = len(flat)
        checks += [
            _check("held-out", f"{len(cases)} held-out CoMs: error x < 0.6 cm, {lab}",
                   "< 0.6 cm", f"median {_fmt(ex['median'])} cm, worst {_fmt(ex['worst'])} cm; "
                   f"{sum(1 for v in ex['values'] if _fin(v) and v < 0.6)} of {n} met",
                   _fin(ex["worst"]) and ex["worst"] < paper.VA_ERROR_CM[0], kind, "held-out"),
            _check("held-out", f"{len(cases)} held-out CoMs: error y < 0.5 cm, {lab}",
                   "< 0.5 cm", f"median {_fmt(ey['median'])} cm, worst {_fmt(ey['worst'])} cm; "
                   f"{sum(1 for v in ey['values'] if _fin(v) and v < 0.5)} of {n} met",
                   _fin(ey["worst"]) and ey["worst"] < paper.VA_ERROR_CM[1], kind, "held-out"),
            _check("held-out", f"{len(cases)} held-out CoMs: within 0.6 / 0.5 cm within 3 s of "
                   f"the trot start, to the end, {lab}", "< 3 s",
                   f"median {_fmt(conv['median'])} s, worst "
                   f"{_fmt(conv['worst']) if conv['n_missing'] == 0 else 'not converged'}"
                   f" s; {sum(1 for v in conv['values'] if _fin(v) and v <= 3.0)} of {n} met",
                   _fin(conv["worst"]) and conv["worst"] <= paper.VA_CONVERGENCE_TIME_S, kind,
                   "held-out")]
        if method == "wrench":
            checks += _wrench_com_checks("held-out", flat, f"{len(cases)} held-out CoMs",
                                     "held-out")
    for key, prefix, suffix, draws in (("eq24", "ho", "eq24", HO_PAYLOADS),
                                       ("impulse", "ho", "impulse", HO_PAYLOADS),
                                       ("wrench", "ho", "wrench", HO_PAYLOADS),
                                       ("impulse150", "ho150", "impulse", HO_PAYLOADS_WIDE),
                                       ("wrench150", "ho150", "wrench", HO_PAYLOADS_WIDE),
                                       ("wrench150f", "ho150f", "wrench", HO_PAYLOADS_FRESH)):
        eq24 = key == "eq24"
        # The second 0-150 kg draw was looked at while the wrench estimator was worked on
        # (2026-12-15): its wrench figures are reported apart, the fresh draw judges.
        set_ = SEEN_SET if key == "wrench150" else "held-out"
        cases = []
        for k, case in enumerate(draws, start=1):
            base = f"{prefix}-pyl{k}-{suffix}"
            if g.has(base):
                for _, r, cfg in g.all(base):
                    pc = payload_case(r, cfg)
                    pc.update(id=base, position_cm=[CM * v for v in case["position"]],
                              com_cm=[CM * v for v in case["com"]])
                    cases.append(pc)
        if not cases:
            continue
        label = "held-out" + {"ho": "", "ho150": " 0-150 kg", "ho150f": " 0-150 kg, fresh draw"}[
            prefix] + (" (seen in development)" if set_ == SEEN_SET else "") + ", " + {
            "eq24": "com-shift, the paper's eq. 24 (cabin told)", "impulse": "impulse, ours",
            "wrench": "wrench estimator, position not told"}[suffix]
        counts, ch = _payload_checks(cases, label, "a" if eq24 else "b", set_,
                                     suffix == "wrench")
        out["payload"][key] = {"cases": cases, "counts": counts, "label": label}
        checks += ch
        if suffix == "wrench":
            crit, crit_checks = _wrench_payload_checks(cases, label, "held-out", set_)
            out["payload"][key]["wrench_criteria"] = crit
            checks += crit_checks
    out["decision"] = _decision(out)
    out["checks"] = checks
    return out


# --------------------------------------------------------------------------------------------
# The wrench estimator's own criteria (kind d) and the default decision


def _wrench_com_checks(section: str, runs: list[dict], label: str, set_: str) -> list[dict]:
    """Band <= 1.5 s after the trot start, final error <= 0.5 cm, calibration >= 90 %."""
    n = len(runs)
    if not n:
        return []
    conv = seed_stats([r["convergence_s"] for r in runs])
    ex = seed_stats([r["error_cm"][0] for r in runs])
    ey = seed_stats([r["error_cm"][1] for r in runs])
    cal = [r.get("calibration") or [None, None] for r in runs]
    cx = seed_stats([c[0] for c in cal])
    cy = seed_stats([c[1] for c in cal])
    lab = f"[wrench criteria] {label}"
    return [
        _check(section, f"{lab}: both axes within 0.6 / 0.5 cm <= {WRENCH_BAND_TIME_S:g} s after "
               "the trot start, to the end", f"(ours: <= {WRENCH_BAND_TIME_S:g} s; paper < 3 s)",
               f"median {_fmt(conv['median'])} s, worst "
               f"{_fmt(conv['worst']) if not conv['n_missing'] else 'not converged'}; "
               f"{sum(1 for v in conv['values'] if _fin(v) and v <= WRENCH_BAND_TIME_S)} of {n} "
               "met",
               _fin(conv["worst"]) and conv["worst"] <= WRENCH_BAND_TIME_S, "d", set_),
        _check(section, f"{lab}: final error <= {WRENCH_ERROR_CM:g} cm per axis",
               f"(ours: <= {WRENCH_ERROR_CM:g} cm)",
               f"x median {_fmt(ex['median'])}, worst {_fmt(ex['worst'])} cm; y median "
               f"{_fmt(ey['median'])}, worst {_fmt(ey['worst'])} cm",
               _fin(ex["worst"]) and _fin(ey["worst"]) and max(ex["worst"], ey["worst"])
               <= WRENCH_ERROR_CM, "d", set_),
        _check(section, f"{lab}: calibrated, |error| < 2 sigma in >= "
               f"{100 * WRENCH_CALIBRATION:.0f} % of the samples after convergence (per axis)",
               f"(ours: >= {100 * WRENCH_CALIBRATION:.0f} %)",
               f"x median {_fmt(_pct(cx['median']), '.0f')} %, lowest "
               f"{_fmt(_pct(_lowest(cx)), '.0f')} %; y median {_fmt(_pct(cy['median']), '.0f')} %, "
               f"lowest {_fmt(_pct(_lowest(cy)), '.0f')} % (n/a: not converged)",
               _fin(_lowest(cx)) and _fin(_lowest(cy)) and min(_lowest(cx), _lowest(cy))
               >= WRENCH_CALIBRATION, "d", set_)]


def _pct(v: Any) -> float | None:
    return 100.0 * v if _fin(v) else None


def _lowest(st: dict) -> float | None:
    """The smallest value of a seed_stats (None if a value is missing)."""
    vals = st["values"]
    if st["n_missing"] or not vals:
        return None
    return float(min(vals))


def _wrench_impact_checks(case: str, results: list[dict | None]) -> list[dict]:
    """No load / unload event for an impact; the CoM back in the band <= 1 s after each."""
    good = [r for r in results if _ok(r)]
    n = len(results)
    imps = [imp for r in good for imp in (r["metrics"].get("impacts") or [])]
    n_mass = sum(int(i.get("mass_events") or 0) for i in imps)
    rec = seed_stats([i.get("recovery_s") for i in imps])
    falls = sum(bool(r["metrics"]["fell"]) for r in good)
    what = "100 kg pushes" if "push100" in case else "V-A pendulum strikes (50 kg)"
    done = len(good) == n and n > 0
    return [
        _check("V-A", f"[wrench criteria] {what}: no load or unload event ({len(imps)} strikes "
               f"over {n} seeds)", "(ours: none)", f"{n_mass} load/unload events; {falls} fell",
               (n_mass == 0) if done else None, "d"),
        _check("V-A", f"[wrench criteria] {what}: CoM back within 0.6 / 0.5 cm <= "
               f"{WRENCH_IMPACT_RECOVERY_S:g} s after each strike", "(ours: <= 1 s; paper < 3 s)",
               f"median {_fmt(rec['median'])} s, worst "
               f"{_fmt(rec['worst']) if not rec['n_missing'] else 'not back'}",
               (_fin(rec["worst"]) and rec["worst"] <= WRENCH_IMPACT_RECOVERY_S) if done else None,
               "d")]


def _wrench_payload_checks(cases: list[dict], label: str, section: str,
                       set_: str) -> tuple[dict, list[dict]]:
    """Mass <= 3 % worst, position <= 3 cm, load and unload <= 0.3 s, mass calibration."""
    run = [c for c in cases if "identified_kg" in c]
    n = len(cases)
    err = seed_stats([c.get("error_pct") for c in run] + [None] * (n - len(run)))
    err_kg = seed_stats([c.get("error_kg") for c in run])
    pos = seed_stats([c.get("position_error_cm") for c in run] + [None] * (n - len(run)))
    lat = seed_stats([c.get("detection_delay_s") for c in run] + [None] * (n - len(run)))
    ulat = seed_stats([c.get("unload_detection_delay_s") for c in run
                       if "unload_detection_delay_s" in c])
    cal = seed_stats([c.get("mass_calibration") for c in run])
    false = sum(int(c.get("false_events") or 0) for c in run)
    n_false_runs = sum(1 for c in run if c.get("false_events"))
    missed = [c["mass_kg"] for c in run if not (_fin(c.get("detection_delay_s")))]
    crit = {"error_pct": err, "error_kg": err_kg, "position_error_cm": pos,
          "load_latency_s": lat, "unload_latency_s": ulat, "mass_calibration": cal,
          "false_events": false, "runs_with_false_events": n_false_runs,
          "missed_masses_kg": sorted(set(missed))}
    done = len(run) == n and n > 0
    lab = f"[wrench criteria] {label}"
    nomiss = f" ({pos['n_missing']} without an estimate)" if pos["n_missing"] else ""
    miss = f"; not detected: {', '.join(f'{m:g}' for m in crit['missed_masses_kg'])} kg" \
        if missed else ""
    checks = [
        _check(section, f"{lab}: mass error <= {WRENCH_MASS_PCT:g} % (worst over cases and seeds)",
               f"(ours: <= {WRENCH_MASS_PCT:g} %)",
               f"median {_fmt(err['median'], '.1f')} %, worst {_fmt(err['worst'], '.1f')} % "
               f"(worst {_fmt(err_kg['worst'], '.1f')} kg){miss}",
               (_fin(err["worst"]) and err["worst"] <= WRENCH_MASS_PCT) if done else None, "d",
               set_),
        _check(section, f"{lab}: payload position within {WRENCH_POSITION_CM:g} cm",
               f"(ours: <= {WRENCH_POSITION_CM:g} cm)",
               f"median {_fmt(pos['median'])} cm, worst "
               f"{_fmt(pos['worst']) if not pos['n_missing'] else 'n/a'} cm"
               f"{nomiss}",
               (_fin(pos["worst"]) and pos["worst"] <= WRENCH_POSITION_CM) if done else None, "d",
               set_),
        _check(section, f"{lab}: load and unload confirmed <= {WRENCH_LATENCY_S:g} s after the "
               "truth",
               f"(ours: <= {WRENCH_LATENCY_S:g} s)",
               f"load median {_fmt(lat['median'])} s, worst "
               f"{_fmt(lat['worst']) if not lat['n_missing'] else 'missed'}; unload median "
               f"{_fmt(ulat['median'])} s, worst "
               f"{_fmt(ulat['worst']) if not ulat['n_missing'] else 'missed'}",
               (_fin(lat["worst"]) and lat["worst"] <= WRENCH_LATENCY_S
                and (ulat["n"] == 0 or (_fin(ulat["worst"]) and ulat["worst"] <= WRENCH_LATENCY_S)))
               if done else None, "d", set_),
        _check(section, f"{lab}: mass calibrated, |error| < 2 sigma_m in >= "
               f"{100 * WRENCH_CALIBRATION:.0f} % of the samples from 1 s after the last change",
               f"(ours: >= {100 * WRENCH_CALIBRATION:.0f} %)",
               f"median {_fmt(_pct(cal['median']), '.0f')} %, lowest "
               f"{_fmt(_pct(_lowest(cal)), '.0f')} %",
               (_fin(_lowest(cal)) and _lowest(cal) >= WRENCH_CALIBRATION) if done else None, "d",
               set_),
        _check(section, f"{lab}: no false events", "(ours: none)",
               f"{false} false events in {n_false_runs} of {len(run)} runs",
               (false == 0) if done else None, "d", set_)]
    return crit, checks


def _decision(ho: dict) -> dict:
    """The held-out figures the default of ``controller.com.method`` is decided on, per method:
    falls, CoM error and convergence (median and worst), mass error on the 0-150 kg payloads."""
    out = {}
    for method, pyl in (("paper", None), ("tuned", "impulse150"), ("wrench", "wrench150")):
        d = ho["com"].get(method)
        if not d:
            continue
        n = sum(len(c["runs"]) for c in d["cases"])
        row = {"com_runs": n, "fell": d["fell"], "error_x_cm": d["error_x_cm"],
               "error_y_cm": d["error_y_cm"], "convergence_s": d["convergence_s"]}
        p = ho["payload"].get(pyl) if pyl else None
        if p:
            row["mass_error_pct"] = p["counts"]["error_pct"]
            row["payload_runs"] = p["counts"]["cases"]
            row["payload_fell"] = p["counts"]["fell"]
        out[method] = row
    return out


# --------------------------------------------------------------------------------------------


def headline(checks: list[dict]) -> dict:
    """Counts per kind: {kind: {met, not_met, open, total}}."""
    out = {}
    for k in KINDS:
        cs = [c for c in checks if c["kind"] == k]
        out[k] = {"met": sum(c["ok"] is True for c in cs),
                  "not_met": sum(c["ok"] is False for c in cs),
                  "open": sum(c["ok"] is None for c in cs), "total": len(cs)}
    return out


def headline_text(h: dict) -> str:
    """'(a) 9 of 14 met; (b) ...' (the kinds with checks)."""
    parts = []
    for k in KINDS:
        d = h[k]
        if d["total"]:
            extra = f", {d['open']} open" if d["open"] else ""
            parts.append(f"({k}) {d['met']} of {d['total']} met{extra}")
    return "; ".join(parts) if parts else "no checks"


ANALYZERS = {"V-A": analyze_va, "V-B": analyze_vb, "V-C": analyze_vc, "V-D": analyze_vd,
             "V-E": analyze_ve, "held-out": analyze_heldout}


def analyze(results: dict[str, dict], exps: tuple[Experiment, ...],
            duration_scale: float = 1.0) -> dict:
    """The report's numbers by column and section, the checks, and the failed runs.

    Args:
        results: task results by run id (missing ids are reported as not run).
        exps: the runs that were planned.
        duration_scale: the factor the durations were scaled by.
    """
    cfgs = {e.id: e.config(duration_scale) for e in exps}
    ran = {e.id for e in exps}
    results = {k: v for k, v in results.items() if k in ran}
    columns: dict[str, Any] = {}
    checks: list[dict] = []
    for col in COLUMNS:
        runs = [e for e in exps if e.column == col]
        if not runs:
            continue
        g = Group(results, cfgs, runs)
        sections = {name: fn(g) for name, fn in ANALYZERS.items()}
        col_checks = [dict(c, column=col) for s in sections.values() for c in s["checks"]]
        for s in sections.values():
            s["checks"] = [dict(c, column=col) for c in s["checks"]]
        columns[col] = {"sections": sections, "checks": col_checks,
                        "headline": headline(col_checks),
                        "headline_heldout": headline([c for c in col_checks
                                                      if c["set"] == "held-out"]),
                        "n_runs": len(runs)}
        checks += col_checks
    failed = [{"id": k, "error": r.get("error")} for k, r in results.items() if not r.get("ok")]
    fell = [k for k, r in results.items() if (r.get("metrics") or {}).get("fell")]
    return {"columns": columns, "checks": checks, "failed": failed, "fell": fell,
            "not_run": sorted(ran - set(results)),
            "runs": {k: {"ok": r.get("ok"), "error": r.get("error"),
                         "wall_time_s": r.get("wall_time_s"), "metrics": r.get("metrics"),
                         "horizon": r.get("horizon"), "band": r.get("band"),
                         "force_residual": r.get("force_residual")}
                     for k, r in results.items()}}
