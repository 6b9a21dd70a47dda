"""Shared fixtures: MPC inputs recorded from a short closed-loop trot, and one exported folder.

The exported folder is built once per session with ``make OPT=-O1`` (about 5 s on two cores
instead of about 40 s at the Makefile's default -O2; the C is the same, only the compiler's
effort differs), in a temporary folder outside the repository.
"""

from __future__ import annotations

import shutil
import subprocess
import time

import numpy as np
import pytest

from scalf_casadi.codegen.export import ExampleCase, export_codegen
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
def example_case(recorded):
    return ExampleCase(recorded.inputs[-1], recorded.params,
                       f"scenario {SCENARIO}, t = {recorded.times[-1]:.3f} s (test)")


@pytest.fixture(scope="session")
def exported(tmp_path_factory, controller, example_case, trot_cfg):
    """An exported folder, written by ``export_codegen`` (not built)."""
    res = export_codegen(controller, lambda: example_case, to_toml(trot_cfg),
                         root=tmp_path_factory.mktemp("export"))
    assert not res.reused
    return res


@pytest.fixture(scope="session")
def deployed(tmp_path_factory, exported):
    """A copy of the exported folder elsewhere, built there by ``make`` alone (OPT=-O1).

    The environment holds only ``PATH=/usr/bin:/bin``: no Python, no casadi, no virtualenv.
    Returns (folder, seconds of make, make's output).
    """
    dest = tmp_path_factory.mktemp("deploy") / "scalf_mpc"
    shutil.copytree(exported.folder, dest)
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.fail("make and a C compiler are part of the set-up (README)")
    t0 = time.perf_counter()
    proc = subprocess.run(["make", "-j2", f"OPT={CI_OPT}"], cwd=dest, capture_output=True,
                          text=True, env={"PATH": "/usr/bin:/bin"})
    seconds = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-4000:]
    return dest, seconds, proc.stdout
