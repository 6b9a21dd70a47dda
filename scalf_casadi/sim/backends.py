"""The Python backends of the closed loop: the controller built as compiled C (or on CasADi's
virtual machine) and the MuJoCo plant.

``control`` does not know how its functions are compiled: :func:`build_controller` injects
``codegen.build``'s loader (generate C, compile into ``build/<name>-<hash>/``, call through
ctypes) into :class:`~scalf_casadi.control.controller.Controller`.
"""

from __future__ import annotations

from scalf_casadi.codegen.build import CompilerNotFound, load_functions
from scalf_casadi.codegen.tick import TICK_LIBRARY, load_tick
from scalf_casadi.config import ScenarioConfig
from scalf_casadi.control.controller import BackendUnavailable, Controller, ControllerProblem
from scalf_casadi.plant.scalf3 import Scalf3Plant


def compiled_loader(name: str, functions: list) -> dict:
    """The controller's :data:`~scalf_casadi.control.controller.FunctionLoader` for generated C:
    the controller's library holds the C tick too (``scalf_step``, ``codegen/tick.py``), which
    the controller then calls once per tick.

    Raises:
        BackendUnavailable: no C compiler.
    """
    try:
        if name == TICK_LIBRARY:
            return load_tick(functions)
        return load_functions(name, functions)
    except CompilerNotFound as e:
        raise BackendUnavailable(str(e)) from e


def build_controller(problem: ControllerProblem, backend: str | None = None) -> Controller:
    """The controller of ``problem`` on ``backend`` ("compiled" or "casadi"; default the
    config's ``controller.backend``)."""
    return Controller(problem, backend=backend, loader=compiled_loader)


def python_backends(cfg: ScenarioConfig, backend: str | None = None
                    ) -> tuple[Scalf3Plant, Controller]:
    """The plant and controller of ``scalf run`` for a scenario."""
    plant = Scalf3Plant.from_scenario(cfg)
    return plant, build_controller(ControllerProblem.from_scenario(cfg), backend)
