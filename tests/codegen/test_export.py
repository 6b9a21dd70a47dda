"""``scalf codegen``: the exported C folder and its tick against the Python controller.

* the folder builds with ``make`` alone in a copy outside the repository and holds no binary;
* ``make check`` runs ``scalf_step`` over >= 2,000 recorded closed-loop ticks (constrained QP
  solves, one NaN sensor frame) and prints its one line, within 1e-9 N m;
* the generated ``mpc_step`` equals the symbolic one on recorded inputs to 1e-9 N;
* ``scalf_defaults.c`` holds the configuration's vectors exactly; the recording round-trips;
* the folder is reused while nothing changed and written anew when the horizon changes.
"""

from __future__ import annotations

import ctypes
import json
import re
import subprocess

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.codegen.build import CASADI_DIR, CompiledFunction
from scalf_casadi.codegen.export import (
    CHECK_TOL,
    RECORDING,
    ExportError,
    build_export,
    export_codegen,
    parse_check_line,
    uses_daqp,
)
from scalf_casadi.codegen.tick import TickRecording, read_recording
from scalf_casadi.config import REPO_ROOT, load_scenario, to_toml
from scalf_casadi.control.controller import CTRL_PARAMS, MEMORY, Controller, ControllerProblem
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS
from scalf_casadi.signals import COMMAND, SENSORS

FORCE_TOL_N = 1e-9
"""Generated C against the symbolic function, N (absolute; forces are ~1 kN)."""
SOURCES = ("scalf_mpc.c", "scalf_mpc.h", "scalf_sense_actuate.c", "scalf_sense_actuate.h",
           "scalf_controller.c", "scalf_controller.h", "scalf_defaults.c", "scalf_layout.h",
           "scalf_work.h", "main.c", "Makefile", "CMakeLists.txt")
ENV = {"PATH": "/usr/bin:/bin"}


def _mpc_step(controller: Controller) -> ca.Function:
    return next(f for f in controller.functions if f.name() == "mpc_step")


@pytest.mark.slow
def test_make_check_runs_the_whole_tick_over_the_recorded_run(deployed, tick_recording):
    folder, _, _ = deployed
    run = subprocess.run(["make", "-s", "check"], cwd=folder, capture_output=True, text=True,
                         env=ENV)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert len(lines) == 1 and re.fullmatch(
        r"checked \d+ ticks \(\d+ constrained solves\), max \|dtau\| = \S+ N m", lines[0])
    ticks, constrained, worst = parse_check_line(run.stdout)
    assert ticks == len(tick_recording) >= 2000
    assert constrained >= 1
    assert worst <= CHECK_TOL
    assert np.isnan(tick_recording.sensors).any(axis=1).sum() == 1, "one NaN sensor frame"


@pytest.mark.slow
def test_make_check_fails_on_a_wrong_torque(deployed, tmp_path):
    folder, _, _ = deployed
    data = bytearray((folder / RECORDING).read_bytes())
    rec = read_recording(bytes(data))
    tau = rec["tau"].copy()
    tau[1500, 3] += 1e-6
    stride = SENSORS.size + COMMAND.size + 12 + 1
    table = np.frombuffer(bytes(data[48:]), dtype="<f8").reshape(-1, stride).copy()
    table[:, SENSORS.size + COMMAND.size:-1] = tau
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(data[:48]) + table.tobytes())
    run = subprocess.run([str(folder / "main"), "--check", str(bad)], capture_output=True,
                         text=True)
    assert run.returncode == 1 and "1e-06" in run.stdout, run.stdout + run.stderr
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a recording")
    run = subprocess.run([str(folder / "main"), str(junk)], capture_output=True, text=True)
    assert run.returncode == 2 and "not a scalf tick recording" in run.stderr


@pytest.mark.slow
def test_the_folder_builds_with_make_alone_and_holds_no_binary(deployed, exported):
    folder, _, _ = deployed
    for name in ("libscalf_controller.a", "libscalf_controller.so", "main"):
        assert (folder / name).is_file(), name
    assert "python" not in (folder / "Makefile").read_text().lower()
    for name in SOURCES:  # nothing points back into the Python installation or the repository
        text = (folder / name).read_text()
        assert str(CASADI_DIR) not in text and str(REPO_ROOT) not in text, name
    shipped = [p.name for p in exported.folder.rglob("*") if p.suffix in (".a", ".so", ".o")]
    daqp = (exported.folder / "daqp").is_dir()
    assert daqp == uses_daqp({n: (exported.folder / n).read_text() for n in SOURCES})
    assert shipped == (["libdaqpstat.a"] if daqp else []), shipped
    # make is incremental: with the same flags nothing is rebuilt.
    again = subprocess.run(["make", "OPT=-O1"], cwd=folder, capture_output=True, text=True,
                           env=ENV)
    assert again.returncode == 0 and " -c " not in again.stdout, again.stdout


@pytest.mark.slow
def test_build_export_reports_the_check(deployed):
    folder, _, _ = deployed
    report = build_export(folder, opt_level="-O1")  # same flags: make has nothing to do
    assert report.max_dtau <= CHECK_TOL and report.ticks >= 2000 and report.constrained >= 1
    assert report.check_line.startswith("checked ")


@pytest.mark.slow
def test_generated_c_equals_the_symbolic_mpc_step(deployed, controller, compared_inputs,
                                                  recorded):
    folder, _, _ = deployed
    f = _mpc_step(controller)
    c_step = CompiledFunction(ctypes.CDLL(str(folder / "libscalf_controller.so")), f)
    worst_u0 = worst_all = 0.0
    for mi in compared_inputs:
        u0, u_all, status = (np.copy(o) for o in c_step(mi, recorded.params))
        ref = [o.full().ravel() for o in f.call([ca.DM(mi), ca.DM(recorded.params)])]
        assert status[0] == ref[2][0] == 0
        worst_u0 = max(worst_u0, np.abs(u0 - ref[0]).max())
        worst_all = max(worst_all, np.abs(u_all - ref[1]).max())
    assert worst_u0 <= FORCE_TOL_N, worst_u0
    assert worst_all <= FORCE_TOL_N, worst_all


def _c_array(text: str, name: str) -> np.ndarray:
    body = text.split(f"{name}[", 1)[1].split("{", 1)[1].split("};", 1)[0]
    vals = [line.split(",", 1)[0].strip() for line in body.splitlines() if line.strip()]
    return np.array([float.fromhex(v) for v in vals])


def test_the_folder_is_complete_and_its_files_round_trip(exported, tick_recording, controller):
    folder = exported.folder
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["hash"] == exported.digest and folder.name == f"codegen-{exported.digest}"
    for name in manifest["files"]:
        assert (folder / name).is_file(), name
    defaults = (folder / "scalf_defaults.c").read_text()
    assert np.array_equal(_c_array(defaults, "scalf_default_params"), controller.params)
    assert np.array_equal(_c_array(defaults, "scalf_default_mpc_params"), controller.mpc_params)
    assert np.array_equal(_c_array(defaults, "scalf_default_memory"), controller.mem)
    rec = read_recording((folder / RECORDING).read_bytes())
    np.testing.assert_array_equal(rec["sensors"], tick_recording.sensors)
    np.testing.assert_array_equal(rec["tau"], tick_recording.tau)
    assert manifest["constrained_solves"] == int(rec["constrained"].sum()) >= 1
    assert set(np.flatnonzero(rec["constrained"])) <= set(np.flatnonzero(tick_recording.solved))
    header = (folder / "scalf_layout.h").read_text()
    for prefix, layout in (("SCALF_MPC_INPUT", MPC_INPUT), ("SCALF_MPC_PARAMS", MPC_PARAMS),
                           ("SCALF_CTRL_PARAMS", CTRL_PARAMS), ("SCALF_MEMORY", MEMORY)):
        assert f"#define {prefix}_SIZE {layout.size}\n" in header
    for name in ("scalf_controller.h", "scalf_layout.h", "scalf_work.h"):
        guard = name.upper().replace(".", "_")
        assert f"#ifndef {guard}\n#define {guard}\n" in (folder / name).read_text(), name
    readme = (folder / "README.md").read_text()
    for word in ("scalf_step", "scalf_init", "make check", "CMAKE_TOOLCHAIN_FILE", "qemu-aarch64",
                 "SAN=1", "heapcheck", "checked N ticks (K constrained solves)"):
        assert word in readme, word


def _stub_recording(calls: list, ctl: Controller, memory_offset: float = 0.0) -> callable:
    def recording() -> TickRecording:
        calls.append(1)
        n = 3
        return TickRecording("stub", np.zeros((n, SENSORS.size)), np.zeros((n, COMMAND.size)),
                             np.zeros((n, 12)), np.zeros(n, dtype=int), np.zeros((0, 1)),
                             ctl.params.copy(), ctl.mpc_params.copy(), ctl.mem + memory_offset,
                             False)
    return recording


def test_reused_while_nothing_changes_and_rewritten_when_the_horizon_does(tmp_path):
    calls: list = []
    cfg = load_scenario("trot-in-place")
    ctl = Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")
    first = export_codegen(ctl, _stub_recording(calls, ctl), to_toml(cfg), root=tmp_path)
    stamp = (first.folder / "manifest.json").stat().st_mtime_ns
    again = export_codegen(ctl, _stub_recording(calls, ctl), to_toml(cfg), root=tmp_path)
    assert not first.reused and again.reused and again.folder == first.folder
    assert calls == [1], "a reused folder records nothing new"
    assert (first.folder / "manifest.json").stat().st_mtime_ns == stamp

    cfg8 = load_scenario("trot-in-place", ["controller.mpc.horizon=8"])
    ctl8 = Controller(ControllerProblem.from_config(cfg8.controller), backend="casadi")
    other = export_codegen(ctl8, _stub_recording(calls, ctl8), to_toml(cfg8), root=tmp_path)
    assert not other.reused and other.digest != first.digest
    assert json.loads((other.folder / "manifest.json").read_text())["horizon"] == 8
    assert "#define SCALF_U_ALL_SIZE 48\n" in (other.folder / "scalf_work.h").read_text()

    # An explicit --out folder: reused when current, replaced when it is an older export.
    out = tmp_path / "mine"
    a = export_codegen(ctl, _stub_recording(calls, ctl), to_toml(cfg), out=out)
    (out / "scalf_mpc.o").write_text("stale object")
    b = export_codegen(ctl8, _stub_recording(calls, ctl8), to_toml(cfg8), out=out)
    assert not a.reused and not b.reused and b.folder == out
    assert not (out / "scalf_mpc.o").exists()
    assert json.loads((out / "manifest.json").read_text())["hash"] == b.digest
    # a recording of another controller is refused
    with pytest.raises(ExportError, match="not the exported controller's"):
        export_codegen(ctl8, _stub_recording(calls, ctl8, 1.0), "other key", out=tmp_path / "x")


def test_a_foreign_folder_is_refused(tmp_path):
    cfg = load_scenario("trot-in-place")
    ctl = Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ExportError, match="not a scalf codegen folder"):
        export_codegen(ctl, _stub_recording([], ctl), "key", out=tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"
