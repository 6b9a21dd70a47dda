"""Contact-aware stance (beyond the paper; for push recovery and the realistic start edge).

The trot schedule (control/gait.py) is a pure clock: at the scheduled touchdown the new pair
gets the MPC's forces (eq. 5-9) and the leg odometry's weight whether or not its feet touched.
With an actuator lag, or after a strike that moved the trunk sideways, a foot can still be in
the air then: its MPC force accelerates a free leg, and its odometry (which assumes a standing
foot) reads the swing motion as trunk velocity.

Here a scheduled stance leg counts as *in contact* only once it is sensed on the ground, from the
sensors only (leg kinematics and the estimated attitude and height):

    clearance_i = (R_WB p_BF_i)_z + h - r_foot            (foot sphere above the ground, m)
    contact_i   = contact_i(k-1) or clearance_i < c_0 or t_stance >= t_out

with ``h`` the trunk-centre height above the stance feet of the previous tick (flat ground),
``c_0`` the contact clearance and ``t_out`` the time-out after the scheduled touchdown (a foot
the kinematics never see down then gets its force anyway: the clock's behaviour). The flag
latches until the leg's next swing; while standing on four feet every leg is in contact.

Until its contact, a scheduled stance leg stays under swing control and keeps reaching down
(the swing trajectory of eq. 11 continued past the end of the swing, see
:func:`late_swing_time`), gets no MPC force (the forces are held, and apply from the contact on)
and no weight in the leg odometry.

A force test (J^-T tau of eq. 20) cannot tell the contact here: the torque sensors measure the
actuator output, so a free leg reads its own command back.
"""

from __future__ import annotations

import casadi as ca

from scalf_casadi.conventions import N_LEGS


def foot_clearance(p_BF, R_WB, height, foot_radius, normal=None) -> ca.SX:
    """Clearance (4,) of each foot sphere above the estimated ground plane, m.

    Args:
        p_BF: (4, 3) foot-centre positions relative to the trunk centre, B axes, m.
        R_WB: (3, 3) estimated trunk orientation.
        height: trunk-centre height above the ground (the stance feet), m.
        foot_radius: m.
        normal: (3,) unit normal of the estimated ground, W (terrain; None: flat, world z);
            the clearance and ``height`` are then taken along it.
    """
    def up(v):
        return v[2] if normal is None else ca.dot(normal, v)

    return ca.vertcat(*[up(R_WB @ p_BF[i, :].T) + height - foot_radius for i in range(N_LEGS)])


def foot_resting(p_BF, J_stack, dq, R_WB, gyro, v_W, clearance, speed_max, reach) -> ca.SX:
    """Feet (4,) at rest in W near the estimated ground (uneven terrain): speed below ``speed_max``
    (m/s) and clearance below ``reach`` (m).

    On uneven ground (a ramp's kink) a foot can stand on ground higher than the plane the
    controller estimates: its clearance stays above the contact clearance and only the time-out
    would give it its force. A late foot that reaches down at the end-of-swing speed (about
    h_step 2 pi / T, 0.94 m/s) and stops is on the ground.

    Args:
        p_BF: (4, 3) foot centres relative to the trunk centre, B, m. J_stack: (12, 3) foot
        Jacobians stacked by leg, B. dq: (12,) rad/s. R_WB: (3, 3). gyro: (3,) rad/s, B.
        v_W: (3,) trunk velocity estimate (last tick), W, m/s. clearance: (4,) m.
    """
    out = []
    for i in range(N_LEGS):
        p_i = p_BF[i, :].T
        v_i = v_W + R_WB @ (ca.cross(gyro, p_i) + J_stack[3 * i:3 * i + 3, :] @ dq[3 * i:3 * i + 3])
        out.append(ca.logic_and(ca.norm_2(v_i) < speed_max, clearance[i] < reach))
    return ca.vertcat(*out)


def contact_update(contact_prev, stance, stance_prev, trotting, t_in_stance, clearance,
                   enabled, clearance_max, timeout, resting=None) -> ca.SX:
    """Latched contact flags (4,) of the scheduled stance legs (1 in contact, 0 otherwise).

    Args:
        contact_prev: (4,) flags of the last tick. stance, stance_prev: (4,) scheduled stance
            now and at the last tick. trotting: 1 while trotting (0: four feet, all in contact).
        t_in_stance: time since the scheduled touchdown of the standing pair, s.
        clearance: (4,) foot clearance (:func:`foot_clearance`), m.
        enabled: 1 contact-aware; 0 the clock (contact = scheduled stance).
        clearance_max: contact clearance c_0, m. timeout: t_out, s.
        resting: (4,) 1 for feet at rest near the ground (:func:`foot_resting`; None: not
            used), which count as in contact too.
    """
    out = ca.SX.zeros(N_LEGS)
    for i in range(N_LEGS):
        touchdown = ca.logic_and(stance[i] > 0.5, stance_prev[i] < 0.5)
        held = ca.if_else(touchdown, 0, contact_prev[i])
        sensed = ca.logic_or(clearance[i] < clearance_max, t_in_stance >= timeout)
        if resting is not None:
            sensed = ca.logic_or(sensed, resting[i])
        aware = stance[i] * ca.logic_or(held > 0.5, sensed)
        out[i] = ca.if_else(ca.logic_and(enabled > 0.5, trotting), aware, stance[i])
    return out


def late_swing_time(t_switch, period) -> ca.SX:
    """Swing time of eq. 11 for a scheduled stance leg not yet in contact, s: the swing goes on
    past its end, T/2 + (time since the scheduled touchdown) = T - t_switch, so that
    ``z = -H + r + h_step sin(2 pi t / T)`` keeps going down (at the end-of-swing speed), to
    h_step below the ground at 3 T / 4 (held there)."""
    return ca.fmin(period - t_switch, 0.75 * period)
