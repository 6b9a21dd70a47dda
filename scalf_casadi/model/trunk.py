"""Trunk rigid-body model of the standing phase (paper Sec. III-A, eq. 1-4), in CasADi.

The state is X = [Theta, P, omega, Pdot, G] (``TRUNK_STATE``, 15 scalars) and the input
U = [F_f, F_h] (``TRUNK_INPUT``, 6 scalars): the ground forces on the front and the hind foot of
the diagonal stance pair, world axes, N. Eq. 1 with the paper's simplifications::

    dTheta/dt = Rz(psi)^T omega                          (paper: dTheta/dt = omega, i.e. psi = 0)
    domega/dt = I_W^-1 sum_i (r_i - r_com_W) x F_i       (omega x I omega neglected, as the paper)
    dP/dt     = Pdot
    dPdot/dt  = sum_i F_i / (m_r + m_pyl) + G            G = G(alpha, beta) of eq. 1
    dG/dt     = 0

with I_W = Rz(psi) I_B Rz(psi)^T and r_com_W = Rz(psi) r_com_B. The yaw psi is not taken from the
state but is an input (the reference yaw), as in MIT Cheetah's convex MPC, so the model is linear:
Xdot = A_c(psi) X + B_c(psi, r_f, r_h, r_com, m, I) U. ``trunk_discrete`` gives the exact
zero-order-hold discretisation X(k+1) = A(k) X(k) + B(k) U(k) of eq. 2-4 (the paper's A, B of
eq. 3-4 are its first-order terms; the exact ones add A^2 dt^2 / 2 and the dt^2, dt^3 terms of B).

Everything here is CasADi-generic (SX, MX or DM arguments).
"""

from __future__ import annotations

import casadi as ca

from scalf_casadi.conventions import GRAVITY
from scalf_casadi.model.state import TRUNK_INPUT, TRUNK_STATE

#: Names of the parameter inputs shared by the model functions (after ``x`` and ``u`` for
#: ``trunk_continuous``).
PARAM_NAMES: tuple[str, ...] = ("r_f", "r_h", "r_com_B", "mass", "inertia_B", "yaw")

NX = TRUNK_STATE.size
NU = TRUNK_INPUT.size


def _mat3(rows) -> object:
    """3x3 matrix from nested entries; literal ``0`` entries stay structural zeros.

    The matrix type follows the entries (MX > SX > DM), so the helpers below are CasADi-generic
    and their sparsity comes from the structure, never from a numeric value.
    """
    entries = [e for row in rows for e in row]
    if any(isinstance(e, ca.MX) for e in entries):
        out = ca.MX(3, 3)
    elif any(isinstance(e, ca.SX) for e in entries):
        out = ca.SX(3, 3)
    else:
        out = ca.DM(3, 3)
    for i, row in enumerate(rows):
        for j, e in enumerate(row):
            if not (isinstance(e, (int, float)) and e == 0):
                out[i, j] = e
    return out


def rot_z(psi):
    """Rotation about z by ``psi``.

    Args:
        psi: yaw angle, rad (scalar CasADi expression or float).

    Returns:
        3x3 rotation matrix R_z(psi) (maps vectors of the rotated frame to the fixed frame).
    """
    c, s = ca.cos(psi), ca.sin(psi)
    return _mat3([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_y(theta):
    """Rotation about y by ``theta`` (rad); 3x3."""
    c, s = ca.cos(theta), ca.sin(theta)
    return _mat3([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_x(phi):
    """Rotation about x by ``phi`` (rad); 3x3."""
    c, s = ca.cos(phi), ca.sin(phi)
    return _mat3([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rpy_to_rot(rpy):
    """Rotation matrix of roll-pitch-yaw angles (``conventions``: R = Rz(psi) Ry(theta) Rx(phi)).

    Args:
        rpy: 3-vector [phi, theta, psi], rad.

    Returns:
        3x3 rotation matrix R_WB (B axes to W axes).
    """
    return ca.mtimes([rot_z(rpy[2]), rot_y(rpy[1]), rot_x(rpy[0])])


def skew(v):
    """Skew-symmetric (cross-product) matrix: ``skew(a) @ b == a x b``.

    Args:
        v: 3-vector.

    Returns:
        3x3 matrix [v]_x.
    """
    return _mat3([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def gravity_vector(alpha, beta, g: float = GRAVITY):
    """Gravity term G of eq. 1 for a terrain of absolute roll ``alpha`` and pitch ``beta``.

    Args:
        alpha: terrain roll, rad.
        beta: terrain pitch, rad.
        g: gravitational acceleration, m/s^2.

    Returns:
        3-vector G = [g cos(a) sin(b), -g sin(a) cos(b), -g cos(a) cos(b)], m/s^2, W axes.
    """
    return ca.vertcat(g * ca.cos(alpha) * ca.sin(beta),
                      -g * ca.sin(alpha) * ca.cos(beta),
                      -g * ca.cos(alpha) * ca.cos(beta))


def trunk_matrices_expr(r_f, r_h, r_com_B, mass, inertia_B, yaw):
    """Continuous-time matrices A_c (15x15) and B_c (15x6) of Xdot = A_c X + B_c U.

    Args:
        r_f: 3-vector, front stance foot minus trunk centre, m, W axes.
        r_h: 3-vector, hind stance foot minus trunk centre, m, W axes.
        r_com_B: 3-vector, CoM offset from the trunk centre, m, B axes.
        mass: trunk plus payload mass m_r + m_pyl, kg.
        inertia_B: 3-vector, principal (diagonal) inertia of the trunk, kg m^2, B axes.
        yaw: linearisation yaw psi, rad.

    Returns:
        (A_c, B_c) with the block structure of ``TRUNK_STATE`` / ``TRUNK_INPUT``.
    """
    st = TRUNK_STATE
    Rz = rot_z(yaw)
    eye3 = ca.DM.eye(3)
    args = (r_f, r_h, r_com_B, mass, inertia_B, yaw)
    A, B = _zeros(NX, NX, *args), _zeros(NX, NU, *args)
    A[st.slice("theta"), st.slice("omega")] = Rz.T
    A[st.slice("p"), st.slice("v")] = eye3
    A[st.slice("v"), st.slice("g")] = eye3
    # I_W^-1 = Rz I_B^-1 Rz^T (I_B diagonal, Rz orthonormal); r_com in W axes.
    inv_I_W = ca.mtimes([Rz, ca.diag(1.0 / inertia_B), Rz.T])
    r_com_W = ca.mtimes(Rz, r_com_B)
    B[st.slice("omega"), TRUNK_INPUT.slice("f_front")] = ca.mtimes(inv_I_W, skew(r_f - r_com_W))
    B[st.slice("omega"), TRUNK_INPUT.slice("f_hind")] = ca.mtimes(inv_I_W, skew(r_h - r_com_W))
    B[st.slice("v"), TRUNK_INPUT.slice("f_front")] = eye3 / mass
    B[st.slice("v"), TRUNK_INPUT.slice("f_hind")] = eye3 / mass
    return A, B


def discretise_expr(A, B, dt: float):
    """Exact zero-order-hold discretisation of Xdot = A X + B U when A^3 = 0.

    For this model A^3 = 0: the only non-zero blocks of A are theta<-omega (Rz^T), p<-v (I) and
    v<-G (I); A^2 keeps only p<-G (I) (the omega and G rows of A are zero, so every product that
    ends in them vanishes), and A^3 = A^2 A has the p<-G block times the G row of A, which is zero.
    Hence expm(A dt) = I + A dt + A^2 dt^2/2 and int_0^dt expm(A s) ds = I dt + A dt^2/2 +
    A^2 dt^3/6, exactly (``tests/model/test_trunk.py`` checks both against scipy's expm).

    Args:
        A: 15x15 continuous system matrix (A^3 = 0).
        B: 15x6 continuous input matrix.
        dt: sampling time, s.

    Returns:
        (Ad, Bd): 15x15 and 15x6 with X(k+1) = Ad X(k) + Bd U(k) for U constant over the step.
    """
    eye = ca.DM.eye(A.shape[0])
    A2 = ca.mtimes(A, A)
    Ad = eye + A * dt + A2 * (dt ** 2 / 2.0)
    Bd = ca.mtimes(eye * dt + A * (dt ** 2 / 2.0) + A2 * (dt ** 3 / 6.0), B)
    return Ad, Bd


def _zeros(n: int, m: int, *args):
    """Structurally empty n x m matrix of the CasADi type of ``args`` (MX > SX > DM)."""
    if any(isinstance(a, ca.MX) for a in args):
        return ca.MX(n, m)
    if any(isinstance(a, ca.SX) for a in args):
        return ca.SX(n, m)
    return ca.DM(n, m)


def _param_symbols():
    return [ca.SX.sym("r_f", 3), ca.SX.sym("r_h", 3), ca.SX.sym("r_com_B", 3),
            ca.SX.sym("mass"), ca.SX.sym("inertia_B", 3), ca.SX.sym("yaw")]


def trunk_continuous() -> ca.Function:
    """Continuous trunk dynamics of eq. 1 as a CasADi Function ``trunk_continuous``.

    Inputs:
        x: [15] trunk state X, layout ``TRUNK_STATE`` (rad, m, rad/s, m/s, m/s^2; W axes).
        u: [6] [F_f, F_h], N, W axes.
        r_f, r_h: [3] front / hind stance foot minus trunk centre, m, W axes.
        r_com_B: [3] CoM offset from the trunk centre, m, B axes.
        mass: [1] m_r + m_pyl, kg.
        inertia_B: [3] principal inertia of the trunk, kg m^2, B axes.
        yaw: [1] yaw psi used for Rz (the reference yaw), rad.

    Outputs:
        xdot: [15] dX/dt, layout ``TRUNK_STATE``.
    """
    x, u = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    params = _param_symbols()
    A, B = trunk_matrices_expr(*params)
    xdot = ca.mtimes(A, x) + ca.mtimes(B, u)
    return ca.Function("trunk_continuous", [x, u, *params], [xdot],
                       ["x", "u", *PARAM_NAMES], ["xdot"])


def trunk_matrices() -> ca.Function:
    """A_c, B_c of ``trunk_continuous`` as a CasADi Function ``trunk_matrices``.

    Inputs: ``r_f, r_h, r_com_B, mass, inertia_B, yaw`` as in :func:`trunk_continuous`.

    Outputs:
        A_c: [15x15] (1/s blocks), B_c: [15x6] (1/(kg m) and 1/kg blocks), so that
        xdot = A_c x + B_c u.
    """
    params = _param_symbols()
    A, B = trunk_matrices_expr(*params)
    return ca.Function("trunk_matrices", params, [A, B], list(PARAM_NAMES), ["A_c", "B_c"])


def trunk_discrete(dt: float) -> ca.Function:
    """Exact ZOH discretisation (eq. 2-4) as a CasADi Function ``trunk_discrete``.

    Args:
        dt: sampling time, s (a structural constant of the function).

    Inputs: ``r_f, r_h, r_com_B, mass, inertia_B, yaw`` as in :func:`trunk_continuous` (the
    discrete matrices do not depend on x and u).

    Outputs:
        Ad: [15x15], Bd: [15x6] with X(k+1) = Ad X(k) + Bd U(k), U held over [k dt, (k+1) dt).
    """
    if not dt > 0.0:
        raise ValueError(f"trunk_discrete: dt must be > 0, got {dt!r}")
    params = _param_symbols()
    Ad, Bd = discretise_expr(*trunk_matrices_expr(*params), float(dt))
    return ca.Function("trunk_discrete", params, [Ad, Bd], list(PARAM_NAMES), ["Ad", "Bd"])
