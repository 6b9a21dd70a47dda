"""The paper's Sec. V numbers, as stated in our copy
(``shared/paper/com-adaptation-payload-identification.md``), for the side-by-side report.

Figures 5-12 are images that our copy does not carry; only the numbers the text and the two
tables state are here. The position-noise row of Table 2 is not legible in our copy (its cells
are bullets), so it is None.
"""

from __future__ import annotations

# Sec. V-A (text): "converges to the real robot CoM within three seconds with the errors less
# than 0.6 cm in x direction and 0.5 cm in y direction"; after each pendulum impact "the
# estimated CoM returns to the real value within three seconds".
VA_CONVERGENCE_TIME_S = 3.0
VA_ERROR_CM = (0.6, 0.5)
VA_RECOVERY_TIME_S = 3.0

# Sec. V-B (text): "The errors of the median values are within 10% of the reference".
VB_MEDIAN_ERROR_PCT = 10.0

# Sec. V-C, Table 2: force noise mu = 100 N, sigma = 100, 200, 300, 400 N; [eps_x, eps_y] cm.
TABLE2_FORCE_STD_N = (100.0, 200.0, 300.0, 400.0)
TABLE2_FORCE_ERROR_CM = ((1.33, 0.39), (2.17, 0.46), (3.14, 0.36), (4.11, 0.39))
"""Convergence errors (eq. 25), cm."""
TABLE2_FORCE_WHISKER_CM = ((3.43, 0.86), (3.99, 0.56), (5.97, 0.61), (6.67, 1.11))
"""Boundary (whisker) errors (eq. 26), cm."""
TABLE2_POSITION_STD_MM = (1.0, 2.0, 3.0, 3.5)
TABLE2_POSITION_ERROR_CM = None
"""Not legible in our copy of the paper."""

# Sec. V-D (text): "with the error less than 15% in the x direction and less than 10% in the y
# direction"; the waypoints and their CAD CoMs are in Fig. 9, which our copy does not carry.
VD_ERROR_PCT = (15.0, 10.0)
VD_FORCE_WINDOW_S = (2.0, 6.0)
"""The paper's Fig. 12 window, "during which c_x varies from zero to a positive value"."""

# Sec. V-E, Table 3: rows = reference CoM c_CAD (cm), the estimated CoM (cm) and the identified
# masses (kg) for 20, 40, 60, 80, 100 kg.
TABLE3_MASSES_KG = (20.0, 40.0, 60.0, 80.0, 100.0)
TABLE3_COMS_CM = ((0.0, 0.0), (9.0, -7.0), (-10.0, 4.0), (-15.0, -8.0))
TABLE3_EST_COMS_CM = ((0.15, 0.01), (8.23, -6.58), (-9.05, 3.74), (-14.05, -7.56))
TABLE3_IDENTIFIED_KG = (
    (19.13, 37.14, 52.66, 72.22, 91.17),
    (20.06, 38.39, 55.65, 74.02, 92.22),
    (17.94, 37.16, 55.70, 71.79, 92.90),
    (20.09, 38.45, 56.82, 75.80, 95.17),
)
TABLE3_BOUND_PCT = 12.0
"""Text: "the biggest error is 12.23 %" (Table 3's 52.66 / 60 kg); our bound: 12 %."""
TABLE3_MOST_PCT = 8.0
"""Text: "The errors between the estimated mass and the real mass are mostly within 8%"."""
DETECTION_DELAY_S = 1.0
"""Our requirement: load detected within 1 s of loading (the paper gives no number)."""


def table3_error_pct() -> tuple[tuple[float, ...], ...]:
    """The paper's Table 3 errors, 100 |m_id - m| / m, %."""
    return tuple(tuple(100.0 * abs(v - m) / m for v, m in zip(row, TABLE3_MASSES_KG))
                 for row in TABLE3_IDENTIFIED_KG)
