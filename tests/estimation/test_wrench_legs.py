"""Heavy legs in the wrench balance (estimation/wrench.py ``leg_balance``) on a synthetic case.

A trunk held at rest (level, 300 kg, CoM [0.10, -0.05, 0] m) stands on four feet while a 15 kg
point mass (a leg's link) swings relative to it. The ground forces are exactly what the whole
system's Newton-Euler balance needs (force held over each tick: the momentum changes from tick k
to k + 1 under the forces of tick k), so the low-passed regressions with the legs' mass moment
and momenta hold exactly: the estimate (the CoM at the leg's home position plus the leg's known
shift) ends on the whole system's CoM now. Without the legs' terms (one rigid body) the swing's
momentum rates and CoM shift leave a visible error.
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.estimation.wrench import (
    WRENCH_INPUT,
    WRENCH_OUTPUT,
    WrenchEstimator,
    build_wrench_function,
)

DT = 1e-3
G = 9.81
M_TRUNK, C_TRUNK = 300.0, np.array([0.10, -0.05, 0.0])
M_LEG, P_HOME = 15.0, np.array([0.30, 0.20, -0.40])
FEET = np.array([[0.6, 0.265, -0.7], [0.6, -0.265, -0.7], [-0.6, 0.265, -0.7],
                 [-0.6, -0.265, -0.7]])


def _leg(t):
    """Leg mass position (3,) and velocity (3,) relative to the trunk, B (a 3 Hz swing)."""
    w = 2 * np.pi * 3.0
    amp = np.array([0.10, 0.02, 0.05])
    return P_HOME + amp * np.sin(w * t), amp * w * np.cos(w * t)


def _foot_forces(force, moment):
    """(4, 3) foot forces with sum = force and sum FEET x F = moment (least norm)."""
    A = np.zeros((6, 12))
    for i, r in enumerate(FEET):
        A[0:3, 3 * i:3 * i + 3] = np.eye(3)
        A[3:6, 3 * i:3 * i + 3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]],
                                             [-r[1], r[0], 0]])
    return (np.linalg.pinv(A) @ np.concatenate([force, moment])).reshape(4, 3)


def _run(leg_balance, duration=3.0):
    est = WrenchEstimator(leg_balance=leg_balance, leg_s_home=tuple(M_LEG * P_HOME),
                          m_nominal=M_TRUNK + M_LEG)
    m = M_TRUNK + M_LEG
    fn = build_wrench_function()
    mem = est.initial_memory(m, (0.0, 0.0), sigma_mass=1.0)
    par = est.params_vector()
    out, truth = [], []
    for k in range(int(duration / DT)):
        t = k * DT
        p, v = _leg(t)
        p1, v1 = _leg(t + DT)
        l, l1 = M_LEG * v, M_LEG * v1
        kk, kk1 = M_LEG * np.cross(p, v), M_LEG * np.cross(p1, v1)
        c = (M_TRUNK * C_TRUNK + M_LEG * p) / m
        # Trunk at rest: sum F = m (-g) + dl/dt, sum r x F = m c x (-g) + dk/dt (B = W).
        g_up = np.array([0.0, 0.0, G])
        force = m * g_up + (l1 - l) / DT
        moment = m * np.cross(c, g_up) + (kk1 - kk) / DT
        f = _foot_forces(force, moment)
        u = WRENCH_INPUT.pack(dict(t=t, stance=[1.0] * 4, f_W=f.ravel(), r_W=FEET.ravel(),
                                   acc=g_up, gyro=np.zeros(3), R_WB=np.eye(3).ravel(),
                                   leg_s=M_LEG * p, leg_l=l, leg_k=kk), default=0.0)
        mem, o = fn(mem, u, par)
        out.append(np.array(o).ravel())
        truth.append(c[:2])
    o = np.array(out)
    return o[:, WRENCH_OUTPUT.slice("c")], o[:, WRENCH_OUTPUT.index("m")], np.array(truth)


def test_legs_in_the_balance_make_it_exact():
    c_full, m_full, truth = _run((1.0, 1.0))
    c_rigid, _, _ = _run((0.0, 0.0))
    late = slice(1500, None)
    err_full = np.abs(c_full[late] - truth[late]).max(axis=0)
    err_rigid = np.abs(c_rigid[late] - truth[late]).max(axis=0)
    print(f"max |c err| late: legs in {err_full * 1e3} mm, one rigid body {err_rigid * 1e3} mm")
    assert np.all(err_full < 1e-6)            # 1 um: exact up to rounding and dc x f_leg
    assert np.abs(m_full[late] - (M_TRUNK + M_LEG)).max() < 0.01
    assert err_rigid[0] > 2e-3                 # > 2 mm without the legs' terms


def test_statics_only_sees_the_shift_but_not_the_momentum():
    """'com' (the configuration CoM only) tracks the CoM's mean but not the swing's momentum
    rates: between the rigid body and the full balance."""
    c_com, _, truth = _run((1.0, 0.0))
    c_full, _, _ = _run((1.0, 1.0))
    late = slice(1500, None)
    err_com = np.abs(c_com[late] - truth[late]).max(axis=0)
    err_full = np.abs(c_full[late] - truth[late]).max(axis=0)
    assert err_full[0] < err_com[0]


@pytest.mark.slow
def test_prototype_realistic_wrench_com_in_the_band():
    """Closed loop, the prototype (15 kg legs) under the realistic plant, Sec. V-A's CoM: the
    wrench estimate is within 0.5 cm of the whole robot's CoM per axis over the last 2 s and in
    the band by 1.5 s (measured with 20 s runs, seeds 0-4: [0.03-0.05, 0.05-0.06] cm, in the band
    from 0.35-0.99 s; 0.73-0.78 cm off in x before, models/scalf3/README.md)."""
    from scalf_casadi.config import load_scenario
    from scalf_casadi.sim.loop import simulate
    from scalf_casadi.sim.metrics import compute_metrics

    cfg = load_scenario("com-offset", ['robot.variant="prototype"', 'plant.realism="realistic"',
                                       'controller.com.method="wrench"', "duration=5"])
    log = simulate(cfg)
    com = compute_metrics(log, cfg)["com"]
    assert np.all(np.asarray(com["error_cm"]) < 0.5), com["error_cm"]
    assert com["convergence_time_s"] <= 1.5, com["convergence_time_s"]
