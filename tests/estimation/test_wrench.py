"""The wrench estimator (mass and CoM from the Newton-Euler balance) on synthetic rigid-body trots.

Sequences come from ``conftest.simulate`` (a known rigid trunk, alternating diagonal stance,
~1.5 kN per foot, realistic sensor noise). Tolerances are the targets of issue 9: mass within
1 %, c_x and c_y within 0.5 cm, inside 2 sigma, converged <= 1.5 s from a wrong start, and
calibrated (|error| < 2 sigma in >= 90 % of the samples after convergence).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from wrench_synth import Noise, Runner, simulate, wrench_function

from scalf_casadi.estimation.wrench import (WRENCH_INPUT, WRENCH_MEMORY, WRENCH_OUTPUT,
                                            WRENCH_PARAMS, WrenchEstimator)

DT = 1e-3


def convergence_time(t, m_err, c_err, m_tol, c_tol):
    """First time after which |m_err| < m_tol and both |c_err| < c_tol to the end, s."""
    ok = (np.abs(m_err) < m_tol) & np.all(np.abs(c_err) < c_tol, axis=1)
    bad = np.flatnonzero(~ok)
    if len(bad) == 0:
        return float(t[0])
    if bad[-1] == len(t) - 1:
        return float("inf")
    return float(t[bad[-1] + 1])


def test_parameters_pack_by_name_and_are_checked():
    est = WrenchEstimator(sigma_force=55.0, inertia=(1.0, 2.0, 3.0))
    p = est.params_vector()
    assert p.shape == (WRENCH_PARAMS.size,)
    assert p[WRENCH_PARAMS.slice("inertia")].tolist() == [1.0, 2.0, 3.0]
    assert p[WRENCH_PARAMS.index("sigma_force")] == 55.0
    mem = est.initial_memory(300.0, (0.1, -0.2), sigma_mass=20.0, sigma_com=0.05)
    M = WRENCH_MEMORY.unpack(mem)
    assert M["m"][0] == 300.0 and M["P_m"][0] == 400.0
    assert M["c"].tolist() == [0.1, -0.2]
    np.testing.assert_allclose(M["P_c"], [0.0025, 0.0, 0.0025], rtol=1e-12)
    with pytest.raises(ValueError):
        WrenchEstimator(filter_tau=0.0)
    with pytest.raises(ValueError):
        WrenchEstimator(q_mass=-1.0)
    with pytest.raises(ValueError):
        WrenchEstimator(inertia=(1.0, 2.0))


def test_noise_free_balance_is_exact():
    """Without noise the low-passed regressions hold exactly: the estimates end on the truth
    (the filters are consistent, dw/dt included) and the innovations vanish."""
    seq = simulate(3.0, seed=11, noise=Noise(force=0, acc=0, gyro=0, foot=0, attitude=0))
    res = Runner(fn=wrench_function()).run(seq)
    late = slice(1000, None)
    m_err = res.get("m")[late] - seq.mass[late]
    c_err = res.get("c")[late] - seq.com[late]
    print(f"noise-free: max |m err| {np.abs(m_err).max():.4f} kg, max |c err| "
          f"{np.abs(c_err).max(axis=0) * 1e3} mm, max |innov_z| "
          f"{np.abs(res.get('innov_z')[late]).max():.3f} N")
    assert np.abs(m_err).max() < 0.05
    assert np.abs(c_err).max() < 5e-5
    assert np.abs(res.get("innov_z")[late]).max() < 1.0
    assert res.events() == []


@pytest.mark.parametrize("mass, com, seed", [(320.0, (0.15, -0.08, 0.0), 1),
                                             (285.0, (-0.10, 0.12, 0.0), 2)])
def test_recovers_mass_and_com_from_a_wrong_start(mass, com, seed):
    """Start at 300 kg and c = 0: converged within 1.5 s, final errors within 1 % and 0.5 cm
    and within 2 sigma, calibrated in >= 90 % of the samples after convergence."""
    seq = simulate(8.0, mass=mass, com=com, seed=seed)
    res = Runner(fn=wrench_function()).run(seq, mass0=300.0, com0=(0.0, 0.0))
    m, sm, c, sc = res.get("m"), res.get("sigma_m"), res.get("c"), res.get("sigma_c")
    m_err, c_err = m - seq.mass, c - seq.com
    t_conv = convergence_time(seq.t, m_err, c_err, 0.01 * mass, 0.005)
    after = seq.t >= t_conv
    cal_m = np.mean(np.abs(m_err[after]) < 2 * sm[after])
    cal_c = np.mean(np.abs(c_err[after]) < 2 * sc[after], axis=0)
    print(f"m {mass} c {com[:2]}: converged at {t_conv:.3f} s; final m {m[-1]:.2f} +- "
          f"{sm[-1]:.2f} kg (err {m_err[-1]:+.2f}), c {c[-1]} +- {sc[-1]} m (err "
          f"{c_err[-1] * 100} cm); rms after convergence: m {np.sqrt(np.mean(m_err[after]**2)):.3f}"
          f" kg, c {np.sqrt(np.mean(c_err[after]**2, axis=0)) * 1e3} mm; calibrated: m "
          f"{cal_m:.3f}, c {cal_c}; max tilt {seq.tilt_deg.max():.1f} deg")
    assert t_conv <= 1.5
    assert abs(m_err[-1]) < 0.01 * mass and abs(m_err[-1]) < 2 * sm[-1]
    assert np.all(np.abs(c_err[-1]) < 0.005) and np.all(np.abs(c_err[-1]) < 2 * sc[-1])
    assert cal_m >= 0.9 and np.all(cal_c >= 0.9)
    assert res.events() == []


def test_sigma_floor_adds_in_quadrature():
    """The systematic floor widens the reported sigmas, never the filters."""
    seq = simulate(0.5, seed=3)
    base = Runner(fn=wrench_function()).run(seq)
    floor = Runner(WrenchEstimator(sigma_floor=(2.0, 0.004)), fn=wrench_function()).run(seq)
    np.testing.assert_allclose(floor.get("m"), base.get("m"), rtol=0, atol=1e-12)
    np.testing.assert_allclose(floor.get("sigma_m") ** 2, base.get("sigma_m") ** 2 + 4.0,
                               rtol=1e-9)
    np.testing.assert_allclose(floor.get("sigma_c") ** 2, base.get("sigma_c") ** 2 + 1.6e-5,
                               rtol=1e-9)


def test_no_update_without_support():
    """In the air (no ground force) nothing is learnt and the state reads 'no support'."""
    est = WrenchEstimator()
    mem0 = est.initial_memory(300.0, (0.05, 0.0))
    inp = WRENCH_INPUT.pack(dict(t=0.0, stance=np.zeros(4), f_W=np.zeros(12),
                                 r_W=np.tile([0.5, 0.3, -0.7], 4), acc=[0.0, 0.0, 0.0],
                                 gyro=[0.0, 0.0, 0.0], R_WB=np.eye(3).ravel()), default=0.0)
    mem = mem0
    for k in range(100):
        inp[WRENCH_INPUT.index("t")] = k * DT
        mem, out = (np.asarray(x).ravel() for x in wrench_function()(mem, inp, est.params_vector()))
    O = WRENCH_OUTPUT.unpack(out)
    assert O["m"][0] == 300.0 and O["c"].tolist() == [0.05, 0.0]
    assert O["state"][0] == 3
    assert O["sigma_m"][0] > 30.0  # only the random walk acted


def test_generated_c_equals_the_symbolic_function(tmp_path, monkeypatch):
    """The estimator compiled to C (as the controller is) gives the CasADi VM's outputs to 1e-9
    on recorded inputs (a trot with a load and a push, so every branch is exercised)."""
    pytest.importorskip("ctypes")
    from wrench_synth import Load, Push

    import scalf_casadi.codegen.build as build
    from scalf_casadi.codegen.build import CompileOptions, load_functions

    monkeypatch.setattr(build, "BUILD_DIR", tmp_path)
    try:
        compiled = load_functions("wrench_estimator_test", [wrench_function()],
                                  CompileOptions(opt_level="-O1"))["wrench_estimator"]
    except build.CompilerNotFound:
        pytest.skip("no C compiler")
    seq = simulate(3.0, seed=21, loads=[Load(1.0, 40.0, (0.2, 0.1, 0.0))],
                   pushes=[Push(2.0, 0.05, (2500.0, 0.0, 0.0), (0.0, 0.0, 0.0))])
    res = Runner(fn=wrench_function()).run(seq, record_memory=True)
    par = WrenchEstimator().params_vector()
    worst = 0.0
    for k in range(len(seq.t)):
        mem_c, out_c = (o.copy() for o in compiled(res.mems[k], seq.inputs[k], par))
        mem_s = res.mems[k + 1] if k + 1 < len(res.mems) else res.mem
        for a, b in ((mem_c, mem_s), (out_c, res.out[k])):
            scale = np.maximum(1.0, np.abs(b))
            worst = max(worst, float(np.max(np.abs(a - b) / scale)))
    print(f"compiled vs symbolic: worst relative difference {worst:.2e} over {len(seq.t)} ticks")
    assert worst < 1e-9
    assert {e[0] for e in res.events()} == {1, 3}


def _with_friction(seq, k_c):
    """The sequence as load cells that do not see a joint friction k_c (N m) would report it:
    each stance foot's measured force is the true one plus k_c phi, phi a Coulomb-like pattern
    (N per N m, W axes) that changes sign within the stance (mean 1, swing 2.5 N/(N m) over a
    stance), given to the estimator as ``phi_c_W``."""
    inp = seq.inputs.copy()
    st = inp[:, WRENCH_INPUT.slice("stance")] > 0
    f = inp[:, WRENCH_INPUT.slice("f_W")].reshape(-1, 4, 3)
    p = 1.0 + 2.5 * np.cos(2 * np.pi * 3.0 * seq.t)      # one period per stance (1/3 s)
    phi = np.zeros_like(f)
    phi[:, :, 2] = st * p[:, None]
    phi[:, :, 0] = st * 0.3 * p[:, None]
    f = f + k_c * phi
    inp[:, WRENCH_INPUT.slice("f_W")] = f.reshape(-1, 12)
    inp[:, WRENCH_INPUT.slice("phi_c_W")] = phi.reshape(-1, 12)
    return dataclasses.replace(seq, inputs=inp)


def test_friction_aware_balance_removes_the_friction_bias():
    """Measured forces that carry an unseen joint friction of 10 N m (about 10-25 N per foot):
    without the friction term the mass is 1.5 kg off (10 of its sigmas); with it (prior std
    20 N m) the mass is within 0.3 % and 2 sigma, the friction within 1 N m, the CoM within
    0.5 cm."""
    seq = _with_friction(simulate(8.0, mass=320.0, com=(0.15, -0.08, 0.0), seed=3), 10.0)
    plain = Runner(fn=wrench_function()).run(seq)
    aware = Runner(WrenchEstimator(sigma_friction=(20.0, 0.0)), wrench_function()).run(seq)
    m_plain, m_aware = plain.get("m")[-1], aware.get("m")[-1]
    k = aware.get("k_f")[-1]
    c_err = aware.get("c")[-1] - seq.com[-1]
    print(f"mass: plain {m_plain:.2f}, friction-aware {m_aware:.2f} +- "
          f"{aware.get('sigma_m')[-1]:.2f} kg (truth 320); k_f {k}; c err {c_err * 100} cm")
    assert abs(m_plain - 320.0) > 1.0 and abs(m_plain - 320.0) > 5 * plain.get("sigma_m")[-1]
    assert abs(m_aware - 320.0) < 0.003 * 320.0
    assert abs(m_aware - 320.0) < 2 * aware.get("sigma_m")[-1]
    assert abs(k[0] - 10.0) < 1.0 and k[1] == 0.0
    assert np.all(np.abs(c_err) < 0.005)
    assert aware.events() == []
