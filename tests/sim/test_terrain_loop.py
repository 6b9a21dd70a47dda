"""Closed-loop trots on inclined ground (issue 10), assertions on ground truth.

The controller is not told the terrain; it estimates the plane through its stance feet
(estimation/terrain.py). Figures about the terrain come from sim/terrain_metrics.py. Nothing was
tuned on these runs (the estimator's time constant, the foothold's gravity-line shift and the
contact test were set from the physics and checked on slope-up at 4-5 s while developing).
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


def check_terrain_run(m, v_cmd):
    t = m["terrain"]
    assert not m["fell"] and m["completed"]
    assert t["roll_deg"]["rms"] < 2.0 and t["pitch_deg"]["rms"] < 2.0
    assert t["slope_error_deg"]["rms"] < 1.0
    v = np.array(t["velocity_mps"]["mean"])
    speed = np.hypot(*v_cmd)
    if speed > 0:
        assert np.linalg.norm(v - v_cmd) <= 0.15 * speed
    else:
        assert np.linalg.norm(v) < 0.05


def test_slope_up():
    _, m = run("slope-up", "duration=6")
    check_terrain_run(m, (0.3, 0.0))
    assert m["terrain"]["slope_deg"]["estimate"] == pytest.approx(15.0, abs=1.0)
    # the trunk follows the terrain's pitch (nose up 15 deg in W)
    assert m["pitch_deg"]["rms"] == pytest.approx(15.0, abs=1.0)
    assert abs(m["terrain"]["height_m"]["mean"] - 0.7) < 0.02


def test_slope_side():
    _, m = run("slope-side", "duration=5")
    check_terrain_run(m, (0.0, 0.0))
    assert m["terrain"]["slope_deg"]["estimate"] == pytest.approx(10.0, abs=1.0)
    assert m["roll_deg"]["rms"] == pytest.approx(10.0, abs=1.0)


def test_ramp():
    """The scenario as shipped (16 s): the whole robot crosses both kinks. Across a kink the
    plane under the hips (the truth) and any plane through the feet differ by ~1 deg: the
    overall rms is 0.97 deg, 0.32 deg while the four hips stand on one piece."""
    log, m = run("ramp")
    check_terrain_run(m, (0.3, 0.0))
    assert m["terrain"]["slope_error_deg"]["rms_sections"] < 0.5
    # the trunk got to the upper flat part with all four hips (rise 0.32 m)
    assert log["truth_p_W"][-1, 0] > 3.0 + 0.6
    assert log["truth_p_W"][-1, 2] == pytest.approx(0.7 + 1.5 * np.tan(np.radians(12.0)),
                                                    abs=0.03)


def test_payload_identification_holds_the_height_on_the_slope():
    """80 kg loaded at 3 s on 15 deg (slope-payload): with eq. 23-24 the trunk sags < 1 cm once
    identified, without it > 2 cm (docs/terrain.md: 0.08 against 2.50 cm)."""
    sag = {}
    for on in ("true", "false"):
        log, m = run("slope-payload", "duration=10", f"controller.identify_payload={on}")
        assert not m["fell"]
        late = log["t"] > 9.0
        sag[on] = float(np.mean(log["truth_height"][late]) - 0.7)
    assert abs(sag["true"]) < 0.01
    assert sag["false"] < -0.02


def test_wrench_estimator_on_the_slope():
    """Issue 10: the 80 kg of slope-payload with the wrench estimator, 3 s after the load: the
    mass within 1.5 kg (measured 80.02: eq. 20 at the contact point; at the sphere centre the
    slope's tangential forces read as +1.7 % support) and the CoM within 0.4 cm of the truth
    (measured [0.08, 0.03] cm: the payload's height in c_z; without it c_x is off by
    dz tan 15 deg = 0.6 cm), the trunk's height within 1 cm."""
    log, m = run("slope-payload", 'controller.com.method="wrench"', "duration=6")
    assert not m["fell"]
    assert log["est_m_pyl"][-1] == pytest.approx(80.0, abs=1.5)
    late = log["t"] > 5.0
    err = np.median(np.abs(log["est_com"][late] - log["truth_com"][late]), axis=0)
    assert np.all(err < 0.004), err
    assert abs(np.mean(log["truth_height"][late]) - 0.7) < 0.01
