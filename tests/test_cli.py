"""The ``scalf`` command line: listing, bad input (one line, exit 2), run/bench/plot outputs.

The closed loop is replaced by a fake ``scalf_casadi.sim.loop`` returning the synthetic log of
``tests/conftest.py``, so these tests check the CLI, not the controller.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
import types

import pytest

from scalf_casadi import cli
from scalf_casadi.config import config_from_dict, load_scenario
from scalf_casadi.report.plots import PLOT_FILES
from scalf_casadi.sim.log import RunLog

SHIPPED = ("trot-forward", "trot-in-place", "trot-sideways", "turn")


def _scalf(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "scalf_casadi.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


class FakeLoop:
    """Stands in for scalf_casadi.sim.loop; records its calls."""

    def __init__(self, make_log, error: Exception | None = None, partial: bool = True):
        self.calls = []
        self.make_log, self.error, self.partial = make_log, error, partial

    def simulate(self, cfg, progress=False, **hooks):
        self.calls.append((cfg, progress))
        log = self.make_log(duration=min(cfg.duration, 4.0))
        if self.error is not None:
            if self.partial:
                log.meta.update(completed=False, reason="boom")
                self.error.log = log
            raise self.error
        return log


@pytest.fixture
def fake_loop(monkeypatch, make_log):
    def install(**kw) -> FakeLoop:
        fake = FakeLoop(make_log, **kw)
        module = types.ModuleType("scalf_casadi.sim.loop")
        module.simulate = fake.simulate
        monkeypatch.setitem(sys.modules, "scalf_casadi.sim.loop", module)
        return fake
    return install


def test_list_shows_the_four_scenarios_with_descriptions():
    r = _scalf("list")
    assert r.returncode == 0, r.stderr
    for name in SHIPPED:
        line = next(ln for ln in r.stdout.splitlines() if ln.startswith(name + " "))
        assert load_scenario(name).description in line


def _assert_one_line_error(code, out, err):
    assert code == 2, (out, err)
    assert "Traceback" not in err and "Traceback" not in out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scalf: error: "), err
    return lines[0]


@pytest.mark.parametrize("args, words", [
    (["run", "no-such-scenario"], "no such shipped scenario"),
    (["run", "trot-forward", "--set", "bogus.key=1"], "bogus: unknown key"),
    (["run", "trot-forward", "--set", "controller.mpc.horizon=2.5"], "integer"),
    (["run", "trot-forward", "--set", "controller.mpc.horizon=0"], "out of range"),
    (["run", "trot-forward", "--set", "plant.trunk_mass=-1"], "plant.trunk_mass"),
    (["run", "trot-forward", "--set", "controller.mpc.mu=0"], "controller.mpc.mu"),
    (["run", "trot-forward", "--set", "duration=nan"], "finite"),
    (["run", "trot-forward", "--set", "duration"], "KEY=VALUE"),
    (["run", "trot-forward", "--set", "duration=[1,"], "not a TOML value"),
    (["run", "missing.toml"], "does not exist"),
    (["bench", "--set", "nope=1"], "nope: unknown key"),
    (["bench", "--duration", "nan"], "finite"),
    (["bench", "--duration", "abc"], "invalid float"),
    (["plot", "missing.npz"], "does not exist"),
    (["frobnicate"], "invalid choice"),
    ([], "required"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    code = cli.main(args)
    captured = capsys.readouterr()
    line = _assert_one_line_error(code, captured.out, captured.err)
    assert words in line
    assert not (tmp_path / "results").exists(), "nothing is written for bad input"


def test_bad_input_through_the_real_entry_point(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = [1,\n")
    for args in (["run", str(bad)], ["run", "turn", "--set", "duration=nan"],
                 ["run", "turn", "--out", str(bad / "sub")]):
        r = _scalf(*args, cwd=tmp_path)
        line = _assert_one_line_error(r.returncode, r.stdout, r.stderr)
        assert ("malformed TOML" in line or "finite" in line or "not writable" in line), line


def test_unwritable_out_is_caught_before_simulating(capsys, tmp_path, fake_loop):
    fake = fake_loop()
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code = cli.main(["run", "trot-forward", "--out", str(blocker / "out")])
    line = _assert_one_line_error(code, *capsys.readouterr())
    assert "not writable" in line and fake.calls == []
    code = cli.main(["plot", "x.npz", "--out", str(blocker)])
    _assert_one_line_error(code, *capsys.readouterr())


def test_run_writes_config_log_metrics_and_plots(capsys, tmp_path, fake_loop):
    fake = fake_loop()
    out = tmp_path / "out"
    code = cli.main(["run", "trot-forward", "--set", "duration=4", "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    cfg, progress = fake.calls[0]
    assert cfg.duration == 4.0 and progress is False
    for name in ("config.toml", "log.npz", "metrics.json", *PLOT_FILES):
        assert (out / name).is_file(), name
    assert config_from_dict(tomllib.loads((out / "config.toml").read_text())) == cfg
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "trot-forward" and metrics["real_time_factor"] == 8.0
    assert RunLog.load(out / "log.npz").n == 4000
    assert "roll rms 1.41 deg" in captured.out and "real-time factor 8.0x" in captured.out
    assert str(out) in captured.out


def test_run_defaults_to_results_folder(capsys, tmp_path, monkeypatch, fake_loop):
    fake_loop()
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "turn", "--quiet"]) == 0
    assert (tmp_path / "results" / "turn" / "metrics.json").is_file()


@pytest.mark.parametrize("partial", [True, False])
def test_failed_run_keeps_what_exists_and_exits_nonzero(capsys, tmp_path, fake_loop, partial):
    fake_loop(error=RuntimeError("solver diverged\nsecond line"), partial=partial)
    out = tmp_path / "out"
    (out).mkdir()
    (out / "metrics.json").write_text("{}")  # stale file of an earlier run
    code = cli.main(["run", "trot-forward", "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    assert code == 1
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "solver diverged second line" in lines[0]
    assert "Traceback" not in captured.err
    assert (out / "config.toml").is_file()
    # Every exit path leaves a readable log and metrics.json (no rows when none were recorded).
    assert RunLog.load(out / "log.npz").n == (4000 if partial else 0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False
    assert metrics["reason"] == ("boom" if partial else
                                 "RuntimeError: solver diverged second line (before the first tick)")
    assert (out / "overview.png").is_file()


def test_bench_prints_the_figures_of_the_run(capsys, fake_loop):
    fake = fake_loop()
    assert cli.main(["bench", "--duration", "3", "--quiet"]) == 0
    out = capsys.readouterr().out
    cfg, progress = fake.calls[0]
    assert cfg.name == "trot-in-place" and cfg.duration == 3.0 and progress is False
    # Synthetic 3 s log: MPC 1..300 us (median 150.5), ticks median 50.5 us, plant 11 us,
    # 3 s simulated in 0.5 s of wall time (RTF 6).
    assert "150.5 us" in out and "50.5 us" in out and "11.0 us" in out and "6.0 x" in out
    assert "0.30 x budget" in out and "0.60 x requirement" in out and "0.30 x goal" in out
    assert "MISSED" in out  # RTF 6 misses the 10x requirement


def test_plot_replots_a_saved_log(capsys, tmp_path, fake_loop):
    fake_loop()
    run = tmp_path / "run"
    assert cli.main(["run", "trot-forward", "--out", str(run), "--quiet"]) == 0
    capsys.readouterr()
    assert cli.main(["plot", str(run / "log.npz"), "--out", str(tmp_path / "again")]) == 0
    assert all((tmp_path / "again" / f).is_file() for f in PLOT_FILES)
    not_a_log = tmp_path / "x.npz"
    not_a_log.write_text("hello")
    code = cli.main(["plot", str(not_a_log)])
    assert "not a scalf run log" in _assert_one_line_error(code, *capsys.readouterr())


def test_python_dash_m_package_works():
    r = subprocess.run([sys.executable, "-m", "scalf_casadi", "--help"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and "run" in r.stdout and "bench" in r.stdout
