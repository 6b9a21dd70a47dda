"""Record whole controller ticks from a closed-loop run: the check of the exported C tick.

Every tick keeps what the controller read (``sensors``, layout ``SENSORS``, faults injected as
the loop injects them; ``command``, layout ``COMMAND``) and what it answered (``tau``, 12 joint
torques, N m), and whether the MPC was solved. The controller runs on CasADi's virtual machine
(the reference rules of :meth:`~scalf_casadi.control.controller.Controller.step`), so the C
tick (``scalf_step``) is checked against the symbolic graphs, not against itself.

The default scenario (:func:`check_scenario`) is the pendulum impact of Sec. V-A brought
forward to 1 s, so that about 2.5 s of run (2,500 ticks at 1 kHz) hold the stand, the trot, one
frame of NaN in every sensor and the impact, whose QPs the fast path rejects (constrained
solves: friction and force bounds active).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scalf_casadi.codegen.tick import TickRecording
from scalf_casadi.config import PendulumImpact, ScenarioConfig, load_scenario
from scalf_casadi.model.state import MPC_INPUT
from scalf_casadi.sim.closed_loop import Tick, run_loop

CHECK_SCENARIO = "pendulum"
CHECK_DURATION_S = 2.5
"""Recorded run, s (2,500 ticks at 1 kHz)."""
CHECK_RELEASE_S = 1.0
"""Release time of the bob, s (it strikes about 0.5 s later, inside the run)."""
CHECK_NAN_FRAME_S = 0.9
"""Time of the one frame of NaN in every sensor, s (trot under way, before the impact)."""


def check_scenario(controller_of: ScenarioConfig | None = None) -> ScenarioConfig:
    """The scenario of the C tick's check (see the module docstring), with the robot and the
    controller section of ``controller_of`` (the exported controller's scenario) if given."""
    cfg = load_scenario(CHECK_SCENARIO, [f"duration={CHECK_DURATION_S!r}",
                                         f"faults.nan_burst_start={CHECK_NAN_FRAME_S!r}",
                                         "faults.nan_burst_duration=0.0005"])
    cfg = replace(cfg, pendulum=replace(cfg.pendulum, impacts=(
        PendulumImpact(time=CHECK_RELEASE_S, direction="left"),)))
    if controller_of is not None:
        cfg = replace(cfg, robot=controller_of.robot, controller=controller_of.controller)
    return cfg


def record_ticks(cfg: ScenarioConfig, backend: str = "casadi") -> TickRecording:
    """Run ``cfg`` in closed loop and keep every tick's sensors, command and torques."""
    from scalf_casadi.sim.backends import python_backends

    plant, ctl = python_backends(cfg, backend)
    params, mpc_params, memory0 = (np.array(v, dtype=float)
                                   for v in (ctl.params, ctl.mpc_params, ctl.mem))
    sensors, command, tau, solved, inputs = [], [], [], [], []

    def record(tick: Tick) -> None:
        sensors.append(np.array(tick.sensors, dtype=float))
        command.append(np.array(tick.command, dtype=float))
        tau.append(np.array(tick.tau, dtype=float))
        solved.append(int(tick.solved))
        if tick.solved:
            inputs.append(np.array(tick.mpc_input, dtype=float).ravel())

    meta: dict = {}
    run_loop(cfg, plant, ctl, observers=[record], meta=meta)
    impacts = ", ".join(f"{i.direction} release {i.time:g} s" for i in cfg.pendulum.impacts)
    return TickRecording(
        provenance=(f"scenario {cfg.name}, {cfg.duration:g} s, NaN burst at "
                  f"{cfg.faults.nan_burst_start:g} s{', pendulum ' + impacts if impacts else ''}"),
        sensors=np.array(sensors), command=np.array(command), tau=np.array(tau),
        solved=np.array(solved, dtype=int),
        mpc_inputs=np.array(inputs).reshape(-1, MPC_INPUT.size), params=params,
        mpc_params=mpc_params, memory0=memory0, fell=bool(meta["fell"]))
