"""The payload reference of the wrench estimator (estimation/wrench.py ``REF_STAGES``): a load's
"before" values (m_old, c_old, m_base) come from a sample of the estimate at least
``REF_MARGIN_S`` before the change's onset, taken from a chain that holds while the load is
suspected; on synthetic rigid-body trots (``wrench_synth.simulate``)."""

from __future__ import annotations

import numpy as np
from wrench_synth import Load, Runner, simulate, wrench_function

from scalf_casadi.estimation.events import EVENT_LOAD
from scalf_casadi.estimation.wrench import (REF_MARGIN_S, REF_PERIOD_S, REF_STAGES,
                                            WRENCH_MEMORY)

T_EVENT = 2.0


def _mem(res, name):
    return np.array([m[WRENCH_MEMORY.slice(name)] for m in res.mems])


def test_reference_chain_samples_and_holds():
    """Stages REF_PERIOD_S apart, newest first, each the estimate of its tick; no sample while
    a load is suspected."""
    seq = simulate(3.0, mass=320.0, com=(0.15, -0.08, 0.0), seed=41,
                   loads=[Load(T_EVENT, 60.0, (0.3, 0.1, 0.0))])
    res = Runner(fn=wrench_function()).run(seq, mass0=320.0, com0=(0.15, -0.08),
                                           record_memory=True)
    ref_t, ref_m = _mem(res, "ref_t"), _mem(res, "ref_m")
    m = _mem(res, "m")[:, 0]
    k = int(round(1.9 / 1e-3))                       # before the load: a full, regular chain
    np.testing.assert_allclose(np.diff(ref_t[k]), -REF_PERIOD_S, atol=1.5e-3)
    assert 0.0 <= seq.t[k] - ref_t[k][0] <= REF_PERIOD_S + 1e-9
    for i in range(REF_STAGES):                      # each stage holds the estimate it sampled
        j = int(np.argmin(np.abs(seq.t - ref_t[k][i])))
        assert abs(ref_m[k][i] - m[j + 1]) < 1e-9   # mems[j + 1] is the memory after tick j
    suspect = _mem(res, "suspect")[:, 0]
    held = np.flatnonzero(np.abs(suspect) > 0.5)
    assert held.size > 0
    assert np.all(ref_t[held] == ref_t[held[0]])


def test_load_before_values_predate_the_onset_by_the_margin():
    """A 30 kg load ramped in over 0.2 s (five steps, the plant's payload ramp): m_old is the
    chain's newest stage sampled <= onset - REF_MARGIN_S, within 0.5 kg of the mass before
    the ramp, and the payload (read 1 s after) within 3 %."""
    mass, com = 300.0, (0.05, 0.02, 0.0)
    loads = [Load(T_EVENT + 0.05 * i, 6.0, (0.4, -0.1, 0.0)) for i in range(5)]
    seq = simulate(3.5, mass=mass, com=com, seed=42, loads=loads)
    res = Runner(fn=wrench_function()).run(seq, mass0=mass, com0=com[:2], record_memory=True)
    events = res.events()
    print(f"events {events}")
    assert [e[0] for e in events] == [EVENT_LOAD]
    k_conf = int(np.flatnonzero(res.get("event") == EVENT_LOAD)[0])
    onset = events[0][2]
    before = _mem(res, "ref_t")[k_conf]              # the chain as the load was confirmed
    ok = np.flatnonzero(before <= onset - REF_MARGIN_S)
    assert ok.size > 0
    m_old = res.mems[k_conf + 1][WRENCH_MEMORY.slice("m_old")][0]
    assert m_old == _mem(res, "ref_m")[k_conf][ok[0]]
    k_pre = int(round((T_EVENT - 0.01) / 1e-3))
    m_pre = _mem(res, "m")[k_pre, 0]
    k = int(round((T_EVENT + 1.2) / 1e-3))
    m_pyl = res.get("m_pyl")[k]
    print(f"onset {onset:.3f} s, m_old {m_old:.2f} (m at {T_EVENT - 0.01:.2f} s: {m_pre:.2f}), "
          f"m_pyl {m_pyl:.2f} kg")
    assert abs(m_old - m_pre) < 0.5
    assert abs(m_pyl - 30.0) <= 0.03 * 30.0
