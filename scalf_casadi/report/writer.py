"""``report.md`` and ``summary.json`` of ``scalf reproduce``: our Sec. V numbers beside the paper's.

:func:`write_report` runs :func:`~scalf_casadi.report.analysis.analyze`, writes the figures
(:mod:`~scalf_casadi.report.figures`, from the ideal column), then the Markdown report and the JSON
summary. The report opens with the headline (checks met per kind and column), then the checks of
each column, then the sections in detail (ideal column; the other columns' numbers are in their
checks), then the runs. No number is adjusted.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from scalf_casadi.report import paper
from scalf_casadi.report.analysis import KINDS, METHODS, SEEN_SET, analyze, headline_text
from scalf_casadi.report.analysis.search import find_search_dir, search_points
from scalf_casadi.report.experiments import (
    COLUMN_TITLES,
    COLUMNS,
    HELDOUT_SEED,
    TUNING_SET,
    Experiment,
)
from scalf_casadi.report.figures import write_figures
from scalf_casadi.report.stats import seed_stats

PAYLOAD_FLOOR_FILE = "wrench-floor.json"
"""The wrench estimator's payload floor beside the report (``scripts/wrench_floor.py --heldout
--out``): a campaign of its own, not one of the report's runs; quoted when present."""

SECTION_TITLES = {
    "V-A": "V-A. CoM estimation with a predefined reference (Fig. 5, 6)",
    "V-B": "V-B. Reliability analysis (Fig. 7)",
    "V-C": "V-C. Sensitivity analysis (Table 2, Fig. 8)",
    "V-D": "V-D. Adaptation to time-varying CoMs (Fig. 10-12)",
    "V-E": "V-E. Mass identification of payloads (Table 3), and unloading",
    "held-out": "Held-out set: CoMs and payloads nothing was tuned on",
}


def _f(x: Any, spec: str = ".2f") -> str:
    if x is None or not isinstance(x, (int, float)) or x != x or x in (float("inf"),
                                                                      float("-inf")):
        return "n/a"
    return format(float(x), spec)


def _xy(v: Any, spec: str = ".2f") -> str:
    if v is None:
        return "n/a"
    return f"[{_f(v[0], spec)}, {_f(v[1], spec)}]"


def _ms(st: dict | None, spec: str = ".2f") -> str:
    """'median / worst' of a seed_stats dict (one value when n = 1)."""
    if not st:
        return "n/a"
    if st["n"] <= 1:
        return _f(st["median"], spec) if not st["n_missing"] else "n/a"
    w = _f(st["worst"], spec) if st["worst"] is not None else "n/a"
    return f"{_f(st['median'], spec)} / {w}"


def _mark(ok: bool | None) -> str:
    return {True: "yes", False: "**no**", None: "n/a"}[ok]


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table (pipes inside cells escaped)."""
    return ["| " + " | ".join(map(_cell, header)) + " |",
            "|" + "|".join("---" for _ in header) + "|",
            *("| " + " | ".join(map(_cell, r)) + " |" for r in rows)]


def _image(name: str | None, alt: str) -> list[str]:
    return [f"![{alt}]({name})", ""] if name else [f"*({alt}: its runs are missing.)*", ""]


def _checks_table(checks: list[dict]) -> list[str]:
    order = {k: i for i, k in enumerate(KINDS)}
    rows = [[f"({c['kind']})", c["section"], c["set"], c["claim"], c["paper"], c["ours"],
             _mark(c["ok"])] for c in sorted(checks, key=lambda c: order[c["kind"]])]
    return _table(["kind", "section", "set", "claim", "paper", "ours", "met"], rows) + [""]


# --------------------------------------------------------------------------------------------


def _headline(summary: dict) -> list[str]:
    cols = [c for c in COLUMNS if c in summary["columns"]]
    rows = []
    for k, text in KINDS.items():
        cells = [f"({k}) {text}"]
        for c in cols:
            h = summary["columns"][c]["headline"][k]
            cells.append(f"{h['met']} of {h['total']}" + (f" ({h['open']} open)" if h["open"]
                                                           else "") if h["total"] else "-")
        rows.append(cells)
    for k in KINDS:
        cells = [f"  of which held-out, ({k})"]
        show = False
        for c in cols:
            h = summary["columns"][c]["headline_heldout"][k]
            show |= bool(h["total"])
            cells.append(f"{h['met']} of {h['total']}" if h["total"] else "-")
        if show:
            rows.append(cells)
    L = ["## Headline: checks met, per kind and column", ""]
    L += _table(["kind of check", *(COLUMN_TITLES[c] for c in cols)], rows) + [""]
    for c in cols:
        L.append(f"- **{COLUMN_TITLES[c]}**: {headline_text(summary['columns'][c]['headline'])} "
                 f"({summary['columns'][c]['n_runs']} runs).")
    L.append("")
    return L


PAPER_ADDITIONS_PLACEHOLDER = (
    "[to be filled at merge from docs/results/paper-search/README.md] the capture-point term "
    "of eq. 10 (`controller.swing.k_cp`), the strike shift (`controller.gait.strike_error`), "
    "the contact-aware stance (`controller.gait.contact_aware`), the force cost around U_nom "
    "of the MPC: which of them the paper column still runs, and why",)
"""What the "How to read" lists when the search's README has no "additions" section."""


def _additions(summary: dict) -> list[str]:
    """Which of our additions the paper column still runs, and why (the search's README)."""
    found = (summary.get("search") or {}).get("additions")
    items = found or list(PAPER_ADDITIONS_PLACEHOLDER)
    src = ("from `docs/results/paper-search/README.md`" if found else
           "**placeholder: the search's README does not list them yet**")
    return ["- **What the paper column still runs of ours** (where the robot cannot trot "
            f"without it; {src}):", *(f"  - {a}" for a in items)]


def _reading_guide(summary: dict | None = None) -> list[str]:
    L = ["## How to read this report", "",
         "- **Kinds.** (a) compares a number of the paper with the paper's method: "
         "`controller.com.method = \"paper\"` alone, eq. 17-24 as the paper states them (eq. 19 "
         "on every sample of the stance, no wait after a command change; eq. 24 sampled once "
         "the CoM estimate has converged, over whole gait cycles), their free parameters (xi and "
         "eta, F_f^th and F_h^th, the window, k_px, k_dx, k_py, k_dy, eq. 24's samples) chosen "
         "for it by a systematic search on the tuning cases (the search and the chosen point: "
         "the V-A section and `docs/results/paper-search/`); (b) compares the same number with "
         "our method (`\"paper-tuned\"`: the stance window 0.3-0.7 and the 1 s wait tuned on "
         "V-A, the `impulse` identification; or the wrench estimator); (c) is direction only "
         "(better with adaptation than without); (d) is our own criteria (no fall, detection "
         "delays, unloading).",
         *_additions(summary or {}),
         "- **Bands.** Convergence is the paper's: both axes within 0.6 cm (x) and 0.5 cm (y) of "
         "the truth, counted from the trot start (the estimator starts there, 0.5 s after "
         "t = 0), read two ways: the first entry into the band, and in the band from then to the "
         "end of the run (the check). V-A sets both beside the bound eq. 17-22 allow at 1.5 Hz "
         "on this MPC ([docs/theory.md](../theory.md)). The 1 cm figure is given beside it.",
         "- **Seeds.** Every run with noise or a random draw (V-C; every run of the `realistic` "
         "columns) runs over 5 seeds; a check is met only if its worst seed meets it; cells "
         "give `median / worst`.",
         "- **Columns.** `ideal` is the paper's setting (the commanded torque reaches the joint, "
         "exact sensors); `realistic` is `plant.realism = \"realistic\"` (actuator lag and "
         "delay, torque-sensor noise and bias, IMU noise, no orientation or velocity sensor); "
         "`realistic + prototype` adds `robot.variant = \"prototype\"` (Table 1's prototype, "
         "15 kg legs). The realistic columns run a subset (V-A, V-D at 0.2 m/s, two Table 3 "
         "cells; `realistic` also the wrench estimator beside the paper's family there, the "
         "pendulum, the 100 kg pushes, Table 3 with the wrench estimator on 3 seeds and the "
         "held-out cases); the prototype column runs 2 seeds and V-C's wrench rows 2 (budget).",
         "- **Methods.** Every run names `controller.com.method`: `paper` for the paper's "
         "method, `paper-tuned` for our tuned variant of it, `wrench` for the Newton-Euler wrench "
         "estimator (kind b against the paper's numbers, kind d `[wrench criteria]` for its own "
         "criteria: the band <= 1.5 s, error <= 0.5 cm, mass <= 3 %, position <= 3 cm, "
         "load / unload <= 0.3 s, no load event for an impact and back in the band <= 1 s, "
         "|error| < 2 sigma in >= 90 % of the samples, no false events).", "",
         "**Tuning set** (every gain, window and threshold was chosen on these; they are not "
         f"evidence of generalisation). The **held-out set** is drawn with the fixed seed "
         f"{HELDOUT_SEED} (10 CoMs in |c_x| <= 18 cm, |c_y| <= 10 cm; 10 payloads of 20-120 kg "
         "over the deck, and 10 of 0-150 kg drawn with the seed + 2) and nothing was "
         "tuned on it. The wrench estimator was worked on while looking at the seed + 2 "
         "draw's misses (2026-12-15): its wrench figures on that draw are set "
         f"\"{SEEN_SET}\" (out of the held-out headline), and a fresh draw (seed + 3) judges "
         "it.", ""]
    L += _table(["tuning case", "what was tuned on it"], [list(t) for t in TUNING_SET]) + [""]
    return L


# --------------------------------------------------------------------------------------------


def _va(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-A']}", "",
         "Trot in place with the true trunk CoM at [15, -8] cm (frame B), a tuning case; the "
         "estimator starts at zero when the trot starts. Paper: converges within 3 s, error "
         "< 0.6 cm (x) and < 0.5 cm (y); back within 3 s after each 50 kg pendulum impact.", ""]
    rows = []
    for method, m in s.get("methods", {}).items():
        r0 = m["runs"][0] if m["runs"] else {}
        rows.append([method, _ms(m.get("first_entry_s")), _ms(m["convergence_s"]),
                     _ms(m["convergence_1cm_s"]),
                     f"{_ms(m['error_x_cm'])} / {_ms(m['error_y_cm'])}",
                     _xy(r0.get("estimate_cm")), _xy(r0.get("true_cm"), ".0f")])
    if rows:
        L += ["\"Converges within three seconds\" read two ways: the first entry into the "
              "0.6 / 0.5 cm band (both axes), and in the band from then to the end (the check).",
              ""]
        L += _table(["estimator", "first entry into the 0.6 / 0.5 cm band, from the trot "
                     "start [s] (paper < 3)", "in the band to the end, from the trot start [s] "
                     "(paper < 3)", "1 cm band to the end, from t = 0 [s]",
                     "error x / y, median abs last 2 s [cm] (paper < 0.6 / 0.5)",
                     "estimate [cm]", "truth [cm]"], rows) + [""]
    L += _bound_table(s)
    L += _image(figs.get("fig5"), "Fig. 5: CoM estimate vs truth (our estimator)")
    f6 = s.get("fig6")
    if f6:
        rows = [[f"{n} rms [deg]", _ms(f6[f"{n}_rms_deg"]["with"], ".3f"),
                 _ms(f6[f"{n}_rms_deg"]["without"], ".3f"), _ms(f6[f"{n}_rms_deg"]["ratio"])]
                for n in ("roll", "pitch")]
        rows.append(["mean drift speed in place [m/s] (until a fall)",
                     _ms(f6["drift_mps"]["with"], ".3f"), _ms(f6["drift_mps"]["without"], ".3f"),
                     ""])
        L += [f"Fig. 6, with ({f6['with_method']} estimator) vs without adaptation "
              "(t >= 1 s):", ""]
        L += _table(["quantity", "with", "without", "ratio with / without"], rows) + [""]
    L += _image(figs.get("fig6"), "Fig. 6: roll and pitch with vs without adaptation")
    rows = []
    for method, m in s.get("methods", {}).items():
        for p in (m.get("pendulum") or [])[:1]:
            if not p:
                continue
            for imp in p["impacts"]:
                rows.append([method, imp["direction"], _f(imp["strike_s"]),
                             _f(imp["pre_impact_error_cm"]), _f(imp["peak_error_cm"], ".1f"),
                             _f(imp["recovery_band_s"]), _f(imp["recovery_1cm_s"]),
                             "yes" if p["fell"] else "no"])
    if rows:
        L += ["Pendulum impacts (50 kg bob, 0.7 m string, released from horizontal; strike = "
              "release + 0.495 s). Errors are the larger of the two axes. \"Not back\" (n/a) "
              "means the error did not return into the band before the next strike or the end.",
              ""]
        L += _table(["estimator", "bob from", "strike [s]", "error before [cm]",
                     "peak error after [cm]", "back in the 0.6 / 0.5 cm band [s] (paper < 3)",
                     "back within 1 cm [s]", "fell"], rows) + [""]
    L += _image(figs.get("fig5_pendulum"), "CoM estimate under the pendulum impacts")
    L += _search(s, figs)
    return L


def _bound_table(s: dict) -> list[str]:
    """The derived bound (docs/theory.md, report/analysis/bound.py) at each V-A run's
    parameters beside the measured convergence and the paper's 3 s, per axis and both."""
    rows, notes = [], []
    for method, m in s.get("methods", {}).items():
        b = m.get("bound")
        if not b:
            continue
        x, y, ax = b["x"], b["y"], m.get("axes") or {}
        y_first = max(_num(y["first_entry_s"]), _nz(y["held_by_x_s"]))
        y_stay = max(_num(y["in_band_s"]), _nz(y["held_by_x_s"]))
        for axis, first, stay, fastest, meas_first, meas_stay in (
                ("x", x["first_entry_s"], x["in_band_s"], b["fastest_s"],
                 (ax.get("x") or {}).get("first_entry_s"), (ax.get("x") or {}).get("in_band_s")),
                ("y", y_first, y_stay, b.get("fastest_y_s"),
                 (ax.get("y") or {}).get("first_entry_s"), (ax.get("y") or {}).get("in_band_s")),
                ("both", b["both"]["first_entry_s"], b["both"]["in_band_s"], b["fastest_s"],
                 m.get("first_entry_s"), m.get("convergence_s"))):
            why = ("not derived (the window holds the touchdown / lift-off transients)"
                   if not x["on_off"] else "none (a limit cycle can form)")
            rows.append([method, axis, _f(first), _f(stay) if _num(stay) == _num(stay) else
                         why, _f(fastest), _ms(meas_first), _ms(meas_stay), "< 3"])
        notes.append(
            f"- **{method}**: c_x step per stance {_f(x['step_cm'], '.3f')} cm against a dead "
            f"band of {_f(x['dead_band_cm'][1] - x['dead_band_cm'][0])} cm "
            f"({'no limit cycle' if x['limit_cycle_free'] else '**a limit cycle can form**'}; "
            + ("the window keeps the touchdown and lift-off transients out" if x["on_off"] else
               "the window **reaches into** the touchdown and lift-off transients: the on/off "
               "model does not hold; the first entry is still bounded by the rate, at most one "
               "step per stance")
            + f"); c_y poles {_f(y['poles_per_s'][0])} / {_f(y['poles_per_s'][1])} 1/s "
            f"({'oscillating' if y['oscillating'] else 'real'}; slow time constant "
            f"{_f(y['time_constant_s'])} s, the fastest without oscillation "
            f"{_f(y['fastest_time_constant_s'])} s at k_py {_f(y['critical_k_py'], '.3f')}; "
            f"alone it would enter at {_f(y['first_entry_s'])} s, "
            + (f"in V-A c_x's error holds it until {_f(y['held_by_x_s'])} s)."
               if _num(y["held_by_x_s"]) == _num(y["held_by_x_s"]) else
               "in V-A c_x's error holds it for as long as c_x does not settle)."))
    if not rows:
        return []
    L = ["**The bound** (derived in [docs/theory.md](../theory.md), \"How fast eq. 17-22 can "
         "converge\"; evaluated at each run's parameters by `report/analysis/bound.py`): c_x "
         "moves by one step per stance while the force difference is outside the dead zone, and "
         "without a limit cycle the step cannot exceed the dead band, nor 2 x 0.6 cm; c_y is a "
         "two-pole loop of eq. 17 and eq. 10, held in V-A by c_x's error. \"Fastest\" is the bound "
         "over every free parameter of eq. 17-22 at 1.5 Hz for an entry that stays (no limit "
         "cycle, every stopping point within 0.6 cm, a comparison window in mid-stance).", ""]
    L += _table(["estimator", "axis", "derived: first entry [s]",
                 "derived: in the band to the end [s]", "fastest eq. 17-22 allow [s]",
                 "measured: first entry [s]", "measured: in the band to the end [s]",
                 "paper [s]"], rows) + [""]
    return L + notes + [""]


def _num(v: Any) -> float:
    """A float, NaN for None (a summary read back from JSON)."""
    return float("nan") if v is None else float(v)


def _nz(v: Any) -> float:
    return 0.0 if v is None or v != v else float(v)


def _search(s: dict, figs: dict) -> list[str]:
    """The paper column's parameter search: the Pareto figure, the front and the choice."""
    L = ["### The paper column's parameter search", ""]
    search = s.get("search")
    if not search or not search.get("points"):
        return L + ["*The search's results (`docs/results/paper-search/**/results.csv`) are "
                    "not there: no Pareto figure.*", ""]
    pts = search["points"]
    L += [f"{len(pts)} V-A points of `scalf sweep` from "
          + ", ".join(f"`{f}`" for f in search["files"])
          + " (`docs/results/paper-search/`). Time: in the 0.6 / 0.5 cm band to the end, from "
          "the trot start; error: the larger axis's final error over its band (1 = the paper's "
          "0.6 / 0.5 cm). Why the chosen point was taken: `docs/results/paper-search/README.md`.",
          ""]
    L += _image(figs.get("search_pareto"), "The search: convergence time vs final error")
    rows = []
    for i in search["front"] + [i for i in search["chosen"] if i not in search["front"]]:
        p = pts[i]
        rows.append(["chosen" if i in search["chosen"] else "front", p["file"],
                     ", ".join(f"{k.rsplit('.', 1)[-1]} = {v}" for k, v in p["params"].items()),
                     _f(p["time_s"]), _f(p["first_entry_s"]),
                     f"{_f(p['error_x_cm'])} / {_f(p['error_y_cm'])}"])
    if rows:
        L += _table(["", "stage", "swept values", "in the band to the end [s]",
                     "first entry [s]", "error x / y [cm]"], rows) + [""]
    if not search["chosen"]:
        L += ["*No point of the search matches `chosen.toml`.*", ""]
    return L


def _five(d: dict) -> str:
    return "/".join(_f(d[k]) for k in ("lo", "q1", "median", "q3", "hi"))


def _changes(c: dict | None, start: float) -> str:
    if not c:
        return "n/a"
    last = c.get("last_change_s")
    return (f"{c['distinct']} value{'' if c['distinct'] == 1 else 's'}, last change "
            f"{'before ' + _f(start, 'g') + ' s' if last is None else _f(last, '.1f') + ' s'}")


def _vb(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-B']}", "",
         "Four reference CoMs (Fig. 7: 1 = [15, -10], 2 = [8, 12], 3 = [-10, 7], 4 = [-18, -8] "
         "cm), 40 s each (budget; the paper summarises one minute); five-number summaries of the "
         "estimate over [10, 40] s at 1 kHz, whiskers 1.5 IQR. Paper: the medians are within "
         "10 % of the reference. A box that is one value means c_x did not move over the "
         "horizon (the +-25 N dead zone of eq. 19 holds it): it says nothing about "
         "reliability, so the table also gives how many distinct values the estimate took "
         "over the horizon and when it last changed.", ""]
    for method, cases in s.get("methods", {}).items():
        rows = []
        for c in cases:
            if "summary_x_cm" not in c:
                rows.append([str(c["case"]), _xy(c["reference_cm"], ".0f"), "run missing", "",
                             "", "", "", ""])
                continue
            fx, fy = c["summary_x_cm"], c["summary_y_cm"]
            rows.append([str(c["case"]), _xy(c["reference_cm"], ".0f"),
                         _five(fx) + (" (one value)" if c["single_value_x"] else ""),
                         _five(fy) + (" (one value)" if c["single_value_y"] else ""),
                         f"{_f(c['median_error_x_pct'], '.1f')} / "
                         f"{_f(c['median_error_y_pct'], '.1f')}",
                         _f(c.get("convergence_s")),
                         _changes(c.get("changes_x"), c["start_s"]),
                         _changes(c.get("changes_y"), c["start_s"])])
        L += [f"**{method} estimator**", ""]
        L += _table(["case", "reference [cm]", "c~_x lo/Q1/med/Q3/hi [cm]",
                     "c~_y lo/Q1/med/Q3/hi [cm]", "median error x / y [% of ref] (paper < 10)",
                     "convergence, 0.6 / 0.5 cm band [s]", "c~_x over the horizon",
                     "c~_y over the horizon"], rows) + [""]
    L += _image(figs.get("fig7"), "Fig. 7: five-number summaries for the four CoMs (paper's "
                "estimator)")
    return L


def _vc(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-C']}", "",
         "True CoM [15, -8] cm, the paper's estimator; Gaussian noise on the contact forces "
         "(mean 100 N along z, std 100-400 N; realised as joint-torque noise -J^T f) or on the "
         "foot positions (std 1 and 3.5 mm; joint-angle noise), 30 s runs, statistics over "
         "t >= 10 s, 5 seeds per level (cells: median / worst). Convergence error = |median - "
         "truth| (eq. 25), whisker error = the farther whisker edge from the truth (eq. 26). "
         "The check is two-sided: our error within a factor 2 of the paper's (better by more "
         "than 2x is not a reproduction either). The position row of Table 2 is not legible in "
         "our copy.", ""]
    rows = []
    for r in s.get("rows", []):
        label = (f"force sigma {r['force_std_n']:g} N" if r["kind"] == "force"
                 else f"position sigma {r['position_std_mm']:g} mm")
        res = r.get("force_residual_n") or {}
        rows.append([label,
                     f"{_ms(r['convergence_error_x_cm'])}, {_ms(r['convergence_error_y_cm'])}",
                     _xy(r["paper_error_cm"]) if r["paper_error_cm"] else "not legible",
                     f"{_ms(r['whisker_error_x_cm'])}, {_ms(r['whisker_error_y_cm'])}",
                     _xy(r["paper_whisker_cm"]) if r["paper_whisker_cm"] else "not legible",
                     f"{_f(res.get('mean'), '.0f')} +- {_f(res.get('std'), '.0f')}"])
    L += _table(["noise", "ours eps x, y [cm]", "paper [eps_x, eps_y] [cm]",
                 "ours whisker x, y [cm]", "paper whisker [cm]",
                 "sensed - true f_z on stance feet [N]"], rows) + [""]
    tr = s.get("trend")
    if tr and tr.get("ratio_last_first") is not None:
        rises = tr["slope_cm_per_100n"] > 0 and tr["ratio_last_first"] >= \
            0.5 * tr["paper_ratio_last_first"]
        L += [f"**Trend with sigma.** The paper's eps_x rises from {tr['paper_x_cm'][0]:.2f} to "
              f"{tr['paper_x_cm'][-1]:.2f} cm ({tr['paper_slope_cm_per_100n']:.2f} cm per "
              f"100 N); ours goes from {_f(tr['ours_x_cm'][0])} to {_f(tr['ours_x_cm'][-1])} cm "
              f"({tr['slope_cm_per_100n']:.2f} cm per 100 N): the paper's trend is "
              f"{'reproduced' if rises else '**not reproduced**'}."
              + ("" if rises else
                 " Why (our reading, not a measurement of the paper's simulation): eq. 19 "
                 "compares the sign of F_f - F_h outside the +-25 N dead zone and eq. 21-22 sum "
                 "the signs over a 50-tick window, so white noise of zero mean on the two "
                 "feet's forces mostly cancels in N_k and only widens the spread (the whisker "
                 "errors grow with sigma); the 100 N mean is along z of B on every foot alike "
                 "and cancels in the front-minus-hind difference. The paper's eps_x growing "
                 "about linearly with sigma suggests its noise entered asymmetrically (e.g. on "
                 "the force estimate of one foot of the pair, or coloured noise that survives "
                 "the window); our noise enters through J^-T tau on every joint independently."),
              ""]
    L += _image(figs.get("fig8"), "Fig. 8: box plots per noise level (seed 0)")
    return L


def _vd(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-D']}", "",
         "A 50 kg load driven over the trunk through O-1-2-3-4-O (our waypoints, in cm: O = [0, "
         "0], 1 = [40, 0], 2 = [40, 20], 3 = [-30, 20], 4 = [-30, -20]; the paper's Fig. 9 "
         "positions are not in our copy), 5 s dwell and 3 s moves, trotting at [0.2, 0], [0.5, "
         "0] and [0, 0.2] m/s (the paper: \"at different speeds, in both x and y\"). The true "
         "CoM is MuJoCo's CoM of trunk + load in B. Paper: within 15 % (x) and 10 % (y) at "
         "each waypoint; a % error is n/a where the true coordinate is below 0.5 cm.", ""]
    rows = []
    for speed, by_method in s.get("speeds", {}).items():
        for method, d in by_method.items():
            wps = d["waypoints"][0]
            if wps is None:
                rows.append([_xy(d["command_mps"], "g"), method, "run failed"] + [""] * 6)
                continue
            cells = []
            for w in wps:
                if w.get("estimate_cm") is None:
                    cells.append("not reached")
                else:
                    px, py = w["error_pct"]
                    cells.append(f"{_f(px, '.1f')} / {_f(py, '.1f')}")
            rows.append([_xy(d["command_mps"], "g"), method, *cells])
    if rows:
        L += _table(["command [m/s]", "estimator", "O", "1", "2", "3", "4", "O (end)"], rows)
        L += ["", "Cells: error x / y [%] at each waypoint (first seed).", ""]
    L += _image(figs.get("fig10"), "Fig. 10: CoM estimate with the moving load (our estimator, "
                "0.2 m/s)")
    f11 = s.get("fig11")
    if f11:
        rows = []
        for key, label in (("roll_rms_deg", "roll rms [deg]"), ("pitch_rms_deg",
                                                                 "pitch rms [deg]"),
                           ("vx_rms_error_mps", "vx rms error [m/s]"),
                           ("vy_rms_error_mps", "vy rms error [m/s]")):
            d = f11[key]
            rows.append([label, _f(d["with"], ".3f"), _f(d["without"], ".3f"),
                         _f(d["ratio_with_over_without"])])
        L += [f"Fig. 11, with ({f11['with_method']} estimator) vs without adaptation, 0.2 m/s:",
              ""]
        L += _table(["quantity", "with", "without", "ratio with / without"], rows) + [""]
    L += _image(figs.get("fig11"), "Fig. 11: states with vs without adaptation")
    f12 = s.get("fig12")
    if f12:
        rows = []
        for name, label in (("paper", "paper's window"), ("rising", "our c_x rising")):
            for tag in ("without", "with"):
                d = f12[name][tag]
                rows.append([f"{label} {_xy(d['window_s'], 'g')} s", tag,
                             _f(d["mean_fr_n"], ".0f"), _f(d["mean_rl_n"], ".0f"),
                             _f(d["mean_diff_n"], ".0f"), _f(d["rms_diff_n"], ".0f")])
        L += ["Fig. 12: vertical forces of FR and RL while both are in stance; the paper's window "
              "[2, 6] s is \"during which c_x varies from zero to a positive value\", in our "
              "schedule that is [5, 9] s; both are given.", ""]
        L += _table(["window", "adaptation", "mean f_FR [N]", "mean f_RL [N]",
                     "mean f_FR - f_RL [N]", "rms f_FR - f_RL [N]"], rows) + [""]
    L += _image(figs.get("fig12"), "Fig. 12: FR and RL vertical forces")
    return L


def _payload_tables(g: dict) -> list[str]:
    masses = paper.TABLE3_MASSES_KG
    rows = []
    for row in g["grid"]:
        cells = [_xy(row["reference_cm"], ".1f"),
                 f"{_xy(row['estimate_cm'])} / {_xy(row['paper_estimate_cm'])}"]
        for c in row["cases"]:
            if "identified_kg" not in c:
                cells.append(f"failed / {_f(c['paper_kg'])}")
            elif c["identified_kg"] is None:
                cells.append(f"**not identified** / {_f(c['paper_kg'])}")
            else:
                cells.append(f"{_f(c['identified_kg'])} / {_f(c['paper_kg'])} "
                             f"({_f(c['error_pct'], '.1f')} % / "
                             f"{_f(c['paper_error_pct'], '.1f')} %)")
        rows.append(cells)
    L = _table(["c_CAD [cm]", "c~ ours / paper [cm]", *(f"{m:g} kg" for m in masses)],
               rows) + [""]
    rows = []
    for row in g["grid"]:
        rows.append([_xy(row["reference_cm"], ".1f"),
                     *(f"{_f(c.get('detection_delay_s'))} / "
                       f"{_f(c.get('after_unload_pct'), '.1f')} % / "
                       f"{_f(c.get('unload_detection_delay_s'))}" for c in row["cases"])])
    L += ["Load detection delay [s] / remaining estimate after unloading [% of the mass] / "
          "unload detection delay [s]:", ""]
    L += _table(["c_CAD [cm]", *(f"{m:g} kg" for m in masses)], rows) + [""]
    k = g["counts"]
    L += [f"{k['identified']} of {k['cases']} identified; {k['within_12_pct']} within 12 %, "
          f"{k['within_8_pct']} within 8 %; error median {_f(k['error_pct']['median'], '.1f')} "
          f"%, worst {_f(k['error_pct']['worst'], '.1f')} % (paper: largest 12.23 %, mostly "
          f"within 8 %); {k['fell']} runs fell.", ""]
    return L


def _ve(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-E']}", "",
         "Trot in place; m_r measured during the stand; at 10 s the payload is loaded at "
         "[51, 20] cm (the cabin, known to the controller), its mass ramping in over 0.2 s; it "
         "is taken off again at 25 s (eq. 24 grid) or 17 s (impulse grid). Each cell: "
         "identified mass just before unloading, ours / paper [kg] (error ours / paper). c~ is "
         "the median estimate over the 2 s before loading.", "",
         "**The paper's method** (kind a): eq. 24 (`com-shift`) on the paper's CoM estimator, "
         "sampling n = 1000 ticks once the estimate has settled (`payload_id.start = "
         "\"settled\"`: 6 touchdowns in a row with neither axis moving more than 8 mm over a "
         "gait cycle, at least 3 s after the detection, at most 15 s). Before, sampling "
         "started a fixed 3 s after the detection, while c_x could still be 6 cm off "
         "(Table 3's [-15, -8] cm, 100 kg cell gave -28.6 %). Eq. 24 turns any standing "
         "error of the CoM estimate into a mass error (a payload shifts the CoM by a few cm "
         "only), and the paper's estimator keeps a standing x bias (V-A: 0.9 cm; see c~ "
         "against c_CAD below), so the paper's method is judged with that bias in.", ""]
    if "eq24" in s:
        L += ["### The paper's eq. 24 (`com-shift`, settled)", ""] + _payload_tables(s["eq24"])
    if "default" in s:
        L += ["### Our method (`impulse`, the tuned estimator)", ""]
        L += _payload_tables(s["default"])
    if "wrench" in s:
        L += ["### The wrench estimator (loaded at 3 s, unloaded at 6.5 s, 9 s; the "
              "position is not told)", ""]
        L += _payload_tables(s["wrench"])
    L += _image(figs.get("table3"), "Table 3: identified vs true payload mass")
    return L


def _heldout(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['held-out']}", "",
         f"Drawn with the fixed seed {HELDOUT_SEED} (`report/experiments.py`): 10 trunk CoMs "
         "uniform in |c_x| <= 18 cm, |c_y| <= 10 cm (at least 2 cm from every CoM of the tuning "
         "and the paper's cases), trot in "
         "place 20 s; 10 payloads uniform in 20-120 kg at positions uniform over the deck "
         "(|x| <= 60 cm, |y| <= 25 cm, inside the trunk's 68 x 28.5 cm half-footprint), on a "
         "trunk CoM uniform in |c_x| <= 10 cm, |c_y| <= 5 cm, loaded at 10 s. The paper assumes a "
         "known cabin: for eq. 24 the controller's `payload_id.cabin_position` is set to the "
         "drawn position; `impulse` is not told it (it does not need it). The wrench "
         "estimator's criteria add 10 payloads of 0-150 kg (seed + 2, the same deck and CoM "
         "bounds): the wrench estimator runs both "
         "sets (loaded at 3 s, unloaded at 6.5 s, 9 s; the position not told), `impulse` the "
         "0-150 kg set too (loaded at 8 s, 16 s); the wrench held-out CoMs run 10 s. On "
         "2026-12-15 the wrench estimator was worked on while looking at the 0-150 kg set's "
         "misses, so its wrench figures are now marked 'seen' (set \"held-out, seen\", out of the "
         "held-out headline), and a fresh draw of 10 payloads of 0-150 kg (seed + 3, run only "
         "for this report) judges it.", ""]
    for method, d in s.get("com", {}).items():
        cs = d["convergence_s"]
        worst = (_f(cs["worst"]) + " s" if not cs["n_missing"]
                 else f"not converged in {cs['n_missing']} case(s)")
        rows = []
        for c in d["cases"]:
            r = c["runs"][0]
            rows.append([c["id"], _xy(c["com_cm"], ".1f"), _xy(r.get("estimate_cm")),
                         _xy(r["error_cm"]), _f(r["convergence_s"]),
                         "yes" if r["fell"] else "no"])
        L += [f"**CoMs, {method} estimator**: error x median {_f(d['error_x_cm']['median'])} "
              f"cm, worst {_f(d['error_x_cm']['worst'])} cm; y median "
              f"{_f(d['error_y_cm']['median'])}, worst {_f(d['error_y_cm']['worst'])} cm; "
              f"convergence (0.6 / 0.5 cm band) median {_f(cs['median'])} s, "
              f"worst {worst}"
              f"; {d['fell']} fell.", ""]
        L += _table(["case", "true CoM [cm]", "estimate [cm]", "|error| x, y [cm]",
                     "convergence [s]", "fell"], rows) + [""]
    for key, d in s.get("payload", {}).items():
        rows = [[c["id"], _f(c["mass_kg"], ".1f"), _xy(c["position_cm"], ".0f"),
                 _xy(c["com_cm"], ".1f"), _f(c.get("identified_kg")),
                 _f(c.get("error_pct"), ".1f"), _f(c.get("detection_delay_s")),
                 "yes" if c.get("fell") else "no"] for c in d["cases"]]
        k = d["counts"]
        L += [f"**Payloads, {d.get('label', key)}**: mass "
              f"error median {_f(k['error_pct']['median'], '.1f')} %, worst "
              f"{_f(k['error_pct']['worst'], '.1f')} %; {k['within_12_pct']} of {k['cases']} "
              f"within 12 %.", ""]
        L += _table(["case", "mass [kg]", "position [cm]", "trunk CoM [cm]", "identified [kg]",
                     "error [%]", "detection delay [s]", "fell"], rows) + [""]
    return L


def _side_by_side(summary: dict) -> list[str]:
    """The paper's estimator family and the wrench estimator per Sec. V experiment, in
    the ideal and realistic columns (median (worst) over seeds where there are several)."""
    L = ["## The paper's estimator and the wrench estimator side by side", "",
         "`paper`: `controller.com.method = \"paper\"`, eq. 17-24 as the paper states them, "
         "their free parameters from the search (kind a); `tuned`: `\"paper-tuned\"`, the same "
         "estimator with our tuned stance window and wait, `impulse` identification (kind b); "
         "`wrench`: "
         "the Newton-Euler wrench estimator (kinds b and d). Cells: median (worst) "
         "over the seeds and cases; `-` not run in that column.", ""]
    for col in ("ideal", "realistic"):
        c = summary["columns"].get(col)
        if not c:
            continue
        sec = c["sections"]
        rows = []
        va = sec["V-A"].get("methods", {})
        for key, label, spec in (("convergence_s", "V-A convergence, 0.6 / 0.5 cm band [s]",
                                  ".2f"), ("error_x_cm", "V-A error x [cm]", ".2f"),
                                 ("error_y_cm", "V-A error y [cm]", ".2f")):
            rows.append([label, *(_mw(va.get(m, {}).get(key), spec) for m in METHODS)])
        rec = {}
        for m, d in va.items():
            vals = [imp["recovery_band_s"] for p in (d.get("pendulum") or []) if p
                    for imp in p["impacts"]]
            rec[m] = seed_stats(vals) if vals else None
        rows.append(["V-A pendulum: back in the band after a strike [s]",
                     *(_mw(rec.get(m)) for m in METHODS)])
        vb = sec["V-B"].get("methods", {})
        rows.append(["V-B median error x / y, worst of 4 cases [% of ref]",
                     *(_vb_worst(vb.get(m)) for m in METHODS)])
        vc = [r for r in sec["V-C"].get("rows", []) if r["kind"] == "force"]
        rows.append(["V-C eq. 25 error x at sigma 400 N [cm]",
                     *(_vc_at(vc, m, 400.0) for m in METHODS)])
        rows.append(["V-D largest waypoint error x / y, 0.2 m/s [%]",
                     *(_vd_worst(sec["V-D"], m) for m in METHODS)])
        ve = sec["V-E"]
        rows.append(["V-E Table 3 mass error [%]",
                     _mw((ve.get("eq24") or {}).get("counts", {}).get("error_pct"), ".1f"),
                     _mw((ve.get("default") or {}).get("counts", {}).get("error_pct"), ".1f"),
                     _mw((ve.get("wrench") or {}).get("counts", {}).get("error_pct"), ".1f")])
        ho = sec["held-out"]
        for key, label in (("error_x_cm", "held-out CoMs error x [cm]"),
                           ("error_y_cm", "held-out CoMs error y [cm]"),
                           ("convergence_s", "held-out CoMs convergence [s]")):
            rows.append([label, *(_mw(ho["com"].get(m, {}).get(key)) for m in METHODS)])
        rows.append(["held-out CoMs: runs fallen",
                     *(f"{ho['com'][m]['fell']} of "
                       f"{sum(len(x['runs']) for x in ho['com'][m]['cases'])}"
                       if m in ho["com"] else "-" for m in METHODS)])
        pl = ho["payload"]
        rows.append(["held-out payloads 20-120 kg, mass error [%]",
                     _mw((pl.get("eq24") or {}).get("counts", {}).get("error_pct"), ".1f"),
                     _mw((pl.get("impulse") or {}).get("counts", {}).get("error_pct"), ".1f"),
                     _mw((pl.get("wrench") or {}).get("counts", {}).get("error_pct"), ".1f")])
        rows.append(["held-out payloads 0-150 kg (wrench: seen), mass error [%]", "-",
                     _mw((pl.get("impulse150") or {}).get("counts", {}).get("error_pct"), ".1f"),
                     _mw((pl.get("wrench150") or {}).get("counts", {}).get("error_pct"), ".1f")])
        rows.append(["held-out payloads 0-150 kg, fresh draw, mass error [%]", "-", "-",
                     _mw((pl.get("wrench150f") or {}).get("counts", {}).get("error_pct"),
                         ".1f")])
        L += [f"**{COLUMN_TITLES[col]}**", ""]
        L += _table(["experiment", "paper", "tuned", "wrench"], rows) + [""]
    real = summary["columns"].get("realistic") or summary["columns"].get("ideal")
    dec = (real or {}).get("sections", {}).get("held-out", {}).get("decision") if real else None
    if dec:
        rows = []
        for m, d in dec.items():
            rows.append([m, f"{d['fell']} of {d['com_runs']}", _mw(d["error_x_cm"]),
                         _mw(d["error_y_cm"]), _mw(d["convergence_s"]),
                         _mw(d.get("mass_error_pct"), ".1f")])
        col = "realistic" if summary["columns"].get("realistic") else "ideal"
        L += [f"**The default of `controller.com.method`**, decided on the held-out cases "
              f"({COLUMN_TITLES[col]} column; CoMs over the seeds, the 0-150 kg payloads; "
              "paper's method has no 0-150 kg payload run):", ""]
        L += _table(["method", "CoM runs fallen", "error x [cm]", "error y [cm]",
                     "convergence [s]", "mass error [%]"], rows) + [""]
    return L


def _mw(st: dict | None, spec: str = ".2f") -> str:
    """'median (worst)' of a seed_stats dict."""
    if not st or not st.get("n"):
        return "-"
    w = _f(st["worst"], spec) if st["worst"] is not None else "n/a"
    return f"{_f(st['median'], spec)} ({w})"


def _vb_worst(cases: list | None) -> str:
    if not cases:
        return "-"
    px = [c.get("median_error_x_pct") for c in cases]
    py = [c.get("median_error_y_pct") for c in cases]
    fx = [v for v in px if v is not None]
    fy = [v for v in py if v is not None]
    return f"{_f(max(fx) if fx else None, '.1f')} / {_f(max(fy) if fy else None, '.1f')}"


def _vc_at(rows: list, method: str, sigma: float) -> str:
    for r in rows:
        if r.get("method") == method and r["force_std_n"] == sigma:
            return _mw(r["convergence_error_x_cm"])
    return "-"


def _vd_worst(vd: dict, method: str) -> str:
    d = vd.get("speeds", {}).get("vx02", {}).get(method)
    if not d:
        return "-"
    xs, ys = [], []
    for wps in d["waypoints"]:
        if wps is None:
            return "run failed"
        xs += [w["error_pct"][0] for w in wps if w.get("estimate_cm") is not None
               and w["error_pct"][0] is not None]
        ys += [w["error_pct"][1] for w in wps if w.get("estimate_cm") is not None
               and w["error_pct"][1] is not None]
    return f"{_f(max(xs) if xs else None, '.1f')} / {_f(max(ys) if ys else None, '.1f')}"


def _runs_table(summary: dict, exps: tuple[Experiment, ...]) -> list[str]:
    rows = []
    for e in exps:
        r = summary["runs"].get(e.id)
        if r is None:
            rows.append([f"`{e.id}`", e.description, "", "", "", "not run"])
            continue
        m = r.get("metrics") or {}
        status = ("ok" if r.get("ok") else f"failed: {r.get('error')}")
        if m.get("fell"):
            status += f"; fell at {_f(m.get('fall_time_s'))} s"
        rows.append([f"`{e.id}`", e.description, _f(m.get("sim_time_s"), ".1f"),
                     _f(r.get("wall_time_s"), ".1f"), _f(m.get("real_time_factor"), ".1f"),
                     status])
    return ["## Runs", "", *_table(["id", "experiment", "simulated [s]", "task wall [s]",
                                    "real-time factor", "status"], rows), ""]


WRITERS = {"V-A": _va, "V-B": _vb, "V-C": _vc, "V-D": _vd, "V-E": _ve, "held-out": _heldout}


WRENCH_CRITERIA_PREFIX = "[wrench criteria] "
"""Claims of the wrench estimator's own criteria (kind d) start with this."""
SET_ORDER = ("tuning", "held-out", SEEN_SET)
"""Order of the sets in :func:`_wrench_criteria` (other sets after them)."""


def _wrench_criteria(summary: dict) -> list[str]:
    """The wrench estimator's own criteria per column, the held-out set apart."""
    L = ["## The wrench estimator's own criteria (kind d)", "",
         "Each criterion as the report measures it, per column, grouped by set: "
         "`tuning` (the cases its gains were chosen on), `held-out` (nothing was tuned on "
         f"them), `{SEEN_SET}` (held out once, then looked at while the estimator was worked "
         "on). The estimator is judged on the realistic column's held-out rows.", ""]
    for col in ("realistic", "ideal"):
        checks = [c for c in (summary["columns"].get(col) or {}).get("checks", [])
                  if c["claim"].startswith(WRENCH_CRITERIA_PREFIX)]
        if not checks:
            continue
        rank = {k: i for i, k in enumerate(SET_ORDER)}
        checks = sorted(checks, key=lambda c: rank.get(c["set"], len(SET_ORDER)))
        met = sum(1 for c in checks if c["ok"])
        L += [f"**{COLUMN_TITLES[col]}**: {met} of {len(checks)} met", ""]
        L += _table(["set", "section", "criterion", "ours", "met"],
                    [[c["set"], c["section"], c["claim"][len(WRENCH_CRITERIA_PREFIX):], c["ours"],
                      _mark(c["ok"])] for c in checks]) + [""]
    L += _payload_floor(summary.get("payload_floor"))
    return L


def _payload_floor(doc: dict | None) -> list[str]:
    """The payload floor (:data:`PAYLOAD_FLOOR_FILE`): the smallest mass detected in every run,
    and the smallest from which every criterion holds in every run."""
    if not doc:
        return []
    fl = doc.get("floor") or {}
    kg = lambda v: "none of the masses swept" if v is None else f"{v:g} kg"  # noqa: E731
    n = sum(r.get("runs", 0) for r in doc.get("masses", []))
    masses = ", ".join(f"{r['mass_kg']:g}" for r in doc.get("masses", []))
    return [f"**Payload floor** ({doc.get('draw')} draw, realistic, {n} runs: {masses} kg at "
            f"{doc.get('positions')} positions x seeds {doc.get('seeds')}; "
            f"`scripts/wrench_floor.py`, `{PAYLOAD_FLOOR_FILE}`): a load is detected in every "
            f"run from {kg(fl.get('detected_kg'))}; every criterion (mass <= 3 %, position <= 3 "
            f"cm, load and unload <= 0.3 s, no false event) holds in every run from "
            f"{kg(fl.get('criteria_kg'))}.", ""]


def render_markdown(summary: dict, exps: tuple[Experiment, ...], figs: dict,
                    run_info: dict) -> str:
    """The report text."""
    est = run_info.get("estimated_wall_time_s")
    L = ["# Sec. V of the paper, reproduced", "",
         f"**Total wall time of the reproduction: {_f(run_info.get('wall_time_s'), '.0f')} s** "
         f"({_f((run_info.get('wall_time_s') or 0) / 60.0, '.1f')} min; estimated before the "
         f"run: {_f((est or 0) / 60.0, '.1f')} min) for {run_info.get('n_experiments')} runs "
         f"({_f(run_info.get('sim_time_s'), '.0f')} s simulated), {run_info.get('cluster')}.",
         "",
         f"Revision {run_info.get('revision') or 'unknown'}, {run_info.get('date')}. "
         "Regenerate with `scripts/regenerate_report.sh` (or `make report`; `make reproduce` "
         "writes to `results/reproduce/`); the numbers are in `summary.json`. Paper: \"Online "
         "CoM adaptation and payload identification\" "
         "(`shared/paper/com-adaptation-payload-identification.md`), Sec. V; its figures are "
         "images our copy does not carry, so only the numbers of its text and Tables 2-3 are "
         "compared.", ""]
    if run_info.get("note"):
        L += [f"> {run_info['note']}", ""]
    if run_info.get("duration_scale", 1.0) != 1.0:
        L += [f"> Durations scaled by {run_info['duration_scale']:g}: not a full reproduction.",
              ""]
    if run_info.get("quick"):
        L += ["> `--quick`: a few short cases, one seed (CI): not a reproduction.", ""]
    L += _headline(summary)
    L += _reading_guide(summary)
    if summary["failed"] or summary["fell"]:
        L += ["## Failed runs", ""]
        L += [f"- `{f['id']}`: {f['error']}" for f in summary["failed"]]
        L += [f"- `{k}` fell" for k in summary["fell"]]
        L += [""]
    L += _side_by_side(summary)
    L += _wrench_criteria(summary)
    for col in COLUMNS:
        if col in summary["columns"]:
            L += [f"## Checks, {COLUMN_TITLES[col]} column", ""]
            L += _checks_table(summary["columns"][col]["checks"])
    ideal = summary["columns"].get("ideal")
    if ideal:
        L += ["# The sections in detail (ideal column)", ""]
        for sec, fn in WRITERS.items():
            L += fn(ideal["sections"][sec], figs)
    L += _runs_table(summary, exps)
    return "\n".join(L).rstrip() + "\n"


def _search_summary(search: dict | None) -> dict | None:
    """The search as summary.json keeps it (without the README's text)."""
    if not search:
        return None
    return {k: v for k, v in search.items() if k != "readme"}


def write_report(results: dict[str, dict], exps: tuple[Experiment, ...], out_dir: Path,
                 run_info: dict) -> dict:
    """Analyse ``results``, write the figures, ``report.md`` and ``summary.json`` in ``out_dir``.

    Args:
        results: task results by run id.
        exps: the runs that were planned.
        out_dir: destination folder (created).
        run_info: wall_time_s (of the simulations; if ``wall0`` (a ``time.perf_counter()``
            value) is given, the total up to the writing of the report is used instead),
            cluster, workers, duration_scale, revision, date, n_experiments, sim_time_s,
            estimated_wall_time_s, quick.

    Returns:
        The summary written to ``summary.json``.
    """
    from scalf_casadi.report.summary_io import write_summary

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scale = run_info.get("duration_scale", 1.0)
    summary = analyze(results, exps, scale)
    # The paper column's parameter search (its CSVs beside the report, or the repository's).
    search = search_points(find_search_dir(out_dir))
    va = ((summary["columns"].get("ideal") or {}).get("sections") or {}).get("V-A")
    if va is not None:
        va["search"] = _search_summary(search)
    bound_s = ((va or {}).get("methods", {}).get("paper", {}).get("bound") or {}).get(
        "fastest_s")
    # Figures: the ideal column, the first seed of each case, keyed by case id.
    first: dict[str, Experiment] = {}
    for e in sorted((e for e in exps if e.column == "ideal"), key=lambda e: e.seed):
        first.setdefault(e.base, e)
    base_results = {b: results.get(e.id) for b, e in first.items()}
    base_cfgs = {b: e.config(scale) for b, e in first.items()}
    figs = write_figures({k: v for k, v in base_results.items() if v is not None}, base_cfgs,
                         out_dir, search, bound_s)
    info = dict(run_info)
    wall0 = info.pop("wall0", None)
    if wall0 is not None:
        info["wall_time_s"] = time.perf_counter() - wall0
    summary = {"run": info, "figures": figs, "search": _search_summary(search), **summary}
    floor_file = out_dir / PAYLOAD_FLOOR_FILE
    if floor_file.is_file():
        floor = json.loads(floor_file.read_text())
        summary["payload_floor"] = {k: v for k, v in floor.items() if k != "cases"}
    (out_dir / "report.md").write_text(render_markdown(summary, exps, figs, info))
    write_summary(summary, out_dir / "summary.json")
    return summary
