"""A command source of the user's own (``simulate(cfg, command=fn)``) replaces the scenario's
schedule: the log's command channel is what it returned, tick for tick; a bad return stops the
run with its message."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.command import CommandSource
from scalf_casadi.sim.loop import SimulationError, simulate


def profile(t: float) -> list[float]:
    """0 until 0.5 s, then yaw rate 0.2 rad/s ramped over 1 s (m/s, m/s, rad/s)."""
    return [0.0, 0.0, 0.2 * min(1.0, max(0.0, t - 0.5))]


def test_the_source_returns_new_float_arrays_and_checks_them():
    buf = [0.0, 0.0, 0.0]
    src = CommandSource(lambda t: buf)
    a = src(0.0)
    buf[0] = 1.0
    assert a[0] == 0.0 and src(0.0)[0] == 1.0 and a.dtype == float
    with pytest.raises(ValueError, match="expected 3 finite numbers"):
        CommandSource(lambda t: [0.0, 0.0])(0.0)
    with pytest.raises(ValueError, match="expected 3 finite numbers"):
        CommandSource(lambda t: [0.0, np.nan, 0.0])(0.0)
    with pytest.raises(TypeError, match="callable"):
        CommandSource([0.0, 0.0, 0.0])


@pytest.mark.slow
def test_the_log_holds_the_users_command_tick_for_tick():
    cfg = load_scenario("trot-in-place", ["duration=2.5"])
    log = simulate(cfg, command=profile)
    assert log.meta["completed"] and not log.meta["fell"]
    t_start = log["t"] - cfg.plant.timestep  # the command is read at the tick's start
    expected = np.array([profile(t) for t in t_start])
    assert_allclose(log["command"], expected, rtol=0, atol=1e-12)  # t rebuilt to 1e-16 s
    # The robot turns with the command (truth, after the 1 s ramp): within 0.05 rad/s.
    late = log["t"] >= 2.0
    assert_allclose(np.mean(log["truth_yaw_rate"][late]), 0.2, atol=0.05)


@pytest.mark.slow
def test_a_bad_command_stops_the_run_with_its_message():
    cfg = load_scenario("trot-in-place", ["duration=1.0"])
    with pytest.raises(SimulationError, match="expected 3 finite numbers") as e:
        simulate(cfg, command=lambda t: [0.0, 0.0] if t > 0.2 else [0.0, 0.0, 0.0])
    assert 150 <= e.value.log.n <= 250  # the ticks before 0.2 s are kept
