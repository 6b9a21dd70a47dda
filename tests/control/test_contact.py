"""Contact-aware stance and stepping sooner after a strike (issue 8; control/contact.py,
control/gait.py): the functions, then short closed loops."""

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.config import load_scenario
from scalf_casadi.control.contact import contact_update, foot_clearance, late_swing_time
from scalf_casadi.control.gait import strike_shift, trot_phase, trot_phase_function
from scalf_casadi.conventions import TROT_PAIRS

PERIOD = 1 / 1.5
HALF = PERIOD / 2


def _dm(x):
    return np.asarray(ca.DM(x)).ravel()


def _contact(prev, stance, stance_prev, clearance, t_in, trotting=1, enabled=1):
    return _dm(contact_update(ca.DM(prev), ca.DM(stance), ca.DM(stance_prev), trotting, t_in,
                              ca.DM(clearance), enabled, 0.01, 0.1))


A, B = [1.0, 0, 0, 1], [0, 1.0, 1, 0]


def test_a_foot_counts_as_in_contact_once_sensed_down_and_stays_so():
    # touchdown of pair A: FL 5 cm up (late), RR 5 mm up (down)
    c = _contact([0, 1, 1, 0], A, B, [0.05, 0.2, 0.2, 0.005], t_in=0.0)
    np.testing.assert_array_equal(c, [0, 0, 0, 1])
    c = _contact(c, A, A, [0.02, 0.2, 0.2, 0.0], t_in=0.03)
    np.testing.assert_array_equal(c, [0, 0, 0, 1])
    c = _contact(c, A, A, [0.008, 0.2, 0.2, 0.0], t_in=0.04)
    np.testing.assert_array_equal(c, [1, 0, 0, 1])
    # latched: a foot that rises (the trunk rolls) keeps its contact until its next swing
    c = _contact(c, A, A, [0.05, 0.2, 0.2, 0.05], t_in=0.2)
    np.testing.assert_array_equal(c, [1, 0, 0, 1])


def test_time_out_off_and_standing_give_the_clock():
    np.testing.assert_array_equal(_contact([0, 1, 1, 0], A, B, [0.05] * 4, t_in=0.1), A)
    np.testing.assert_array_equal(_contact([0, 1, 1, 0], A, B, [0.05] * 4, t_in=0.0,
                                           enabled=0), A)
    np.testing.assert_array_equal(_contact([0] * 4, [1.0] * 4, [1.0] * 4, [0.05] * 4, t_in=0.0,
                                           trotting=0), [1, 1, 1, 1])


def test_foot_clearance_of_a_level_trunk():
    p_BF = ca.DM([[0.6, 0.3, -0.65], [0.6, -0.3, -0.70], [-0.6, 0.3, -0.70], [-0.6, -0.3, -0.7]])
    np.testing.assert_allclose(_dm(foot_clearance(p_BF, ca.DM.eye(3), 0.72, 0.02)),
                               [0.05, 0.0, 0.0, 0.0], atol=1e-12)


def test_a_late_leg_keeps_reaching_down():
    t = _dm(late_swing_time(ca.DM([HALF, HALF - 0.05, 0.0]), PERIOD))
    np.testing.assert_allclose(t, [HALF, HALF + 0.05, 0.75 * PERIOD], atol=1e-12)
    z = 0.1 * np.sin(2 * np.pi * t / PERIOD)      # eq. 11 height above the ground
    assert z[0] == pytest.approx(0.0, abs=1e-12) and z[1] < -0.04 and z[2] == pytest.approx(-0.1)


def _shift(shift, t_switch, t_swing, err):
    return float(strike_shift(shift, 1, t_switch, t_swing, err, 0.6, 0.1, 0.06))


def test_a_strike_moves_the_clock_to_the_last_part_of_the_stance():
    assert _shift(0.0, 0.2, 0.133, -0.8) == pytest.approx(0.14)
    assert _shift(0.3, 0.2, 0.133, 0.8) == pytest.approx(0.44)
    assert _shift(0.0, 0.2, 0.133, 0.5) == 0.0       # below the threshold
    assert _shift(0.0, 0.3, 0.033, 0.8) == 0.0       # the swing just started
    assert _shift(0.0, 0.05, 0.283, 0.8) == 0.0      # the switch is near anyway
    f = trot_phase_function()
    t, shift = 2.0, 0.14
    g0 = [float(x) for x in f(t + shift, PERIOD, 0.5)[:4]]
    sym = ca.SX.sym("t")
    g = trot_phase(sym, PERIOD, 0.5, shift)
    g1 = ca.Function("g", [sym], [g.trotting, g.pair, g.t_switch, g.t_swing])(t)
    np.testing.assert_allclose([float(x) for x in g1], g0, atol=1e-12)
    assert float(ca.Function("g", [sym], [g.trotting])(0.4)) == 0.0  # still standing


# --------------------------------------------------------------------------------------------
# closed loop

START_EDGE = ["plant.com_offset=[-0.15, -0.08, 0.0]", "payload.mass=0",
              'plant.realism="realistic"', "duration=2.5"]
"""Table 3's CoM [-0.15, -0.08] m under the realistic plant: with the clock (and no step
sooner) the landing feet miss the ground at the 1.17 s touchdown and the trot falls at 1.52 s."""


@pytest.mark.slow
@pytest.mark.parametrize("aware, falls", [(False, True), (True, False)])
def test_realistic_start_edge_trots_only_contact_aware(aware, falls):
    from scalf_casadi.sim.loop import simulate
    from scalf_casadi.sim.metrics import compute_metrics

    sets = [*START_EDGE, f"controller.gait.contact_aware={str(aware).lower()}"]
    if not aware:
        sets.append("controller.gait.strike_error=10.0")
    cfg = load_scenario("payload", sets)
    m = compute_metrics(simulate(cfg), cfg)
    assert m["fell"] is falls
    if not falls:
        assert m["roll_deg"]["max_abs"] < 5.0 and m["pitch_deg"]["max_abs"] < 5.0


@pytest.mark.slow
def test_a_late_foot_gets_no_mpc_force_until_it_touches(monkeypatch):
    """Realistic plant (10 ms lag + 2 ms delay): the landing feet touch late. Until a foot is
    sensed down, its torques do not depend on the MPC's forces; the flag comes before its
    ground force but by less than 15 ms; by the time-out every foot touched."""
    import scalf_casadi.sim.backends as backends
    import scalf_casadi.sim.loop as loop
    from scalf_casadi.control.controller import AUX, MEMORY

    rows = []

    class Probe(backends.Controller):
        def _chain(self):  # one call at a time, so this step() is the one the loop calls
            return False

        def step(self, sensors, command):
            mem1, mpc_in, due, aux, est = self._sense(self.mem, sensors, command, self.params)
            u0 = np.zeros(6)
            solved = 0.0
            if due[0] > 0.5:
                u0, _, status = self._mpc(mpc_in, self.mpc_params)
                solved = 1.0 if int(status[0]) == 0 else -1.0
            mem1, aux, u0 = mem1.copy(), aux.copy(), np.array(u0, dtype=float)
            est = est.copy()
            mem, tau = (x.copy() for x in self._actuate(mem1, aux, u0, solved, self.params))
            # the same tick with other forces (twice the solve's, or held forces doubled)
            mem_x = mem1.copy()
            mem_x[MEMORY.slice("forces")] *= 2.0
            tau_x = self._actuate(mem_x, aux, 2.0 * u0, solved, self.params)[1].copy()
            m = MEMORY.unpack(mem.copy())
            rows.append((m["t"][0], *m["contact"], *AUX.unpack(aux.copy())["stance"],
                         *np.abs(np.asarray(tau_x) - np.asarray(tau)).reshape(4, 3).max(axis=1)))
            self.mem = mem.copy()
            self.last_estimate = est.copy()
            return tau.copy()

    monkeypatch.setattr(backends, "Controller", Probe)
    cfg = load_scenario("trot-in-place", ['plant.realism="realistic"', "duration=2.0"])
    log = loop.simulate(cfg)
    assert not log.meta["fell"]
    r = np.array(rows)
    t, contact, stance_aux, dtau = r[:, 0], r[:, 1:5], r[:, 5:9], r[:, 9:13]
    sched = log["stance"][: len(t)]
    late = (sched > 0.5) & (contact < 0.5)
    assert late.sum() > 50                           # realistic: the feet land late
    np.testing.assert_array_equal(stance_aux[late], 0.0)
    assert dtau[late].max() == pytest.approx(0.0, abs=1e-9)       # no MPC force on a late leg
    assert dtau[(sched > 0.5) & (contact > 0.5)].max() > 10.0      # but on the standing ones
    # each flag: at most 15 ms before the true touchdown (50 N), none after the time-out
    tf = log["truth_fz"][: len(t)]
    for leg in range(4):
        rise = np.flatnonzero(np.diff(contact[:, leg]) > 0.5) + 1
        for k in rise:
            if t[k] < cfg.controller.gait.stand_time + 0.1:
                continue
            touch = k + np.flatnonzero(tf[k:, leg] > 50.0)[0]
            assert touch - k <= 15
            assert tf[k + 20, leg] > 50.0             # 20 ms later it is really down


@pytest.mark.slow
@pytest.mark.parametrize("on", [False, True])
def test_a_lateral_strike_shortens_the_step(on):
    from scalf_casadi.sim.loop import simulate

    sets = ["duration=5.0", "pendulum.mass=90.0",
            'pendulum.impacts=[{time=3.05, direction="left"}]']
    if not on:
        sets.append("controller.gait.strike_error=10.0")
    cfg = load_scenario("trot-in-place", sets)
    log = simulate(cfg)
    assert not log.meta["fell"]
    t = log["t"]
    pair_a = log["stance"][:, TROT_PAIRS[0][0]] > 0.5
    switches = t[np.flatnonzero(np.diff(pair_a.astype(int)) != 0) + 1]
    halves = np.diff(switches[switches > cfg.controller.gait.stand_time])
    shortest = halves.min()
    if on:
        assert shortest < HALF - 0.05                  # one step came at least 50 ms sooner
    else:
        assert shortest == pytest.approx(HALF, abs=2e-3)
