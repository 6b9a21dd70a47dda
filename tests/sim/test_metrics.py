"""compute_metrics on synthetic logs with answers known in closed form (see tests/conftest.py)."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from scalf_casadi.config import ScenarioConfig
from scalf_casadi.sim import metrics as M
from scalf_casadi.sim.log import RunLog

CFG = ScenarioConfig(name="synthetic")
TOL = dict(rtol=0, atol=1e-9)


@pytest.fixture
def m(make_log):
    return M.compute_metrics(make_log(), CFG)


def test_outcome(m):
    assert m["scenario"] == "synthetic"
    assert m["fell"] is False and m["completed"] is True
    assert math.isnan(m["fall_time_s"])
    assert_allclose([m["sim_time_s"], m["wall_time_s"], m["real_time_factor"]], [4.0, 0.5, 8.0],
                    **TOL)


def test_attitude_uses_truth_after_window(m):
    assert_allclose(m["roll_deg"]["rms"], math.sqrt(2.0), **TOL)  # 2 deg amplitude / sqrt(2)
    assert_allclose(m["roll_deg"]["max_abs"], 2.0, **TOL)
    assert_allclose([m["pitch_deg"]["rms"], m["pitch_deg"]["max_abs"]], [1.5, 1.5], **TOL)


def test_height(m):
    h = m["height_m"]
    assert_allclose([h["mean"], h["nominal"], h["max_abs_error"]], [0.7, 0.7, 0.02], **TOL)


def test_velocity_tracking_against_applied_command(m):
    v = m["velocity_mps"]
    assert_allclose(v["mean"], [0.5, 0.2], **TOL)
    assert_allclose(v["rms_error"], [0.1 / math.sqrt(2.0), 0.2], **TOL)
    assert_allclose([m["yaw_rate_radps"]["mean"], m["yaw_rate_radps"]["command"]], [0.25, 0.3],
                    **TOL)


def test_estimation_error(m):
    e = m["estimation_error"]
    assert_allclose(e["velocity_rms_mps"], [0.03, 0.04], **TOL)
    assert_allclose(e["height_rms_m"], 0.01, **TOL)


def test_timings(m):
    # tick_us: 1..100, each 40 times -> median 50.5, p99 (linear) 99.01;
    # mpc_solve_us: 1..400 -> median 200.5, p99 = 1 + 0.99 * 399.
    assert_allclose(list(m["controller_tick_us"].values()), [50.5, 99.01], **TOL)
    assert_allclose(list(m["plant_step_us"].values()), [11.0, 11.0], **TOL)
    assert_allclose(list(m["mpc_solve_us"].values()), [200.5, 1 + 0.99 * 399], **TOL)


def test_plain_json_types(m):
    text = M.metrics_json(m)
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    assert back["fall_time_s"] is None
    assert isinstance(back["velocity_mps"]["mean"], list)

    def plain(v):
        if isinstance(v, dict):
            return all(plain(x) for x in v.values())
        if isinstance(v, list):
            return all(plain(x) for x in v)
        return type(v) in (float, int, bool, str)

    assert plain(m), "compute_metrics must return plain floats, ints (counts), bools, strings and lists"


def test_window_constants_are_documented():
    assert (M.ATTITUDE_WINDOW_S, M.HEIGHT_WINDOW_S, M.VELOCITY_WINDOW_S) == (1.0, 1.0, 2.0)
    for name in ("ATTITUDE_WINDOW_S", "VELOCITY_WINDOW_S", "ESTIMATION_WINDOW_S"):
        assert name in M.__doc__


@pytest.mark.parametrize("duration", [0.0, 0.5, 1.5])
def test_short_runs_give_null_not_errors(make_log, duration):
    log = make_log(duration=duration, sim_time_s=duration)
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")  # no "mean of empty slice"
        m = M.compute_metrics(log, CFG)
    back = json.loads(M.metrics_json(m))
    assert back["velocity_mps"]["mean"] == [None, None]
    assert back["yaw_rate_radps"]["mean"] is None
    if duration < 1.0:
        assert back["roll_deg"]["rms"] is None and back["height_m"]["mean"] is None
        assert back["estimation_error"]["velocity_rms_mps"] == [None, None]
    else:
        assert_allclose(back["pitch_deg"]["rms"], 1.5, **TOL)
    assert back["height_m"]["nominal"] == 0.7


def test_empty_log_without_meta():
    log = RunLog(capacity=0)
    m = M.compute_metrics(log, CFG)
    back = json.loads(M.metrics_json(m))
    assert back["fell"] is False and back["completed"] is False
    assert back["real_time_factor"] is None and back["mpc_solve_us"]["median"] is None
    assert back["height_m"]["nominal"] == CFG.controller.height  # fallback without meta


def test_fall_and_saved_log_round_trip(make_log, tmp_path):
    log = make_log(fell=True, fall_time_s=3.2, reason="fell")
    log.save(tmp_path / "log.npz")
    m = M.compute_metrics(RunLog.load(tmp_path / "log.npz"), CFG)
    assert m["fell"] is True and m["fall_time_s"] == 3.2
    assert M.metrics_json(m) == M.metrics_json({**M.compute_metrics(log, CFG)})
