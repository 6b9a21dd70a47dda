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

from dataclasses import dataclass, replace

import numpy as np

from scalf_casadi.config import PendulumImpact, ScenarioConfig, load_scenario
from scalf_casadi.sim.closed_loop import Tick, run_loop

CHECK_SCENARIO = "pendulum"
CHECK_DURATION_S = 2.5
"""Recorded run, s (2,500 ticks at 1 kHz)."""
CHECK_RELEASE_S = 1.0
"""Release time of the bob, s (it strikes about 0.5 s later, inside the run)."""
CHECK_NAN_FRAME_S = 0.9
"""Time of the one frame of NaN in every sensor, s (trot under way, before the impact)."""


@dataclass(frozen=True)
class TickRecording:
    """The ticks of one closed-loop run.

    Attributes:
        scenario: scenario name and what was changed, one line.
        sensors: (n, SENSORS.size) the frame the controller read at each tick (NaN injected).
        command: (n, COMMAND.size) the command of each tick.
        tau: (n, 12) the controller's torques, N m.
        solved: (n,) 1 where the MPC was solved at that tick.
        mpc_inputs: (number of solves, MPC_INPUT.size) the input of each solve, in order.
        mpc_params: (MPC_PARAMS.size,) of the run.
        fell: whether the run fell (it then stopped early).
    """

    scenario: str
    sensors: np.ndarray
    command: np.ndarray
    tau: np.ndarray
    solved: np.ndarray
    mpc_inputs: np.ndarray
    mpc_params: np.ndarray
    fell: bool

    def __len__(self) -> int:
        return len(self.tau)


def check_scenario(overrides: list[str] | None = None) -> ScenarioConfig:
    """The scenario of the C tick's check (see the module docstring)."""
    cfg = load_scenario(CHECK_SCENARIO, [f"duration={CHECK_DURATION_S!r}",
                                         f"faults.nan_burst_start={CHECK_NAN_FRAME_S!r}",
                                         "faults.nan_burst_duration=0.0005",
                                         *(overrides or [])])
    return replace(cfg, pendulum=replace(cfg.pendulum, impacts=(
        PendulumImpact(time=CHECK_RELEASE_S, direction="left"),)))


def record_ticks(cfg: ScenarioConfig, backend: str = "casadi") -> TickRecording:
    """Run ``cfg`` in closed loop and keep every tick's sensors, command and torques."""
    from scalf_casadi.sim.backends import python_backends

    plant, ctl = python_backends(cfg, backend)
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
        scenario=(f"scenario {cfg.name}, {cfg.duration:g} s, NaN burst at "
                  f"{cfg.faults.nan_burst_start:g} s{', pendulum ' + impacts if impacts else ''}"),
        sensors=np.array(sensors), command=np.array(command), tau=np.array(tau),
        solved=np.array(solved, dtype=int), mpc_inputs=np.array(inputs),
        mpc_params=np.array(ctl.mpc_params, dtype=float), fell=bool(meta["fell"]))
