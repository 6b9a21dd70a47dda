"""Swing legs: landing point (eq. 10), foot trajectory (eq. 11), virtual-model control.

All positions are in the heading frame H relative to the trunk centre.

eq. 10   [x, y]_land = hip + T/4 v_d + K_v (v - v_d) + c_xy       (per leg, velocities of the hip)
eq. 11   x_sw(k+1) = x_sw(k) + (x_land - x_sw(k)) / (T/2 - t) * dt   (same for y)
         z_sw(t) = -H + r_foot + h_step sin(2 pi t / T)
VMC      F_H = K_p (p_ref - p) + K_d (v_ref - v)     (a Cartesian spring-damper on the foot)

Going beyond the paper (push recovery; off with ``k_cp = 0``), eq. 10 gets a
capture-point term on the part of the velocity error beyond a dead zone e_0:

eq. 10+  [x, y]_land += k_cp sqrt(H_b / g) dz(v - v_d, e_0),   dz(e, e_0) = sign(e) max(|e| - e_0, 0)

(the instantaneous capture point of a linear inverted pendulum of height H_b is
v sqrt(H_b / g)). Inside the dead zone, eq. 10 is the paper's: the ordinary trot, the CoM drift
that eq. 17 reads from the lateral velocity error, and the no-adaptation baseline see no change;
a push (a velocity error of ~1 m/s) moves the foothold further out.

Also going beyond the paper, the hip velocities in eq. 10 include the yaw rate (so the feet land
right while turning) and the swing height is taken above the *estimated* ground under the trunk
rather than the nominal height (a trunk that sits low would otherwise drive its feet into the
ground early).
"""

from __future__ import annotations

import casadi as ca

from scalf_casadi.conventions import GRAVITY


def landing_point(hip_H, v_H, v_d_H, yaw_rate, yaw_rate_d, period, k_v, c_xy,
                  k_cp=0.0, cp_dead_zone=0.0, height=0.7) -> ca.SX:
    """Landing point (2,) in H relative to the trunk centre, eq. 10 (+ the capture-point term).

    Args:
        hip_H: (3,) hip position relative to the trunk centre, H, m.
        v_H, v_d_H: (3,) measured and desired trunk velocity, H, m/s.
        yaw_rate, yaw_rate_d: measured and desired yaw rate, rad/s.
        period: gait period T, s. k_v: (2,) gains, s. c_xy: (2,) CoM offset estimate, m.
        k_cp: (2,) capture-point gains (x, y), 1 (0: the paper's eq. 10).
        cp_dead_zone: (2,) dead zone e_0 of the velocity error (x, y), m/s.
        height: H_b of the capture point, m.
    """
    ez = ca.vertcat(0, 0, 1)
    v_hip = v_H + ca.cross(yaw_rate * ez, hip_H)
    v_hip_d = v_d_H + ca.cross(yaw_rate_d * ez, hip_H)
    err = v_hip[0:2] - v_hip_d[0:2]
    eq10 = hip_H[0:2] + period / 4 * v_hip_d[0:2] + k_v * err + c_xy
    beyond = ca.sign(err) * ca.fmax(ca.fabs(err) - cp_dead_zone, 0)
    return eq10 + k_cp * ca.sqrt(height / GRAVITY) * beyond


def velocity_integral(v_int, err, on, dt, k_i, limit, error_max) -> ca.SX:
    """Next landing-point offset (2,) from the integrated velocity error, H, m (beyond the paper).

    Eq. 10 is proportional in the velocity error, so a trot that needs a constant foothold offset
    (actuator lag, a CoM estimate a centimetre off: 1 cm of foothold is ~0.04 m/s at k_y =
    0.25 s) keeps a steady velocity error. The paper's eq. 17 hides it by turning that error into
    a CoM offset; an estimator that finds the true CoM (the wrench estimator) does not. This
    integral takes the part of the foothold offset the CoM does not explain.

    Args:
        v_int: (2,) the offset so far, m. err: (2,) v - v_d in H, m/s. on: 1 while trotting
        (0 holds the offset). dt: tick, s. k_i: (2,) gains, 1 (0: off, the paper's eq. 10).
        limit: (2,) bound of the offset, m. error_max: clip of the error, m/s (a push's
        velocity error does not wind the integral up; the capture-point term handles pushes).
    """
    step = k_i * ca.fmin(ca.fmax(err, -error_max), error_max) * dt * on
    return ca.fmin(ca.fmax(v_int + step, -limit), limit)


MIN_REMAINING_S = 0.05
"""Floor of the remaining swing time in eq. 11, s: near touchdown the recursion's gain
1 / (T/2 - t) goes to infinity, and a landing point that still moves (it follows the measured
velocity, eq. 10) would make the reference jump; below 50 ms it converges exponentially."""
MAX_FOOT_SPEED = 4.0
"""Bound of the reference's horizontal speed (damping feed-forward), m/s."""


def swing_reference(xy_prev, xy_land, t_swing, period, dt, height, foot_radius, step_height):
    """Next swing-foot reference, eq. 11.

    Args:
        xy_prev: (2,) previous reference, H relative to the trunk centre, m.
        xy_land: (2,) landing point (eq. 10), m.
        t_swing: time since lift-off, s. period: T, s. dt: controller tick, s.
        height: trunk height above the ground, m. foot_radius, step_height: m.

    Returns:
        (p_ref (3,), v_ref (3,)) in H relative to the trunk centre, m and m/s.
    """
    remaining = ca.fmax(period / 2 - t_swing, MIN_REMAINING_S)
    xy_vel = (xy_land - xy_prev) / remaining
    xy = xy_prev + xy_vel * dt
    xy_vel = ca.fmin(ca.fmax(xy_vel, -MAX_FOOT_SPEED), MAX_FOOT_SPEED)
    w = 2 * ca.pi / period
    z = -height + foot_radius + step_height * ca.sin(w * t_swing)
    z_vel = step_height * w * ca.cos(w * t_swing)
    return ca.vertcat(xy, z), ca.vertcat(xy_vel, z_vel)


def virtual_model_force(p_ref, v_ref, p, v, kp, kd) -> ca.SX:
    """Cartesian spring-damper force (3,) on the foot, same axes as the inputs, N."""
    return kp * (p_ref - p) + kd * (v_ref - v)
