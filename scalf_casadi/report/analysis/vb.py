"""Sec. V-B: five-number summaries of the CoM estimate over the convergence horizon (eq. 25-26)
and its median error in % of the reference, per axis."""

from __future__ import annotations

from typing import Any

from scalf_casadi.report import paper
from scalf_casadi.report.analysis.common import (
    CM,
    METHOD_KIND,
    METHODS,
    Group,
    _check,
    _fin,
    _fmt,
    _horizon_errors,
    _method_label,
    _ok,
    _xy,
)
from scalf_casadi.report.experiments import (
    VB_COMS,
)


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
