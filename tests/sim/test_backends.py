"""The generated C and CasADi's virtual machine run the same controller graph (1e-9)."""

import numpy as np
import pytest

from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import Controller, ControllerProblem
from scalf_casadi.plant.scalf3 import Scalf3Plant
from scalf_casadi.sim.backends import build_controller
from scalf_casadi.sim.loop import applied_command

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def recorded():
    """Sensor frames, commands and torques of 1.5 s of trot run on the virtual machine."""
    cfg = load_scenario("trot-forward", ["duration=1.5"])
    problem = ControllerProblem.from_config(cfg.controller)
    plant = Scalf3Plant(cfg.plant)
    ctl = Controller(problem, backend="casadi")
    frames, commands, torques, mems = [], [], [], []
    for _ in range(1500):
        s, c = plant.sensors().copy(), applied_command(cfg, plant.time)
        tau = ctl.step(s, c)
        frames.append(s), commands.append(c), torques.append(tau), mems.append(ctl.mem.copy())
        plant.step(tau)
    return problem, np.array(frames), np.array(commands), np.array(torques), np.array(mems)


def test_compiled_controller_replays_the_virtual_machine(recorded):
    problem, frames, commands, torques, mems = recorded
    ctl = build_controller(problem, backend="compiled")
    assert ctl.backend == "compiled", "gcc is part of the set-up (README); no fallback here"
    worst_tau = worst_mem = 0.0
    for s, c, tau, mem in zip(frames, commands, torques, mems):
        out = ctl.step(s, c)
        worst_tau = max(worst_tau, np.abs(out - tau).max())
        worst_mem = max(worst_mem, np.abs(ctl.mem - mem).max())
    assert worst_tau < 1e-9 * max(1.0, np.abs(torques).max()), worst_tau
    assert worst_mem < 1e-9 * max(1.0, np.abs(mems).max()), worst_mem
