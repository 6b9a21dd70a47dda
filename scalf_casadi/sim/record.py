"""Record the MPC's inputs from a closed-loop run (benchmarks, generated-C tests, C examples).

The recorder is an observer of the one closed loop (:func:`scalf_casadi.sim.closed_loop.run_loop`)
with the plant and controller of :func:`scalf_casadi.sim.loop.simulate` (same fall test, same
sensor faults), so every QP the controller solved is kept exactly as it was posed:
``mpc_input`` (layout ``MPC_INPUT``) per solve, the constant ``mpc_params`` (layout
``MPC_PARAMS``) once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scalf_casadi.config import ScenarioConfig
from scalf_casadi.model.state import MPC_INPUT
from scalf_casadi.sim.closed_loop import Tick, run_loop


@dataclass(frozen=True)
class MpcRecording:
    """The MPC inputs of one closed-loop run.

    Attributes:
        scenario: scenario name.
        inputs: (n, MPC_INPUT.size) ``mpc_input`` of every solve, in order.
        times: (n,) controller time of each solve, s.
        params: (MPC_PARAMS.size,) ``mpc_params`` of the run.
        fell: whether the run fell (then it stopped early).
    """

    scenario: str
    inputs: np.ndarray
    times: np.ndarray
    params: np.ndarray
    fell: bool

    def __len__(self) -> int:
        return len(self.inputs)


def record_mpc_inputs(cfg: ScenarioConfig, backend: str | None = None,
                      max_solves: int | None = None) -> MpcRecording:
    """Run ``cfg`` in closed loop and keep the input of every MPC solve.

    Args:
        cfg: the scenario (its duration bounds the run).
        backend: controller backend (``compiled`` or ``casadi``; default the config's).
        max_solves: stop once this many solves are recorded (default: the whole run).

    Returns:
        The recording (the run stops early on a fall, with ``fell`` set).
    """
    from scalf_casadi.sim.backends import python_backends

    plant, ctl = python_backends(cfg, backend)
    inputs: list[np.ndarray] = []
    times: list[float] = []

    def record(tick: Tick) -> bool:
        if tick.solved:
            inputs.append(np.array(tick.mpc_input, dtype=float).ravel())
            times.append(tick.t)
        return max_solves is not None and len(inputs) >= max_solves

    meta: dict = {}
    run_loop(cfg, plant, ctl, observers=[record], meta=meta)
    arr = np.array(inputs, dtype=float).reshape(-1, MPC_INPUT.size)
    if max_solves is not None:
        arr, times = arr[:max_solves], times[:max_solves]
    return MpcRecording(scenario=cfg.name, inputs=arr, times=np.array(times),
                        params=np.array(ctl.mpc_params, dtype=float), fell=bool(meta["fell"]))
