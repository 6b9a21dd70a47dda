"""Closed-loop trots in MuJoCo with physical assertions (issue: closed-loop trot).

Each run is a real simulation of the plant with the controller reading sensors only; the
assertions are on ground truth. Durations are short for CI but cover many gait cycles.
"""

import numpy as np
import pytest

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics

pytestmark = pytest.mark.slow


def run(name, *overrides):
    cfg = load_scenario(name, list(overrides))
    log = simulate(cfg)
    return log, compute_metrics(log, cfg)


@pytest.fixture(scope="module")
def in_place():
    return run("trot-in-place", "duration=8")


def test_trot_in_place_is_level_and_still(in_place):
    log, m = in_place
    assert not m["fell"] and m["completed"]
    assert m["roll_deg"]["rms"] < 1.0 and m["pitch_deg"]["rms"] < 1.0
    assert abs(m["height_m"]["mean"] - m["height_m"]["nominal"]) < 0.02
    assert np.hypot(*m["velocity_mps"]["mean"]) < 0.05
    # it really trots: every foot carries about half the weight on average, and lifts off
    fz = log["truth_fz"][log["t"] > 1.0]
    assert np.all((fz < 1.0).mean(axis=0) > 0.4)


def test_state_estimate_tracks_truth(in_place):
    log, m = in_place
    assert max(m["estimation_error"]["velocity_rms_mps"]) < 0.05
    assert m["estimation_error"]["height_rms_m"] < 0.01


@pytest.mark.parametrize("name, v_cmd", [("trot-forward", (0.5, 0.0)),
                                         ("trot-sideways", (0.0, 0.2))])
def test_velocity_tracking(name, v_cmd):
    _, m = run(name, "duration=8")
    assert not m["fell"]
    mean = np.array(m["velocity_mps"]["mean"])
    axis = int(np.argmax(np.abs(v_cmd)))
    assert abs(mean[axis] - v_cmd[axis]) <= 0.1 * abs(v_cmd[axis])
    assert abs(mean[1 - axis]) < 0.05
    assert m["roll_deg"]["rms"] < 1.0 and m["pitch_deg"]["rms"] < 1.0


def test_turn_completes():
    log, m = run("turn", "duration=8")
    assert not m["fell"]
    assert m["yaw_rate_radps"]["mean"] == pytest.approx(0.3, rel=0.15)
    assert abs(np.unwrap(log["truth_rpy"][:, 2])[-1]) > 1.0  # rad turned in 8 s


def test_com_offset_without_adaptation_drifts_but_stands(in_place):
    """Sec. III: an unknown CoM offset tilts the trunk and drives it sideways; no fall."""
    _, ref = in_place
    # adapt_com / identify_payload switch either estimator's values off the MPC (the wrench
    # method's since issue 10: tests/sim/test_wrench_loop.py); the baseline names the tuned variant of the paper's.
    _, m = run("trot-in-place", "duration=8", "plant.com_offset=[0.15, -0.08, 0.0]",
               'controller.com.method="paper-tuned"', "controller.adapt_com=false",
               "controller.identify_payload=false")
    assert not m["fell"]
    assert m["roll_deg"]["rms"] > 3 * ref["roll_deg"]["rms"]
    assert np.hypot(*m["velocity_mps"]["mean"]) > 0.1


def test_com_offset_is_found_and_compensated():
    """Sec. V-A: the CoM [0.15, -0.08] m is found online (eq. 17, 19-22) within 1 cm, and the
    attitude and drift of the uncompensated baseline drop."""
    log, m = run("trot-in-place", "duration=16", "plant.com_offset=[0.15, -0.08, 0.0]")
    assert not m["fell"]
    late = log["t"] > 14.0
    err = np.abs(log["est_com"][late] - log["truth_com"][late])
    assert np.median(err[:, 0]) < 0.01 and np.median(err[:, 1]) < 0.01, np.median(err, axis=0)
    assert m["roll_deg"]["rms"] < 1.0 and m["pitch_deg"]["rms"] < 1.0
    assert np.hypot(*m["velocity_mps"]["mean"]) < 0.05


def test_payload_loaded_while_trotting_is_identified():
    """Sec. V-E: a 60 kg payload put into the cabin while trotting is detected within 1 s and
    identified within 10 %; the gait never stops. (The paper method's settled test and its four
    gait cycles of samples identify this cell 8.5 s after the load, hence the scenario's 20 s.)"""
    log, m = run("payload")
    assert not m["fell"]
    assert m["payload"]["error_pct"] < 10.0, m["payload"]
    assert 0.0 <= m["payload"]["detected_at_s"] - 10.0 <= 1.0
    stance = log["stance"][log["t"] > 1.0]
    assert np.all(np.abs(np.diff(stance, axis=0)).sum(axis=0) > 20)  # every leg keeps stepping


def test_pendulum_impacts_are_survived():
    """Sec. V-A: 50 kg bob from 0.7 m, lateral and longitudinal hits; no fall, and the CoM
    estimate is back within 1 cm of the truth 3 s after the last hit."""
    log, m = run("pendulum")
    assert not m["fell"]
    last_hit = 14.0 + 0.5  # the scenario's last release plus the bob's fall (~0.5 s)
    t = log["t"]
    back = t > last_hit + 3.0
    err = np.abs(log["est_com"][back] - log["truth_com"][back])
    assert np.median(err, axis=0).max() < 0.01, np.median(err, axis=0)


def test_injected_faults_are_survived_and_counted():
    """Issue 5: a 20 ms NaN burst, a 50 ms one-leg dropout and forced QP failures while
    trotting at 0.5 m/s: the robot keeps going and every fault is counted."""
    _, m = run("trot-forward", "duration=8", "faults.nan_burst_start=3.0",
               "faults.dropout_start=4.0", 'faults.dropout_leg="RR"',
               "faults.qp_failure_times=[5.0, 5.01, 5.02, 6.0]")
    assert not m["fell"]
    assert m["faults"]["sensor_not_finite"] == 20 + 50
    assert m["faults"]["qp_failed"] == 4
    assert not m["faults"]["safe_stop"]
    assert m["roll_deg"]["max_abs"] < 3.0 and m["pitch_deg"]["max_abs"] < 3.0
