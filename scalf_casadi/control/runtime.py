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
from scalf_casadi.control.mpc import MpcProblem, MpcSolver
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
A callable that also has ``inputs`` / ``outputs`` (its argument buffers), ``bind_input(i, a)``,
``bind_output(i, a)`` and ``call()`` (run on the buffers) lets :class:`Controller` chain the
three functions' buffers (no copies between them). Raises :class:`BackendUnavailable`."""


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
        if backend == "compiled":
            if loader is None:
                raise ValueError("the 'compiled' backend needs a loader: build the controller "
                                 "with scalf_casadi.sim.backends.build_controller")
            try:
                fns = loader("scalf_controller", self.functions)
                return [fns[n] for n in self.FUNCTION_NAMES]
            except BackendUnavailable as e:
                warnings.warn(f"{e}: running the controller on CasADi's virtual machine",
                              stacklevel=3)
                self.backend = "casadi"
        elif backend != "casadi":
            raise ValueError(f"backend {backend!r} is not 'compiled' or 'casadi'")
        return [VmFunction(f) for f in self.functions]

    def _chain(self) -> bool:
        """Chain the buffers of compiled functions (sense's outputs are the MPC's and actuate's
        inputs, actuate's new memory is sense's memory input; the parameters are copied in once).
        Returns whether the functions allow it (else :meth:`step` calls them one by one)."""
        fns = (self._sense, self._mpc, self._actuate)
        if not all(hasattr(f, "bind_input") for f in fns):
            return False
        sense, mpc, act = fns
        # sense (mem, sensors, command, params) -> (mem1, mpc_in, due, aux, est)
        # mpc_step (mpc_in, mpc_params) -> (u0, u_all, status)
        # actuate (mem1, aux, u0, solved, params) -> (mem_next, tau)
        act.bind_input(0, sense.outputs[0])
        act.bind_input(1, sense.outputs[3])
        mpc.bind_input(0, sense.outputs[1])
        act.bind_output(0, sense.inputs[0])
        act.bind_input(4, sense.inputs[3])
        sense.inputs[0][:] = self._mem
        self._mem = sense.inputs[0]
        sense.inputs[3][:] = self._params
        self._params = sense.inputs[3]
        mpc.inputs[1][:] = self.mpc_params
        self.mpc_params = mpc.inputs[1]
        self._io = (sense.inputs[1], sense.inputs[2], sense.outputs[2], sense.outputs[4],
                    act.inputs[2], act.inputs[3], mpc.outputs[0], mpc.outputs[2], act.outputs[1])
        self._sense_fn, self._sense_ptrs = sense.raw_call
        self._actuate_fn, self._actuate_ptrs = act.raw_call
        self._u0_set = True  # zero u0 and solved before the first tick
        self.last_estimate = sense.outputs[4]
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
            solved = 1.0 if self.last_status == 0 else -1.0
        self.last_estimate = est.copy()
        mem, tau = self._actuate(mem1, aux, u0, solved, self._params)
        self._mem = mem.copy()
        return tau.copy()

    def _step_chained(self, sensors: np.ndarray, command: np.ndarray) -> np.ndarray:
        """:meth:`step` on chained buffers: the same calls on the same values, no copies
        between the functions; ``last_estimate`` is then the estimate buffer itself."""
        s_in, c_in, due, est, u0, solved, u_out, status, tau = self._io
        s_in[:] = sensors
        c_in[:] = command
        if self._sense_fn(*self._sense_ptrs):
            raise RuntimeError("controller_sense returned an error")
        if due[0] > 0.5:
            self.last_mpc_input = self._sense.outputs[1]
            t0 = time.perf_counter()
            self._mpc.call()
            self.last_solve_s = time.perf_counter() - t0
            self.last_status = int(status[0])
            if self._fail_next_solve:  # fault injection (tests): as if the QP failed
                self.last_status, self._fail_next_solve = FORCED_FAILURE, False
            solved[0] = 1.0 if self.last_status == 0 else -1.0
            u0[:] = u_out
            self._u0_set = True
        else:
            self.last_solve_s = None
            if self._u0_set:
                solved[0] = 0.0
                u0[:] = 0.0
                self._u0_set = False
        if self._actuate_fn(*self._actuate_ptrs):
            raise RuntimeError("controller_actuate returned an error")
        return tau.copy()

    def inject_qp_failure(self) -> None:
        """Make the next MPC solve report a failure (fault-injection tests)."""
        self._fail_next_solve = True

    def memory(self) -> dict:
        """The memory by name (copies), for logs."""
        return MEMORY.unpack(self._mem.copy())


_ZERO_U = np.zeros(6)
_FORCES = MEMORY.slice("forces")
FORCED_FAILURE = 99
"""Status reported for an injected QP failure."""
