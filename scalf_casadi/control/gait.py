"""Trot schedule (duty factor 0.5): which diagonal pair stands, and the phase timings.

Before ``stand_time`` all four feet stand; then pair A (FL, RR) and pair B (FR, RL) alternate,
each standing T/2 with T = 1 / frequency (the paper trots at 1.5 Hz, duty 0.5, Sec. V).
Written as CasADi expressions so the schedule is part of the controller graph (and of its C).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from scalf_casadi.conventions import N_LEGS, TROT_PAIRS

STAND = -1
"""Pair index while all four feet stand."""


@dataclass(frozen=True)
class GaitPhase:
    """Schedule at one instant (CasADi expressions).

    Attributes:
        trotting: 1 while trotting, 0 while standing on four feet.
        pair: index of the standing pair (0 = A, 1 = B) or STAND.
        t_switch: time until the standing pair lifts off, s (T/2 while standing).
        t_swing: time elapsed in the current swing of the other pair, s.
        stance: (4,) 1 for legs on the ground by schedule.
    """

    trotting: ca.SX
    pair: ca.SX
    t_switch: ca.SX
    t_swing: ca.SX
    stance: ca.SX


def trot_phase(t: ca.SX, period: ca.SX, stand_time: ca.SX, shift=0) -> GaitPhase:
    """Trot schedule at controller time ``t`` (s) for gait period ``period`` (s); the clock of
    the trot runs ``shift`` (s) ahead (:func:`strike_shift`)."""
    half = period / 2
    tg = t - stand_time
    trotting = tg >= 0
    tg_pos = ca.fmax(tg, 0) + shift
    in_cycle = ca.fmod(tg_pos, period)
    pair_b = in_cycle >= half
    t_in_half = in_cycle - pair_b * half
    pair = ca.if_else(trotting, pair_b, STAND)
    stance_a = ca.SX.zeros(4)
    stance_b = ca.SX.zeros(4)
    for leg in TROT_PAIRS[0]:
        stance_a[leg] = 1
    for leg in TROT_PAIRS[1]:
        stance_b[leg] = 1
    stance = ca.if_else(trotting, ca.if_else(pair_b, stance_b, stance_a), ca.SX.ones(4))
    return GaitPhase(trotting=trotting, pair=pair,
                     t_switch=ca.if_else(trotting, half - t_in_half, half),
                     t_swing=ca.if_else(trotting, t_in_half, 0), stance=stance)


def trot_phase_function() -> ca.Function:
    """The schedule as a named Function (t, period, stand_time) -> (trotting, pair, t_switch,
    t_swing, stance[4]), for tests."""
    t, period, stand = ca.SX.sym("t"), ca.SX.sym("period"), ca.SX.sym("stand_time")
    g = trot_phase(t, period, stand)
    return ca.Function("trot_phase", [t, period, stand],
                       [g.trotting, g.pair, g.t_switch, g.t_swing, g.stance],
                       ["t", "period", "stand_time"],
                       ["trotting", "pair", "t_switch", "t_swing", "stance"])


def strike_shift(shift_prev, trotting, t_switch, t_swing, v_err_y, threshold, swing_min,
                 remaining) -> ca.SX:
    """Phase shift of the trot clock after a lateral strike (beyond the paper; push recovery), s.

    The schedule runs on ``t + shift``. When the lateral velocity error |v_y - v_d,y| (H, m/s)
    passes ``threshold`` while the swing pair has swung at least ``swing_min`` (s) and more than
    ``remaining`` (s) of the stance is left, the clock jumps ahead so that only ``remaining`` is
    left: the swing legs land ``t_switch - remaining`` sooner, at the landing points of eq. 10
    (with the capture-point term), instead of waiting out the half-cycle. Off with
    ``threshold`` above any reachable error.

    Args:
        shift_prev: shift of the last tick, s. trotting: 1 while trotting.
        t_switch, t_swing: schedule at ``t + shift_prev`` (:func:`trot_phase`), s.
        v_err_y: lateral velocity error, H, m/s.
    """
    jump = ca.logic_and(ca.logic_and(trotting, ca.fabs(v_err_y) > threshold),
                        ca.logic_and(t_swing >= swing_min, t_switch > remaining))
    return shift_prev + ca.if_else(jump, t_switch - remaining, 0)


def stance_of_pair(pair) -> list:
    """Stance flags (4 expressions) of a pair index (0 A, 1 B)."""
    out = [0] * N_LEGS
    for p, legs in enumerate(TROT_PAIRS):
        for leg in legs:
            out[leg] = pair if p == 1 else 1 - pair
    return out
