"""Events told apart by the wrench estimator: load, unload (a persistent step in m) and impact
(a transient external wrench), on synthetic rigid-body trots (``wrench_synth.simulate``).

Targets of issue 9: a load/unload detected <= 0.3 s after it happens, the payload's mass within
3 % and its position within 3 cm (no cabin position given); an impact gives an impact event and
no load, and the CoM moves < 0.5 cm; no false events over a long noisy trot.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from wrench_synth import Load, Noise, Push, Runner, simulate, wrench_function

from scalf_casadi.estimation.events import (EVENT_IMPACT, EVENT_LOAD, EVENT_UNLOAD, chi_square,
                                            cusum_step, event_kind_names)

T_EVENT = 2.0


def test_cusum_alarm_delay_on_a_step_and_silence_on_noise():
    """A step s beyond the drift k reaches the threshold h after h / (s - k) s; zero-mean
    noise well below the drift never does."""
    sp, sn, x, k, dt = ca.SX.sym("sp"), ca.SX.sym("sn"), ca.SX.sym("x"), ca.SX.sym("k"), 1e-3
    f = ca.Function("cusum", [sp, sn, x, k], list(cusum_step(sp, sn, x, k, dt)))
    a, b, n = 0.0, 0.0, 0
    while a <= 5.0:
        a, b = (float(v) for v in f(a, b, 600.0, 50.0))
        n += 1
    assert n == int(np.ceil(5.0 / (550.0 * dt)))           # 10 ticks
    assert b == 0.0
    rng = np.random.default_rng(0)
    a, b, worst = 0.0, 0.0, 0.0
    for e in rng.normal(0, 10.0, 20000):
        a, b = (float(v) for v in f(a, b, e, 50.0))
        worst = max(worst, a, b)
    assert worst < 0.05
    on = ca.Function("c0", [sp, sn, x], list(cusum_step(sp, sn, x, 1.0, dt, active=0)))
    assert [float(v) for v in on(3.0, 2.0, 100.0)] == [0.0, 0.0]
    assert float(chi_square(ca.DM([3.0, 4.0]), 25.0)) == pytest.approx(1.0)
    assert event_kind_names([0, 1, 3, 2]) == ["load", "impact", "unload"]


def _run(seq, **kw):
    assert seq.tilt_deg.max() < 10.0, "the synthetic trot should stay upright"
    return Runner(fn=wrench_function()).run(seq, **kw)


@pytest.mark.parametrize("step, position, seed", [(60.0, (0.35, 0.15, 0.0), 31),
                                                  (60.0, (-0.25, -0.20, 0.0), 32),
                                                  (-60.0, (0.30, 0.10, 0.0), 33)])
def test_payload_step_is_detected_and_identified(step, position, seed):
    """One load (unload) event <= 0.3 s after the step, its onset within 20 ms; then
    m_pyl within 3 % and its position within 3 cm (read 1 s after the step)."""
    mass, com = (320.0, (0.15, -0.08, 0.0)) if step > 0 else (380.0, (0.18, -0.05, 0.0))
    seq = simulate(3.5, mass=mass, com=com, seed=seed, loads=[Load(T_EVENT, step, position)])
    res = _run(seq, mass0=mass, com0=com[:2])
    events = res.events()
    kind = EVENT_LOAD if step > 0 else EVENT_UNLOAD
    k = int(round((T_EVENT + 1.0) / 1e-3))
    m_pyl, p_pyl = res.get("m_pyl")[k], res.get("p_pyl")[k]
    delay = events[0][1] - T_EVENT if events else float("nan")
    onset = events[0][2] - T_EVENT if events else float("nan")
    p_err = np.linalg.norm(p_pyl - np.array(position[:2]))
    print(f"step {step:+.0f} kg at {position[:2]}: events {events}; delay {delay:.3f} s, onset "
          f"{onset * 1e3:+.0f} ms; m_pyl {m_pyl:.2f} kg "
          f"({(m_pyl - step) / abs(step) * 100:+.2f} %),"
          f" p_pyl {p_pyl} (error {p_err * 100:.2f} cm); m {res.get('m')[-1]:.2f} +- "
          f"{res.get('sigma_m')[-1]:.2f} (truth {seq.mass[-1]:.1f}), c {res.get('c')[-1]} "
          f"(truth {seq.com[-1]})")
    assert [e[0] for e in events] == [kind]
    assert 0.0 < delay <= 0.3
    assert abs(onset) <= 0.02
    assert abs(m_pyl - step) <= 0.03 * abs(step)
    assert p_err <= 0.03
    assert abs(res.get("m")[-1] - seq.mass[-1]) < 0.01 * seq.mass[-1]
    assert np.all(np.abs(res.get("c")[-1] - seq.com[-1]) < 0.005)


@pytest.mark.parametrize("force, point, seed", [((0.0, 3000.0, 0.0), (0.0, -0.28, 0.0), 41),
                                                ((-3000.0, 0.0, -600.0), (0.68, 0.1, 0.05), 42),
                                                ((2100.0, -2100.0, 0.0), (-0.3, 0.28, 0.1), 43)])
def test_impact_is_an_impact_not_a_load(force, point, seed):
    """3 kN for 50 ms: one impact event at once, no load/unload; updates freeze, so the CoM
    moves < 0.5 cm and the mass < 1 % from before the push to 1 s after it."""
    seq = simulate(3.5, seed=seed, pushes=[Push(T_EVENT, 0.05, force, point)])
    res = _run(seq)
    events = res.events()
    k0, k1 = int(T_EVENT * 1000) - 1, int((T_EVENT + 1.0) * 1000)
    c, m = res.get("c"), res.get("m")
    dc = np.abs(c[k0:k1] - c[k0]).max(axis=0)
    dm = np.abs(m[k0:k1] - m[k0]).max()
    frozen = np.sum(res.get("state")[k0:k1] == 2) * 1e-3
    print(f"push {force} N at {point}: events {events}; CoM moved {dc * 100} cm, mass "
          f"{dm:.2f} kg; frozen {frozen:.3f} s; max tilt {seq.tilt_deg.max():.1f} deg")
    assert [e[0] for e in events] == [EVENT_IMPACT]
    assert abs(events[0][1] - T_EVENT) <= 0.01
    assert np.all(dc < 0.005) and dm < 0.01 * 320.0


def test_vertical_shove_is_not_a_load():
    """A 1.5 kN downward shove for 50 ms raises the vertical innovation like a load, but it does
    not persist through the hold: no load event (it is reported as an impact)."""
    seq = simulate(3.5, seed=51, pushes=[Push(T_EVENT, 0.05, (0.0, 0.0, -1500.0))])
    res = _run(seq)
    events = res.events()
    print(f"vertical shove: events {events}; mass after {res.get('m')[-1]:.2f} kg")
    assert EVENT_LOAD not in [e[0] for e in events]
    assert EVENT_UNLOAD not in [e[0] for e in events]
    assert abs(res.get("m")[-1] - 320.0) < 0.01 * 320.0


def test_load_dropped_with_a_thud_is_found_after_the_holdoff():
    """A payload landing with a horizontal transient: the impact comes first (frozen), the load
    is confirmed after the hold-off and identified as well (delay measured, not 0.3 s: the
    hold-off comes first by design)."""
    seq = simulate(4.0, seed=61, loads=[Load(T_EVENT, 50.0, (0.3, 0.1, 0.0))],
                   pushes=[Push(T_EVENT, 0.03, (1500.0, 0.0, -800.0), (0.3, 0.1, 0.0))])
    res = _run(seq)
    events = res.events()
    m_pyl, p_pyl = res.get("m_pyl")[-1], res.get("p_pyl")[-1]
    print(f"thud: events {events}; m_pyl {m_pyl:.2f} kg, p_pyl {p_pyl}")
    assert [e[0] for e in events] == [EVENT_IMPACT, EVENT_LOAD]
    assert events[1][1] - T_EVENT < 0.3 + 0.2 + 0.1   # hold-off + hold + CUSUM
    assert abs(m_pyl - 50.0) <= 0.03 * 50.0
    assert np.linalg.norm(p_pyl - [0.3, 0.1]) <= 0.03


@pytest.mark.slow
def test_no_false_events_over_a_long_noisy_trot():
    """60 s of trot with realistic noise and sensor biases (accelerometer 0.02 m/s^2 per axis,
    foot forces up to 12 N per component, i.e. the realistic torque bias): no event at all."""
    seq = simulate(60.0, seed=71, noise=Noise(acc_bias=(0.02, -0.02, 0.02), force_bias=12.0))
    res = _run(seq)
    late = seq.t > 1.0
    m_err = res.get("m")[late] - seq.mass[late]
    c_err = res.get("c")[late] - seq.com[late]
    chi2 = res.get("chi2")[late]
    iz = res.get("innov_z")[late]
    print(f"60 s with biases: events {res.events()}; max chi2 {chi2.max():.1f} (alarm at "
          f"{Runner().est.impact_chi2}); max |innov_z| {np.abs(iz).max():.1f} N (drift "
          f"{0.5 * Runner().est.detect_mass * 9.81:.1f} N); max |m err| {np.abs(m_err).max():.2f}"
          f" kg; max |c err| {np.abs(c_err).max(axis=0) * 100} cm")
    assert res.events() == []
    assert np.abs(m_err).max() < 0.01 * 320.0
    assert np.all(np.abs(c_err).max(axis=0) < 0.005)


def test_small_vertical_transient_is_dropped_without_an_event():
    """A 120 N downward push for 0.15 s raises a load suspicion (beyond the 49 N drift of the
    default 10 kg) that does not persist, and its first-half mean stays below 3 drifts: it is
    dropped without any event (reporting it as an impact gave false events under realistic
    noise), and the mass is not changed."""
    seq = simulate(3.5, seed=52, pushes=[Push(T_EVENT, 0.15, (0.0, 0.0, -120.0))])
    res = _run(seq)
    events = res.events()
    print(f"small vertical transient: events {events}; mass after {res.get('m')[-1]:.2f} kg")
    assert events == []
    assert abs(res.get("m")[-1] - 320.0) < 0.01 * 320.0
