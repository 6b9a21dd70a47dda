"""Run every robot's five cases (scalf_casadi.report.robots) and print the robots table.

    python scripts/robots_table.py                       # hyq b1 b1-z1 go2 scalf3, 8 s runs
    python scripts/robots_table.py go2 --duration 6 --out results/robots

Writes ``<out>/robots.json`` (every figure) and ``<out>/table.md`` (default ``results/robots``):
the table of ``docs/results.md`` ("Other robots") and ``docs/robots.md``. The MPC solve time is
given as a ratio to a bare MuJoCo step of the same robot's scene measured in the same run (the
machine's speed varies 4-5x between days).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import mujoco
import numpy as np

from scalf_casadi.config import MODEL_DIR
from scalf_casadi.report.robots import (case_figures, com_tolerance, markdown_table, robot_cases,
                                        robot_mass)
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics, nan_to_none

DEFAULT_ROBOTS = ("hyq", "b1", "b1-z1", "go2", "scalf3")


def bare_step_us(name: str, steps: int = 2000, repeats: int = 5) -> float:
    """Median wall time of one ``mj_step`` of the robot's scene from its home keyframe, us."""
    scene = MODEL_DIR / name / "scene.xml"
    m = mujoco.MjModel.from_xml_path(str(scene))
    d = mujoco.MjData(m)
    out = []
    for _ in range(repeats):
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        out.append((time.perf_counter() - t0) / steps * 1e6)
    return float(np.median(out))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=list(DEFAULT_ROBOTS))
    ap.add_argument("--duration", type=float, default=8.0, help="simulated time per case, s")
    ap.add_argument("--out", type=Path, default=Path("results/robots"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.robots:
        cases = robot_cases(name, duration=args.duration)
        figures, metrics = {}, {}
        for case, rc in cases.items():
            t0 = time.perf_counter()
            log = simulate(rc.cfg)
            metrics[case] = compute_metrics(log, rc.cfg)
            figures[case] = case_figures(rc, metrics[case])
            print(f"{name:7s} {case:9s} {time.perf_counter() - t0:6.1f} s wall  "
                  + "  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                              for k, v in figures[case].items()), flush=True)
        rows.append({"robot": name, "mass": robot_mass(name), "cases": figures,
                     "step_us": bare_step_us(name), "com_tol_m": com_tolerance(name),
                     "metrics": metrics})
    table = markdown_table(rows)
    (args.out / "table.md").write_text(table + "\n", encoding="utf-8")
    (args.out / "robots.json").write_text(json.dumps(nan_to_none(rows), indent=1),
                                          encoding="utf-8")
    print(table)


if __name__ == "__main__":
    main()
