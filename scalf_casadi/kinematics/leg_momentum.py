"""The legs' mass moment and momentum relative to the trunk as a CasADi SX function.

The wrench estimator (:mod:`scalf_casadi.estimation.wrench`) balances the whole robot as one
rigid body of mass m and CoM c. With heavy legs the robot is not rigid: the whole robot's CoM is
``c(q) = c_bar + (s(q) - s(q_home)) / m`` with ``s(q) = sum_j m_j p_j(q)`` the legs' first mass
moment about the trunk origin O (B axes, every leg link j with mass m_j and CoM p_j), and the
legs carry momentum relative to the trunk. Written in B (rotating with the gyro's w), the whole
robot's Newton-Euler equations about O read exactly::

    sum F   = m (f + dw x c + w x (w x c)) + 2 w x l + dl/dt
    sum r x F = c x (sum F - 2 w x l - dl/dt) + I_G dw + w x I_G w + dI_O/dt w + dk/dt + w x k

with f the specific force at O, ``l = sum_j m_j dp_j/dt`` the legs' linear momentum relative to
the trunk and ``k = sum_j (m_j p_j x dp_j/dt + I_j^B w_j)`` their angular momentum about O
relative to the trunk (dp_j/dt and w_j the link's velocity and angular velocity relative to B,
I_j^B its inertia about its CoM in B axes); derivatives are taken in B. This module gives s, l and
k from the joint angles and rates (the trunk's motion enters through the estimator's w and f).

Leg chain as :mod:`scalf_casadi.kinematics.leg` and :mod:`scalf_casadi.kinematics.leg_dynamics`
(link frames at the joints, ``R_i = R(a_i, q_i)``, joint offsets ``d_i``, link CoMs ``c_i`` and
inertias ``I_i`` in the joint frames read from the MJCF by Pinocchio)::

    R_B0 = R_0, R_Bi = R_B,i-1 R_i;  o_0 = p_hip, o_i = o_i-1 + R_B,i-1 d_i;  p_i = o_i + R_Bi c_i
    w_i = w_i-1 + R_Bi a_i dq_i (w_-1 = 0);  dp_i/dt = (d p_i / d q) dq

Tested against Pinocchio (centre of mass, centroidal momentum of the floating-base model with
the trunk at rest) to 1e-9 in ``tests/kinematics/test_leg_momentum.py``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

from scalf_casadi import conventions
from scalf_casadi.kinematics.leg import axis_rotation

if TYPE_CHECKING:
    from scalf_casadi.kinematics.robot import RobotDescription


def _leg_terms(robot: RobotDescription, leg: int, q3, dq3) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(s, l, k) of one leg (3x1 SX each, B axes; see the module docstring)."""
    axes = robot.joint_axes[leg]
    d = [robot.hip_positions_B[leg], robot.hip_to_thigh[leg], robot.thigh_to_calf[leg]]
    R_B, o, w = ca.SX.eye(3), ca.SX.zeros(3), ca.SX.zeros(3)
    s, k, p_links = ca.SX.zeros(3), ca.SX.zeros(3), []
    for i in range(3):
        o = o + R_B @ ca.DM(d[i])
        R_B = R_B @ axis_rotation(axes[i], q3[i])
        w = w + R_B @ ca.DM(axes[i]) * dq3[i]
        m = float(robot.link_masses[leg, i])
        p = o + R_B @ ca.DM(robot.link_coms[leg, i])
        I_B = R_B @ ca.DM(robot.link_inertias[leg, i]) @ R_B.T
        s = s + m * p
        k = k + I_B @ w
        p_links.append((m, p))
    l = ca.SX.zeros(3)
    for m, p in p_links:
        v = ca.jtimes(p, q3, dq3)
        l = l + m * v
        k = k + m * ca.cross(p, v)
    return s, l, k


def leg_momentum_function(robot: RobotDescription) -> ca.Function:
    """CasADi function ``leg_momentum``: the legs' mass moment and momentum relative to B.

    Inputs:
        q (12): joint angles, ``conventions.JOINT_NAMES`` order, rad.
        dq (12): joint velocities, same order, rad/s.

    Outputs:
        s_B (3): sum over the leg links of m_j p_j, p_j the link CoM relative to the trunk
            origin, B axes, kg m.
        l_B (3): sum of m_j dp_j/dt (velocities relative to the trunk), B axes, kg m/s.
        k_B (3): sum of m_j p_j x dp_j/dt + I_j^B w_j (angular momentum about the trunk origin
            relative to the trunk), B axes, kg m^2/s.

    Args:
        robot: the robot description (link inertials from the MJCF).
    """
    n = len(conventions.JOINTS_PER_LEG)
    q = ca.SX.sym("q", conventions.N_JOINTS)
    dq = ca.SX.sym("dq", conventions.N_JOINTS)
    s, l, k = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3)
    for leg in range(conventions.N_LEGS):
        sk, lk, kk = _leg_terms(robot, leg, q[n * leg:n * leg + n], dq[n * leg:n * leg + n])
        s, l, k = s + sk, l + lk, k + kk
    return ca.Function("leg_momentum", [q, dq], [s, l, k], ["q", "dq"], ["s_B", "l_B", "k_B"])
