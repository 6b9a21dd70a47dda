"""Realistic sensing and actuation (plant/actuators.py, plant/sensing.py), element by element.

Each element is checked against its specification: the torque step shows the delay and the lag
(time constant fitted from the response), the rate limit, friction in the joint but not in the
torque sensor, sensor biases within their bounds and noise at its std on a held static pose,
the gyro bias growing as a random walk over many seeds, encoder quantisation, the missing quat
and dq blocks, and the ideal keys leaving the plant bit for bit as it was.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scalf_casadi.config import ActuatorConfig, SensorConfig, config_from_dict
from scalf_casadi.conventions import JOINT_NAMES
from scalf_casadi.plant.actuators import ActuatorDynamics
from scalf_casadi.plant.scalf3 import Scalf3Plant
from scalf_casadi.plant.sensing import SensorErrors
from scalf_casadi.signals import SENSORS

DT = 0.001

QUAT, GYRO, ACC = SENSORS.slice("quat"), SENSORS.slice("gyro"), SENSORS.slice("acc")
Q, DQ, TAU = SENSORS.slice("q"), SENSORS.slice("dq"), SENSORS.slice("tau")
CALF = JOINT_NAMES.index("FL_calf_joint")


def _plant(seed=0, actuators=None, sensors=None, **data):
    plant = dict(actuators=actuators or {}, sensors=sensors or {})
    return Scalf3Plant.from_scenario(config_from_dict(dict(seed=seed, plant=plant, **data)))


def _raw(p: Scalf3Plant) -> np.ndarray:
    """MuJoCo's exact sensor frame (no sensor model)."""
    return p.data.sensordata[p._sensor_index].copy()


def _step_response(cfg: ActuatorConfig, height: float, n_before=10, n_after=80) -> np.ndarray:
    """Outputs (n_before + n_after, 12) for a command step of ``height`` on every joint at
    step ``n_before`` (limits: the MJCF's)."""
    limits = np.array([[-800, 800], [-1500, 1500], [-1500, 1500]] * 4, dtype=float)
    act = ActuatorDynamics(cfg, DT, limits)
    cmd = np.zeros(12)
    out = [act.step(cmd).copy() for _ in range(n_before)]
    cmd[:] = height
    out += [act.step(cmd).copy() for _ in range(n_after)]
    return np.array(out)


def test_torque_step_shows_the_delay_and_the_lag():
    T, delay, h = 0.010, 0.002, 300.0
    y = _step_response(ActuatorConfig(time_constant=T, delay=delay), h)[:, CALF]
    k0 = 10
    assert np.all(y[: k0 + 2] == 0.0)  # 2 steps of delay: nothing moves
    assert y[k0 + 2] > 0.0
    n = np.arange(1, 50)  # n-th step after the delay ends at t = n dt
    resp = y[k0 + 1 + n]
    np.testing.assert_allclose(resp, h * (1 - np.exp(-n * DT / T)), rtol=1e-12)
    # the time constant fitted from the response (log-linear least squares)
    slope = np.polyfit(n * DT, np.log(1 - resp / h), 1)[0]
    assert abs(-1 / slope - T) < 0.05 * T
    # 63.2 % is reached one time constant after the delay
    assert abs(np.argmax(y >= (1 - np.exp(-1)) * h) - (k0 + 1 + T / DT)) <= 1


def test_torque_rate_limit():
    # 50 /s x 1500 N m x 1 ms = 75 N m per step on the calf; 800 N m x 50 /s x 1 ms = 40 N m
    y = _step_response(ActuatorConfig(rate_limit=50.0), 1200.0)
    dy = np.diff(y, axis=0)
    assert dy[:, CALF].max() == pytest.approx(75.0, rel=1e-12)
    assert dy[:, 0].max() == pytest.approx(40.0, rel=1e-12)
    assert np.argmax(y[:, CALF] >= 1200.0) == 10 + 1200 / 75 - 1  # 16 steps to the top
    assert y[-1, 0] == 800.0  # the hip stops at its torque limit


def test_torque_limit_and_no_windup():
    y = _step_response(ActuatorConfig(time_constant=0.005), 5000.0, n_after=200)
    assert y[:, CALF].max() == 1500.0
    limits = np.array([[-800, 800], [-1500, 1500], [-1500, 1500]] * 4, dtype=float)
    act = ActuatorDynamics(ActuatorConfig(time_constant=0.005), DT, limits)
    for _ in range(50):
        act.step(np.full(12, 5000.0))
    out = act.step(np.zeros(12))  # from the limit, the lag starts at once (no wound-up state)
    assert out[CALF] == pytest.approx(1500.0 * np.exp(-DT / 0.005), rel=1e-12)


def test_plant_applies_the_actuator_output_and_the_sensor_reads_it(held):
    held = held(plant=dict(actuators=dict(time_constant=0.01, delay=0.002)))
    p = held.plant
    cmd, applied, sensed = [], [], []
    for k in range(60):
        tau = held.tau() + (200.0 if k >= 20 else 0.0)
        p.step(tau)
        cmd.append(tau)
        applied.append(p.actuator_torque())
        sensed.append(p.sensors()[TAU])
    applied, sensed = np.array(applied), np.array(sensed)
    np.testing.assert_array_equal(sensed, applied)           # the load cell reads the output
    np.testing.assert_array_equal(p.data.ctrl[p.actuator_ids], applied[-1])
    assert np.abs(applied[21] - np.array(cmd)[21]).max() > 150.0  # the step has not arrived


def test_friction_acts_on_the_joint_but_not_in_the_torque_sensor(held):
    coulomb, viscous = 40.0, 30.0
    held = held(plant=dict(actuators=dict(coulomb_friction=coulomb, viscous_friction=viscous)))
    p = held.plant
    ideal = _plant()
    dof = p.model.jnt_dofadr[p.model.joint("FL_calf_joint").id]
    assert p.model.dof_frictionloss[dof] == coulomb
    assert p.model.dof_damping[dof] == ideal.model.dof_damping[dof] + viscous
    n_slide = 0
    while p.time < 1.0:
        wiggle = np.zeros(12)
        wiggle[CALF] = 300.0 * np.sin(2 * np.pi * 3.0 * p.time)
        tau = held.tau() + wiggle
        v = p.data.qvel[dof]  # the velocity the step's forces are computed at
        p.step(tau)
        d = p.data
        np.testing.assert_array_equal(p.sensors()[TAU], d.actuator_force[p.actuator_ids])
        rows = np.flatnonzero((d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
                              & (d.efc_id[: d.nefc] == dof))
        assert rows.size == 1  # MuJoCo's dry-friction row of this joint
        f_dry = d.efc_force[rows[0]]
        assert abs(f_dry) <= coulomb * (1 + 1e-6)
        if abs(v) > 0.15:  # sliding: the full Coulomb force, against the motion
            n_slide += 1
            assert -np.sign(v) * f_dry > 0.95 * coulomb
    assert n_slide > 100
    np.testing.assert_allclose(d.qfrc_passive[dof], -v * p.model.dof_damping[dof],
                               rtol=1e-9, atol=1e-9)  # viscous: model damping + the added


REALISTIC = dict(torque_noise=0.01, torque_bias=0.005, gyro_noise_density=4.4e-5,
                 gyro_bias=1.2e-3, accel_noise_density=1.0e-3, accel_bias=2.0e-2)


@pytest.fixture
def static_errors(held):
    """Measured minus exact frames (N, SENSORS.size) on a held pose, and the plant."""
    held = held(seed=3, plant=dict(sensors=REALISTIC))
    p = held.plant
    err = []
    for _ in range(4000):
        err.append(p.sensors() - _raw(p))
        p.step(held.tau())
    return np.array(err), p


def test_static_pose_sensor_biases_within_bounds_and_noise_std(static_errors):
    err, p = static_errors
    se = p.sensor_errors
    limit = np.abs(p.ctrl_range).max(axis=1)
    n = len(err)
    # torque: bias within +- 0.5 % of the limit, white std 1 % of the limit (10 %)
    assert np.all(np.abs(se.torque_bias) <= REALISTIC["torque_bias"] * limit)
    std = REALISTIC["torque_noise"] * limit
    np.testing.assert_allclose(err[:, TAU].mean(axis=0), se.torque_bias,
                               atol=4 * std.max() / np.sqrt(n))
    np.testing.assert_allclose(err[:, TAU].std(axis=0), std, rtol=0.10)
    # IMU: biases within their bounds (no walk configured: constant), white std from the density
    assert np.all(np.abs(se.gyro_bias) <= REALISTIC["gyro_bias"])
    assert np.all(np.abs(se.accel_bias) <= REALISTIC["accel_bias"])
    for block, bias, density in ((GYRO, se.gyro_bias, REALISTIC["gyro_noise_density"]),
                                 (ACC, se.accel_bias, REALISTIC["accel_noise_density"])):
        sigma = density / np.sqrt(DT)
        np.testing.assert_allclose(err[:, block].std(axis=0), sigma, rtol=0.10)
        np.testing.assert_allclose(err[:, block].mean(axis=0), bias, atol=4 * sigma / np.sqrt(n))
    # nothing else is touched
    assert np.all(err[:, Q] == 0) and np.all(err[:, DQ] == 0) and np.all(err[:, QUAT] == 0)


def test_biases_are_drawn_uniformly_within_their_bounds():
    limit = np.full(12, 1000.0)
    cfg = SensorConfig(torque_bias=0.005, gyro_bias=1e-3, accel_bias=2e-2)
    tb = np.array([SensorErrors(cfg, DT, limit, s).torque_bias for s in range(300)]).ravel()
    gb = np.array([SensorErrors(cfg, DT, limit, s).gyro_bias for s in range(300)]).ravel()
    assert np.abs(tb).max() <= 5.0 and np.abs(gb).max() <= 1e-3
    # uniform on [-b, b]: std b / sqrt(3), both signs
    assert np.std(tb) == pytest.approx(5.0 / np.sqrt(3), rel=0.10)
    assert np.std(gb) == pytest.approx(1e-3 / np.sqrt(3), rel=0.10)


def test_gyro_and_accel_bias_drift_as_a_random_walk():
    K_g, K_a, n_seeds = 1e-3, 2e-3, 400
    cfg = SensorConfig(gyro_bias_walk=K_g, accel_bias_walk=K_a)
    checkpoints = (100, 400, 1600)
    bg = np.zeros((len(checkpoints), n_seeds, 3))
    ba = np.zeros_like(bg)
    for s in range(n_seeds):
        e = SensorErrors(cfg, DT, np.ones(12), s)
        assert np.all(e.gyro_bias == 0)  # no initial bias configured
        for k in range(1, checkpoints[-1] + 1):
            e.advance()
            if k in checkpoints:
                i = checkpoints.index(k)
                bg[i, s], ba[i, s] = e.gyro_bias, e.accel_bias
    for i, k in enumerate(checkpoints):
        # variance K^2 t grows linearly in time; 1200 samples: std of a variance estimate 4 %
        assert bg[i].var() == pytest.approx(K_g**2 * k * DT, rel=0.15)
        assert ba[i].var() == pytest.approx(K_a**2 * k * DT, rel=0.15)
        assert abs(bg[i].mean()) < 4 * K_g * np.sqrt(k * DT / bg[i].size)
    # independent increments: the late increment is uncorrelated with the early walk
    inc = (bg[2] - bg[1]).ravel()
    assert abs(np.corrcoef(bg[0].ravel(), inc)[0, 1]) < 0.1


def test_encoder_quantisation():
    res = 2 * np.pi / 2**16
    p = _plant(sensors=dict(encoder_resolution=res))
    for _ in range(20):
        p.step(np.zeros(12))
    q, q_true = p.sensors()[Q], _raw(p)[Q]
    np.testing.assert_allclose(q / res, np.rint(q / res), atol=1e-9)  # whole counts
    assert np.all(np.abs(q - q_true) <= res / 2 + 1e-15)
    assert np.any(q != q_true)


def test_no_orientation_and_no_joint_velocity_blocks():
    p = _plant(sensors=dict(orientation=False, joint_velocity=False),
               controller=dict(estimator=dict(attitude="filter", joint_velocity="difference")))
    for _ in range(30):
        p.step(np.full(12, 50.0))
        s, raw = p.sensors(), _raw(p)
        np.testing.assert_array_equal(s[QUAT], [1.0, 0.0, 0.0, 0.0])
        np.testing.assert_array_equal(s[DQ], 0.0)
        keep = np.r_[GYRO, ACC, Q, TAU]
        np.testing.assert_array_equal(s[keep], raw[keep])
    assert np.abs(raw[DQ]).max() > 1e-3 and abs(raw[QUAT][0]) < 1.0  # the robot moved


def test_same_seed_same_errors_and_independent_of_the_table_2_stream():
    def frames(seed, **data):
        p = _plant(seed=seed, sensors=REALISTIC | dict(gyro_bias_walk=1e-4), **data)
        out = []
        for _ in range(50):
            out.append(p.sensors() - _raw(p))
            p.step(np.zeros(12))
        return np.array(out), p.sensor_errors

    a, ea = frames(5)
    b, _ = frames(5)
    c, ec = frames(6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c) and not np.array_equal(ea.torque_bias, ec.torque_bias)
    # with the Table 2 noise on as well, the realism draws are the same (own streams)
    _, en = frames(5, noise=dict(force_std=100.0))
    np.testing.assert_array_equal(en.torque_bias, ea.torque_bias)
    np.testing.assert_array_equal(en.gyro_bias, ea.gyro_bias)


def test_reset_restarts_the_run():
    p = _plant(seed=2, actuators=dict(time_constant=0.01, delay=0.003),
               sensors=REALISTIC | dict(gyro_bias_walk=1e-3))
    first = []
    for _ in range(30):
        first.append(p.sensors())
        p.step(np.full(12, 100.0))
    p.reset()
    again = []
    for _ in range(30):
        again.append(p.sensors())
        p.step(np.full(12, 100.0))
    np.testing.assert_array_equal(np.array(first), np.array(again))


def test_ideal_keys_leave_the_plant_bit_for_bit(held):
    """The ideal values (explicit) against the old code path: ctrl = tau, mj_step."""
    explicit = dict(time_constant=0.0, delay=0.0, rate_limit=0.0, coulomb_friction=0.0,
                    viscous_friction=0.0)
    held_new = held(plant=dict(actuators=explicit,
                               sensors=dict(torque_noise=0.0, orientation=True)))
    held_old = held()
    p, old = held_new.plant, held_old.plant
    assert p.actuators is None and p.sensor_errors is None and not p.realistic
    np.testing.assert_array_equal(p.model.dof_damping, old.model.dof_damping)
    np.testing.assert_array_equal(p.model.dof_frictionloss, old.model.dof_frictionloss)
    for _ in range(300):
        p.step(held_new.tau())
        old.data.ctrl[old.actuator_ids] = held_old.tau()  # the plant's step before issue 8
        mujoco.mj_step(old.model, old.data)
        np.testing.assert_array_equal(p.sensors(), _raw(old))
    np.testing.assert_array_equal(p.data.qpos, old.data.qpos)
    np.testing.assert_array_equal(p.data.qvel, old.data.qvel)
    gyro_bias, accel_bias = p.imu_bias()
    assert not gyro_bias.any() and not accel_bias.any()


def test_realistic_preset_switches_every_element_on():
    p = Scalf3Plant.from_scenario(config_from_dict(dict(plant=dict(realism="realistic"))))
    assert p.realistic and p.actuators is not None and p.sensor_errors is not None
    assert p.actuators.n_delay == 2
    dof = p.model.jnt_dofadr[p.model.joint("RR_hip_joint").id]
    assert p.model.dof_frictionloss[dof] > 0
