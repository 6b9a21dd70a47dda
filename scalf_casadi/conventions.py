"""Conventions used everywhere in scalf_casadi (names, orders, frames, units).

Legs
    Order ``FL, FR, RL, RR`` (front-left, front-right, rear-left, rear-right). Every per-leg array
    has the legs in this order; joints of a leg are ``hip`` (ab/adduction, about x), ``thigh`` and
    ``calf`` (flexion/extension, about y), so joint ``3 * leg + j``.
Trot pairs
    The diagonal pairs of the trot: pair A = (FL, RR), pair B = (FR, RL). In the MPC input
    U = [F_f, F_h] (paper eq. 1) the "front" foot of a pair is its front leg (FL or FR) and the
    "hind" foot its rear leg (RR or RL).
Frames (Drake monogram style in names: ``p_WB`` = position of B in W, ``R_WB``, ``v_WB_W``, ...)
    W  world, z up, gravity -z;
    B  trunk (base) frame at the geometric centre of the trunk box, x forward, z up;
    H  heading frame: origin at B, rotated from W by the trunk yaw only;
    F  foot (centre of the foot sphere).
Quaternions are ``[w, x, y, z]``. Euler angles are roll-pitch-yaw ``[phi, theta, psi]`` with
``R = Rz(psi) Ry(theta) Rx(phi)``. Units are SI (m, s, kg, N, N m, rad).
"""

from __future__ import annotations

LEGS: tuple[str, ...] = ("FL", "FR", "RL", "RR")
JOINTS_PER_LEG: tuple[str, ...] = ("hip", "thigh", "calf")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}_joint" for leg in LEGS for j in JOINTS_PER_LEG)
ACTUATOR_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in JOINTS_PER_LEG)
FOOT_NAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEGS)
N_LEGS = len(LEGS)
N_JOINTS = len(JOINT_NAMES)

# Diagonal trot pairs as (front leg index, hind leg index); pair A first.
TROT_PAIRS: tuple[tuple[int, int], tuple[int, int]] = ((0, 3), (1, 2))

GRAVITY = 9.81
"""Standard gravity used by the controller, m/s^2 (the plant uses MuJoCo's own value)."""
