"""The compiled controller's C tick (``scalf_step``: the rules between its three compiled
functions in C, the buffers in its context) changes nothing: the same torques, memory and
estimate, bit for bit, as calling the same compiled functions one by one under the Python
rules of ``Controller.step``, an injected QP failure included."""

from __future__ import annotations

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import Controller, ControllerProblem
from scalf_casadi.plant.scalf3 import Scalf3Plant
from scalf_casadi.sim.backends import compiled_loader
from scalf_casadi.sim.command import CommandSchedule, applied_command


class _Unchained:
    """A compiled function (or the C tick) without its buffer interface (so the controller
    calls the functions one by one)."""

    def __init__(self, f) -> None:
        self._f = f

    def __call__(self, *args):
        return self._f(*args)


def _unchained_loader(name, functions):
    return {k: _Unchained(f) for k, f in compiled_loader(name, functions).items()}


def test_chained_and_unchained_controllers_agree_bit_for_bit():
    cfg = load_scenario("com-offset", ["duration=1.5", "faults.qp_failure_times=[1.0]"])
    problem = ControllerProblem.from_scenario(cfg)
    fast = Controller(problem, backend="compiled", loader=compiled_loader)
    slow = Controller(problem, backend="compiled", loader=_unchained_loader)
    assert fast._chained and not slow._chained
    plant = Scalf3Plant.from_scenario(cfg)
    command = CommandSchedule(cfg)
    solves = 0
    for _ in range(1500):
        s, c = plant.sensors(), command(plant.time)
        np.testing.assert_array_equal(c, applied_command(cfg, plant.time))
        if plant.time >= 1.0 and not solves:
            fast.inject_qp_failure(), slow.inject_qp_failure()
            solves = 1
        tau = fast.step(s, c)
        np.testing.assert_array_equal(tau, slow.step(s, c))
        np.testing.assert_array_equal(fast.mem, slow.mem)
        np.testing.assert_array_equal(fast.last_estimate, slow.last_estimate)
        np.testing.assert_array_equal(fast.forces, slow.forces)
        assert (fast.last_solve_s is None) == (slow.last_solve_s is None)
        plant.step(tau)
