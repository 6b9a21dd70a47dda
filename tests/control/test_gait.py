"""Trot timing: duty 0.5, 1.5 Hz, pairs alternate, four feet before the trot."""

import numpy as np
import pytest

from scalf_casadi.control.gait import STAND, trot_phase_function

PERIOD = 1 / 1.5
STAND_TIME = 0.5


@pytest.fixture(scope="module")
def phase():
    f = trot_phase_function()

    def call(t):
        out = f(t, PERIOD, STAND_TIME)
        return [float(o) for o in out[:4]] + [np.asarray(out[4]).ravel()]

    return call


def test_four_feet_before_trot(phase):
    trotting, pair, _, _, stance = phase(0.2)
    assert trotting == 0 and pair == STAND
    np.testing.assert_array_equal(stance, [1, 1, 1, 1])


def test_duty_factor_and_frequency(phase):
    ts = STAND_TIME + np.arange(0, 10 * PERIOD, 1e-3)
    stances = np.array([phase(t)[4] for t in ts])
    # every leg stands half the time (duty factor 0.5) ...
    np.testing.assert_allclose(stances.mean(axis=0), 0.5, atol=2e-3)
    # ... exactly two diagonal legs stand at any instant
    np.testing.assert_array_equal(stances.sum(axis=1), 2)
    np.testing.assert_array_equal(stances[:, 0], stances[:, 3])  # FL with RR
    np.testing.assert_array_equal(stances[:, 1], stances[:, 2])  # FR with RL
    # FL touches down once per cycle: 1.5 Hz
    touchdowns = np.sum(np.diff(stances[:, 0]) > 0)
    assert touchdowns == pytest.approx(10 * 1 - 1, abs=1)


def test_switch_and_swing_times(phase):
    t = STAND_TIME + 0.1
    _, pair, t_switch, t_swing, _ = phase(t)
    assert pair == 0
    assert t_switch == pytest.approx(PERIOD / 2 - 0.1, abs=1e-12)
    assert t_swing == pytest.approx(0.1, abs=1e-12)
    _, pair, t_switch, _, _ = phase(STAND_TIME + PERIOD / 2 + 0.05)
    assert pair == 1 and t_switch == pytest.approx(PERIOD / 2 - 0.05, abs=1e-12)
