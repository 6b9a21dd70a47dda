"""Static force distribution: the ground forces that produce a desired trunk wrench.

Used while standing on four feet before the trot and as the fallback of a failed QP. Minimum-norm
solution of  sum_i F_i = F_d,  sum_i (r_i - r_com) x F_i = M_d  over the standing feet:
``F = A^T (A A^T + eps I)^-1 w`` (eps regularises the rank-5 two-foot case).
"""

from __future__ import annotations

import casadi as ca

from scalf_casadi.conventions import GRAVITY, N_LEGS
from scalf_casadi.rotations import skew


def distribute_wrench(r_W, stance, wrench, eps: float = 1e-6) -> ca.SX:
    """Minimum-norm foot forces for a wrench.

    Args:
        r_W: (4, 3) foot positions relative to the CoM, W axes, m.
        stance: (4,) 1 for feet that may carry force.
        wrench: (6,) [F_d (N), M_d (N m)] about the CoM, W axes.

    Returns:
        (12,) forces on the feet, W axes, N, legs in order (zero for feet not standing).
    """
    cols = []
    for i in range(N_LEGS):
        block = ca.vertcat(ca.SX.eye(3), skew(r_W[i, :].T)) * stance[i]
        cols.append(block)
    A = ca.horzcat(*cols)
    scale = ca.diag(ca.vertcat(1, 1, 1, 1, 1, 1))
    AAt = A @ A.T + eps * scale
    return A.T @ ca.solve(AAt, wrench)


def stand_wrench(rpy, w_W, p_W, v_W, height, mass, kp, kd, kp_rot, kd_rot) -> ca.SX:
    """PD wrench (6,) holding the trunk level at ``height`` with zero velocity, W axes.

    Args:
        rpy: (3,) rad. w_W: (3,) rad/s. p_W: (3,) m (z = height above the feet).
        v_W: (3,) m/s. height: reference height, m. mass: supported mass, kg.
        kp, kd: (3,) N/m, N s/m (x, y act on velocity only). kp_rot, kd_rot: (3,) N m/rad, N m s/rad.
    """
    force = ca.vertcat(-kd[0] * v_W[0], -kd[1] * v_W[1],
                       mass * GRAVITY + kp[2] * (height - p_W[2]) - kd[2] * v_W[2])
    moment = ca.vertcat(-kp_rot[0] * rpy[0] - kd_rot[0] * w_W[0],
                        -kp_rot[1] * rpy[1] - kd_rot[1] * w_W[1],
                        -kd_rot[2] * w_W[2])
    return ca.vertcat(force, moment)
