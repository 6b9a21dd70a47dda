"""Statistics of the paper's Sec. V: five-number summaries and the errors of eq. 25-26.

The paper summarises the CoM estimate over its *convergence horizon* by a five-number summary
(Fig. 7, Fig. 8) whose whiskers are 1.5 times the inter-quartile range, and scores it by

* the convergence error (eq. 25), ``|c - median(c~)|`` per axis, and
* the boundary (whisker) error (eq. 26), ``max(|c~_up - c|, |c~_lo - c|)`` per axis, the larger
  distance from the true value to the two whisker edges.

Whisker edges follow Tukey's convention (as matplotlib's and MATLAB's box plots): the upper edge is
the largest sample not above ``Q3 + 1.5 IQR``, the lower edge the smallest sample not below
``Q1 - 1.5 IQR``; samples beyond them are outliers. Quartiles use linear interpolation
(``numpy.percentile``'s default).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

WHISKER_IQR = 1.5
"""Whisker reach in inter-quartile ranges (Sec. V-C)."""


@dataclass(frozen=True)
class FiveNumber:
    """Five-number summary of one sample set (units of the samples).

    Attributes:
        lo: lower whisker edge (smallest sample >= Q1 - 1.5 IQR).
        q1: first quartile.
        median: median.
        q3: third quartile.
        hi: upper whisker edge (largest sample <= Q3 + 1.5 IQR).
        n: number of samples.
        n_outliers: samples outside [lo, hi].
        minimum: smallest sample.
        maximum: largest sample.
    """

    lo: float
    q1: float
    median: float
    q3: float
    hi: float
    n: int
    n_outliers: int
    minimum: float
    maximum: float

    def to_dict(self) -> dict:
        return asdict(self)

    def scaled(self, k: float) -> FiveNumber:
        """The same summary with every value multiplied by ``k`` (> 0), e.g. m -> cm."""
        if k <= 0:
            raise ValueError(f"scale {k!r} must be positive")
        return FiveNumber(self.lo * k, self.q1 * k, self.median * k, self.q3 * k, self.hi * k,
                          self.n, self.n_outliers, self.minimum * k, self.maximum * k)


NAN_SUMMARY = FiveNumber(*(float("nan"),) * 5, 0, 0, float("nan"), float("nan"))
"""Summary of an empty sample set."""


def five_number_summary(x: np.ndarray, whisker: float = WHISKER_IQR) -> FiveNumber:
    """Five-number summary of the finite samples of ``x`` (Tukey whiskers, ``whisker`` IQR).

    Args:
        x: samples (any shape; NaNs are ignored).
        whisker: whisker reach in inter-quartile ranges.

    Returns:
        The summary; :data:`NAN_SUMMARY` when no finite sample is left.
    """
    x = np.asarray(x, dtype=float).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return NAN_SUMMARY
    q1, med, q3 = (float(v) for v in np.percentile(x, [25.0, 50.0, 75.0]))
    iqr = q3 - q1
    inside = x[(x >= q1 - whisker * iqr) & (x <= q3 + whisker * iqr)]
    lo, hi = float(inside.min()), float(inside.max())
    return FiveNumber(lo=lo, q1=q1, median=med, q3=q3, hi=hi, n=int(x.size),
                      n_outliers=int(x.size - inside.size), minimum=float(x.min()),
                      maximum=float(x.max()))


def convergence_error(summary: FiveNumber, truth: float) -> float:
    """Eq. 25: ``|c - median|`` (units of the samples)."""
    return abs(truth - summary.median)


def whisker_error(summary: FiveNumber, truth: float) -> float:
    """Eq. 26: ``max(|c_up - c|, |c_lo - c|)``, the farther whisker edge from the truth."""
    return max(abs(summary.hi - truth), abs(summary.lo - truth))


def percent_error(estimate: float, truth: float) -> float:
    """``100 |estimate - truth| / |truth|``; NaN when the truth is zero."""
    return 100.0 * abs(estimate - truth) / abs(truth) if truth != 0 else float("nan")


def recovery_time(t: np.ndarray, error: np.ndarray, t_event: float, t_end: float | None = None,
                  tolerance: float = 0.01) -> float:
    """Time after ``t_event`` until ``error`` is back within ``tolerance`` and stays there.

    Args:
        t: sample times (N,), s, increasing.
        error: error magnitude (N,) (e.g. the larger of the two axes' |estimate - truth|).
        t_event: the disturbance, s.
        t_end: end of the window (the next disturbance or the end of the run), s; default the
            last sample.
        tolerance: the band, units of ``error``.

    Returns:
        Seconds from ``t_event`` to the first sample after which every sample up to ``t_end``
        is within the band: 0 if the error never leaves it, NaN if it is not back by ``t_end``
        or the window is empty.
    """
    t, error = np.asarray(t, dtype=float), np.asarray(error, dtype=float)
    t_end = float(t[-1]) if t_end is None and t.size else t_end
    w = (t >= t_event) & (t <= t_end)
    if not np.any(w):
        return float("nan")
    tw, ew = t[w], error[w]
    out = np.flatnonzero(~(ew <= tolerance))
    if out.size == 0:
        return 0.0
    if out[-1] == tw.size - 1:
        return float("nan")
    return float(tw[out[-1] + 1] - t_event)
