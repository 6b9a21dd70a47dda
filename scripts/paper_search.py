"""The search of the paper's free parameters (``controller.com.method = "paper"``).

Runs the stages of ``sweeps/paper-*.toml`` with ``scalf sweep`` (Dask; tuning cases only: V-A's
``com-offset`` and its ``pendulum``, and two Table 3 cells of the ``payload`` scenario), adds the
convergence columns the run metrics do not have (from each run's ``log.npz``), and copies each
stage's ``results.csv`` to ``docs/results/paper-search/<stage>.csv``:

* ``search.first_in_band_s``: the first time both axes of the CoM error are inside the paper's
  band (0.6 cm in x, 0.5 cm in y, :data:`~scalf_casadi.sim.metrics.COM_BAND_M`), s from the run's
  start (NaN: never); ``search.first_in_band_x_s`` / ``_y_s`` per axis;
* ``search.settled_x_s`` / ``search.settled_y_s``: per axis, the time after which the error
  stays in its band to the end (``com.convergence_time_s`` is the same for both axes at once);
* ``search.error_max_cm[0|1]``: per axis the largest error over the last 2 s (the metric's
  ``com.error_cm`` is the median there);
* payload runs that unload: ``search.identified_kg`` (the mass estimate just before the unload
  starts, as the report reads Table 3) and ``search.after_unload_pct`` (the estimate at the
  run's end, % of the payload's mass; the report's "back within 12 %" check).

Usage::

    python scripts/paper_search.py --stage all --out results/paper-search
    python scripts/paper_search.py --stage 2-cx --out results/paper-search   # one stage
    python scripts/paper_search.py --augment results/paper-search/2-cx       # columns only

Each stage's TOML fixes every parameter of the stages before it in its ``[set]``, so a stage
reruns alike whatever the ``"paper"`` preset holds. The run folders (``--out``) are not
committed; the CSVs are.
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from scalf_casadi.sim.metrics import COM_BAND_M, COM_WINDOW_S

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("1-cy", "2-cx", "3-pendulum", "4-eq24-c2m60", "4-eq24-c1m20")
"""The stages, in order: sweeps/paper-<stage>.toml."""
RESULTS = ROOT / "docs" / "results" / "paper-search"
EXTRA = ("search.first_in_band_s", "search.first_in_band_x_s", "search.first_in_band_y_s",
         "search.settled_x_s", "search.settled_y_s", "search.error_max_cm[0]",
         "search.error_max_cm[1]", "search.identified_kg", "search.after_unload_pct")


def _first(t: np.ndarray, inside: np.ndarray) -> float:
    idx = np.flatnonzero(inside)
    return float(t[idx[0]]) if idx.size else math.nan


def _settled(t: np.ndarray, inside: np.ndarray) -> float:
    out = np.flatnonzero(~inside)
    if out.size == 0:
        return 0.0
    if out[-1] == t.size - 1:
        return math.nan
    return float(t[out[-1] + 1])


def convergence_columns(log_path: Path) -> dict[str, float]:
    """The :data:`EXTRA` columns of one run from its ``log.npz``."""
    z = np.load(log_path)
    t, err = z["t"], np.abs(z["est_com"] - z["truth_com"])
    band = np.asarray(COM_BAND_M)
    inside = err <= band
    late = t >= t[-1] - COM_WINDOW_S
    cols = {"search.first_in_band_s": _first(t, inside.all(axis=1)),
            "search.first_in_band_x_s": _first(t, inside[:, 0]),
            "search.first_in_band_y_s": _first(t, inside[:, 1]),
            "search.settled_x_s": _settled(t, inside[:, 0]),
            "search.settled_y_s": _settled(t, inside[:, 1]),
            "search.error_max_cm[0]": 100.0 * float(err[late, 0].max()),
            "search.error_max_cm[1]": 100.0 * float(err[late, 1].max())}
    truth, est = z["truth_m_pyl"].ravel(), z["est_m_pyl"].ravel()
    mass = float(truth.max())
    if mass > 0.0 and truth[-1] == 0.0:
        carried = np.flatnonzero(truth >= mass)
        cols["search.identified_kg"] = float(est[carried[-1]])
        cols["search.after_unload_pct"] = 100.0 * abs(float(est[-1])) / mass
    return cols


def augment(out: Path) -> Path:
    """Add the :data:`EXTRA` columns to ``out/results.csv`` (rows without a log keep them
    empty); returns the path."""
    path = out / "results.csv"
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    fields = list(rows[0]) if rows else []
    fields += [k for k in EXTRA if k not in fields]
    for r in rows:
        log = out / "runs" / r["run"] / "log.npz"
        if r["status"] == "ok" and log.exists():
            r.update({k: f"{v:.4g}" for k, v in convergence_columns(log).items()})
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    return path


def run_stage(stage: str, out: Path, workers: int) -> Path:
    """``scalf sweep sweeps/paper-<stage>.toml`` into ``out/<stage>``, the columns added, the
    CSV copied to docs/results/paper-search/<stage>.csv."""
    folder = out / stage
    subprocess.run([sys.executable, "-m", "scalf_casadi.cli", "sweep",
                    str(ROOT / "sweeps" / f"paper-{stage}.toml"), "--out", str(folder),
                    "--workers", str(workers), "--quiet"], check=True)
    csv_path = augment(folder)
    RESULTS.mkdir(parents=True, exist_ok=True)
    shutil.copy(csv_path, RESULTS / f"{stage}.csv")
    return RESULTS / f"{stage}.csv"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stage", default="all", help=f"one of {', '.join(STAGES)} or 'all'")
    ap.add_argument("--out", type=Path, default=Path("results/paper-search"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--augment", type=Path, help="only add the columns to DIR/results.csv")
    a = ap.parse_args()
    if a.augment:
        print(augment(a.augment))
        return
    stages = STAGES if a.stage == "all" else (a.stage,)
    for s in stages:
        if s not in STAGES:
            ap.error(f"--stage: {s!r} is not one of {', '.join(STAGES)} or 'all'")
        print(run_stage(s, a.out, a.workers))


if __name__ == "__main__":
    main()
