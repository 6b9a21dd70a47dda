"""``scalf codegen``: the exported C folder against the symbolic MPC step (issue 4).

* the generated C equals the symbolic ``mpc_step`` (CasADi's virtual machine) on recorded
  closed-loop inputs to 1e-9 N;
* the folder builds with ``make`` alone in a copy outside the repository and ``./main`` prints
  the recorded answer;
* the folder is reused while nothing changed and written anew when the horizon changes.
"""

from __future__ import annotations

import ctypes
import json
import subprocess

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.codegen.build import CASADI_DIR, CompiledFunction
from scalf_casadi.codegen.export import (
    CHECK_TOL_N,
    DAQP_ARCHIVE,
    EXAMPLE_INPUT,
    EXPECTED_OUTPUT,
    ExampleCase,
    ExportError,
    build_export,
    export_codegen,
    read_values,
    read_values_text,
)
from scalf_casadi.config import REPO_ROOT, load_scenario, to_toml
from scalf_casadi.control.controller import CTRL_PARAMS, MEMORY, Controller, ControllerProblem
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS

FORCE_TOL_N = 1e-9
"""Generated C against the symbolic function, N (absolute; forces are ~1 kN)."""
SOURCES = ("scalf_mpc.c", "scalf_mpc.h", "scalf_controller.c", "scalf_controller.h",
           "scalf_layout.h", "main.c", "Makefile")


def _mpc_step(controller: Controller) -> ca.Function:
    return next(f for f in controller.functions if f.name() == "mpc_step")


@pytest.mark.slow
def test_generated_c_equals_the_symbolic_mpc_step(deployed, controller, compared_inputs,
                                                  recorded):
    folder, _, _ = deployed
    f = _mpc_step(controller)
    c_step = CompiledFunction(ctypes.CDLL(str(folder / "libscalf_mpc.so")), f)
    assert len(compared_inputs) >= 20
    worst_u0 = worst_all = 0.0
    for mi in compared_inputs:
        u0, u_all, status = (np.copy(o) for o in c_step(mi, recorded.params))
        ref = [o.full().ravel() for o in f.call([ca.DM(mi), ca.DM(recorded.params)])]
        assert status[0] == ref[2][0] == 0
        worst_u0 = max(worst_u0, np.abs(u0 - ref[0]).max())
        worst_all = max(worst_all, np.abs(u_all - ref[1]).max())
    assert worst_u0 <= FORCE_TOL_N, worst_u0
    assert worst_all <= FORCE_TOL_N, worst_all


@pytest.mark.slow
def test_the_folder_builds_with_make_alone_and_main_prints_the_answer(deployed):
    folder, _, _ = deployed
    for name in ("libscalf_mpc.a", "libscalf_mpc.so", "main"):
        assert (folder / name).is_file(), name
    assert "python" not in (folder / "Makefile").read_text().lower()
    for name in SOURCES:  # nothing points back into the Python installation or the repository
        text = (folder / name).read_text()
        assert str(CASADI_DIR) not in text and str(REPO_ROOT) not in text, name

    env = {"PATH": "/usr/bin:/bin"}
    run = subprocess.run(["./main"], cwd=folder, capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    printed = read_values_text(run.stdout)
    expected = read_values(folder / EXPECTED_OUTPUT)
    assert printed.shape == expected.shape == (7,)
    assert np.abs(printed[:6] - expected[:6]).max() <= FORCE_TOL_N
    assert printed[6] == expected[6] == 0
    assert np.abs(expected[2::3][:2]).min() > 100.0, "a stance pair carries the weight"

    check = subprocess.run(["make", "check", "OPT=-O1"], cwd=folder, capture_output=True, text=True,
                           env=env)
    assert check.returncode == 0 and ": ok" in check.stdout, check.stdout + check.stderr
    # make is incremental: with the same flags nothing is rebuilt.
    again = subprocess.run(["make", "OPT=-O1"], cwd=folder, capture_output=True, text=True,
                           env=env)
    assert again.returncode == 0 and " -c " not in again.stdout, again.stdout


@pytest.mark.slow
def test_main_reports_a_mismatch(deployed, tmp_path):
    folder, _, _ = deployed
    wrong = read_values(folder / EXPECTED_OUTPUT)
    wrong[2] += 10 * CHECK_TOL_N * max(1.0, abs(wrong[2]))
    bad = tmp_path / "wrong.txt"
    bad.write_text("\n".join(repr(float(v)) for v in wrong) + "\n")
    run = subprocess.run(["./main", EXAMPLE_INPUT, str(bad)], cwd=folder, capture_output=True,
                         text=True)
    assert run.returncode == 1 and "MISMATCH" in run.stdout
    junk = tmp_path / "junk.txt"
    junk.write_text("1 2 three\n")
    run = subprocess.run(["./main", str(junk)], cwd=folder, capture_output=True, text=True)
    assert run.returncode == 2 and "not a number" in run.stderr


@pytest.mark.slow
def test_build_export_checks_the_example(deployed):
    folder, _, _ = deployed
    report = build_export(folder, opt_level="-O1")  # same flags: make has nothing to do
    assert report.max_error_n <= FORCE_TOL_N
    assert ": ok" in report.example_output


def test_the_folder_is_complete_and_its_files_round_trip(exported, example_case, controller):
    folder = exported.folder
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["hash"] == exported.digest and folder.name == f"codegen-{exported.digest}"
    for name in manifest["files"]:
        assert (folder / name).is_file(), name
    assert (folder / "daqp" / "lib" / DAQP_ARCHIVE.name).read_bytes() == DAQP_ARCHIVE.read_bytes()
    assert "MIT" in (folder / "daqp" / "LICENSE").read_text()
    values = read_values(folder / EXAMPLE_INPUT)
    assert np.array_equal(values, np.r_[example_case.mpc_input, example_case.mpc_params])
    assert np.array_equal(read_values(folder / "controller_params.txt"), controller.params)
    assert np.array_equal(read_values(folder / "controller_memory0.txt"), controller.mem)
    header = (folder / "scalf_layout.h").read_text()
    for prefix, layout in (("SCALF_MPC_INPUT", MPC_INPUT), ("SCALF_MPC_PARAMS", MPC_PARAMS),
                           ("SCALF_CTRL_PARAMS", CTRL_PARAMS), ("SCALF_MEMORY", MEMORY)):
        assert f"#define {prefix}_SIZE {layout.size}\n" in header
    readme = (folder / "README.md").read_text()
    for word in ("mpc_input", "mpc_params", "MIT", "libdaqpstat.a", "u0", "status"):
        assert word in readme


def _stub_example(calls: list) -> callable:
    def example() -> ExampleCase:
        calls.append(1)
        mi = np.zeros(MPC_INPUT.size)
        return ExampleCase(mi, np.ones(MPC_PARAMS.size), "stub")
    return example


def test_reused_while_nothing_changes_and_rewritten_when_the_horizon_does(tmp_path):
    calls: list = []
    cfg = load_scenario("trot-in-place")
    ctl = Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")
    first = export_codegen(ctl, _stub_example(calls), to_toml(cfg), root=tmp_path)
    stamp = (first.folder / "manifest.json").stat().st_mtime_ns
    again = export_codegen(ctl, _stub_example(calls), to_toml(cfg), root=tmp_path)
    assert not first.reused and again.reused and again.folder == first.folder
    assert calls == [1], "a reused folder records no new example"
    assert (first.folder / "manifest.json").stat().st_mtime_ns == stamp

    cfg8 = load_scenario("trot-in-place", ["controller.mpc.horizon=8"])
    ctl8 = Controller(ControllerProblem.from_config(cfg8.controller), backend="casadi")
    other = export_codegen(ctl8, _stub_example(calls), to_toml(cfg8), root=tmp_path)
    assert not other.reused and other.digest != first.digest
    assert json.loads((other.folder / "manifest.json").read_text())["horizon"] == 8
    assert "48" in (other.folder / "main.c").read_text()  # u_all[6 l]

    # An explicit --out folder: reused when current, replaced when it is an older export.
    out = tmp_path / "mine"
    a = export_codegen(ctl, _stub_example(calls), to_toml(cfg), out=out)
    (out / "scalf_mpc.o").write_text("stale object")
    b = export_codegen(ctl8, _stub_example(calls), to_toml(cfg8), out=out)
    assert not a.reused and not b.reused and b.folder == out
    assert not (out / "scalf_mpc.o").exists()
    assert json.loads((out / "manifest.json").read_text())["hash"] == b.digest


def test_a_foreign_folder_is_refused(tmp_path):
    cfg = load_scenario("trot-in-place")
    ctl = Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ExportError, match="not a scalf codegen folder"):
        export_codegen(ctl, _stub_example([]), "key", out=tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"
