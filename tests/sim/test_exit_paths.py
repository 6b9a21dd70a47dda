"""A run that fails loses nothing: SIGINT, SIGTERM, SIGKILL and a fall leave a log scalf can plot.

Each test runs the real command line in a subprocess: ``scalf run trot-in-place`` for 30 s
simulated, stopped as soon as its first part file (2 s simulated) is on disk, i.e. a few seconds
in. The exception path is tested with a fake loop in ``tests/test_cli.py``.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scalf_casadi.report.plots import PLOT_FILES
from scalf_casadi.sim.log import RunLog, parts_dir

pytestmark = pytest.mark.slow

FIRST_PART_TIMEOUT_S = 900.0
"""Waiting for the first part includes building the controller's C in a fresh clone."""


def _scalf(*args: str) -> list[str]:
    return [sys.executable, "-m", "scalf_casadi.cli", *args]


def _start_and_stop(out: Path, sig: signal.Signals) -> subprocess.CompletedProcess:
    """Start a 30 s run, send ``sig`` once its first part exists; returns the finished process."""
    first_part = parts_dir(out / "log.npz") / "part-000000.npz"
    # A child of a non-interactive shell may inherit SIGINT ignored: give it the default back.
    proc = subprocess.Popen(_scalf("run", "trot-in-place", "--set", "duration=30", "--out",
                                   str(out), "--quiet"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + FIRST_PART_TIMEOUT_S
    try:
        while not first_part.exists():
            assert proc.poll() is None, f"the run ended before its first part: {proc.stderr.read()}"
            assert time.monotonic() < deadline, "no part file written"
            time.sleep(0.02)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _replot(log_path: Path, out: Path) -> subprocess.CompletedProcess:
    r = subprocess.run(_scalf("plot", str(log_path), "--out", str(out)), capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert all((out / f).is_file() for f in PLOT_FILES)
    return r


@pytest.mark.parametrize("sig, code, reason", [
    (signal.SIGINT, 130, "interrupted (SIGINT)"),
    (signal.SIGTERM, 143, "terminated (SIGTERM)"),
])
def test_a_stopped_run_keeps_its_log_and_says_why(tmp_path, sig, code, reason):
    out = tmp_path / "run"
    r = _start_and_stop(out, sig)
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"scalf: error: {reason}; partial results")
    log = RunLog.load(out / "log.npz")
    assert 2000 <= log.n < 30000, log.n  # at least the first part, not the whole run
    assert log.meta["completed"] is False and log.meta["reason"] == reason
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False and metrics["reason"] == reason
    assert metrics["sim_time_s"] == pytest.approx(log["t"][-1], abs=2e-3)
    assert metrics["fell"] is False
    assert not parts_dir(out / "log.npz").exists(), "the parts go once log.npz is written"
    _replot(out / "log.npz", tmp_path / "replot")


def test_a_killed_run_leaves_parts_that_plot(tmp_path):
    """SIGKILL cannot be caught: the part files written as the run went are what is left."""
    out = tmp_path / "run"
    r = _start_and_stop(out, signal.SIGKILL)
    assert r.returncode == -signal.SIGKILL
    assert not (out / "log.npz").exists()
    metrics = json.loads((out / "metrics.json").read_text())  # written before the first tick
    assert metrics["completed"] is False and "without a clean exit" in metrics["reason"]
    log = RunLog.load(out / "log.npz")  # falls back to log.npz.parts/
    assert log.n >= 2000 and log.meta["completed"] is False
    assert log.meta["reason"].startswith("the run ended without writing its log")
    p = _replot(out, tmp_path / "replot")  # the run's folder works as well
    assert "parts of an unfinished run" in p.stderr  # a status note (logging, stderr)


def test_a_fall_is_not_completed_and_says_fell(tmp_path):
    """A trunk four times heavier than the controller assumes collapses within seconds."""
    out = tmp_path / "run"
    r = subprocess.run(_scalf("run", "trot-in-place", "--set", "duration=5", "--set",
                              "plant.trunk_mass=2000", "--out", str(out), "--quiet"),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr  # a fall is a result, not a failure of the program
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fell"] is True and metrics["completed"] is False
    assert metrics["reason"] == "fell" and metrics["sim_time_s"] < 5.0
    assert RunLog.load(out / "log.npz").n > 0
