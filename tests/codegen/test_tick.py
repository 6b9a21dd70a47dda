"""The C tick API (``scalf_controller.h``) of the exported folder: what ``scalf_step`` reports,
its fault handling, reentrancy, no heap after ``scalf_init``, sanitizer-clean, strict C99.

The folder's own library (``libscalf_controller.so``, defaults from ``scalf_defaults.c``) is
driven through the Python binding :class:`~scalf_casadi.codegen.tick.CTick`.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from scalf_casadi.codegen.export import CHECK_TOL, parse_check_line
from scalf_casadi.codegen.tick import CTick
from scalf_casadi.control.controller import FAULT_KINDS, FORCED_FAILURE

pytestmark = pytest.mark.slow
ENV = {"PATH": "/usr/bin:/bin"}
SENSOR_FAULT, QP_FAILED = FAULT_KINDS.index("sensor_not_finite"), FAULT_KINDS.index("qp_failed")


@pytest.fixture(scope="module")
def lib(deployed):
    folder, _, _ = deployed
    return ctypes.CDLL(str(folder / "libscalf_controller.so"))


def _replay(tick: CTick, rec, stop: int | None = None):
    """Step ``tick`` over the recording; yields (k, torques, status) per tick."""
    for k in range(len(rec) if stop is None else stop):
        tau = tick.step(rec.sensors[k], rec.command[k])
        yield k, tau, tick.status


def test_scalf_step_reports_each_tick_as_the_python_controller_ran_it(lib, tick_recording):
    tick = CTick(lib)
    rec = tick_recording
    nan_tick = int(np.flatnonzero(np.isnan(rec.sensors).any(axis=1))[0])
    worst, due, faults = 0.0, [], []
    for k, tau, st in _replay(tick, rec):
        worst = max(worst, float(np.abs(tau - rec.tau[k]).max()))
        due.append(st.mpc_due)
        assert st.tick == k + 1
        assert st.sensor_fault == (k == nan_tick), k
        assert st.solved == (1 if st.mpc_due else 0) and st.mpc_status == 0
        assert not st.safe_stop and not st.budget_fallback
        assert st.step_s >= st.mpc_s >= 0.0
        faults.append(st.faults[SENSOR_FAULT])
    assert worst <= CHECK_TOL
    np.testing.assert_array_equal(due, rec.solved)
    assert faults[nan_tick - 1] == 0 and faults[-1] == 1, "the NaN frame counted once"


def test_an_injected_qp_failure_falls_back_and_is_counted(lib, tick_recording):
    tick = CTick(lib)
    rec = tick_recording
    k = int(np.flatnonzero(rec.solved)[2])
    for _ in _replay(tick, rec, k):
        pass
    tick.inject_qp_failure()

    def next_solve(k: int) -> int:
        while True:
            tick.step(rec.sensors[k], rec.command[k])
            k += 1
            if tick.status.mpc_due:
                return k

    k = next_solve(k)
    st = tick.status
    assert st.solved == -1 and st.mpc_status == FORCED_FAILURE
    assert st.faults[QP_FAILED] == 1
    next_solve(k)
    assert tick.status.solved == 1, "the injection is for one solve only"


def test_a_requested_safe_stop_latches_and_stops_solving(lib, tick_recording):
    tick = CTick(lib)
    rec = tick_recording
    for _ in _replay(tick, rec, 1000):
        pass
    lib.scalf_request_safe_stop.argtypes = [ctypes.c_void_p]
    lib.scalf_request_safe_stop(tick._ctx_ptr)
    for k in range(1000, 1300):
        tick.step(rec.sensors[k], rec.command[k])
        assert tick.status.safe_stop == 1 and tick.status.mpc_due == 0, k


def test_two_contexts_are_independent(lib, tick_recording):
    """Reentrant: two contexts stepped in turn, one on a shifted sequence, each give the torques
    of a context stepped alone."""
    rec = tick_recording
    a, b, alone = CTick(lib), CTick(lib), CTick(lib)
    for k in range(600):
        ta = a.step(rec.sensors[k], rec.command[k]).copy()
        b.step(rec.sensors[k + 100], rec.command[k + 100])
        np.testing.assert_array_equal(ta, alone.step(rec.sensors[k], rec.command[k]))
        np.testing.assert_array_equal(ta, rec.tau[k])


def test_no_heap_call_after_scalf_init(deployed):
    """10,000 ticks with constrained solves, the program linked with the linker's --wrap of
    malloc, calloc, realloc and free: not one call (a probe proves the wrap counts)."""
    folder, _, _ = deployed
    run = subprocess.run(["make", "-s", "heapcheck"], cwd=folder, capture_output=True,
                         text=True, env=ENV)
    assert run.returncode == 0, run.stdout + run.stderr
    line = run.stdout.strip().splitlines()[-1]
    assert line.startswith("heap: 10000 ticks (") and ", 0 heap calls after scalf_init" in line
    assert "probe malloc+free counted 2" in line
    assert int(line.split("(")[1].split()[0]) >= 1, "constrained solves among the ticks"


def test_bench_prints_median_p99_and_max(deployed):
    folder, _, _ = deployed
    run = subprocess.run(["./main", "--bench", "3000"], cwd=folder, capture_output=True,
                         text=True, env=ENV)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("bench: 3000 ticks (") and "p99" in run.stdout


def _sanitizers_work(tmp_path) -> bool:
    src = tmp_path / "probe.c"
    src.write_text("int main(void) { return 0; }\n")
    exe = tmp_path / "probe"
    made = subprocess.run(["cc", "-fsanitize=address,undefined", str(src), "-o", str(exe)],
                          capture_output=True)
    return made.returncode == 0 and subprocess.run([str(exe)]).returncode == 0


def test_the_check_passes_under_address_and_undefined_sanitizers(exported, tmp_path_factory):
    work = tmp_path_factory.mktemp("san")
    if not _sanitizers_work(work):
        pytest.skip("the C compiler has no AddressSanitizer/UBSan runtime (Debian: libasan, "
                    "libubsan come with gcc)")
    folder = work / "folder"
    shutil.copytree(exported.folder, folder)
    made = subprocess.run(["make", "-j2", "SAN=1", "OPT=-O1"], cwd=folder, capture_output=True,
                          text=True, env=ENV)
    assert made.returncode == 0, made.stderr[-3000:]
    run = subprocess.run(["make", "-s", "check"], cwd=folder, capture_output=True, text=True,
                         env=ENV)
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    ticks, constrained, worst = parse_check_line(run.stdout)
    assert ticks >= 2000 and constrained >= 1 and worst <= CHECK_TOL
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr


def test_the_tick_is_strict_c99_and_builds_without_a_clock(exported, tmp_path):
    folder = exported.folder
    for extra in ([], ["-DSCALF_NO_CLOCK"], ["-DSCALF_NO_DEFAULTS"]):
        for name in ("scalf_controller.c", "scalf_defaults.c", "main.c"):
            run = subprocess.run(["cc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
                                  *extra, "-I.", "-c", name, "-o", str(tmp_path / "x.o")],
                                 cwd=folder, capture_output=True, text=True)
            assert run.returncode == 0, (name, extra, run.stderr)


def test_cmake_configures_the_folder(exported, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed")
    run = subprocess.run(["cmake", "-S", str(exported.folder), "-B", str(tmp_path / "build")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
