"""Event timing of the wrench estimator under realistic-like sensing (issue 9's events), on the
synthetic rigid-body trot (``wrench_synth.simulate``) with the realistic preset's event numbers
(detect_mass 5 kg, cusum_threshold 2 N s, hold_time 0.1 s, sigma_force 190 N):

* re-baselining after a confirmed load: a per-pair residual that changes with the load (here a
  +-3 % gain error of each pair's force sensors) is not read as the opposite event;
* the CUSUM holds its sums through a stance switch's guard (zero stance weights, event_guard 1),
  and bridges a load that was building up when the guard began (the guard bridge);
* the noise-scaled vertical test: sensed-force noise far above the noise model (Table 2's 400 N
  per foot) raises no load/unload event, and a load is still found under it.
"""

from __future__ import annotations

import numpy as np
from wrench_synth import HALF_PERIOD, PAIRS, Load, Noise, Runner, simulate, wrench_function

from scalf_casadi.estimation.events import EVENT_LOAD, EVENT_UNLOAD
from scalf_casadi.estimation.wrench import WRENCH_INPUT, WrenchEstimator

REALISTIC = dict(detect_mass=5.0, cusum_threshold=2.0, hold_time=0.1, q_mass=1.0, sigma_force=190.0)
"""The realistic preset's event numbers (config.py REALISM_PRESETS)."""
GUARD_S = 0.1
T_LOAD = 3.05


def _pair_gain(seq, gain, t_from):
    """From ``t_from`` on, scale the sensed forces of pair 0 by (1 + gain) and pair 1 by
    (1 - gain): a per-pair residual that appears with the load (on the realistic plant a 110 kg
    load moved one pair's residual ~45 N against the other's)."""
    f = WRENCH_INPUT.slice("f_W")
    rows = seq.t >= t_from
    for pair, g in zip(PAIRS, (gain, -gain)):
        for leg in pair:
            cols = slice(f.start + 3 * leg, f.start + 3 * leg + 3)
            seq.inputs[rows, cols] *= 1.0 + g
    return seq


def _guard(seq):
    """The controller's switch guard: GUARD_S after each stance switch, zero stance weights and
    event_guard 1."""
    t_in = seq.t - np.floor(seq.t / HALF_PERIOD) * HALF_PERIOD
    on = t_in < GUARD_S
    seq.inputs[on, WRENCH_INPUT.slice("stance")] = 0.0
    seq.inputs[on, WRENCH_INPUT.slice("event_guard")] = 1.0
    return seq


def _run(seq, **est):
    return Runner(WrenchEstimator(**est), fn=wrench_function()).run(seq)


def test_no_opposite_event_after_a_large_load():
    """110 kg loaded, with it per-pair residuals of +-1.2 % of the forces (+-50 N): one load
    event, confirmed <= 0.3 s after the step, and no unload afterwards (the old pattern
    baselines read the changed per-pair residual as an unload ~0.5 s after the load)."""
    seq = _guard(_pair_gain(simulate(5.0, seed=81, loads=[Load(T_LOAD, 110.0, (0.1, -0.15, 0.0))]),
                            0.012, T_LOAD))
    res = _run(seq, **REALISTIC)
    ev = res.events()
    print(f"110 kg, +-1.2 % pair gains: events {ev}")
    assert [e[0] for e in ev] == [EVENT_LOAD]
    assert 0.0 < ev[0][1] - T_LOAD <= 0.3


def test_cusum_keeps_its_sum_through_a_switch_guard():
    """A 7 kg load 30 ms before a switch guard: the CUSUM's onset is the step (within 30 ms),
    not the guard's end (the guard's zero stance weights used to reset the sums)."""
    t0 = 9 * HALF_PERIOD - 0.03
    seq = _guard(simulate(5.0, seed=82, loads=[Load(t0, 7.0, (0.0, 0.0, 0.0))]))
    res = _run(seq, **REALISTIC)
    ev = res.events()
    print(f"7 kg before a guard at {t0:.3f} s: events {ev}")
    assert [e[0] for e in ev] == [EVENT_LOAD]
    assert abs(ev[0][2] - t0) <= 0.03
    assert ev[0][1] - t0 <= 0.3


def test_guard_bridge_confirms_a_load_that_meets_a_guard_sooner():
    """15 kg 30 ms and 30 kg 10 ms before a switch guard: confirmed <= 0.18 s after the step, the
    onset within 10 ms of it (holding the sums through the guard instead: 0.234 and 0.215 s,
    the guard's 0.1 s added to the test)."""
    for mass, before in ((15.0, 0.03), (30.0, 0.01)):
        t0 = 9 * HALF_PERIOD - before
        seq = _guard(simulate(5.0, seed=82, loads=[Load(t0, mass, (0.0, 0.0, 0.0))]))
        ev = _run(seq, **REALISTIC).events()
        print(f"{mass:g} kg {1e3 * before:.0f} ms before a guard: events {ev}")
        assert [e[0] for e in ev] == [EVENT_LOAD]
        assert ev[0][1] - t0 <= 0.18
        assert abs(ev[0][2] - t0) <= 0.01


def test_sensed_force_noise_far_above_the_model_raises_no_load():
    """400 N of white noise per foot force component (the noise model says 40 N): no load or
    unload event over 12 s of trot, and a 60 kg load is still found (<= 0.5 s)."""
    quiet = simulate(12.0, seed=83, noise=Noise(force=400.0))
    res = _run(quiet, sigma_force=40.0)
    kinds = [e[0] for e in res.events()]
    print(f"400 N noise: events {res.events()}")
    assert EVENT_LOAD not in kinds and EVENT_UNLOAD not in kinds
    seq = simulate(8.0, seed=84, noise=Noise(force=400.0),
                   loads=[Load(6.0, 60.0, (0.2, 0.1, 0.0))])
    ev = [e for e in _run(seq, sigma_force=40.0).events() if e[0] in (EVENT_LOAD, EVENT_UNLOAD)]
    print(f"400 N noise, 60 kg at 6 s: events {ev}")
    assert [e[0] for e in ev] == [EVENT_LOAD]
    assert 0.0 < ev[0][1] - 6.0 <= 0.5
