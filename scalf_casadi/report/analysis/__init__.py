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

One module per experiment: :mod:`~scalf_casadi.report.analysis.va`, ``vb``, ``vc``, ``vd``,
``ve``, ``heldout``; the wrench estimator's own criteria in
:mod:`~scalf_casadi.report.analysis.wrench`; what they share (checks, groups, formatting,
headline) in :mod:`~scalf_casadi.report.analysis.common`. Every name is re-exported here.
"""

from __future__ import annotations

from typing import Any

# Every name of the experiment modules, the private ones too (scripts and figures use some).
from scalf_casadi.report.analysis.common import (  # noqa: F401
    CM,
    GRAVITY,
    K_HALF,
    KINDS,
    METHOD_KIND,
    METHODS,
    PCT_MIN_TRUTH_M,
    PRE_LOAD_WINDOW_S,
    RECOVERY_TOLERANCE_M,
    SECTION_SET,
    SEEN_SET,
    UNLOAD_BOUND_PCT,
    VC_FACTOR,
    WAYPOINT_WINDOW_S,
    Group,
    _check,
    _com_run,
    _fin,
    _fmt,
    _horizon_errors,
    _method_label,
    _ms,
    _nan,
    _ok,
    _run_status,
    _series,
    _summary,
    _xy,
    headline,
    headline_text,
)
from scalf_casadi.report.analysis.heldout import analyze_heldout  # noqa: F401
from scalf_casadi.report.analysis.va import (  # noqa: F401
    _band_error,
    _drift_speed,
    _pendulum,
    _strike_time,
    analyze_va,
)
from scalf_casadi.report.analysis.vb import analyze_vb  # noqa: F401
from scalf_casadi.report.analysis.vc import analyze_vc  # noqa: F401
from scalf_casadi.report.analysis.vd import (  # noqa: F401
    _force_stats,
    _waypoints,
    analyze_vd,
    rising_window,
    waypoint_windows,
)
from scalf_casadi.report.analysis.ve import _payload_checks, analyze_ve, payload_case  # noqa: F401
from scalf_casadi.report.analysis.wrench import (  # noqa: F401
    WRENCH_BAND_TIME_S,
    WRENCH_CALIBRATION,
    WRENCH_ERROR_CM,
    WRENCH_IMPACT_RECOVERY_S,
    WRENCH_LATENCY_S,
    WRENCH_MASS_PCT,
    WRENCH_POSITION_CM,
    _decision,
    _lowest,
    _pct,
    _wrench_com_checks,
    _wrench_impact_checks,
    _wrench_payload_checks,
)
from scalf_casadi.report.experiments import COLUMNS, Experiment

__all__ = [
    "KINDS", "GRAVITY", "K_HALF", "RECOVERY_TOLERANCE_M", "WAYPOINT_WINDOW_S", "PCT_MIN_TRUTH_M",
    "PRE_LOAD_WINDOW_S", "VC_FACTOR", "UNLOAD_BOUND_PCT", "CM", "METHOD_KIND", "METHODS",
    "SECTION_SET", "SEEN_SET", "Group", "headline", "headline_text", "analyze_va", "analyze_vb",
    "analyze_vc", "waypoint_windows", "rising_window", "analyze_vd", "payload_case",
    "analyze_ve", "analyze_heldout", "WRENCH_BAND_TIME_S", "WRENCH_ERROR_CM", "WRENCH_MASS_PCT",
    "WRENCH_POSITION_CM", "WRENCH_LATENCY_S", "WRENCH_IMPACT_RECOVERY_S", "WRENCH_CALIBRATION",
    "ANALYZERS", "analyze",
]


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
