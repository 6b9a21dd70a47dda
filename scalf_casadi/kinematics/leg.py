"""Leg kinematics and eq. 20's joint-torque contact forces as CasADi SX functions.

Both functions are built from the numbers of a
:class:`~scalf_casadi.kinematics.robot.RobotDescription` (hip positions, link offsets and joint
axes read from the MJCF by Pinocchio) and written explicitly in CasADi (``pinocchio.casadi`` is not
in the PyPI wheel), so they can be embedded in the controller tick and generated to C: SX only, no
callbacks. They are tested against numeric Pinocchio and MuJoCo.

Leg chain (see :mod:`scalf_casadi.kinematics.robot`)::

    p_foot_B = p_hip_B + R(a_0, q_0) (d_01 + R(a_1, q_1) (d_12 + R(a_2, q_2) d_2f))

with the Rodrigues rotation ``R(a, q) = I + sin q [a]x + (1 - cos q) [a]x^2``.

Contact force (paper eq. 20, ``J^-T(q) tau``). For a leg in quasi-static stance with negligible
leg mass, the leg's rows of the equations of motion read ``0 = tau + J^T F`` where ``tau`` are the
actuator torques on the leg joints and ``F`` is the force the ground applies on the foot (B axes;
the Jacobian rows of the leg joints in B do not depend on the trunk pose). Hence::

    F = -J^-T tau

This sign is checked against MuJoCo's contact forces in ``tests/kinematics/test_contact_force.py``
(a standing robot: F_z > 0 pushes the foot up). Near a singular J (knee straight) the inverse is
replaced by damped least squares::

    F = -(J J^T + lambda^2 I)^-1 J tau

which equals ``-J^-T tau`` for lambda = 0 and is bounded by ``|tau| / (2 lambda)`` at a
singularity. The relative bias along a singular direction of J with singular value sigma is
lambda^2 / (sigma^2 + lambda^2). With the default lambda = 1e-3 m: at the home pose (0.70 m,
sigma_min = 0.238 m) 1.8e-5; with the foot 0.3 m or more below the trunk anywhere in the joint
ranges sigma_min >= 0.067 m (knee at its -0.35 rad limit), 2.2e-4. (J is singular only with the
knee straight, outside the range, or with the foot at the height of the hip axis, outside stance.)
The force is that on the foot-sphere centre; the ground force acts at the contact point 0.03 m
lower, which makes the estimate differ by the moment of the tangential force about the centre:
:func:`contact_point_forces_from_torques` takes the contact point's Jacobian instead (the
controller's eq. 20, since the slopes of docs/terrain.md, where that moment made F_z 1.7 % too
large).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from scalf_casadi import conventions
from scalf_casadi.rotations import skew

if TYPE_CHECKING:
    from scalf_casadi.kinematics.robot import RobotDescription

DEFAULT_DAMPING = 1e-3
"""Damping lambda of the damped-least-squares J^-T, m (see the module docstring)."""


def axis_rotation(axis: np.ndarray, q: ca.SX) -> ca.SX:
    """Rotation matrix about a constant unit ``axis`` (3,) by the symbolic angle ``q``."""
    a = np.asarray(axis, dtype=float)
    K = ca.DM([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    K2 = ca.mtimes(K, K)
    return ca.SX.eye(3) + ca.sin(q) * K + (1 - ca.cos(q)) * K2


def _foot_position(robot: RobotDescription, leg: int, q3: ca.SX) -> ca.SX:
    """Foot-sphere centre in B (3x1 SX) of one leg for its joint angles ``q3`` (3x1 SX)."""
    ax = robot.joint_axes[leg]
    R0 = axis_rotation(ax[0], q3[0])
    R1 = axis_rotation(ax[1], q3[1])
    R2 = axis_rotation(ax[2], q3[2])
    d01 = ca.DM(robot.hip_to_thigh[leg])
    d12 = ca.DM(robot.thigh_to_calf[leg])
    d2f = ca.DM(robot.calf_to_foot[leg])
    p_hip = ca.DM(robot.hip_positions_B[leg])
    return p_hip + ca.mtimes(R0, d01 + ca.mtimes(R1, d12 + ca.mtimes(R2, d2f)))


def _calf_angular_jacobian(robot: RobotDescription, leg: int, q3: ca.SX) -> ca.SX:
    """Angular Jacobian (3x3 SX) of the calf relative to the trunk, B axes: w = Jw dq."""
    ax = robot.joint_axes[leg]
    R0 = axis_rotation(ax[0], q3[0])
    R01 = ca.mtimes(R0, axis_rotation(ax[1], q3[1]))
    return ca.horzcat(ca.DM(ax[0]), ca.mtimes(R0, ca.DM(ax[1])), ca.mtimes(R01, ca.DM(ax[2])))


def _leg_expressions(robot: RobotDescription, q: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Stacked foot positions (12x1), Jacobians (12x3) and calf angular Jacobians (12x3)."""
    n = len(conventions.JOINTS_PER_LEG)
    ps, Js, Jws = [], [], []
    for k in range(conventions.N_LEGS):
        q3 = q[n * k:n * (k + 1)]
        p = _foot_position(robot, k, q3)
        ps.append(p)
        Js.append(ca.jacobian(p, q3))
        Jws.append(_calf_angular_jacobian(robot, k, q3))
    return ca.vertcat(*ps), ca.vertcat(*Js), ca.vertcat(*Jws)


def leg_kinematics_function(robot: RobotDescription) -> ca.Function:
    """CasADi function ``leg_kinematics``: joint angles -> foot positions and leg Jacobians.

    Inputs:
        q (12): joint angles, ``conventions.JOINT_NAMES`` order, rad.

    Outputs:
        p_foot_B (12): foot-sphere centres in B stacked by leg, ``p_foot_B[3*leg + i]`` is
            coordinate i (x, y, z) of leg ``conventions.LEGS[leg]``, m.
        J_foot_B (12x3): the four 3x3 leg Jacobians stacked by leg,
            ``J_foot_B[3*leg + i, j] = d p_foot_B[3*leg + i] / d q[3*leg + j]`` (rows x, y, z in
            B; columns the leg's hip, thigh, calf joint), m/rad. The Jacobian with respect to
            another leg's joints is zero and not stored.
        Jw_calf_B (12x3): the calf's angular Jacobians relative to the trunk, same stacking,
            B axes, 1 (the foot sphere rolls with the calf: leg odometry needs it).

    Args:
        robot: the robot description (numbers from the MJCF).
    """
    q = ca.SX.sym("q", conventions.N_JOINTS)
    p, J, Jw = _leg_expressions(robot, q)
    return ca.Function("leg_kinematics", [q], [p, J, Jw], ["q"],
                       ["p_foot_B", "J_foot_B", "Jw_calf_B"])


def _inv3_spd(A: ca.SX) -> ca.SX:
    """Inverse of a symbolic symmetric positive-definite 3x3 matrix by its adjugate."""
    a, b, c = A[0, 0], A[0, 1], A[0, 2]
    d, e = A[1, 1], A[1, 2]
    f = A[2, 2]
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    c11 = a * f - c * c
    c12 = b * c - a * e
    c22 = a * d - b * b
    det = a * c00 + b * c01 + c * c02
    adj = ca.vertcat(ca.horzcat(c00, c01, c02), ca.horzcat(c01, c11, c12),
                     ca.horzcat(c02, c12, c22))
    return adj / det


def contact_forces_from_torques(robot: RobotDescription,
                                damping: float = DEFAULT_DAMPING) -> ca.Function:
    """CasADi function ``contact_forces``: eq. 20, ground force on each foot from joint torques.

    ``F_leg = -(J J^T + damping^2 I)^-1 J tau_leg`` per leg (= ``-J^-T tau_leg`` away from
    singularities), the force the ground applies on the foot, B axes; see the module docstring
    for the sign, the damping and the neglected leg mass.

    Inputs:
        q (12): joint angles, ``conventions.JOINT_NAMES`` order, rad.
        tau (12): actuator torques on the joints (MuJoCo ``jointactuatorfrc``), same order, N m.

    Outputs:
        F_foot_B (12): ground force on each foot stacked by leg, ``F_foot_B[3*leg + i]``, B axes,
            N (z > 0 when the ground pushes the foot up with the trunk level).

    Args:
        robot: the robot description (numbers from the MJCF).
        damping: damped-least-squares lambda, m (>= 0; 0 gives the plain inverse).
    """
    at_point = contact_point_forces_from_torques(robot, damping)  # checks damping
    q = ca.SX.sym("q", conventions.N_JOINTS)
    tau = ca.SX.sym("tau", conventions.N_JOINTS)
    # The force at the sphere centre: the contact-point form with d = 0 (J_c = J).
    at_centre = at_point(q, tau, ca.DM.zeros(conventions.N_JOINTS))
    return ca.Function("contact_forces", [q, tau], [at_centre], ["q", "tau"], ["F_foot_B"])


def _dls_force(Jk: ca.SX, tau_k: ca.SX, damping: float) -> ca.SX:
    """``-(J J^T + damping^2 I)^-1 J tau`` of one leg (3x1 SX): eq. 20 for the point of ``Jk``."""
    A = ca.mtimes(Jk, Jk.T) + damping ** 2 * ca.SX.eye(3)
    return -ca.mtimes(_inv3_spd(A), ca.mtimes(Jk, tau_k))


def contact_point_forces_from_torques(robot: RobotDescription,
                                      damping: float = DEFAULT_DAMPING) -> ca.Function:
    """CasADi function ``contact_point_forces``: eq. 20 for a force acting at the contact point.

    The ground pushes the foot sphere at its contact point ``p_c = p_foot + d`` (``d`` = minus
    the foot radius along the ground's normal), not at its centre; the sphere is fixed to the
    calf, so the torques read ``tau = -J_c^T F`` with the contact point's Jacobian
    ``J_c = J - [d]x Jw`` (``Jw`` the calf's angular Jacobian). :func:`contact_forces_from_torques`
    (``d = 0``) reads the moment ``d x F`` of a tangential force as a force: on a 15 deg slope the
    stance feet carry ``F sin 15`` along the slope and the 0.03 m radius makes the vertical
    support 1.7 % too large (docs/terrain.md). With ``d = 0`` the two are equal.

    Inputs:
        q (12): joint angles, ``conventions.JOINT_NAMES`` order, rad.
        tau (12): actuator torques on the joints, same order, N m.
        d_B (12): contact point relative to each foot-sphere centre, stacked by leg, B, m.

    Outputs:
        F_contact_B (12): ground force on each foot (at its contact point), stacked by leg,
            B axes, N.

    Args:
        robot: the robot description. damping: damped-least-squares lambda, m (>= 0).
    """
    if not damping >= 0.0:
        raise ValueError(f"damping must be >= 0, got {damping}")
    q = ca.SX.sym("q", conventions.N_JOINTS)
    tau = ca.SX.sym("tau", conventions.N_JOINTS)
    d = ca.SX.sym("d_B", conventions.N_JOINTS)
    _, J, Jw = _leg_expressions(robot, q)
    n = len(conventions.JOINTS_PER_LEG)
    forces = []
    for k in range(conventions.N_LEGS):
        rows = slice(n * k, n * (k + 1))
        Jc = J[rows, :] - ca.mtimes(skew(d[rows]), Jw[rows, :])     # v_c = v_foot + w x d
        forces.append(_dls_force(Jc, tau[rows], damping))
    return ca.Function("contact_point_forces", [q, tau, d], [ca.vertcat(*forces)],
                       ["q", "tau", "d_B"], ["F_contact_B"])
