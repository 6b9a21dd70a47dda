"""Determinism: the same scenario and seed give identical results on the same machine.

Three 3 s runs of ``trot-in-place`` with contact-force noise (``noise.force_std = 100`` N), each
in its own process through the command line: two with seed 1, one with seed 2. The two seed-1
runs must agree exactly (bit for bit) in every metric and log channel except the wall-time
measurements; the seed-2 run must differ in the numbers the noise affects.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scalf_casadi.sim.log import RunLog

pytestmark = pytest.mark.slow

WALL_TIME_METRICS = ("wall_time_s", "real_time_factor", "mpc_solve_us", "controller_tick_us",
                     "plant_step_us")
"""metrics.json fields that measure the machine, not the run."""
WALL_TIME_CHANNELS = ("tick_us", "plant_us", "mpc_solve_us")
NOISE_AFFECTED = ("roll_deg", "pitch_deg", "height_m", "estimation_error", "com")


def _run(out: Path, seed: int) -> tuple[dict, RunLog]:
    r = subprocess.run([sys.executable, "-m", "scalf_casadi.cli", "run", "trot-in-place",
                        "--set", "duration=3", "--set", "noise.force_std=100", "--set",
                        f"seed={seed}", "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "metrics.json").read_text()), RunLog.load(out / "log.npz")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("determinism")
    return {name: _run(base / name, seed) for name, seed in
            (("a", 1), ("b", 1), ("other-seed", 2))}


def _without_wall_time(m: dict) -> dict:
    return {k: v for k, v in m.items() if k not in WALL_TIME_METRICS}


def test_same_seed_same_metrics(runs):
    (ma, _), (mb, _) = runs["a"], runs["b"]
    assert ma["completed"] and not ma["fell"]
    assert _without_wall_time(ma) == _without_wall_time(mb)
    assert set(ma) - set(_without_wall_time(ma)) == set(WALL_TIME_METRICS)


def test_same_seed_same_log(runs):
    (_, la), (_, lb) = runs["a"], runs["b"]
    assert la.n == lb.n == 3000
    for name in [*la.data, *la.solves]:
        if name in WALL_TIME_CHANNELS:
            continue
        np.testing.assert_array_equal(la[name], lb[name], err_msg=name)


def test_another_seed_changes_the_noise_affected_numbers(runs):
    (ma, la), (mc, lc) = runs["a"], runs["other-seed"]
    changed = [k for k in NOISE_AFFECTED if ma[k] != mc[k]]
    assert changed == list(NOISE_AFFECTED), f"unchanged: {set(NOISE_AFFECTED) - set(changed)}"
    assert not np.array_equal(la["est_fz"], lc["est_fz"])  # the sensed forces carry the noise
    assert ma["scenario"] == mc["scenario"] and ma["sim_time_s"] == mc["sim_time_s"]
