"""Closed loop on robots of example-robot-data (``robot.name``): the cases of
:mod:`scalf_casadi.report.robots`, short runs, ideal sensing, the robot's preset (Scalf-III's
gains scaled by Froude similarity, nothing tuned per robot).

Asserted on ground truth: no fall in place, forward at half the natural speed and turning; roll
and pitch rms < 1 deg; forward speed and yaw rate within 15 %; the CoM (the whole robot's, legs
included) found within 1 cm, or 1 % of the trunk length below 1 m; a payload of 20 % of the mass
identified within 5 %.

Known misses would be marked ``xfail`` (strict) with their measured figures; none today (the
legs' configuration in the wrench balance and the torque-offset calibration's fix: docs/robots.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.report.robots import com_tolerance, robot_cases
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics

pytestmark = pytest.mark.slow

ROBOTS = ("hyq", "b1", "b1-z1", "go2")
TROT_S, COM_S, PAYLOAD_S, LOAD_AT_S = 5.0, 6.0, 7.0, 2.5

COM_XFAIL: dict[str, str] = {}
"""None since the split switch guard (controller.wrench.heavy_legs): b1, b1-z1 and go2 read
0.33 / 0.31 / 0.24 cm (8 s runs, scripts/robots_table.py) against 0.65 / 0.65 / 0.38 cm."""
PAYLOAD_XFAIL: dict[str, str] = {}
"""None since the wrench event test arms per stance pair once its baseline is learnt (a later
fix): the false 'unload' at the trot start that left B1-Z1 and Go2 13 % low is gone."""
REALISTIC_SMOKE = ("go1", "anymal_c")
"""Two electric robots under their realistic preset (a Unitree current-loop drive, ANYmal's
series-elastic drive): a short trot in place each (every robot and case:
scripts/robots_table.py)."""


def _run(name: str, case: str, duration: float):
    rc = robot_cases(name, duration=duration, payload_time=LOAD_AT_S)[case]
    log = simulate(rc.cfg)
    return rc, compute_metrics(log, rc.cfg)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("case", ["in-place", "forward", "turn"])
def test_trots_without_falling(name, case):
    rc, m = _run(name, case, TROT_S)
    assert not m["fell"] and m["completed"]
    assert m["roll_deg"]["rms"] < 1.0 and m["pitch_deg"]["rms"] < 1.0
    assert abs(m["height_m"]["mean"] - rc.cfg.controller.height) < 0.03 * rc.cfg.controller.height
    cmd = rc.cfg.command.velocity
    if case == "forward":
        assert m["velocity_mps"]["mean"][0] == pytest.approx(cmd[0], rel=0.15)
    elif case == "turn":
        assert m["yaw_rate_radps"]["mean"] == pytest.approx(cmd[2], rel=0.15)
    else:
        assert np.hypot(*m["velocity_mps"]["mean"]) < 0.05 * rc.cfg.controller.height


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    reason=COM_XFAIL[n], strict=True)) if n in COM_XFAIL else n for n in ROBOTS])
def test_finds_an_offset_com(name):
    rc, m = _run(name, "com", COM_S)
    assert not m["fell"]
    assert max(m["com"]["error_cm"]) / 100.0 < com_tolerance(name)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    reason=PAYLOAD_XFAIL[n], strict=True)) if n in PAYLOAD_XFAIL else n for n in ROBOTS])
def test_identifies_a_payload_of_a_fifth_of_its_mass(name):
    rc, m = _run(name, "payload", PAYLOAD_S)
    assert not m["fell"]
    assert m["payload"]["true_kg"] == pytest.approx(rc.cfg.payload.mass)
    assert m["payload"]["error_pct"] < 5.0


@pytest.mark.parametrize("name", REALISTIC_SMOKE)
def test_electric_robot_trots_under_its_realistic_preset(name):
    rc = robot_cases(name, duration=3.0, realism="realistic")["in-place"]
    assert rc.cfg.plant.actuators.time_constant > 0 and rc.cfg.plant.sensors.torque_noise > 0
    m = compute_metrics(simulate(rc.cfg), rc.cfg)
    assert not m["fell"] and m["completed"]
    assert m["roll_deg"]["rms"] < 1.0 and m["pitch_deg"]["rms"] < 1.0
    assert abs(m["height_m"]["mean"] - rc.cfg.controller.height) < 0.05 * rc.cfg.controller.height
