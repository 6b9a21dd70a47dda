"""The wrench estimator's small-step test (the payload floor), on the synthetic rigid-body trot
(``wrench_synth.simulate``) with the realistic preset's event numbers and its switch guard:

* a 3 kg load (1 % of the robot) is confirmed by the small-step test, its onset at the step,
  where the fast test alone (detect_mass 5 kg) misses it: its innovation decays as the mass
  filter learns the step;
* no load or unload event on a trot without a payload change, at the noise model's level and at
  Table 2's 400 N per foot (the small test's drift is noise-scaled as the fast one's).
"""

from __future__ import annotations

from test_event_timing import _guard
from wrench_synth import Load, Noise, Runner, simulate, wrench_function

from scalf_casadi.config.presets import REALISM_PRESETS
from scalf_casadi.estimation.events import EVENT_LOAD, EVENT_UNLOAD
from scalf_casadi.estimation.wrench import WrenchEstimator

_W = REALISM_PRESETS["realistic"]["controller"]["wrench"]
REALISTIC = {k: _W[k] for k in ("detect_mass", "cusum_threshold", "hold_time", "q_mass",
                                "sigma_force", "small_mass", "small_threshold", "small_hold")}
"""The realistic preset's event numbers (config/presets.py), with its small-step test."""
T_LOAD = 3.05


def _changes(seq, **est):
    res = Runner(WrenchEstimator(**est), fn=wrench_function()).run(seq)
    return [e for e in res.events() if e[0] in (EVENT_LOAD, EVENT_UNLOAD)]


def test_a_3kg_load_is_found_by_the_small_step_test():
    """3 kg at 3.05 s: one load event, onset within 0.2 s of the step, confirmed <= 1.2 s after
    it; without the small-step test (small_mass 0) none."""
    assert REALISTIC["small_mass"] <= 3.0
    seq = _guard(simulate(5.0, seed=91, loads=[Load(T_LOAD, 3.0, (0.2, -0.1, 0.0))]))
    ev = _changes(seq, **REALISTIC)
    print(f"3 kg, small-step test: events {ev}")
    assert [e[0] for e in ev] == [EVENT_LOAD]
    assert abs(ev[0][2] - T_LOAD) <= 0.2
    assert 0.0 < ev[0][1] - T_LOAD <= 1.2
    ev_fast = _changes(seq, **dict(REALISTIC, small_mass=0.0))
    print(f"3 kg, fast test only: events {ev_fast}")
    assert ev_fast == []


def test_no_small_step_event_without_a_payload_change():
    """10 s of trot at the noise model's level and at 400 N per foot force component: no load
    or unload event."""
    for seed, noise in ((92, None), (93, Noise(force=400.0))):
        seq = _guard(simulate(10.0, seed=seed, noise=noise))
        est = dict(REALISTIC) if noise is None else dict(REALISTIC, sigma_force=40.0)
        ev = _changes(seq, **est)
        print(f"no payload change, noise {noise}: events {ev}")
        assert ev == []
