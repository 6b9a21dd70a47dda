"""Vector layouts of the trunk model and of the MPC's inputs, defined once (see ``layout.py``).

The trunk state is X = [Theta, P, omega, Pdot, G] of the paper's eq. 1-2 (15 scalars) and the
input U = [F_f, F_h] (6 scalars), the forces the ground applies on the front and the hind foot of
the stance pair, world axes, N.
"""

from __future__ import annotations

from scalf_casadi.layout import Field, Layout

TRUNK_STATE = Layout("trunk_state", [
    Field("theta", 3, "rad", "roll, pitch, yaw of B in W (R = Rz Ry Rx)"),
    Field("p", 3, "m", "position of the trunk centre, W"),
    Field("omega", 3, "rad/s", "angular velocity of the trunk, W axes"),
    Field("v", 3, "m/s", "linear velocity of the trunk centre, W axes"),
    Field("g", 3, "m/s^2", "gravity term G(alpha, beta) of eq. 1, W axes"),
])
"""X of eq. 1-2."""

TRUNK_INPUT = Layout("trunk_input", [
    Field("f_front", 3, "N", "ground force on the front stance foot, W axes"),
    Field("f_hind", 3, "N", "ground force on the hind stance foot, W axes"),
])
"""U of eq. 1-2."""

MPC_INPUT = Layout("mpc_input", [
    Field("x0", TRUNK_STATE.size, "", "measured trunk state X(0), layout TRUNK_STATE"),
    Field("command", 3, "m/s, rad/s", "[vx, vy] in the heading frame H and the yaw rate"),
    Field("z_ref", 1, "m", "reference height of the trunk centre above the stance feet"),
    Field("r_cur", 6, "m", "current stance pair [front, hind] foot minus trunk centre, W axes"),
    Field("r_next", 6, "m", "next stance pair [front, hind] landing point minus trunk centre, W"),
    Field("t_switch", 1, "s", "time until the current stance pair lifts off"),
    Field("t_stance", 1, "s", "stance duration of one pair (T/2 at duty 0.5)"),
    Field("r_com", 3, "m", "CoM offset r_com estimate, B frame (eq. 1)"),
    Field("m_pyl", 1, "kg", "payload mass estimate m_pyl (eq. 1)"),
])
"""Everything that changes from one MPC solve to the next."""

MPC_PARAMS = Layout("mpc_params", [
    Field("m_r", 1, "kg", "trunk mass without payload"),
    Field("inertia", 3, "kg m^2", "principal inertia of the trunk, B axes"),
    Field("mu", 1, "", "friction coefficient of the pyramid"),
    Field("fz_max", 1, "N", "maximum vertical force of one foot"),
    Field("q_theta", 3, "1/rad^2", "weights of roll, pitch, yaw"),
    Field("q_p", 3, "1/m^2", "weights of x, y, z"),
    Field("q_omega", 3, "s^2/rad^2", "weights of the angular velocity"),
    Field("q_v", 3, "s^2/m^2", "weights of the linear velocity"),
    Field("r_force", 1, "1/N^2", "weight of each force component"),
])
"""Tunable constants of the MPC (FMU parameters)."""
