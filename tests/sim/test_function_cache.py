"""The controller's graphs are built once per process (control.controller.controller_functions)
and its library is loaded once (codegen.build.load_functions): runs in one process must equal a
run in a fresh process bit for bit, whatever ran before them."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import ControllerProblem, controller_functions
from scalf_casadi.control.mpc import MpcProblem
from scalf_casadi.sim.backends import build_controller
from scalf_casadi.sim.loop import simulate

WALL_TIME_CHANNELS = ("tick_us", "plant_us", "mpc_solve_us")
PAYLOAD = ["duration=1.5", "payload.load_time=0.8", "payload.mass=40.0"]
OTHER = ["duration=0.5", 'plant.realism="realistic"', 'controller.com.method="wrench"']

FRESH_PROCESS = """
import sys, numpy as np
from scalf_casadi.config import load_scenario
from scalf_casadi.sim.loop import simulate
log = simulate(load_scenario("payload", sys.argv[2:]))
np.savez(sys.argv[1], **{k: log.data[k][:log.n] for k in log.data})
"""


def _channels(log) -> dict[str, np.ndarray]:
    return {k: np.asarray(log.data[k][:log.n]) for k in log.data if k not in WALL_TIME_CHANNELS}


def test_graphs_are_shared_and_controllers_are_not():
    cfg = load_scenario("payload")
    p = ControllerProblem.from_scenario(cfg)
    a, b = build_controller(p), build_controller(p)
    assert a.functions == b.functions  # the same CasADi functions (built once)
    key = (p.robot, p.cfg.height, MpcProblem.from_config(p.cfg.mpc))
    assert controller_functions(*key)[1] == tuple(a.functions)
    assert a._mem is not b._mem and a._params is not b._params  # buffers of their own


def test_runs_after_other_runs_equal_a_fresh_process(tmp_path):
    first = _channels(simulate(load_scenario("payload", PAYLOAD)))
    simulate(load_scenario("payload", OTHER))  # another config in between, same process
    again = _channels(simulate(load_scenario("payload", PAYLOAD)))
    out = tmp_path / "fresh.npz"
    subprocess.run([sys.executable, "-c", FRESH_PROCESS, str(out), *PAYLOAD], check=True,
                   timeout=600)
    fresh = dict(np.load(out))
    assert first.keys() == again.keys()
    for k in first:
        assert np.array_equal(first[k], again[k], equal_nan=True), k
        assert np.array_equal(first[k], fresh[k], equal_nan=True), k
