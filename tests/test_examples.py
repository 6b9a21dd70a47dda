"""The three examples under examples/ run (short durations) and print what they promise.

Each runs as a user would run it, ``python examples/NAME.py``, from an empty folder, with this
checkout's package first on the path (PYTHONPATH: the package is not installed from here)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import scalf_casadi

ROOT = Path(scalf_casadi.__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _run(tmp_path: Path, name: str, *args: str) -> str:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    r = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def _floats(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.\d+", line)]


@pytest.mark.slow
def test_compare_horizons_prints_one_row_per_horizon(tmp_path):
    out = _run(tmp_path, "compare_horizons.py", "--duration", "3", "--horizons", "6", "10")
    rows = {line.split()[0]: line.split() for line in out.splitlines()
            if line.strip() and line.split()[0] in ("6", "10")}
    assert set(rows) == {"6", "10"}
    for r in rows.values():
        assert r[2] == "no"  # no fall
        assert abs(float(r[5]) - 0.5) < 0.05  # mean vx over 2..3 s, m/s, for 0.5


@pytest.mark.slow
def test_command_profile_tracks_the_users_profile(tmp_path):
    out = _run(tmp_path, "command_profile.py", "--duration", "3", "--out", "run")
    assert "no fall" in out
    seg = [line for line in out.splitlines() if line.strip().startswith("0.5")]
    (line,) = seg
    cmd, meas = _floats(line)[1:4], _floats(line)[4:7]
    assert cmd == [0.4, 0.0, 0.0]
    assert abs(meas[0] - 0.4) < 0.05 and abs(meas[2]) < 0.05  # m/s, rad/s
    assert (tmp_path / "run" / "metrics.json").is_file() and (tmp_path / "run" / "log.npz").is_file()


@pytest.mark.slow
def test_user_sweep_runs_its_grid_on_dask(tmp_path):
    out = _run(tmp_path, "user_sweep.py", "--duration", "3", "--workers", "2", "--out", "sw")
    assert "4 runs (4 ok, 0 fell, 0 error)" in out
    lines = (tmp_path / "sw" / "results.csv").read_text().splitlines()
    assert len(lines) == 5  # header + 4 rows
    assert (tmp_path / "sw" / "plots" / "payload.estimate_kg.png").is_file()
