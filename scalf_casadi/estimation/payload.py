"""Robot mass and payload identification, paper Sec. IV-C, as CasADi expressions.

- m_r: mean total vertical contact force (J^-T tau, eq. 20) over the end of the four-foot stand,
  divided by g.
- Load / unload detection: the mean total vertical force over each stance half-cycle (where the
  mean vertical acceleration is close to zero) is compared with the weight of the mass the
  controller assumes; a difference beyond ``detect_mass`` g on two half-cycles in a row is a
  load (positive) or an unload (negative).
- Identification, eq. 23-24: after ``settle_time`` (the CoM estimator follows the new CoM),
  n samples of the CoM estimate c_j give the least-squares payload

      min_m sum_j | m (c_j - c_pyl) - m_r (c_old - c_j) |^2,   m > 0 (load) or m < 0 (unload)

  whose solution is m = m_r sum (c_old - c_j).(c_j - c_pyl) / sum |c_j - c_pyl|^2, accumulated
  as two running sums (no sample buffer, so the C and FMU carry it), then clipped to the sign.
"""

from __future__ import annotations

IDLE, SETTLING, COLLECTING = 0, 1, 2
"""States of the identification."""

import casadi as ca


def eq24_terms(c_j, c_old, c_pyl, m_before):
    """Per-sample terms (a.b, a.a) of eq. 24 with a = c_j - c_pyl, b = m_before (c_old - c_j).

    Args:
        c_j: (2,) CoM estimate now, B, m. c_old: (2,) estimate before the event, m.
        c_pyl: (2,) cabin position, m. m_before: supported mass before the event, kg.
    """
    a = c_j - c_pyl
    b = m_before * (c_old - c_j)
    return ca.dot(a, b), ca.dot(a, a)


def eq24_solution(s_ab, s_aa, sign):
    """Least-squares payload of eq. 24 from the running sums, with its sign constraint:
    ``max(m, 0)`` for a load (sign > 0), ``min(m, 0)`` for an unload, kg."""
    m = s_ab / ca.fmax(s_aa, 1e-12)
    return ca.if_else(sign > 0, ca.fmax(m, 0), ca.fmin(m, 0))
