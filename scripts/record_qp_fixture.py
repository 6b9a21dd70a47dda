"""Record the MPC QPs of tests/codegen/data/mpc_qps.txt from closed-loop runs.

Usage: ``python scripts/record_qp_fixture.py`` (a few minutes: four short runs with the
compiled controller, built first if needed). Keeps, per run of
``codegen.bench.FIXTURE_SOURCES`` (trot-forward, turn, payload from just before the load,
pendulum from just before the first impact), every QP whose unconstrained optimum violates a
constraint (the fast path's fallback; at most ``--max-active``) and up to ``--per-set`` others
spread evenly over the run. Prints what it kept.
"""

from __future__ import annotations

import argparse

import numpy as np

from scalf_casadi.codegen.bench import (
    FIXTURE_SOURCES,
    QpSet,
    fast_path_stats,
    record_qp_set,
    write_qp_sets,
)
from scalf_casadi.config import REPO_ROOT, load_scenario
from scalf_casadi.control.mpc import MpcProblem

OUT = REPO_ROOT / "tests" / "codegen" / "data" / "mpc_qps.txt"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-set", type=int, default=40,
                    help="unconstrained QPs kept per run (default 40)")
    ap.add_argument("--max-active", type=int, default=60,
                    help="QPs with an active constraint kept per run (default 60)")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    sets = []
    header = ["MPC QPs recorded from closed-loop runs by scripts/record_qp_fixture.py",
              "(regenerate with it; the tests compare solvers on them, 1e-6 N)."]
    for name, src in FIXTURE_SOURCES.items():
        qps = record_qp_set(name, src)
        cfg = load_scenario(src.scenario, list(src.overrides))
        stats = fast_path_stats(MpcProblem.from_config(cfg.controller.mpc), qps)
        act = np.flatnonzero(stats.path == 1)
        free = np.flatnonzero(stats.path == 0)
        keep_act = act[np.linspace(0, len(act) - 1, min(len(act), args.max_active))
                       .round().astype(int)] if len(act) else act
        keep_free = free[np.linspace(0, len(free) - 1, min(len(free), args.per_set))
                         .round().astype(int)] if len(free) else free
        idx = np.unique(np.concatenate([keep_act, keep_free]))
        sets.append(QpSet(name, qps.inputs[idx], qps.times[idx], qps.params))
        line = (f"{name}: {len(qps)} QPs recorded ({src.scenario} {' '.join(src.overrides)}, "
                f"t >= {src.t_start:g} s), {len(act)} with the fallback (at most "
                f"{stats.n_active.max()} active); kept {len(idx)} ({len(keep_act)} fallback)")
        header.append(line)
        print(line)
    write_qp_sets(args.out, sets, header)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
