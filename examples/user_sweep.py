"""A user-defined sweep: payload mass against its position, on Dask, through the sweep API.

Run:  python examples/user_sweep.py [--duration 8] [--workers 2] [--out DIR]

The same as ``scalf sweep GRID.toml`` with this GRID.toml, built in Python instead::

    scenario = "trot-in-place"
    [set]
    duration = 8.0
    "payload.load_time" = 1.0
    [grid]
    "payload.mass" = [20.0, 60.0]
    "payload.position" = [[0.51, 0.2], [-0.4, -0.1]]

Every point runs on a local Dask cluster (``--workers`` processes; or ``--scheduler ADDRESS``);
``OUT/results.csv`` gets one row per point and ``OUT/plots/`` a plot per metric; re-running
into the same OUT skips the runs already done. The table printed: the payload the robot was
given against the one its controller estimated (kg) and the CoM error at the end (cm, B).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from scalf_casadi import SweepSpec, sweep


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=8.0, help="simulated time per run, s")
    p.add_argument("--workers", type=int, default=2, help="local Dask worker processes")
    p.add_argument("--scheduler", help="an existing Dask scheduler instead, tcp://HOST:PORT")
    p.add_argument("--out", type=Path, default=Path("results/example-sweep"))
    args = p.parse_args()

    spec = SweepSpec(
        scenario="trot-in-place",
        grid=(("payload.mass", (20.0, 60.0)),
              ("payload.position", ((0.51, 0.2), (-0.4, -0.1)))),
        fixed=(("duration", args.duration), ("payload.load_time", 1.0)),
        plots=("payload.estimate_kg", "com.error_cm[0]", "roll_deg.rms"))
    res = sweep(spec, args.out, workers=None if args.scheduler else args.workers,
                scheduler=args.scheduler, progress=False, log=None)
    print(f"{len(res.rows)} runs ({res.n_ok} ok, {res.n_fell} fell, {res.n_error} error) in "
          f"{res.wall_time_s:.1f} s on {res.where or 'nothing (all done earlier)'}; "
          f"{res.csv_path}")
    print("mass [kg]  position [m]     status  estimate [kg]  CoM error x, y [cm]")
    for r in res.rows:
        est = r.get("payload.estimate_kg")
        ex, ey = r.get("com.error_cm[0]"), r.get("com.error_cm[1]")
        print(f"{r['payload.mass']:9.1f}  {str(list(r['payload.position'])):15s}  "
              f"{r['status']:6s}  {'n/a' if est is None else f'{est:13.1f}'}  "
              f"{'n/a' if ex is None else f'{ex:.2f}, {ey:.2f}'}")


if __name__ == "__main__":
    main()
