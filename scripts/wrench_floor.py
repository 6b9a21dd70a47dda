"""Detection and accuracy floor of the wrench estimator: payload mass swept at drawn positions.

Usage (from the repository root; ``SCALF_OPT=-O1`` while developing)::

    PYTHONPATH=$PWD python scripts/wrench_floor.py [--masses 3,5,8,...] [--seeds 0,1,2]
                                                   [--positions 3] [--jobs 2] [--set K=V ...]
                                                   [--heldout] [--out floor.json]

Each mass is loaded (at 3 s, unloaded at 6.5 s, as the report's wrench payload runs) at the
first ``--positions`` payload positions and trunk CoMs of a draw, realistic column, on every
seed. The draw is the small-payload tuning draw (``scripts/wrench_subset.py`` group
``tune-small``, seed TUNE_SEED + 3: tuning positions) or, with ``--heldout``, a fresh held-out
draw of its own (:data:`FLOOR_HELDOUT_SEED`, run once, after tuning: it judges the floor).

Printed per mass: how often the load was detected, the mass error (kg and %), the payload
position error, the load and unload latencies, each as median (worst) over the detected runs,
the false events, and whether every criterion holds in every run (mass <= 3 %, position <= 3 cm,
load and unload <= 0.3 s, no false event). Then the campaign's floor (:func:`floor_figures`):
the smallest mass from which every run detects the load, and the smallest from which every
criterion holds in every run (the mass and every larger one swept). A Markdown table (stdout):
the floor table of ``docs/wrench-evaluation.md``, "Small payloads"; ``--out`` writes the table's
numbers, the floor and the per-run cases as JSON (``docs/results/wrench-floor.json`` is one).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from wrench_subset import _run, tune_small_draws  # noqa: E402

from scalf_casadi.report import analysis as A  # noqa: E402
from scalf_casadi.report.experiments import _ho_wrench_pyl, heldout_payloads  # noqa: E402
from scalf_casadi.sim.metrics import nan_to_none  # noqa: E402

MASSES_KG = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 30.0)
FLOOR_HELDOUT_SEED = 20261223
"""Seed of the floor's held-out draw of positions and CoMs (the report's held-out draws use
20260815-18, the tuning draws 4242-4245): looked at only to judge the floor. The earlier floor
draws, seeds 20261221 and 20261222, were looked at while the small-step test was worked on (its
take-over's onset, its retries; docs/wrench-evaluation.md, "The payload floor"): seen, no
longer judges."""
N_DRAW = 10
CRITERIA = {"mass_pct": 3.0, "position_cm": 3.0, "load_s": 0.3, "unload_s": 0.3}
"""The wrench criteria per run: mass error <= 3 %, position error <= 3 cm, load and unload
confirmed <= 0.3 s after the true change (and no false event)."""


def floor_draws(heldout: bool) -> tuple[dict, ...]:
    """Positions and CoMs of the sweep: the tune-small draw, or the fresh held-out draw."""
    if heldout:
        return heldout_payloads(FLOOR_HELDOUT_SEED, N_DRAW, (0.0, 20.0))
    return tune_small_draws()


def floor_runs(masses, n_positions: int, seeds, heldout: bool = False) -> list:
    draws = floor_draws(heldout)[:n_positions]
    tag = "floorho" if heldout else "floor"
    out = []
    for m in masses:
        for k, case in enumerate(draws, start=1):
            c = dict(case, mass=float(m))
            e = dataclasses.replace(_ho_wrench_pyl(k, c, True), id=f"{tag}-m{m:g}-p{k}",
                                    base=f"{tag}-m{m:g}-p{k}",
                                    tags=("heldout" if heldout else "tuning", "wrench"))
            out += [e.in_column("realistic", s) for s in seeds]
    return out


def case_holds(c: dict) -> bool:
    """Every wrench criterion holds in this run (:data:`CRITERIA`, detected, no false event)."""
    def le(key, bound):
        v = c.get(key)
        return v is not None and np.isfinite(v) and v <= bound
    return (le("error_pct", CRITERIA["mass_pct"]) and le("position_error_cm",
                                                          CRITERIA["position_cm"])
            and le("detection_delay_s", CRITERIA["load_s"])
            and le("unload_detection_delay_s", CRITERIA["unload_s"])
            and not int(c.get("false_events") or 0))


def _detected(c: dict) -> bool:
    d = c.get("detection_delay_s")
    return d is not None and bool(np.isfinite(d))


def floor_figures(by_mass: dict[float, list[dict]]) -> dict:
    """The campaign's floor: ``detected_kg``, the smallest swept mass from which (it and every
    larger one) every run detected the load, and ``criteria_kg``, the smallest from which every
    criterion holds in every run (None: not even at the largest)."""
    masses = sorted(m for m in by_mass if by_mass[m])
    out = {}
    for key, ok in (("detected_kg", _detected), ("criteria_kg", case_holds)):
        floor = None
        for m in reversed(masses):
            if all(ok(c) for c in by_mass[m]):
                floor = m
            else:
                break
        out[key] = floor
    return out


def _vals(cases, key):
    return [float(c[key]) for c in cases if c.get(key) is not None and np.isfinite(c[key])]


def _stat(v, fmt="{:.2f}"):
    if not v:
        return "n/a"
    return f"{fmt.format(float(np.median(v)))} ({fmt.format(float(np.max(v)))})"


def mass_row(m: float, cases: list[dict]) -> dict:
    det = [c for c in cases if _detected(c)]
    row = {"mass_kg": m, "runs": len(cases), "detected": len(det),
           "false_events": sum(int(c.get("false_events") or 0) for c in cases),
           "all_criteria": sum(case_holds(c) for c in cases)}
    for key in ("error_kg", "error_pct", "position_error_cm", "detection_delay_s",
                "unload_detection_delay_s"):
        v = _vals(det, key)
        row[key] = {"median": float(np.median(v)) if v else None,
                    "worst": float(np.max(v)) if v else None}
    return row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--masses", default=",".join(f"{m:g}" for m in MASSES_KG))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--positions", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--heldout", action="store_true",
                    help="the floor's fresh held-out draw (judge once, after tuning)")
    ap.add_argument("--out", type=Path, help="write the figures and the per-run cases (JSON)")
    a = ap.parse_args(argv)
    masses = [float(m) for m in a.masses.split(",")]
    seeds = [int(s) for s in a.seeds.split(",")]
    exps = floor_runs(masses, a.positions, seeds, a.heldout)
    draw = "held-out" if a.heldout else "tuning"
    print(f"{len(exps)} runs ({len(masses)} masses x {a.positions} {draw} positions x "
          f"{len(seeds)} seeds), {sum(e.duration for e in exps):.0f} s simulated; extra "
          f"{a.set}", flush=True)
    t0 = time.perf_counter()
    work = [(e, tuple(a.set)) for e in exps]
    with ProcessPoolExecutor(a.jobs) as pool:
        results = list(pool.map(_run, work))
    wall = time.perf_counter() - t0
    print(f"ran in {wall:.0f} s\n")
    by_mass: dict[float, list[dict]] = {}
    for e, r in zip(exps, results):
        cfg = dataclasses.replace(e, overrides=(*e.overrides, *a.set)).config()
        c = A.payload_case(r, cfg)
        c.update(id=e.id, seed=e.seed, position=list(cfg.payload.position),
                 events=[f"{x['kind']}@{x['time_s']:.2f}" for x in
                         ((r or {}).get("metrics") or {}).get("events") or []])
        by_mass.setdefault(cfg.payload.mass, []).append(c)
    print("| payload | detected | mass error, kg | mass error, % | position error, cm | "
          "load latency, s | unload latency, s | false events | every criterion |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = []
    for m in masses:
        cases = by_mass.get(m, [])
        row = mass_row(m, cases)
        rows.append(row)
        det = [c for c in cases if _detected(c)]
        print(f"| {m:g} kg | {row['detected']}/{row['runs']} | "
              f"{_stat(_vals(det, 'error_kg'))} | {_stat(_vals(det, 'error_pct'), '{:.1f}')} | "
              f"{_stat(_vals(det, 'position_error_cm'))} | "
              f"{_stat(_vals(det, 'detection_delay_s'))} | "
              f"{_stat(_vals(det, 'unload_detection_delay_s'))} | {row['false_events']} | "
              f"{row['all_criteria']}/{row['runs']} |")
    fl = floor_figures(by_mass)
    print("\n(detected payloads only in the error and latency columns: median (worst))")
    print(f"floor ({draw} draw): detected in every run from {fl['detected_kg']} kg; every "
          f"criterion in every run from {fl['criteria_kg']} kg (of the masses swept)")
    if a.out:
        doc = {"draw": draw, "draw_seed": FLOOR_HELDOUT_SEED if a.heldout else "TUNE_SEED + 3",
               "positions": a.positions, "seeds": seeds, "overrides": a.set,
               "criteria": CRITERIA, "floor": fl, "masses": rows,
               "cases": [c for m in masses for c in by_mass.get(m, [])]}
        write_floor(doc, a.out)
        print(f"wrote {a.out}")


CASE_KEYS = ("id", "seed", "mass_kg", "position", "identified_kg", "error_kg", "error_pct",
             "position_error_cm", "detection_delay_s", "unload_detection_delay_s",
             "false_events", "events", "fell")
"""What the JSON keeps of each run (one line each)."""


def write_floor(doc: dict, path: Path) -> None:
    """The floor document as JSON: the figures indented, one line per run."""
    doc = nan_to_none(doc)
    head = {k: v for k, v in doc.items() if k != "cases"}
    text = json.dumps(head, indent=1, default=float)[:-2]
    cases = [json.dumps({k: c.get(k) for k in CASE_KEYS}, default=float)
             for c in doc.get("cases", [])]
    text += ',\n "cases": [\n  ' + ",\n  ".join(cases) + "\n ]\n}\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


if __name__ == "__main__":
    main()
