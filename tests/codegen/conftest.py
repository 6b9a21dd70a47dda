"""Shared fixtures: MPC inputs recorded from a short closed-loop trot, the ticks of the C tick's
check, and one exported folder.

The exported folder is written once per session and built once natively with ``make OPT=-O1``
(the C is the same as at the Makefile's default -O2, only the compiler's effort differs), in a
temporary folder outside the repository; the cross and sanitizer builds copy it.
"""

from __future__ import annotations

import shutil
import subprocess
import time

import numpy as np
import pytest

from scalf_casadi.codegen.export import export_codegen
from scalf_casadi.config import load_scenario, to_toml
from scalf_casadi.control.controller import Controller, ControllerProblem

CI_OPT = "-O1"
"""Optimisation level of the compile-heavy tests (see the module docstring)."""
SCENARIO = "trot-forward"
N_COMPARED = 25


@pytest.fixture(scope="session")
def trot_cfg():
    """1.5 s of trot-forward: 0.5 s stand, then about 100 MPC solves."""
    return load_scenario(SCENARIO, ["duration=1.5"])


@pytest.fixture(scope="session")
def controller(trot_cfg):
    """The controller on CasADi's virtual machine (its functions are what gets exported)."""
    return Controller(ControllerProblem.from_config(trot_cfg.controller), backend="casadi")


@pytest.fixture(scope="session")
def recorded(trot_cfg):
    """Every MPC input of the closed-loop trot (controller on the virtual machine)."""
    from scalf_casadi.sim.record import record_mpc_inputs

    rec = record_mpc_inputs(trot_cfg, backend="casadi")
    assert not rec.fell and len(rec) >= N_COMPARED
    return rec


@pytest.fixture(scope="session")
def compared_inputs(recorded):
    """N_COMPARED recorded inputs spread over the run."""
    idx = np.linspace(0, len(recorded) - 1, N_COMPARED).round().astype(int)
    return recorded.inputs[idx]


@pytest.fixture(scope="session")
def check_cfg(trot_cfg):
    """The check's closed loop (pendulum impact, NaN frame) with trot-forward's controller."""
    from scalf_casadi.sim.tick_record import check_scenario

    return check_scenario(trot_cfg)


@pytest.fixture(scope="session")
def tick_recording(check_cfg):
    """Every tick of the check's run, the controller on the virtual machine."""
    from scalf_casadi.sim.tick_record import record_ticks

    rec = record_ticks(check_cfg, backend="casadi")
    assert not rec.fell and len(rec) >= 2000
    return rec


@pytest.fixture(scope="session")
def exported(tmp_path_factory, controller, tick_recording, check_cfg):
    """An exported folder, written by ``export_codegen`` (not built)."""
    res = export_codegen(controller, lambda: tick_recording, to_toml(check_cfg),
                         root=tmp_path_factory.mktemp("export"))
    assert not res.reused
    return res


@pytest.fixture(scope="session")
def deployed(tmp_path_factory, exported):
    """A copy of the exported folder elsewhere, built there by ``make`` alone (OPT=-O1).

    The environment holds only ``PATH=/usr/bin:/bin``: no Python, no casadi, no virtualenv.
    Returns (folder, seconds of make, make's output).
    """
    dest = tmp_path_factory.mktemp("deploy") / "scalf_controller"
    shutil.copytree(exported.folder, dest)
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.fail("make and a C compiler are part of the set-up (README)")
    t0 = time.perf_counter()
    proc = subprocess.run(["make", "-j2", f"OPT={CI_OPT}"], cwd=dest, capture_output=True,
                          text=True, env={"PATH": "/usr/bin:/bin"})
    seconds = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-4000:]
    return dest, seconds, proc.stdout
