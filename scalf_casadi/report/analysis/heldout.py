"""The held-out set: CoMs and payloads nothing was tuned on, for every estimator."""

from __future__ import annotations

from typing import Any

from scalf_casadi.report import paper
from scalf_casadi.report.analysis.common import (
    CM,
    METHOD_KIND,
    METHODS,
    SEEN_SET,
    Group,
    _check,
    _com_run,
    _fin,
    _fmt,
    _method_label,
)
from scalf_casadi.report.analysis.ve import _payload_checks, payload_case
from scalf_casadi.report.analysis.wrench import (
    _decision,
    _wrench_com_checks,
    _wrench_payload_checks,
)
from scalf_casadi.report.experiments import (
    HO_COMS,
    HO_PAYLOADS,
    HO_PAYLOADS_FRESH,
    HO_PAYLOADS_WIDE,
)
from scalf_casadi.report.stats import (
    seed_stats,
)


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
