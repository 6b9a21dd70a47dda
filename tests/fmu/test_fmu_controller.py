"""The controller FMU alone, driven by a sensor log recorded from the Python loop.

A short trot-forward run of the Python :class:`Controller` on the MuJoCo plant records the sensor
frame, the command and the torques of every tick; the FMU (FMI 2.0 and 3.0) replays the sensor
frames and commands and must give the same torques to 1e-6 N m. The Python reference runs on
CasADi's virtual machine, so the generated C of the FMU is checked against the symbolic graphs.
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.config import load_scenario

pytestmark = pytest.mark.slow

TORQUE_TOL_NM = 1e-6
RECORD_S = 1.5
"""0.5 s stand + 1 s trot (three touchdowns per leg pair, ~150 MPC solves)."""


@pytest.fixture(scope="module")
def recording():
    from scalf_casadi.control.controller import Controller, ControllerProblem
    from scalf_casadi.plant.scalf3 import Scalf3Plant
    from scalf_casadi.sim.loop import applied_command

    cfg = load_scenario("trot-forward", [f"duration={RECORD_S}"])
    plant = Scalf3Plant.from_scenario(cfg)
    ctl = Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")
    n = int(round(cfg.duration * cfg.controller.rate_hz))
    sensors, commands, taus = [], [], []
    for _ in range(n):
        s, c = plant.sensors().copy(), applied_command(cfg, plant.time)
        tau = ctl.step(s, c)
        plant.step(tau)
        sensors.append(s)
        commands.append(c)
        taus.append(tau)
    return cfg, np.array(sensors), np.array(commands), np.array(taus)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_controller_fmu_reproduces_the_python_torques(recording, fmi_version, fmu_opt):
    from scalf_casadi.fmu.build import build_controller_fmu
    from scalf_casadi.fmu.runner import FmuInstance

    cfg, sensors, commands, taus = recording
    b = build_controller_fmu(cfg.controller, fmi_version, opt_level=fmu_opt)
    t = b.table
    vin = np.array(t.vrs("sensors") + t.vrs("command"), dtype=np.uint32)
    vout = np.array(t.vrs("actuators"), dtype=np.uint32)
    h = 1.0 / cfg.controller.rate_hz
    out = np.empty_like(taus)
    with FmuInstance(b.path) as f:
        f.initialize()
        time = 0.0
        for k in range(len(taus)):
            f.set(vin, np.concatenate([sensors[k], commands[k]]))
            f.do_step(time, h)
            time += h
            f.get(vout, out[k])
        solves = f.get(f.refs(["status.mpc_solves"]))[0]
    assert solves > 100
    assert np.abs(taus).max() > 100.0  # a real trot, not a trivial signal
    err = np.abs(out - taus).max()
    assert err <= TORQUE_TOL_NM, f"max torque difference {err:.3g} N m"
