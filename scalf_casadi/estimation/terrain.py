"""Terrain estimation from the stance feet: the ground plane, alpha and beta of eq. 1.

Sensors only: the contact point of every stance foot, from leg kinematics and the estimated trunk
pose, is kept per leg in a world-fixed odometry frame; a plane is fitted through the four latest
contact points and low-passed. Per tick (all CasADi, part of ``controller_sense``, hence of the
generated C and the FMU)::

    p_odo(k)  = p_odo(k-1) + dt v_W                     (trunk position by the velocity estimate)
    c_i       = p_odo + R_WB p_BF_i - r n(k-1)           (contact point of foot i, W)
    f_i(k)    = c_i if w_i > 1/2 else f_i(k-1)           (w_i: odometry trust x contact)
    z = z0 + g_x x + g_y y  least squares through f_1..f_4 (relative to their mean)
    n_fit     = [-g_x, -g_y, 1] / |.|
    n(k)      = normalise(n(k-1) + min(dt / tau, 1) (n_fit - n(k-1)))

At power-on (all four feet standing) the plane is taken as fitted, without the low-pass. While
trotting the four points are the standing pair's current ones and the swinging pair's last
footholds (at most half a gait cycle old; the odometry drift over that time is what enters).

The terrain frame T (no yaw, z axis n) is R_WT = Ry(beta) Rx(alpha) with

    alpha = atan2(-n_y, sqrt(n_x^2 + n_z^2)),   beta = atan2(n_x, n_z),

the absolute roll and pitch of the topography that enter G(alpha, beta) of eq. 1
(``model.trunk.gravity_vector``). Gravity in T is exactly -g R_WT^T e_z = [g sin b,
-g sin a cos b, -g cos a cos b]; eq. 1's G has g cos a sin b as its first entry, the same where
either angle is zero (a slope along or across the heading) and 0.03 m/s^2 apart on a 15 deg slope
at 45 deg; the controller uses eq. 1's G as the paper writes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from scalf_casadi.conventions import N_LEGS
from scalf_casadi.model.trunk import rot_x, rot_y

FIT_REGULARISATION = 1e-6
"""Added to the diagonal of the plane fit's 2x2 normal equations, m^2 (four feet of Scalf-III
span 1.44 and 0.28 m^2)."""


def terrain_angles(n) -> tuple:
    """(alpha, beta) of eq. 1, rad, of the unit ground normal ``n`` (3,), W."""
    return ca.atan2(-n[1], ca.sqrt(n[0] ** 2 + n[2] ** 2)), ca.atan2(n[0], n[2])


def terrain_rotation(n):
    """R_WT (3, 3) = Ry(beta) Rx(alpha) of the unit ground normal ``n`` (3,), W."""
    alpha, beta = terrain_angles(n)
    return ca.mtimes(rot_y(beta), rot_x(alpha))


def fit_plane_normal(points, eps: float = FIT_REGULARISATION):
    """Unit normal (3,) (n_z > 0) of the least-squares plane z = z0 + g . [x, y] through
    ``points`` (N, 3), W, m."""
    n = points.shape[0]
    mean = ca.sum1(points) / n
    d = points - ca.repmat(mean, n, 1)
    sxx, syy, sxy = ca.sumsqr(d[:, 0]) + eps, ca.sumsqr(d[:, 1]) + eps, ca.dot(d[:, 0], d[:, 1])
    sxz, syz = ca.dot(d[:, 0], d[:, 2]), ca.dot(d[:, 1], d[:, 2])
    det = sxx * syy - sxy * sxy
    gx = (syy * sxz - sxy * syz) / det
    gy = (sxx * syz - sxy * sxz) / det
    v = ca.vertcat(-gx, -gy, 1)
    return v / ca.norm_2(v)


@dataclass(frozen=True)
class TerrainEstimate:
    """One step of the terrain estimator (CasADi expressions).

    Attributes:
        n: (3,) unit ground normal, W. feet: (12,) latest contact point of each leg, W
        (odometry origin), legs FL FR RL RR. p: (3,) trunk position by the integrated velocity,
        W, m. ready: 1 once the plane was initialised.
    """

    n: ca.SX
    feet: ca.SX
    p: ca.SX
    ready: ca.SX


def terrain_step(n_prev, feet_prev, p_prev, ready, v_W, R_WB, p_BF, weight, dt, foot_radius,
                 time_constant, enabled) -> TerrainEstimate:
    """One tick of the estimator (see the module doc).

    Args:
        n_prev: (3,) last normal, W. feet_prev: (12,) last contact points, W, m.
        p_prev: (3,) last odometry position, W, m. ready: 1 once initialised.
        v_W: (3,) trunk velocity estimate, W, m/s. R_WB: (3, 3) trunk orientation estimate.
        p_BF: (4, 3) foot-centre positions relative to the trunk centre, B, m.
        weight: (4,) weight of each foot in [0, 1] (odometry trust times contact; > 1/2: a
            standing foot whose contact point is taken).
        dt: tick, s. foot_radius: m. time_constant: low-pass tau, s.
        enabled: 1 estimate; 0 the normal stays [0, 0, 1] (flat).
    """
    p = p_prev + dt * v_W
    first = ready < 0.5
    feet = []
    for i in range(N_LEGS):
        c = p + R_WB @ p_BF[i, :].T - foot_radius * n_prev
        take = ca.logic_or(weight[i] > 0.5, first)
        feet.append(ca.if_else(take, c, feet_prev[3 * i:3 * i + 3]))
    points = ca.horzcat(*feet).T
    n_fit = fit_plane_normal(points)
    gain = ca.fmin(dt / time_constant, 1)
    n_lp = n_prev + gain * (n_fit - n_prev)
    n_new = ca.if_else(first, n_fit, n_lp / ca.norm_2(n_lp))
    flat = ca.DM([0.0, 0.0, 1.0])
    on = enabled > 0.5
    return TerrainEstimate(n=ca.if_else(on, n_new, flat), feet=ca.vertcat(*feet), p=p,
                           ready=ca.DM(1.0) + 0 * ready)
