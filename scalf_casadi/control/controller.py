"""The controller tick as CasADi functions with explicit state (memory in, memory out).

One tick at 1 kHz reads a sensor frame and the command and writes 12 joint torques:

1. ``controller_sense`` (mem, sensors, command, params) -> (mem', mpc_input, due, aux, estimate):
   state estimation, trot schedule, swing legs (eq. 10-11 + VMC), the four-foot stand
   distribution, and the MPC input (stance feet, next landing points, CoM and payload estimates).
   An ordered pipeline of named stages (``control/sense.py`` wires them; one module each in
   ``control/stages/``, the CoM and mass estimators in ``estimation/paper.py`` and
   ``estimation/wrench.py``; docs/controller-pipeline.md lists them).
2. ``mpc_step`` (mpc_input, mpc_params) -> forces of the stance pair (eq. 5-9), only when ``due``
   (every ``decimation`` ticks and at every touchdown; ``control/mpc.py``).
3. ``controller_actuate`` (mem', aux, u0, solved) -> (mem'', tau): stance torques
   tau = -J^T R_WB^T F (forces held between solves), torque limits
   (``control/stages/actuate.py``).

The flat vectors by name (``control/layouts.py``), their packing from the config
(``control/params.py``) and the built controller (:class:`Controller`, ``control/runtime.py``)
are imported from here. Python, the generated C and the FMU run these same three functions; the
only logic outside them is "call ``mpc_step`` if ``due``".
"""

from __future__ import annotations

from scalf_casadi.control.layouts import AUX, CTRL_PARAMS, ESTIMATE, FAULT_KINDS, MEMORY  # noqa: F401
from scalf_casadi.control.params import (  # noqa: F401
                                          SWITCH_GUARD_S,
                                          controller_params,
                                          initial_memory,
                                          learn_guard,
                                          wrench_estimator,
)
from scalf_casadi.control.runtime import (  # noqa: F401
                                          FORCED_FAILURE,
                                          BackendUnavailable,
                                          Controller,
                                          ControllerProblem,
                                          FunctionLoader,
                                          VmFunction,
                                          controller_functions,
)
from scalf_casadi.control.sense import build_sense_function, pipeline_table, sense_stages  # noqa: F401
from scalf_casadi.control.stages.actuate import _swing_lead, build_actuate_function  # noqa: F401
