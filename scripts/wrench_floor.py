"""Detection and accuracy floor of the wrench estimator: payload mass swept at tuning positions.

Usage (from the repository root; ``SCALF_OPT=-O1`` while developing)::

    PYTHONPATH=$PWD python scripts/wrench_floor.py [--masses 2,3,4,...] [--seeds 0,1,2]
                                                   [--positions 3] [--jobs 2] [--set K=V ...]

Each mass is loaded (at 3 s, unloaded at 6.5 s, as the report's wrench payload runs) at the
first ``--positions`` payload positions and trunk CoMs of the small-payload tuning draw
(``scripts/wrench_subset.py`` group ``tune-small``, seed TUNE_SEED + 3: tuning positions, not
held-out ones), realistic column, on every seed. Printed per mass: how often the load was
detected, the mass error (kg and %), the payload position error, the load latency, each as
median (worst), and the false events. It characterises where the wrench criteria (mass <= 3 %,
position <= 3 cm, load <= 0.3 s) hold: our own figure, not a judged check. Prints a Markdown
table (stdout; writes nothing): the floor table of ``docs/wrench-evaluation.md``, "Small
payloads".
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from wrench_subset import _run, tune_small_draws  # noqa: E402

from scalf_casadi.report import analysis as A  # noqa: E402
from scalf_casadi.report.experiments import _ho_wrench_pyl  # noqa: E402

MASSES_KG = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 30.0)


def floor_runs(masses, n_positions: int, seeds) -> list:
    draws = tune_small_draws()[:n_positions]
    out = []
    for m in masses:
        for k, case in enumerate(draws, start=1):
            c = dict(case, mass=float(m))
            e = dataclasses.replace(_ho_wrench_pyl(k, c, True), id=f"floor-m{m:g}-p{k}",
                                    base=f"floor-m{m:g}-p{k}", tags=("tuning", "wrench"))
            out += [e.in_column("realistic", s) for s in seeds]
    return out


def _stat(v, fmt="{:.2f}"):
    v = [x for x in v if x is not None and np.isfinite(x)]
    if not v:
        return "n/a"
    return f"{fmt.format(float(np.median(v)))} ({fmt.format(float(np.max(v)))})"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--masses", default=",".join(f"{m:g}" for m in MASSES_KG))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--positions", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    masses = [float(m) for m in a.masses.split(",")]
    seeds = [int(s) for s in a.seeds.split(",")]
    exps = floor_runs(masses, a.positions, seeds)
    print(f"{len(exps)} runs ({len(masses)} masses x {a.positions} positions x {len(seeds)} "
          f"seeds), {sum(e.duration for e in exps):.0f} s simulated; extra {a.set}", flush=True)
    t0 = time.perf_counter()
    work = [(e, tuple(a.set)) for e in exps]
    with ProcessPoolExecutor(a.jobs) as pool:
        results = list(pool.map(_run, work))
    print(f"ran in {time.perf_counter() - t0:.0f} s\n")
    print("| payload | detected | mass error, kg | mass error, % | position error, cm | "
          "load latency, s | false events |")
    print("|---|---|---|---|---|---|---|")
    by_mass: dict[float, list[dict]] = {}
    for e, r in zip(exps, results):
        cfg = dataclasses.replace(e, overrides=(*e.overrides, *a.set)).config()
        by_mass.setdefault(cfg.payload.mass, []).append(A.payload_case(r, cfg))
    for m in masses:
        cases = by_mass.get(m, [])
        false = sum(int(c.get("false_events") or 0) for c in cases)
        det = [c for c in cases if c.get("detection_delay_s") is not None]
        print(f"| {m:g} kg | {len(det)}/{len(cases)} | "
              f"{_stat([c.get('error_kg') for c in det])} | "
              f"{_stat([c.get('error_pct') for c in det], '{:.1f}')} | "
              f"{_stat([c.get('position_error_cm') for c in det])} | "
              f"{_stat([c.get('detection_delay_s') for c in det])} | {false} |")
    print("\n(detected payloads only in the error columns: median (worst))")


if __name__ == "__main__":
    main()
