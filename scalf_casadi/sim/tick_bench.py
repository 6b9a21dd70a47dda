"""``scalf bench --tick``: the exported C tick's own timing beside a bare MuJoCo step.

The folder of ``scalf codegen`` is built (default -O2) and ``./main --bench N`` times N ticks of
``scalf_step`` (the check's recorded closed-loop run replayed from power-on as often as needed:
the stand, the trot, the pendulum impact with its constrained QP solves) with the tick's own
``CLOCK_MONOTONIC`` timing. In the same run, as the yardstick, :data:`MUJOCO_STEPS` bare
``mj_step`` calls of the Scalf-III scene (the plant's physics step, timed one by one from
Python). Machine speed varies several times from day to day: read the ratios.
"""

from __future__ import annotations

import re
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scalf_casadi.config import ScenarioConfig

MUJOCO_STEPS = 20_000
BENCH_LINE = re.compile(r"bench: (\d+) ticks \((\d+) constrained solves\): step median (\S+) us, "
                        r"p99 (\S+) us, max (\S+) us")


@dataclass(frozen=True)
class TickBench:
    """Timings of one run, us.

    Attributes:
        ticks, constrained: ticks timed, of which constrained MPC solves.
        tick_us: (median, p99, max) of ``scalf_step``.
        mujoco_us: (median, p99, max) of a bare ``mj_step``, before and after the tick's run
            pooled.
    """

    ticks: int
    constrained: int
    tick_us: tuple[float, float, float]
    mujoco_us: tuple[float, float, float]

    def rows(self) -> list[tuple[str, str, str, str]]:
        """(quantity, C tick us, MuJoCo step us, ratio) per statistic."""
        return [(name, f"{t:.2f}", f"{m:.2f}", f"{t / m:.2f}x")
                for name, t, m in zip(("median", "p99", "max"), self.tick_us, self.mujoco_us)]


def mujoco_step_times(cfg: ScenarioConfig, n: int = MUJOCO_STEPS) -> np.ndarray:
    """(n,) wall time of each of n bare ``mj_step`` calls of the scenario's scene, s."""
    import mujoco

    from scalf_casadi.plant.scalf3 import Scalf3Plant

    plant = Scalf3Plant.from_scenario(cfg)
    m, d = plant.model, plant.data
    perf, step = time.perf_counter, mujoco.mj_step
    out = np.empty(n)
    for i in range(n):
        t0 = perf()
        step(m, d)
        out[i] = perf() - t0
    return out


def _stats(t_s: np.ndarray) -> tuple[float, float, float]:
    return (float(np.median(t_s) * 1e6), float(np.percentile(t_s, 99) * 1e6),
            float(t_s.max() * 1e6))


def bench_tick(folder: Path, cfg: ScenarioConfig, ticks: int = 100_000,
               opt: str = "-O2") -> TickBench:
    """Build ``folder`` at ``opt``, time ``ticks`` ticks and the MuJoCo yardstick in one run.

    Raises:
        RuntimeError: ``make`` or the bench failed.
    """
    made = subprocess.run(["make", "-j2", f"OPT={opt}", "SAN=0", "main"], cwd=folder,
                          capture_output=True, text=True)
    if made.returncode != 0:
        raise RuntimeError(f"make failed in {folder}:\n{made.stderr[-3000:]}")
    before = mujoco_step_times(cfg, MUJOCO_STEPS // 2)
    run = subprocess.run(["./main", "--bench", str(ticks)], cwd=folder, capture_output=True,
                         text=True)
    after = mujoco_step_times(cfg, MUJOCO_STEPS // 2)
    m = BENCH_LINE.search(run.stdout)
    if run.returncode != 0 or m is None:
        raise RuntimeError(f"./main --bench failed:\n{run.stdout}{run.stderr}")
    return TickBench(ticks=int(m.group(1)), constrained=int(m.group(2)),
                     tick_us=(float(m.group(3)), float(m.group(4)), float(m.group(5))),
                     mujoco_us=_stats(np.concatenate([before, after])))
