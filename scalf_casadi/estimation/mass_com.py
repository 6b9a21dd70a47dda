"""The one output of the CoM and mass estimators, whichever runs (``controller.com.method``).

Both estimators are stages of ``controller_sense`` (:class:`~scalf_casadi.stage.Stage`) with
the same interface: their own memory slice and parameter block, ground forces from eq. 20 and
the trunk state in, and out the estimate :data:`MASS_COM` (what the MPC and the stand use)
followed by their own diagnostics:

- :mod:`scalf_casadi.estimation.paper`: the paper's estimator (eq. 17, 19-24),
- :mod:`scalf_casadi.estimation.wrench`: the Newton-Euler ("wrench") balance with events.
"""

from __future__ import annotations

from scalf_casadi.layout import Field, Layout

MASS_COM = Layout("mass_com_estimate", [
    Field("r_com", 3, "m", "CoM offset estimate, B"),
    Field("m_pyl", 1, "kg", "payload mass estimate"),
    Field("m_r", 1, "kg", "robot mass estimate m_r"),
])
"""What a CoM and mass estimator hands to the controller (and to the estimate ``ESTIMATE``)."""

TICK_PARAMS = Layout("tick_params", [
    Field("dt", 1, "s", "controller tick"),
    Field("period", 1, "s", "gait period T"),
    Field("stand_time", 1, "s", "four-foot standing time before the trot"),
    Field("trunk_mass", 1, "kg", "trunk mass m_r assumed by the controller"),
    Field("foot_radius", 1, "m", "foot sphere radius"),
])
"""Controller parameters the estimators share with the rest of the tick (fields of the
controller parameters, defined here once)."""
