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
