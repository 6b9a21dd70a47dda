"""Sec. V-C: the estimate under force and position sensor noise (Fig. 8), two-sided: each level
within a factor 2 of the paper's, and the paper's rise of eps_x with sigma."""

from __future__ import annotations

from typing import Any

import numpy as np

from scalf_casadi.report import paper
from scalf_casadi.report.analysis.common import (
    VC_FACTOR,
    Group,
    _check,
    _fin,
    _fmt,
    _horizon_errors,
    _ok,
    _xy,
)
from scalf_casadi.report.experiments import (
    VC_FORCE,
    VC_POSITION,
    VC_WRENCH,
)
from scalf_casadi.report.stats import (
    seed_stats,
)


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
