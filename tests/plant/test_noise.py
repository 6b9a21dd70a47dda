"""Sensor noise of Table 2 seen through the controller's own kinematics (FK of q, -J^-T tau).

Measured (4000 frames x 4 feet at the home stance, seed 7): foot-position error std 2.97-3.04 mm
per foot and axis for position_std = 3 mm (mean < 0.04 mm); force noise mean [-1.1, 1.1, 98.4] N
(standard error 1.6 N) and std 196.6-203.2 N per foot and axis for force_mean = 100 N,
force_std = 200 N.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.config import config_from_dict
from scalf_casadi.kinematics.leg import contact_forces_from_torques
from scalf_casadi.kinematics.robot import load_robot
from scalf_casadi.plant.scalf3 import Scalf3Plant
from scalf_casadi.signals import SENSORS

N = 4000
NOISE = dict(position_std=0.003, force_mean=100.0, force_std=200.0)
Q, TAU = SENSORS.slice("q"), SENSORS.slice("tau")


def _plant(seed=7, **noise):
    return Scalf3Plant.from_scenario(config_from_dict(dict(seed=seed, noise=noise)))


@pytest.fixture(scope="module")
def samples():
    p = _plant(**NOISE)
    frame = p.data.sensordata[p._sensor_index].copy()
    draws = np.array([p.noise.draw(p.data) for _ in range(N)])
    return frame, draws


def test_foot_position_noise_through_forward_kinematics(samples):
    robot = load_robot()
    frame, draws = samples
    q = frame[Q]
    p0 = robot.foot_positions_B(q)
    err = np.array([robot.foot_positions_B(q + dq) - p0 for dq in draws[:, Q]])  # (N, 4, 3)
    std = err.reshape(-1, 3).std(axis=0)
    np.testing.assert_allclose(std, NOISE["position_std"], rtol=0.10)
    np.testing.assert_allclose(err.std(axis=0), NOISE["position_std"], rtol=0.10)  # each foot
    assert np.abs(err.reshape(-1, 3).mean(axis=0)).max() < 1e-4


def test_contact_force_noise_through_minus_J_inverse_transpose_tau(samples):
    frame, draws = samples
    f = contact_forces_from_torques(load_robot()).map(N)
    q = np.repeat(frame[Q][:, None], N, axis=1)
    tau = frame[TAU][:, None]
    F = np.asarray(f(ca.DM(q), ca.DM(tau + draws[:, TAU].T))
                   - f(ca.DM(q), ca.DM(np.repeat(tau, N, axis=1))))
    per_axis = F.T.reshape(N, 4, 3).reshape(-1, 3)
    np.testing.assert_allclose(per_axis.mean(axis=0), [0.0, 0.0, NOISE["force_mean"]],
                               atol=0.10 * NOISE["force_mean"])
    np.testing.assert_allclose(per_axis.std(axis=0), NOISE["force_std"], rtol=0.10)


def test_noise_touches_only_q_and_tau(samples):
    _, draws = samples
    rest = np.ones(SENSORS.size, bool)
    rest[Q] = rest[TAU] = False
    assert not draws[:, rest].any()


def _stream(plant, steps=200):
    """Sensor frames of an open-loop torque sequence (independent of the sensors)."""
    rng = np.random.default_rng(1)
    out = []
    for _ in range(steps):
        out.append(plant.sensors().copy())
        assert np.array_equal(plant.sensors(), out[-1])  # one draw per step
        plant.step(rng.uniform(-50.0, 50.0, 12))
    return np.array(out), plant.data.qpos.copy()


def test_same_seed_same_stream_and_physics_untouched():
    a, qa = _stream(_plant(seed=3, **NOISE))
    b, qb = _stream(_plant(seed=3, **NOISE))
    c, qc = _stream(_plant(seed=4, **NOISE))
    clean, q0 = _stream(Scalf3Plant(config_from_dict({}).plant))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[:, Q], c[:, Q])
    # the physics never sees the noise
    np.testing.assert_array_equal(qa, q0)
    np.testing.assert_array_equal(qc, q0)
    rest = np.ones(SENSORS.size, bool)
    rest[Q] = rest[TAU] = False
    np.testing.assert_array_equal(a[:, rest], clean[:, rest])
    # reset restarts the stream
    p = _plant(seed=3, **NOISE)
    _stream(p, 10)
    p.reset()
    np.testing.assert_array_equal(_stream(p)[0], a)


def test_noise_off_gives_the_plain_sensor_frames():
    p = _plant()
    assert p.noise is None
    np.testing.assert_array_equal(p.sensors(), p.data.sensordata[p._sensor_index])
    plain, _ = _stream(Scalf3Plant(config_from_dict({}).plant))
    np.testing.assert_array_equal(_stream(p)[0], plain)
