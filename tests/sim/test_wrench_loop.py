"""Closed loop with ``controller.com.method = "wrench"`` (issue 9): the wrench estimator drives
the MPC, the footholds and the stand; ``paper`` keeps the paper's eq. 17-24 values bit for bit.
Short real simulations, ideal plant; ground truth only in the assertions."""

import numpy as np
import pytest

from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import (CTRL_PARAMS, ESTIMATE, MEMORY, Controller,
                                             ControllerProblem)
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics

pytestmark = pytest.mark.slow

WRENCH = 'controller.com.method="wrench"'


def run(name, *overrides):
    cfg = load_scenario(name, list(overrides))
    log = simulate(cfg)
    return log, compute_metrics(log, cfg)


def test_method_selects_the_estimate_and_paper_keeps_its_values():
    """One controller_sense call on a mid-trot memory: with com_method = 0 the estimate, the MPC
    input's CoM and mass delta are exactly the paper estimator's memory; with 1 the wrench's."""
    cfg = load_scenario("com-offset", ["duration=1.2", "controller.backend=\"casadi\""])
    ctrl = Controller(ControllerProblem.from_scenario(cfg))
    from scalf_casadi.plant.scalf3 import Scalf3Plant
    from scalf_casadi.sim.loop import applied_command
    plant = Scalf3Plant.from_scenario(cfg)
    for _ in range(600):   # stand + first steps
        tau = ctrl.step(plant.sensors(), applied_command(cfg, plant.time))
        plant.step(tau)
    sensors, cmd = plant.sensors(), applied_command(cfg, plant.time)
    sense = ctrl.functions[0]
    outs = {}
    for method in (0.0, 1.0):
        p = ctrl.params.copy()
        p[CTRL_PARAMS.index("com_method")] = method
        mem1, mpc_in, _, _, est = (np.asarray(x).ravel()
                                   for x in sense(ctrl.mem, sensors, cmd, p))
        outs[method] = (MEMORY.unpack(mem1), mpc_in, ESTIMATE.unpack(est))
    M, mpc_in, E = outs[0.0]
    assert np.array_equal(E["r_com"], M["r_com"])
    assert np.array_equal(E["m_pyl"], M["m_pyl"]) and np.array_equal(E["m_r"], M["m_r"])
    assert np.array_equal(mpc_in[-4:-1], M["r_com"])          # MPC_INPUT ends r_com, delta m
    assert mpc_in[-1] == (M["m_r"] + M["m_pyl"] - cfg.controller.trunk_mass)[0]
    M1, mpc_in1, E1 = outs[1.0]
    assert np.array_equal(E1["r_com"][:2], E1["wrench_c"])
    assert mpc_in1[-1] == pytest.approx(E1["wrench_m"][0] - cfg.controller.trunk_mass, abs=1e-9)
    # The paper's memory evolves the same whichever method is selected (bit for bit).
    assert np.array_equal(M1["com_window"], M["com_window"])


def test_wrench_com_offset_converges_in_the_band():
    log, m = run("com-offset", "duration=3", WRENCH)
    assert not m["fell"] and m["completed"]
    # measured: in the band from 0.10 s (during the stand), errors [0.13, 0.07] cm, sigma 0.06
    assert m["com"]["convergence_time_s"] < 1.5
    assert m["com"]["error_cm"][0] < 0.5 and m["com"]["error_cm"][1] < 0.5
    sigma = m["com"]["sigma_cm"]
    assert 0.0 < sigma[0] < 0.5 and 0.0 < sigma[1] < 0.5
    assert m["events"] == [] and m["false_events"] == []
    assert m["com"]["method"] == "wrench"


def test_wrench_identifies_a_payload_at_an_untold_position():
    """80 kg at [0.2, -0.15] (not the cabin: the wrench method is told no position)."""
    log, m = run("payload", "duration=4", WRENCH, "payload.mass=80.0",
                 "payload.position=[0.2, -0.15]", "payload.load_time=2.0",
                 "plant.com_offset=[0.05, 0.04, 0.0]")
    assert not m["fell"]
    # measured: one load, onset 2.051 s, confirmed 2.256 s; 79.98 kg, position within 0.09 cm
    loads = [e for e in m["events"] if e["kind"] == "load"]
    assert len(loads) == 1 and m["false_events"] == []
    assert -0.05 <= loads[0]["time_s"] - 2.0 <= 0.3
    assert m["payload"]["estimate_kg"] == pytest.approx(80.0, rel=0.03)
    assert m["payload"]["position_error_m"] < 0.03


def test_wrench_pendulum_strike_is_an_impact_not_a_load():
    log, m = run("pendulum", "duration=3.5", WRENCH, "pendulum.impacts=[{time=1.5, "
                 "direction=\"left\"}]")
    assert not m["fell"]
    kinds = [e["kind"] for e in m["events"]]
    assert "load" not in kinds and "unload" not in kinds
    t = log["t"]
    err = np.abs(log["est_com"] - log["truth_com"])
    late = t > 3.0   # strike at ~2 s; back within 1 s (measured: one impact at 1.97 s, no
    # load; errors after 3 s at most [0.15, 0.12] cm)
    assert np.all(err[late] < np.array([0.006, 0.005]))


def test_switches_keep_the_nominal_mass_and_com_with_the_wrench_method():
    """Issue 10: ``controller.identify_payload = false`` keeps the MPC's mass at trunk_mass (no
    payload) and ``controller.adapt_com = false`` its CoM at [0, 0, c_z] with the wrench method
    too, while the wrench filters still run (their log channels find the load and the CoM)."""
    log, m = run("payload", WRENCH, "duration=5", "payload.load_time=2.5",
                 "controller.identify_payload=false", "controller.adapt_com=false")
    assert not m["fell"]
    np.testing.assert_array_equal(log["est_m_r"], 300.0)
    np.testing.assert_array_equal(log["est_m_pyl"], 0.0)
    np.testing.assert_array_equal(log["est_com"], 0.0)
    # the filters: 300 + 60 kg carried at the end, the CoM moved towards [0.09, -0.07] and the
    # cabin (truth at the end [0.16, -0.03] m)
    assert log["wrench_m"][-1] == pytest.approx(360.0, abs=6.0)
    assert log["wrench_com"][-1, 0] > 0.05
