"""``scalf sweep`` and ``scalf reproduce --quick`` against a real Dask cluster.

A ``dask scheduler`` and two ``dask worker`` processes (one thread each) are started as
subprocesses in a folder of their own, with this checkout's package first on their path (the
workers import it, as an installed package would be imported on a cluster). The CLI runs as a
separate process from yet another folder and talks to the scheduler by its address only. The
cluster is killed in ``finally`` (its process groups, SIGTERM then SIGKILL).

What the issue asks to show: a sweep of 12 runs on 2 workers with one deliberately bad run gives
11 result rows and 1 error row. The grid is load time x unload time of a 40 kg payload during a
3 s trot in place; the point (load 1.5 s, unload 1.6 s) breaks the config's rule that the unload
starts after the 0.2 s loading ramp (``payload.unload_time >= load_time + 0.2``).

``reproduce --quick`` runs its 12 cases (8 ideal, 2 realistic, 2 prototype) with
``--duration-scale 0.25`` (2.5-4 s each instead of 10-16 s: the same code path, submitted the
same way; unscaled it takes about 50 s on 2 workers of this 2-core machine, builds included).
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

import scalf_casadi

ROOT = Path(scalf_casadi.__file__).resolve().parent.parent

GRID = """\
scenario = "trot-in-place"
plots = ["roll_deg.rms", "payload.estimate_kg"]

[set]
duration = 3.0
"payload.mass" = 40.0

[grid]
"payload.load_time" = [0.5, 1.0, 1.5]
"payload.unload_time" = [-1.0, 1.6, 2.0, 2.5]
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def _start(cmd: list[str], cwd: Path, name: str) -> subprocess.Popen:
    return subprocess.Popen(cmd, cwd=cwd, env=_env(), start_new_session=True,
                            stdout=open(cwd / f"{name}.out", "w"),
                            stderr=subprocess.STDOUT)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):  # workers first, then the scheduler
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + 20
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)


def _wait_for_workers(address: str, n: int, timeout: float = 120.0) -> None:
    from distributed import Client

    with Client(address, timeout=30) as client:
        client.wait_for_workers(n, timeout=timeout)


def _scalf(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "scalf_casadi.cli", *args], cwd=cwd,
                          env=_env(), capture_output=True, text=True, timeout=900)


@pytest.mark.slow
def test_sweep_and_reproduce_on_a_separately_started_cluster(tmp_path):
    cluster_dir, user_dir = tmp_path / "cluster", tmp_path / "user"
    cluster_dir.mkdir()
    user_dir.mkdir()
    scheduler_file = cluster_dir / "scheduler.json"
    procs = []
    try:
        procs.append(_start(["dask", "scheduler", "--port", "0", "--no-dashboard",
                             "--scheduler-file", str(scheduler_file)], cluster_dir,
                            "scheduler"))
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file():
            assert procs[0].poll() is None, (cluster_dir / "scheduler.out").read_text()
            assert time.monotonic() < deadline, "the scheduler wrote no scheduler file"
            time.sleep(0.2)
        time.sleep(0.2)  # the file is written whole, but give it a moment
        address = json.loads(scheduler_file.read_text())["address"]
        for i in range(2):
            procs.append(_start(["dask", "worker", "--scheduler-file", str(scheduler_file),
                                 "--nthreads", "1", "--no-dashboard", "--name", f"w{i}",
                                 "--local-directory", str(cluster_dir / f"w{i}")],
                                cluster_dir, f"worker{i}"))
        _wait_for_workers(address, 2)

        # The sweep: 12 points, 1 bad.
        (user_dir / "grid.toml").write_text(GRID)
        t0 = time.perf_counter()
        r = _scalf(["sweep", "grid.toml", "--out", "sweep", "--scheduler", address], user_dir)
        sweep_wall = time.perf_counter() - t0
        assert r.returncode == 0, r.stderr[-3000:]
        assert f"scheduler {address} (2 workers)" in r.stderr
        with open(user_dir / "sweep" / "results.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == 12
        ok = [row for row in rows if row["status"] == "ok"]
        bad = [row for row in rows if row["status"] == "error"]
        assert len(ok) == 11 and len(bad) == 1
        assert (bad[0]["payload.load_time"], bad[0]["payload.unload_time"]) == ("1.5", "1.6")
        assert "payload.unload_time" in bad[0]["error"] and "ConfigError" in bad[0]["error"]
        workers = set()
        for row in ok:
            assert row["fell"] == "false" and row["completed"] == "true"
            assert_allclose(float(row["sim_time_s"]), 3.0, atol=2e-3)
            assert float(row["roll_deg.rms"]) < 1.0  # deg: a steady trot
            run = json.loads((user_dir / "sweep" / "runs" / row["run"] / "run.json").read_text())
            workers.add(run["worker"].rsplit(":", 1)[1])
        assert len(workers) == 2  # both worker processes ran some of the runs
        assert (user_dir / "sweep" / "plots" / "payload.estimate_kg.png").is_file()
        print(f"sweep: 12 rows (11 ok, 1 error) in {sweep_wall:.1f} s on 2 workers")

        # Re-running skips what is done: nothing is simulated.
        r = _scalf(["sweep", "grid.toml", "--out", "sweep", "--scheduler", address], user_dir)
        assert r.returncode == 0, r.stderr[-3000:]
        assert "11 done earlier" in r.stderr and "0 simulated now" in r.stderr

        # reproduce --quick on the same cluster (durations scaled, see the module docstring).
        t0 = time.perf_counter()
        r = _scalf(["reproduce", "--quick", "--duration-scale", "0.25", "--out", "rep",
                    "--scheduler", address, "--quiet"], user_dir)
        rep_wall = time.perf_counter() - t0
        assert r.returncode == 0, r.stderr[-3000:]
        summary = json.loads((user_dir / "rep" / "summary.json").read_text())
        assert summary["failed"] == [] and len(summary["runs"]) == 12
        assert summary["run"]["workers"] == 2 and address in summary["run"]["cluster"]
        assert not any(run["metrics"]["fell"] for run in summary["runs"].values())
        assert (user_dir / "rep" / "report.md").is_file()
        print(f"reproduce --quick --duration-scale 0.25: 12 runs in {rep_wall:.1f} s")
    finally:
        _stop(procs)
    assert all(p.poll() is not None for p in procs)
