"""``report.md`` and ``summary.json`` of ``scalf reproduce``: our Sec. V numbers beside the paper's.

:func:`write_report` runs :func:`~scalf_casadi.report.analysis.analyze`, writes the figures
(:mod:`~scalf_casadi.report.figures`), then the Markdown report and the JSON summary. Every
section ends with a plain statement of where we match the paper and where we do not, taken from
the checks of the analysis (no number is adjusted).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from scalf_casadi.report import paper
from scalf_casadi.report.analysis import analyze
from scalf_casadi.report.experiments import EXPERIMENTS, SECTIONS, Experiment
from scalf_casadi.report.figures import write_figures

SECTION_TITLES = {
    "V-A": "V-A. CoM estimation with a predefined reference (Fig. 5, 6)",
    "V-B": "V-B. Reliability analysis (Fig. 7)",
    "V-C": "V-C. Sensitivity analysis (Table 2, Fig. 8)",
    "V-D": "V-D. Adaptation to time-varying CoMs (Fig. 10-12)",
    "V-E": "V-E. Mass identification of payloads (Table 3)",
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


def _verdict(checks: list[dict]) -> list[str]:
    yes = [c for c in checks if c["ok"] is True]
    no = [c for c in checks if c["ok"] is False]
    na = [c for c in checks if c["ok"] is None]
    lines = ["**Where we match and where we do not.**", ""]
    if yes:
        lines.append(f"- Match ({len(yes)}): " + "; ".join(f"{c['claim']} ({c['ours']})"
                                                          for c in yes) + ".")
    if no:
        lines.append(f"- **Do not match** ({len(no)}): " + "; ".join(
            f"{c['claim']}: ours {c['ours']}, paper {c['paper']}" for c in no) + ".")
    if na:
        lines.append(f"- Not comparable ({len(na)}): " + "; ".join(
            f"{c['claim']} ({c['ours']}{'; paper: ' + c['paper'] if c['paper'] else ''})"
            for c in na) + ".")
    if not checks:
        lines.append("- Nothing to compare: the runs of this section are missing.")
    return [*lines, ""]


def _runs_missing(section: dict) -> list[str]:
    bad = [(k, s) for k, s in section.get("runs", {}).items() if not s.get("ok")]
    return [f"> Run `{k}`: {s.get('error') or 'failed'}" for k, s in bad] + ([""] if bad else [])


# --------------------------------------------------------------------------------------------


def _va(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-A']}", "",
         "Trot in place with the true trunk CoM at [15, -8] cm (frame B); the estimator starts "
         "at zero when the trot starts. Without adaptation = `controller.adapt_com=false`, "
         "`controller.identify_payload=false`. Paper: converges within 3 s, error < 0.6 cm (x) "
         "and < 0.5 cm (y); back within 3 s after each 50 kg pendulum impact; roll and pitch "
         "oscillation \"remarkably decreased\" with adaptation.", ""]
    L += _runs_missing(s)
    f5 = s.get("fig5")
    if f5:
        h = f5.get("horizon", {})
        rows = [["first time both axes are within 1 cm", f"{_f(f5['first_within_1cm_s'])} s",
                 "-"],
                ["convergence time (both axes within 1 cm to the end)",
                 f"{_f(f5['convergence_time_s'])} s from t = 0 "
                 f"({_f(f5['convergence_after_trot_start_s'])} s after the trot starts at "
                 f"{_f(f5['trot_start_s'], 'g')} s)", "< 3 s"],
                ["estimate [x, y] (median, last 2 s)", f"{_xy(f5['estimate_cm'])} cm",
                 f"truth {_xy(f5['true_cm'], '.0f')} cm"],
                ["error [x, y] (median abs, last 2 s)", f"{_xy(f5['error_cm'])} cm",
                 f"< {_xy(paper.VA_ERROR_CM, '.1f')} cm"]]
        if h:
            rows.append([f"eq. 25 / eq. 26 errors over t >= {_f(h['start_s'], 'g')} s",
                         f"{_xy([h['convergence_error_x_cm'], h['convergence_error_y_cm']])} / "
                         f"{_xy([h['whisker_error_x_cm'], h['whisker_error_y_cm']])} cm", "-"])
        L += _table(["quantity", "ours", "paper"], rows) + [""]
    L += _image(figs.get("fig5"), "Fig. 5: CoM estimate vs truth")
    f6 = s.get("fig6")
    if f6:
        rows = []
        for name in ("roll", "pitch"):
            d = f6[f"{name}_rms_deg"]
            rows.append([f"{name} rms [deg]", _f(d["with"], ".3f"), _f(d["without"], ".3f"),
                         _f(d["ratio_with_over_without"])])
        vw, vwo = f6["velocity_rms_error_mps"]["with"], f6["velocity_rms_error_mps"]["without"]
        rows.append(["velocity rms error [vx, vy] [m/s]", _xy(vw, ".3f"), _xy(vwo, ".3f"),
                     _xy([a / b if a is not None and b else None for a, b in zip(vw, vwo)])])
        rows.append(["distance drifted while trotting in place [m]",
                     _f(f6["drift_m"]["with"]), _f(f6["drift_m"]["without"]),
                     _f(f6["drift_m"]["with"] / f6["drift_m"]["without"])
                     if f6["drift_m"]["with"] is not None and f6["drift_m"]["without"] else "n/a"])
        L += ["Fig. 6, with vs without adaptation (statistics over t >= 1 s):", ""]
        L += _table(["quantity", "with", "without", "ratio with / without"], rows) + [""]
    L += _image(figs.get("fig6"), "Fig. 6: roll and pitch with vs without adaptation")
    pend = s.get("pendulum")
    if pend:
        rows = [[imp["direction"], _f(imp["release_s"], "g"), _f(imp["strike_s"]),
                 _f(imp["pre_impact_error_cm"]), _f(imp["peak_error_cm"], ".1f"),
                 _f(imp["recovery_s"]), _f(imp["recovery_to_pre_impact_s"]),
                 f"{_f(imp['peak_speed_before_mps'])} -> {_f(imp['peak_speed_after_mps'])}"]
                for imp in pend["impacts"]]
        L += ["Pendulum impacts (50 kg bob, 0.7 m string, released from horizontal; the strike "
              "time is release + 0.495 s). Errors are the larger of the two axes. The check is "
              "the recovery to within 1 cm of the truth; the next column, the recovery to within "
              "1 cm of the estimate's value before the strike, separates the effect of the "
              "impact from a standing bias of the estimate.", ""]
        L += _table(["bob from", "release [s]", "strike [s]", "error before [cm]",
                     "peak error after [cm]", "recovery to 1 cm of truth [s] (paper < 3 s)",
                     "recovery to 1 cm of the pre-strike estimate [s]",
                     "peak trunk speed 1 s before -> 0.5 s after [m/s]"], rows)
        L += ["", f"Fall: {'yes' if pend['fell'] else 'no'}. Final error "
              f"{_xy(pend['error_cm'])} cm.", ""]
    L += _image(figs.get("fig5_pendulum"), "CoM estimate under the pendulum impacts")
    return L + _verdict(s["checks"])


def _vb(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-B']}", "",
         "Four reference CoMs (Fig. 7: 1 = [15, -10], 2 = [8, 12], 3 = [-10, 7], 4 = [-18, -8] "
         "cm), 70 s each; five-number summaries of the estimate over one minute of the "
         "convergence horizon (t in [10, 70] s, 1 kHz samples), whiskers 1.5 IQR. Paper: the "
         "medians are within 10 % of the reference.", ""]
    rows = []
    for c in s["cases"]:
        if "summary_x_cm" not in c:
            rows.append([str(c["case"]), _xy(c["reference_cm"], ".0f"), "run missing or failed",
                         "", "", "", ""])
            continue
        fx, fy = c["summary_x_cm"], c["summary_y_cm"]
        five = lambda d: "/".join(_f(d[k]) for k in ("lo", "q1", "median", "q3", "hi"))  # noqa
        rows.append([str(c["case"]), _xy(c["reference_cm"], ".0f"), five(fx), five(fy),
                     f"{_f(c['median_error_x_pct'], '.1f')} / {_f(c['median_error_y_pct'], '.1f')}",
                     _xy([c["convergence_error_x_cm"], c["convergence_error_y_cm"]]),
                     f"{fx['n_outliers']} / {fy['n_outliers']}"])
    L += _table(["case", "reference [cm]", "c~_x lo/Q1/med/Q3/hi [cm]",
                 "c~_y lo/Q1/med/Q3/hi [cm]", "median error x / y [% of ref] (paper < 10)",
                 "eq. 25 [x, y] [cm]", "outliers x / y"], rows) + [""]
    L += _image(figs.get("fig7"), "Fig. 7: five-number summaries for the four CoMs")
    return L + _verdict(s["checks"])


def _vc(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-C']}", "",
         "True CoM [15, -8] cm; Gaussian noise on the contact forces (mean 100 N along z, std "
         "100-400 N; realised as joint-torque noise) or on the foot positions (mean 0, std "
         "1-3.5 mm; realised as joint-angle noise), 40 s runs, statistics over t >= 10 s. "
         "Convergence error = |median - truth| (eq. 25), whisker (boundary) error = the "
         "farther whisker edge from the truth (eq. 26).", "",
         "The position-noise row of Table 2 is **not legible in our copy of the paper** (its "
         "cells are bullets), so those four levels have no paper values to compare with.", ""]
    rows = []
    for r in s["rows"]:
        label = (f"force mu {r['force_mean_n']:g} N, sigma {r['force_std_n']:g} N"
                 if r["kind"] == "force" else f"position sigma {r['position_std_mm']:g} mm")
        if "convergence_error_x_cm" not in r:
            rows.append([label, "run missing or failed", "", "", "", ""])
            continue
        ours = [r["convergence_error_x_cm"], r["convergence_error_y_cm"]]
        wsk = [r["whisker_error_x_cm"], r["whisker_error_y_cm"]]
        pe, pw = r["paper_error_cm"], r["paper_whisker_cm"]
        ok = (None if pe is None else all(o is not None and o <= p for o, p in zip(ours, pe)))
        okw = (None if pw is None else all(o is not None and o <= p for o, p in zip(wsk, pw)))
        res = r.get("force_residual_n") or {}
        rows.append([label, _xy(ours), _xy(pe) if pe else "not legible", _xy(wsk),
                     _xy(pw) if pw else "not legible", f"{_mark(ok)} / {_mark(okw)}",
                     f"{_f(res.get('mean'), '.0f')} +- {_f(res.get('std'), '.0f')}"])
    L += _table(["noise", "ours [eps_x, eps_y] cm", "paper [eps_x, eps_y] cm",
                 "ours whisker [x, y] cm", "paper whisker [x, y] cm",
                 "no worse than paper (eq. 25 / 26)",
                 "sensed - true f_z on stance feet [N] (mean +- std)"], rows) + [""]
    L += _image(figs.get("fig8"), "Fig. 8: box plots per noise level")
    return L + _verdict(s["checks"])


def _vd(s: dict, figs: dict) -> list[str]:
    L = [f"## {SECTION_TITLES['V-D']}", "",
         "A 50 kg load driven over the trunk through O-1-2-3-4-O (our waypoints, in cm: O = [0, "
         "0], 1 = [40, 0], 2 = [40, 20], 3 = [-30, 20], 4 = [-30, -20]; the paper's Fig. 9 "
         "positions and CAD CoMs are not in our copy), 5 s dwell and 3 s moves, trot forward at "
         "0.2 m/s. The true CoM is MuJoCo's CoM of trunk + load in B. Paper: the estimate "
         "converges at each waypoint within 15 % (x) and 10 % (y).", ""]
    L += _runs_missing(s)
    if s.get("waypoints"):
        rows = []
        for w in s["waypoints"]:
            if w.get("estimate_cm") is None:
                rows.append([w["waypoint"], _xy(w["window_s"], ".0f"), "not reached", "", "",
                             ""])
                continue
            pct = w["error_pct"]
            rows.append([w["waypoint"], _xy(w["window_s"], ".0f"),
                         _xy(w["load_position_cm"], ".0f"), _xy(w["truth_cm"]),
                         _xy(w["estimate_cm"]), _xy(w["error_cm"]),
                         f"{_f(pct[0], '.1f')} / {_f(pct[1], '.1f')}"])
        L += _table(["waypoint", "window [s]", "load at [cm]", "true CoM [cm]",
                     "estimate [cm]", "|error| [cm]", "error x / y [%] (paper < 15 / < 10)"],
                    rows)
        L += ["", "A % error is n/a where the true coordinate is below 0.5 cm (the load at O).",
              ""]
    L += _image(figs.get("fig10"), "Fig. 10: CoM estimate with the moving load")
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
        L += ["Fig. 11, with vs without adaptation (t >= 1 s; velocities from 2 s):", ""]
        L += _table(["quantity", "with", "without", "ratio with / without"], rows) + [""]
    L += _image(figs.get("fig11"), "Fig. 11: states with vs without adaptation")
    f12 = s.get("fig12")
    if f12:
        rows = []
        for name, label in (("paper", "paper's window"), ("rising", "our c_x rising")):
            for tag in ("without", "with"):
                d = f12[name][tag]
                rows.append([f"{label} {_xy(d['window_s'], 'g')} s", tag, _f(d["mean_fr_n"], ".0f"),
                             _f(d["mean_rl_n"], ".0f"), _f(d["mean_diff_n"], ".0f"),
                             _f(d["rms_diff_n"], ".0f")])
        L += ["Fig. 12: vertical forces of the right-front (FR) and left-hind (RL) feet while "
              "both are in stance. The paper's window [2, 6] s is \"during which c_x varies "
              "from zero to a positive value\"; in our schedule the load rests at O until 5 s "
              "and reaches waypoint 1 at 8 s, so the corresponding window is [5, 9] s; both are "
              "given.", ""]
        L += _table(["window", "adaptation", "mean f_FR [N]", "mean f_RL [N]",
                     "mean f_FR - f_RL [N]", "rms f_FR - f_RL [N]"], rows) + [""]
    L += _image(figs.get("fig12"), "Fig. 12: FR and RL vertical forces")
    return L + _verdict(s["checks"])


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
                     *(_f(c.get("detection_delay_s")) + ("" if c.get("payload_applied", True)
                                                         else " (payload not applied)")
                       for c in row["cases"])])
    L += ["Detection delay after loading [s] (issue: within 1 s):", ""]
    L += _table(["c_CAD [cm]", *(f"{m:g} kg" for m in masses)], rows) + [""]
    k = g["counts"]
    L += [f"{k['identified']} of {k['cases']} cases identified; {k['within_12_pct']} within "
          f"12 %, {k['within_8_pct']} within 8 %; largest error {_f(k['max_error_pct'], '.1f')} "
          f"% (paper: largest 12.23 %, mostly within 8 %); {k['fell']} runs fell.", ""]
    return L


def _ve(s: dict, figs: dict) -> list[str]:
    d, p = s["default"], s["eq24"]
    L = [f"## {SECTION_TITLES['V-E']}", "",
         "Trot in place; m_r measured during the stand; at 10 s the payload is loaded at "
         "[51, 20] cm (its mass ramps in over 0.2 s); after the detection the identification "
         "waits `settle_time` = 3 s, then collects n = 1000 samples. Each cell: identified mass "
         "ours / paper [kg] (error ours / paper). The estimated CoM c~ is the median over the "
         "2 s before loading. The grid is run twice: with the default identification method "
         f"(`controller.payload_id.method = \"{d['method']}\"`) and with the paper's eq. 24 "
         f"(`\"{p['method']}\"`: least squares on the shift of the CoM estimate).", "",
         f"### Default method (`{d['method']}`)", ""]
    L += _payload_tables(d)
    L += ["### The paper's eq. 24 (`" + p["method"] + "`)", ""]
    L += _payload_tables(p)
    L += _image(figs.get("table3"), "Table 3: identified vs true payload mass")
    return L + _verdict(s["checks"])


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


def render_markdown(summary: dict, exps: tuple[Experiment, ...], figs: dict,
                    run_info: dict) -> str:
    """The report text."""
    checks = summary["checks"]
    n_yes = sum(c["ok"] is True for c in checks)
    n_no = sum(c["ok"] is False for c in checks)
    n_na = sum(c["ok"] is None for c in checks)
    L = ["# Sec. V of the paper, reproduced", "",
         f"**Total wall time of the reproduction: {_f(run_info.get('wall_time_s'), '.0f')} s** "
         f"({_f(run_info.get('wall_time_s', 0) / 60.0, '.1f')} min) for "
         f"{run_info.get('n_experiments')} experiments ({_f(run_info.get('sim_time_s'), '.0f')} "
         f"s simulated), {run_info.get('cluster')}.", "",
         f"Revision {run_info.get('revision') or 'unknown'}, {run_info.get('date')}. "
         "Regenerate with `scripts/regenerate_report.sh` (or `make report`; `make reproduce` "
         "writes to `results/reproduce/`); the numbers are in `summary.json`.", ""]
    if run_info.get("duration_scale", 1.0) != 1.0:
        L += [f"> Durations scaled by {run_info['duration_scale']:g}: not a full reproduction.",
              ""]
    L += [f"Paper: \"Online CoM adaptation and payload identification\" "
          "(`shared/paper/com-adaptation-payload-identification.md`), Sec. V. Its figures are "
          "images our copy does not carry, so only the numbers of its text and Tables 2-3 are "
          "compared; the rest is described.", "",
          f"**{n_yes} checks match, {n_no} do not, {n_na} cannot be compared.**", ""]
    L += _table(["section", "claim", "paper", "ours", "match"],
                [[c["section"], c["claim"], c["paper"], c["ours"], _mark(c["ok"])]
                 for c in checks]) + [""]
    if summary["failed"] or summary["fell"]:
        L += ["## Failed runs", ""]
        L += [f"- `{f['id']}`: {f['error']}" for f in summary["failed"]]
        L += [f"- `{k}` fell" for k in summary["fell"]]
        L += [""]
    writers = {"V-A": _va, "V-B": _vb, "V-C": _vc, "V-D": _vd, "V-E": _ve}
    for sec in SECTIONS:
        L += writers[sec](summary["sections"][sec], figs)
    L += _runs_table(summary, exps)
    return "\n".join(L).rstrip() + "\n"


def write_report(results: dict[str, dict], exps: tuple[Experiment, ...], out_dir: Path,
                 run_info: dict) -> dict:
    """Analyse ``results``, write the figures, ``report.md`` and ``summary.json`` in ``out_dir``.

    Args:
        results: task results by experiment id.
        exps: the experiments that were run.
        out_dir: destination folder (created).
        run_info: wall_time_s (of the simulations; if ``wall0`` (a ``time.perf_counter()``
            value) is given, the total up to the writing of the report is used instead),
            cluster, workers, duration_scale, revision, date, n_experiments, sim_time_s.

    Returns:
        The summary written to ``summary.json``.
    """
    from scalf_casadi.report.reproduce import write_summary

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scale = run_info.get("duration_scale", 1.0)
    summary = analyze(results, exps, scale)
    cfgs = {e.id: e.config(scale) for e in EXPERIMENTS}
    figs = write_figures(results, cfgs, out_dir)
    info = dict(run_info)
    wall0 = info.pop("wall0", None)
    if wall0 is not None:
        info["wall_time_s"] = time.perf_counter() - wall0
    summary = {"run": info, "figures": figs, **summary}
    (out_dir / "report.md").write_text(render_markdown(summary, exps, figs, info))
    write_summary(summary, out_dir / "summary.json")
    return summary
