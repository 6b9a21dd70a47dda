"""Rotation helpers written for CasADi symbols (SX/MX) and usable with numbers.

Conventions: quaternion [w, x, y, z]; R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import casadi as ca


def quat_to_rot(quat) -> ca.SX:
    """Rotation matrix (3, 3) of a quaternion [w, x, y, z] (normalised here)."""
    n = ca.sqrt(ca.sumsqr(quat))
    n = ca.if_else(n > 1e-9, n, 1.0)
    w, x, y, z = quat[0] / n, quat[1] / n, quat[2] / n, quat[3] / n
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def rot_to_rpy(R) -> ca.SX:
    """Roll, pitch, yaw (3,) of a rotation matrix, R = Rz Ry Rx."""
    roll = ca.atan2(R[2, 1], R[2, 2])
    pitch = ca.atan2(-R[2, 0], ca.sqrt(R[2, 1] ** 2 + R[2, 2] ** 2))
    yaw = ca.atan2(R[1, 0], R[0, 0])
    return ca.vertcat(roll, pitch, yaw)


def rot_z(psi) -> ca.SX:
    """Rotation (3, 3) about z by ``psi`` rad."""
    c, s = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def skew(v) -> ca.SX:
    """Skew-symmetric matrix [v]x (3, 3), so that skew(a) @ b = a x b."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))
