"""The built controller: the three tick functions with their buffers and explicit memory
(:class:`Controller`), and how they are built and loaded."""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from scalf_casadi.config import ControllerConfig, ScenarioConfig
from scalf_casadi.control.layouts import ESTIMATE, MEMORY
from scalf_casadi.control.mpc import APPLIED_STATUSES, MpcProblem, MpcSolver
from scalf_casadi.control.params import controller_params, initial_memory
from scalf_casadi.control.sense import build_actuate_function, build_sense_function
from scalf_casadi.kinematics.robot import RobotDescription, load_robot, robot_description


@functools.lru_cache(maxsize=4)
def controller_functions(robot: RobotDescription, height: float, mpc_problem: MpcProblem
                         ) -> tuple[MpcSolver, tuple[ca.Function, ca.Function, ca.Function]]:
    """The MPC solver and the three functions of :attr:`Controller.FUNCTION_NAMES`, built once
    per process for each (robot, height, MPC problem).

    Building the graphs takes ~1 s, and every number that differs between runs of one robot
    (gains, estimator settings, the payload prior) is in the parameter vectors, not in the
    graph: a Dask worker or a test session that runs many scenarios builds them once. The
    functions are immutable; each :class:`Controller` wraps them with buffers of its own.
    """
    mpc = MpcSolver.build(mpc_problem)
    return mpc, (build_sense_function(robot, height), mpc.mpc_step, build_actuate_function())


@dataclass(frozen=True)
class ControllerProblem:
    """Description of the controller: config and robot; no side effects."""

    cfg: ControllerConfig
    robot: RobotDescription

    @classmethod
    def from_config(cls, cfg: ControllerConfig, robot: RobotDescription | None = None):
        """From the controller section and a robot (default: the simulation model)."""
        return cls(cfg=cfg, robot=robot or load_robot())

    @classmethod
    def from_scenario(cls, cfg: ScenarioConfig) -> ControllerProblem:
        """The controller of a scenario, with the robot its plant simulates
        (:func:`~scalf_casadi.kinematics.robot.robot_description`, ``robot.variant``)."""
        return cls(cfg=cfg.controller, robot=robot_description(cfg))


class BackendUnavailable(RuntimeError):
    """The requested backend cannot be loaded here (e.g. no C compiler); the controller then
    runs on CasADi's virtual machine."""


FunctionLoader = Callable[[str, list], dict]
"""``loader(name, functions) -> {function name: callable}``: builds and loads the controller's
CasADi functions as compiled code (injected by ``sim.backends``; control does not know how it is
compiled). Each callable takes the inputs positionally and returns the outputs (numpy vectors).
An entry ``"scalf_step"`` with ``raw_call`` and the context's buffers (``codegen.tick.CTick``:
the C tick) makes :class:`Controller` run each tick as that one call. Raises
:class:`BackendUnavailable`."""


class VmFunction:
    """A CasADi function on CasADi's virtual machine with the loader's call interface."""

    def __init__(self, f: ca.Function) -> None:
        self.name = f.name()
        self._f = f

    def __call__(self, *args) -> list[np.ndarray]:
        out = self._f.call([ca.DM(np.ravel(a)) for a in args])
        return [o.full().ravel() for o in out]


class Controller:
    """The built controller: the three functions, parameter vectors and the explicit memory.

    ``step(sensors, command) -> tau`` runs one tick; ``mem`` (layout :data:`MEMORY`) is the
    whole controller state. ``backend`` "compiled" runs the functions as generated C through
    ``loader`` (see :data:`FunctionLoader`; ``scalf_casadi.sim.backends.build_controller``
    injects the one of ``codegen``); "casadi" runs the same graphs on CasADi's virtual machine.
    A loader that raises :class:`BackendUnavailable` (no C compiler) falls back to "casadi" with
    a warning.

    After :meth:`step`: ``last_estimate`` (ESTIMATE), ``last_solve_s`` (the MPC's wall time, s,
    or None without a solve this tick), ``last_mpc_input`` (MPC_INPUT of that solve) and
    :attr:`forces` (12,) the ground forces asked, W, N; with compiled functions these are the
    buffers themselves, valid until the next tick (copy to keep).
    """

    FUNCTION_NAMES = ("controller_sense", "mpc_step", "controller_actuate")

    def __init__(self, problem: ControllerProblem, backend: str | None = None,
                 loader: FunctionLoader | None = None) -> None:
        cfg, robot = problem.cfg, problem.robot
        self.problem = problem
        self.mpc, functions = controller_functions(robot, cfg.height,
                                                   MpcProblem.from_config(cfg.mpc))
        self.functions = list(functions)
        self.backend = backend or cfg.backend
        self._sense, self._mpc, self._actuate = self._load(self.backend, loader)
        self._params = controller_params(cfg, robot)
        inertia = (robot.trunk_inertia_diag if cfg.body_inertia == "trunk" else
                   np.diag(robot.composite_inertia_B(robot.home_joint_angles(cfg.height))))
        self.mpc_params = self.mpc.problem.params_vector(cfg.mpc, cfg.trunk_mass, inertia)
        self._mem = initial_memory(cfg)
        self.last_solve_s: float | None = None
        self.last_estimate = np.zeros(ESTIMATE.size)
        self.last_mpc_input: np.ndarray | None = None
        self.last_status = 0
        self._fail_next_solve = False
        self._chained = self._chain()

    def _load(self, backend: str, loader: FunctionLoader | None) -> list:
        self._tick = None
        if backend == "compiled":
            if loader is None:
                raise ValueError("the 'compiled' backend needs a loader: build the controller "
                                 "with scalf_casadi.sim.backends.build_controller")
            try:
                fns = loader("scalf_controller", self.functions)
                self._tick = fns.get("scalf_step")
                return [fns[n] for n in self.FUNCTION_NAMES]
            except BackendUnavailable as e:
                warnings.warn(f"{e}: running the controller on CasADi's virtual machine",
                              stacklevel=3)
                self.backend = "casadi"
        elif backend != "casadi":
            raise ValueError(f"backend {backend!r} is not 'compiled' or 'casadi'")
        return [VmFunction(f) for f in self.functions]

    def _chain(self) -> bool:
        """Run every tick as the C tick's one ``scalf_step`` (the loader's ``"scalf_step"``,
        see :data:`FunctionLoader`): the parameter vectors and the memory become views of its
        context (copied in once). Returns whether the loader gave one (else :meth:`step` calls
        the three functions one by one, with the same rules)."""
        tick = self._tick
        if tick is None or not hasattr(tick, "raw_call"):
            return False
        tick.params[:] = self._params
        tick.mpc_params[:] = self.mpc_params
        tick.mem[:] = self._mem
        self._params, self.mpc_params, self._mem = tick.params, tick.mpc_params, tick.mem
        self.last_estimate = tick.estimate
        self._tick_fn, self._tick_args = tick.raw_call
        self._tick_io = (tick.sensors, tick.command, tick.tau, tick.status, tick.mpc_input)
        self.step = self._step_chained  # the hot path without the dispatch (same signature)
        return True

    @property
    def mem(self) -> np.ndarray:
        """(MEMORY.size,) the controller's memory (the buffer the next tick reads)."""
        return self._mem

    @mem.setter
    def mem(self, value: np.ndarray) -> None:
        if self._chained:
            self._mem[:] = value
        else:
            self._mem = np.array(value, dtype=float)

    @property
    def params(self) -> np.ndarray:
        """(CTRL_PARAMS.size,) the controller's parameters."""
        return self._params

    @params.setter
    def params(self, value: np.ndarray) -> None:
        if self._chained:
            self._params[:] = value
        else:
            self._params = np.array(value, dtype=float)

    @property
    def forces(self) -> np.ndarray:
        """(12,) ground force asked of each foot (legs FL FR RL RR x (x, y, z)), W, N."""
        return self._mem[_FORCES]

    def step(self, sensors: np.ndarray, command: np.ndarray) -> np.ndarray:
        """One tick. sensors: (SENSORS.size,), command: (3,) -> tau (12,), N m."""
        if self._chained:
            return self._step_chained(sensors, command)
        mem1, mpc_in, due, aux, est = self._sense(self._mem, sensors, command, self._params)
        solved = 0.0
        u0 = _ZERO_U
        self.last_solve_s = None
        if due[0] > 0.5:
            self.last_mpc_input = mpc_in
            t0 = time.perf_counter()
            u0, _, status = self._mpc(mpc_in, self.mpc_params)
            self.last_solve_s = time.perf_counter() - t0
            self.last_status = int(status[0])
            if self._fail_next_solve:  # fault injection (tests): as if the QP failed
                self.last_status, self._fail_next_solve = FORCED_FAILURE, False
            solved = 1.0 if self.last_status in APPLIED_STATUSES else -1.0
        self.last_estimate = est.copy()
        mem, tau = self._actuate(mem1, aux, u0, solved, self._params)
        self._mem = mem.copy()
        return tau.copy()

    def _step_chained(self, sensors: np.ndarray, command: np.ndarray) -> np.ndarray:
        """:meth:`step` as one call of the C tick (``scalf_step``: the same rules on the same
        values); ``last_estimate`` and ``last_mpc_input`` are then the context's buffers."""
        s_in, c_in, tau, status, mpc_input = self._tick_io
        s_in[:] = sensors
        c_in[:] = command
        rc = self._tick_fn(*self._tick_args)
        if rc:
            raise RuntimeError(f"scalf_step returned {rc}")
        if status.mpc_due:
            self.last_mpc_input = mpc_input
            self.last_solve_s = status.mpc_s
            self.last_status = status.mpc_status
        else:
            self.last_solve_s = None
        return tau.copy()

    def inject_qp_failure(self) -> None:
        """Make the next MPC solve report a failure (fault-injection tests)."""
        if self._chained:
            self._tick.inject_qp_failure()
        else:
            self._fail_next_solve = True

    def memory(self) -> dict:
        """The memory by name (copies), for logs."""
        return MEMORY.unpack(self._mem.copy())


_ZERO_U = np.zeros(6)
_FORCES = MEMORY.slice("forces")
FORCED_FAILURE = 99
"""Status reported for an injected QP failure."""
