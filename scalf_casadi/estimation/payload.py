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
- When the n samples start (``payload_id.start``): after ``settle_time`` ('timer'), or
  ('settled', :func:`settled_trigger`) once the CoM estimate has adapted to the new CoM, as the
  paper's Sec. IV-C asks ("once the robot has already adapted"): ``settled_stances`` touchdowns
  in a row at which neither axis of the estimate moved more than ``settled_change`` over the
  last gait cycle, counted from the detection; at the latest after ``settle_timeout``. A fixed
  3 s starts eq. 24 while c_x is still centimetres off after a
  100 kg load (Table 3's [-15, -8] cm row: -28.6 %).

**Eq. 24 sampling** (``payload_id.sampling``). The estimate swings with the stance pair (about
+-1 cm between the two diagonal pairs with the paper's eq. 19), so one sample of it is not the
converged value Sec. V-E means ("once the estimated value reaches its convergence horizon (the
fluctuation maintains within a certain small range), it is adopted"):

- ``"touchdown"``: c_old is the estimate at the touchdown three touchdowns before the detection;
  the n samples are ``samples`` ticks from the start (any tick).
- ``"cycles"`` (the paper's reading, :func:`half_cycle_update`, :func:`cycles_c_old`,
  :func:`cycle_settled`): the estimate is averaged over every stance (half-cycle, touchdown to
  touchdown) into a history of half-cycle means H_0 (the stance that just ended), H_1, ...
  A detection comes at a touchdown after two loaded half-cycles (H_0, H_1) beyond
  ``detect_mass``; H_2 may hold the load's first ticks. So c_old is the mean of
  H_3 .. H_{2 k + 2} with k = ``old_cycles``: k whole gait cycles (each pair k times) that ended
  before the load. The samples start at a touchdown once the whole-cycle mean
  C_i = (H_0 + H_1) / 2 has settled: at ``settled_stances`` touchdowns in a row neither axis of
  C_i moved more than ``settled_change`` from one gait cycle before, (H_2 + H_3) / 2, counted
  after the detection, not before ``settle_time`` and at the latest ``settle_timeout`` after
  it; they are every tick of the next ``cycles`` whole gait cycles (2 ``cycles`` stances, each
  pair equally often), ending at a touchdown.
"""

from __future__ import annotations

import casadi as ca

IDLE, SETTLING, COLLECTING = 0, 1, 2
"""States of the identification."""
OLD_CYCLES_MAX = 8
"""Largest ``old_cycles``: c_old averages at most this many gait cycles."""
HALF_CYCLES = 3 + 2 * OLD_CYCLES_MAX
"""Half-cycle means kept (newest first): the three around the detection and 2 old_cycles."""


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


def half_cycle_count(count_prev, change, detect_mass, complete, armed):
    """Eq. 23's count of half-cycles in a row whose supported mass changed, with its sign.

    A load is two rises beyond ``detect_mass`` in a row, an unload two drops: the count goes
    +1, +2, ... on rises and -1, -2, ... on drops, and a half-cycle of the other sign or within
    ``detect_mass`` restarts it (the trot start's alternating half-cycle means, e.g. -18 / +11 /
    -15 kg, are no load). Before the detection is ``armed`` (the stand-to-trot transient)
    every completed half-cycle leaves it at 0.

    Args:
        count_prev: the count so far (> 0 rises, < 0 drops).
        change: the completed half-cycle's mean supported mass minus the reference, kg.
        detect_mass: smallest change counted, kg.
        complete: 1 at the touchdown that completes a half-cycle (else the count holds).
        armed: 1 once the detection may count.

    Returns:
        The new count; a load or an unload is detected at |count| >= 2.
    """
    beyond = ca.fabs(change) > detect_mass
    up = ca.logic_and(beyond, change > 0)
    dn = ca.logic_and(beyond, change < 0)
    counted = ca.if_else(up, ca.fmax(count_prev, 0) + 1,
                         ca.if_else(dn, ca.fmin(count_prev, 0) - 1, 0))
    return ca.if_else(complete, ca.if_else(armed, counted, 0), count_prev)


def settled_trigger(count_prev, c_xy, c_cycle, touchdown, reset, max_change):
    """One tick of the 'settled' test of the CoM estimate (the start of eq. 24's samples).

    The estimate is compared over one whole gait cycle (two stances), not one stance: both
    axes swing with the stance pair (c_y by ~1.8 mm between touchdowns even when converged).
    S_flag itself is not required to be quiet: with the paper's eq. 19 (every sample of the
    stance) it fires in ~75 % of the ticks of a converged trot, balanced in sign.

    Args:
        count_prev: stances in a row judged settled so far.
        c_xy: (2,) CoM estimate now, B, m. c_cycle: (2,) estimate two touchdowns ago, B, m.
        touchdown: 1 at a touchdown (the end of a stance). reset: 1 restarts the count (a
            detection).
        max_change: largest change of either axis over one gait cycle still called settled, m.

    Returns:
        The new count: +1 at a touchdown where neither axis moved more than ``max_change``
        over the last gait cycle, 0 at one where it did or at ``reset``.
    """
    quiet = ca.mmax(ca.fabs(c_xy - c_cycle)) <= max_change
    count = ca.if_else(touchdown, ca.if_else(quiet, count_prev + 1, 0), count_prev)
    return ca.if_else(reset, 0, count)


def half_cycle_update(c_xy, hc_sum, hc_count, hc_means, touchdown, trotting):
    """One tick of the half-cycle means of the CoM estimate (sampling ``"cycles"``).

    Args:
        c_xy: (2,) CoM estimate now, B, m. hc_sum: (2,) sum over the current stance, m;
            hc_count: its ticks. hc_means: (2 HALF_CYCLES,) the means of the last stances,
            newest first ([c_x, c_y] pairs), m. touchdown: 1 at a touchdown (the tick starts
            the new stance). trotting: 1 while trotting.

    Returns:
        (hc_sum, hc_count, hc_means) after this tick: at a touchdown the stance that ended is
        pushed as H_0 (if it had samples) and the sums restart with this tick's estimate.
    """
    ended = ca.logic_and(touchdown, hc_count > 0)
    mean = hc_sum / ca.fmax(hc_count, 1)
    means = ca.if_else(ended, ca.vertcat(mean, hc_means[0:2 * HALF_CYCLES - 2]), hc_means)
    s = ca.if_else(touchdown, 0, 1) * hc_sum + trotting * c_xy
    n = ca.if_else(touchdown, 0, hc_count) + trotting
    return s, n, means


def cycles_c_old(hc_means, old_cycles):
    """c_old of eq. 24 (sampling ``"cycles"``): the mean of the half-cycle means H_3 ..
    H_{2 old_cycles + 2}, i.e. ``old_cycles`` whole gait cycles ending before the load.

    Args:
        hc_means: (2 HALF_CYCLES,) half-cycle means, newest first (after this tick's push), m.
        old_cycles: whole gait cycles averaged (1 .. OLD_CYCLES_MAX).

    Returns:
        (2,) c_old, B, m.
    """
    k = ca.fmin(ca.fmax(old_cycles, 1), OLD_CYCLES_MAX)
    total = ca.DM.zeros(2)
    for i in range(3, HALF_CYCLES):
        w = ca.if_else(i < 3 + 2 * k, 1, 0)
        total = total + w * hc_means[2 * i:2 * i + 2]
    return total / (2 * k)


def cycle_settled(count_prev, hc_means, touchdown, reset, max_change):
    """The 'settled' test on whole-cycle means (sampling ``"cycles"``).

    Args:
        count_prev: touchdowns in a row judged settled so far.
        hc_means: (2 HALF_CYCLES,) half-cycle means, newest first (after this tick's push), m.
        touchdown: 1 at a touchdown. reset: 1 restarts the count (a detection).
        max_change: largest change of either axis of the whole-cycle mean over one gait cycle
            still called settled, m.

    Returns:
        The new count: +1 at a touchdown where |(H_0 + H_1) / 2 - (H_2 + H_3) / 2| <=
        max_change on both axes, 0 at one where not or at ``reset``.
    """
    now = 0.5 * (hc_means[0:2] + hc_means[2:4])
    before = 0.5 * (hc_means[4:6] + hc_means[6:8])
    quiet = ca.mmax(ca.fabs(now - before)) <= max_change
    count = ca.if_else(touchdown, ca.if_else(quiet, count_prev + 1, 0), count_prev)
    return ca.if_else(reset, 0, count)
