"""Fault handling inside the controller graph (so the generated C and the FMU have it too)."""

import numpy as np
import pytest

from scalf_casadi.config import ControllerConfig
from scalf_casadi.control.controller import (AUX, ESTIMATE, FAULT_KINDS, MEMORY, Controller,
                                             ControllerProblem)
from scalf_casadi.conventions import GRAVITY
from scalf_casadi.signals import SENSORS


@pytest.fixture(scope="module")
def ctl():
    return Controller(ControllerProblem.from_config(ControllerConfig()), backend="casadi")


def standing_frame(ctl, roll=0.0):
    q = ctl.problem.robot.home_joint_angles(ctl.problem.cfg.height)
    quat = [np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0]
    return SENSORS.pack(dict(quat=quat, gyro=np.zeros(3), acc=[0, 0, GRAVITY], q=q,
                             dq=np.zeros(12), tau=np.zeros(12)))


def fresh(ctl):
    from scalf_casadi.control.controller import initial_memory
    ctl.mem = initial_memory(ctl.problem.cfg)
    return ctl


def test_nan_sensor_holds_the_last_finite_value(ctl):
    fresh(ctl)
    good = standing_frame(ctl)
    ctl.step(good, np.zeros(3))
    mem_after_good = ctl.mem.copy()
    tau_ref = ctl.step(good, np.zeros(3))
    ctl.mem = mem_after_good
    bad = good.copy()
    bad[SENSORS.slice("q")][:3] = np.nan
    bad[SENSORS.slice("quat")][0] = np.inf
    tau = ctl.step(bad, np.array([np.nan, 0.0, 0.0]))
    assert np.all(np.isfinite(tau))
    np.testing.assert_allclose(tau, tau_ref, atol=1e-9)
    faults = ESTIMATE.unpack(ctl.last_estimate)["faults"]
    assert faults[FAULT_KINDS.index("sensor_not_finite")] == 1


def test_attitude_beyond_the_bound_latches_a_damped_safe_stop(ctl):
    fresh(ctl)
    frame = standing_frame(ctl, roll=np.deg2rad(40.0))
    frame[SENSORS.slice("dq")] = 1.0
    tau = ctl.step(frame, np.zeros(3))
    est = ESTIMATE.unpack(ctl.last_estimate)
    assert est["safe_stop"][0] == 1.0
    assert est["faults"][FAULT_KINDS.index("attitude_limit")] == 1
    np.testing.assert_allclose(tau, -ctl.problem.cfg.safety.damping * np.ones(12), atol=1e-9)
    tau = ctl.step(standing_frame(ctl), np.zeros(3))    # level again: the stop stays latched
    assert ESTIMATE.unpack(ctl.last_estimate)["safe_stop"][0] == 1.0


def test_failed_qp_falls_back_to_the_static_distribution(ctl):
    fresh(ctl)
    frame = standing_frame(ctl)
    mem1, _, _, aux, _ = ctl._sense(ctl.mem, frame, np.zeros(3), ctl.params)
    fallback = AUX.unpack(aux)["fallback"].reshape(4, 3)
    assert fallback[:, 2].sum() == pytest.approx(ctl.problem.cfg.trunk_mass * GRAVITY, rel=0.02)
    mem2, _ = ctl._actuate(mem1, aux, np.zeros(6), -1.0, ctl.params)
    M = MEMORY.unpack(mem2)
    np.testing.assert_allclose(M["forces"].reshape(4, 3), fallback, atol=1e-9)
    assert M["faults"][FAULT_KINDS.index("qp_failed")] == 1
