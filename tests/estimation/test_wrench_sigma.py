"""The wrench estimator's reported sigmas: ``sigma_scale`` and ``sigma_floor`` change them, never
the filters (the estimates stay bit for bit), on a synthetic rigid-body trot."""

from __future__ import annotations

import numpy as np
import pytest
from wrench_synth import Load, Runner, simulate, wrench_function

from scalf_casadi.estimation.wrench import WRENCH_MEMORY, WrenchEstimator


def test_sigma_scale_and_floor_change_the_reported_sigmas_only():
    seq = simulate(0.5, seed=3)
    base = Runner(fn=wrench_function()).run(seq)
    rep = Runner(WrenchEstimator(sigma_scale=(0.4, 0.45), sigma_floor=(0.2, 0.001)),
                 fn=wrench_function()).run(seq)
    for name in ("m", "c", "m_pyl", "event"):
        np.testing.assert_array_equal(rep.get(name), base.get(name))
    np.testing.assert_allclose(rep.get("sigma_m") ** 2,
                               0.4 ** 2 * base.get("sigma_m") ** 2 + 0.2 ** 2, rtol=1e-9)
    np.testing.assert_allclose(rep.get("sigma_pyl") ** 2,
                               0.4 ** 2 * base.get("sigma_pyl") ** 2 + 0.2 ** 2, rtol=1e-9)
    np.testing.assert_allclose(rep.get("sigma_c") ** 2,
                               0.45 ** 2 * base.get("sigma_c") ** 2 + 0.001 ** 2, rtol=1e-9)


def test_sigma_scale_must_be_positive():
    with pytest.raises(ValueError, match="sigma_scale"):
        WrenchEstimator(sigma_scale=(0.0, 1.0))


def test_payload_sigma_carries_the_base_estimate_error():
    """The payload m - m_base: its sigma is the filter's std of that difference (m_base's
    error, frozen at the first load, included), the mass's own before the load."""
    seq = simulate(3.0, seed=21, loads=[Load(1.0, 40.0, (0.2, 0.1, 0.0))])
    res = Runner(fn=wrench_function()).run(seq, record_memory=True)
    assert 1 in {e[0] for e in res.events()}
    mems = np.vstack([*res.mems[1:], res.mem])        # memory after each tick
    P_m = mems[:, WRENCH_MEMORY.slice("P_m")].ravel()
    P_b = mems[:, WRENCH_MEMORY.slice("P_b")]
    n_ev = mems[:, WRENCH_MEMORY.slice("n_events")]
    sig_m, sig_pyl = res.get("sigma_m"), res.get("sigma_pyl")
    np.testing.assert_allclose(sig_pyl ** 2, P_m + P_b[:, 3] - 2 * P_b[:, 0], rtol=1e-9,
                               atol=1e-12)
    before = n_ev[:, 0] + n_ev[:, 1] < 0.5
    after = ~before
    assert np.any(before) and np.any(after)
    np.testing.assert_array_equal(sig_pyl[before], sig_m[before])
    # After the load m_base holds the mass's error at the load: the payload's variance is the
    # sum of both minus their covariance, well above the mass's own once m has re-converged.
    assert np.all(sig_pyl[-500:] > 1.2 * sig_m[-500:])
