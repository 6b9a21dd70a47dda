"""The attitude filter (estimation/attitude.py) on synthetic IMU signals with known answers, and
the controller tick's independence of the sensors it is told to ignore (issue 8)."""

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import (ESTIMATE, MEMORY, build_sense_function,
                                             controller_params, initial_memory)
from scalf_casadi.conventions import GRAVITY
from scalf_casadi.estimation.attitude import (correct_attitude, predict_attitude,
                                              quat_from_gravity, trunk_acceleration)
from scalf_casadi.kinematics.robot import load_robot
from scalf_casadi.model.state import MPC_INPUT
from scalf_casadi.signals import SENSORS

DT = 1e-3


@pytest.fixture(scope="module")
def filter_step():
    """One tick (quat, bias, ready, gyro, acc, a_W, gain, standing) -> (quat', bias', ready',
    predicted quat), the controller's order: predict, then correct with a given a_W."""
    q, b, r = ca.SX.sym("q", 4), ca.SX.sym("b", 3), ca.SX.sym("r")
    gyro, acc, a_W = ca.SX.sym("gyro", 3), ca.SX.sym("acc", 3), ca.SX.sym("a_W", 3)
    gain, standing = ca.SX.sym("gain"), ca.SX.sym("standing")
    pred = predict_attitude(q, b, r, gyro, acc, DT)
    corr = correct_attitude(pred, acc, a_W, DT, gain, standing)
    return ca.Function("att", [q, b, r, gyro, acc, a_W, gain, standing],
                       [corr.quat, corr.bias, corr.ready, pred.quat])


def _rp(quat_wxyz):
    """Roll, pitch, yaw (rad) of a [w, x, y, z] quaternion (R = Rz Ry Rx)."""
    w, x, y, z = np.ravel(quat_wxyz)
    return Rotation.from_quat([x, y, z, w]).as_euler("ZYX")[::-1]


def _specific_force(R_WB, a_W=np.zeros(3)):
    """Accelerometer reading (3,), B, of a trunk at attitude R_WB accelerating at a_W (W)."""
    return R_WB.T @ (np.asarray(a_W) + [0.0, 0.0, GRAVITY])


def test_power_on_takes_roll_and_pitch_from_the_accelerometer(filter_step):
    R = Rotation.from_euler("ZYX", [0.0, -0.03, 0.05]).as_matrix()
    q, _, ready, q_pred = filter_step([1, 0, 0, 0], 0, 0, 0, _specific_force(R), 0, 0.5, 1)
    np.testing.assert_allclose(_rp(q_pred)[:2], [0.05, -0.03], atol=1e-12)
    assert float(ready) == 1.0
    # while |f| is far from g (the robot not at rest), no initialisation
    _, _, ready, q_pred = filter_step([1, 0, 0, 0], 0, 0, 0, 0.5 * _specific_force(R), 0, 0.5, 1)
    assert float(ready) == 0.0 and np.allclose(_rp(q_pred), 0)


@pytest.mark.parametrize("gain", [0.5, 2.0])
def test_static_tilt_converges_from_a_wrong_start(filter_step, gain):
    """Standing still at roll 3 deg, pitch -2 deg, started level: the tilt error decays as the
    critically damped (1 + k t / 2) exp(-k t / 2) of the module doc; the yaw moves only by the
    geometric coupling of a tilted correction (< 0.1 deg)."""
    truth = np.deg2rad([3.0, -2.0])
    R = Rotation.from_euler("ZYX", [0.0, truth[1], truth[0]]).as_matrix()
    f = _specific_force(R)
    q, b = np.array([1.0, 0, 0, 0]), np.zeros(3)
    T = 40.0 / gain
    for _ in range(int(T / DT)):
        q, b, _, _ = (np.ravel(v) for v in filter_step(q, b, 1, 0, f, 0, gain, 0))
    k_t = gain * T
    bound = (1 + k_t / 2) * np.exp(-k_t / 2) * np.abs(truth).max()
    err = _rp(q) - [*truth, 0.0]
    assert np.abs(err[:2]).max() < max(1.5 * bound, 1e-7), (err, bound)
    assert abs(err[2]) < np.deg2rad(0.1)
    assert np.abs(b).max() < 1e-4  # no gyro bias: the integral term returns to ~0


def test_gyro_bias_is_estimated_and_removed(filter_step):
    """A constant gyro bias (0.01 rad/s on x and y) while standing level: the integral term
    finds its horizontal components, the tilt error goes back to ~0; the z component is
    unobservable from gravity and integrates into yaw."""
    bias = np.array([0.01, -0.01, 0.002])
    f = _specific_force(np.eye(3))
    q, b = np.array([1.0, 0, 0, 0]), np.zeros(3)
    gain = 0.5
    for _ in range(int(60.0 / DT)):
        q, b, _, _ = (np.ravel(v) for v in filter_step(q, b, 1, bias, f, 0, gain, 0))
    np.testing.assert_allclose(b[:2], bias[:2], atol=2e-4)
    assert np.abs(_rp(q)[:2]).max() < np.deg2rad(0.01)
    assert _rp(q)[2] == pytest.approx(bias[2] * 60.0, rel=0.02)


def test_tracks_a_synthetic_rotation(filter_step):
    """The trunk rocks (roll 4 deg at 1.5 Hz, pitch 3 deg at 0.7 Hz) and turns at 0.3 rad/s while
    its centre shakes (+-1 m/s^2 horizontally at 3 Hz, the acceleration handed to the filter):
    gyro (the exact rotation of each tick) and accelerometer consistent with it. Started from the
    truth, the estimate stays within 0.01 deg of the true roll and pitch; the yaw follows the
    integrated gyro."""
    t = np.arange(0, 10.0, DT)
    roll = np.deg2rad(4.0) * np.sin(2 * np.pi * 1.5 * t)
    pitch = np.deg2rad(3.0) * np.sin(2 * np.pi * 0.7 * t + 0.4)
    yaw = 0.3 * t
    Rs = Rotation.from_euler("ZYX", np.c_[yaw, pitch, roll])
    a_W = np.c_[np.sin(2 * np.pi * 3 * t), np.cos(2 * np.pi * 3 * t), np.zeros_like(t)]
    q0 = Rs[0].as_quat()
    q, b = np.r_[q0[3], q0[:3]], np.zeros(3)
    worst = 0.0
    for k in range(1, t.size):
        gyro = (Rs[k - 1].inv() * Rs[k]).as_rotvec() / DT
        f = _specific_force(Rs[k].as_matrix(), a_W[k])
        q, b, _, q_pred = (np.ravel(v) for v in filter_step(q, b, 1, gyro, f, a_W[k], 0.5, 0))
        err = _rp(q_pred) - [roll[k], pitch[k], yaw[k]]
        worst = max(worst, np.abs(err[:2]).max())
    assert np.rad2deg(worst) < 0.01
    assert _rp(q)[2] == pytest.approx(yaw[-1], abs=1e-6)


def test_trunk_acceleration_cancels_the_accelerometer_and_keeps_the_correction():
    """a_W = a_imu + low-passed velocity-filter correction: a velocity that follows the IMU
    exactly gives a_W = a_imu (whatever the accelerometer does); a constant correction comes
    through with the first-order step response of the 3 Hz low-pass."""
    corr0, v, v0 = ca.SX.sym("c", 3), ca.SX.sym("v", 3), ca.SX.sym("v0", 3)
    R, acc = ca.SX.sym("R", 3, 3), ca.SX.sym("acc", 3)
    a_W, corr = trunk_acceleration(corr0, v, v0, R, acc, DT)
    f = ca.Function("ta", [corr0, v, v0, R, acc], [a_W, corr])
    rng = np.random.default_rng(0)
    Rm = Rotation.from_euler("ZYX", [0.3, 0.05, -0.02]).as_matrix()
    for _ in range(5):
        acc_k = rng.normal(0, 20, 3)  # a foot impact
        a_imu = Rm @ acc_k - [0, 0, GRAVITY]
        out, c = f(0, a_imu * DT, 0, Rm, acc_k)
        np.testing.assert_allclose(np.ravel(out), a_imu, atol=1e-9)
        np.testing.assert_allclose(np.ravel(c), 0, atol=1e-9)
    c = np.zeros(3)
    extra = np.array([0.5, 0.0, 0.0])  # the velocity filter adds 0.5 m/s^2 every tick
    for _ in range(1000):
        _, c = f(c, (Rm @ [0, 0, GRAVITY] - [0, 0, GRAVITY] + extra) * DT, 0, Rm,
                 [0, 0, GRAVITY])
        c = np.ravel(c)
    assert c[0] == pytest.approx(0.5 * (1 - np.exp(-2 * np.pi * 3.0 * 1.0)), rel=1e-6)


def test_quat_from_gravity_inverts_the_specific_force():
    for roll, pitch in [(0.1, -0.2), (-0.4, 0.3), (0.0, 0.0)]:
        R = Rotation.from_euler("ZYX", [0.0, pitch, roll]).as_matrix()
        q = np.ravel(ca.evalf(quat_from_gravity(ca.DM(_specific_force(R)))))
        np.testing.assert_allclose(_rp(q), [roll, pitch, 0.0], atol=1e-12)


# ------------------------------------------------------------------------------------------
# The tick ignores the sensors it is told to ignore.


@pytest.fixture(scope="module")
def sense():
    robot = load_robot()
    return build_sense_function(robot, 0.7), robot


def _run_ticks(fn, params, frames):
    """Run the sense function over frames; return all outputs of every tick but the memory's
    copy of the raw sensor frame (kept for the NaN hold), flattened."""
    mem = initial_memory(load_scenario("trot-in-place").controller)
    keep = np.ones(MEMORY.size, dtype=bool)
    keep[MEMORY.slice("last_sensors")] = False
    outs = []
    for k, s in enumerate(frames):
        mem_next, mpc_in, due, aux, est = fn(mem, s, [0.0, 0.0, 0.0], params)
        mem = np.ravel(mem_next)
        outs.append(np.concatenate([mem[keep], np.ravel(mpc_in), np.ravel(due), np.ravel(aux),
                                    np.ravel(est)]))
    return np.array(outs)


def _frames(n, rng):
    """n sensor frames of a robot standing slightly tilted with small joint motions."""
    R = Rotation.from_euler("ZYX", [0.0, 0.01, -0.02])
    q_home = np.tile([0.0, 0.8, -1.6], 4)
    frames = []
    for k in range(n):
        s = SENSORS.pack(dict(quat=[1, 0, 0, 0], gyro=rng.normal(0, 0.01, 3),
                              acc=_specific_force(R.as_matrix()) + rng.normal(0, 0.05, 3),
                              q=q_home + 0.01 * np.sin(0.01 * k) + rng.normal(0, 1e-4, 12),
                              dq=np.zeros(12), tau=rng.normal(0, 50, 12)))
        frames.append(s)
    return np.array(frames)


@pytest.mark.parametrize("block, key, value", [
    ("quat", "controller.estimator.attitude", '"filter"'),
    ("dq", "controller.estimator.joint_velocity", '"difference"'),
])
def test_outputs_do_not_depend_on_an_ignored_sensor(sense, block, key, value):
    """With the filter (difference) selected, perturbing the quat (dq) block changes no output
    of the tick over 30 ticks; with the sensor selected, it does."""
    fn, robot = sense
    rng = np.random.default_rng(1)
    frames = _frames(30, rng)
    other = frames.copy()
    sl = SENSORS.slice(block)
    if block == "quat":
        q = Rotation.from_euler("ZYX", [0.4, -0.1, 0.2]).as_quat()
        other[:, sl] = np.r_[q[3], q[:3]]
    else:
        other[:, sl] = rng.normal(0, 2.0, (30, 12))
    cfg = load_scenario("trot-in-place", [f"{key}={value}"]).controller
    params = controller_params(cfg, robot)
    np.testing.assert_array_equal(_run_ticks(fn, params, frames),
                                  _run_ticks(fn, params, other))
    params_sensor = controller_params(load_scenario("trot-in-place").controller, robot)
    assert not np.array_equal(_run_ticks(fn, params_sensor, frames[:3]),
                              _run_ticks(fn, params_sensor, other[:3]))


def test_filter_selected_estimate_is_the_accelerometer_tilt(sense):
    """At power-on with the filter, the estimated roll and pitch (ESTIMATE.rpy) are the
    accelerometer's, whatever the quat block says; the MPC's state starts from them (about
    flat ground: with the terrain estimator on, x0's attitude is taken about the plane through
    the feet, issue 10)."""
    fn, robot = sense
    cfg = load_scenario("trot-in-place", ['controller.estimator.attitude="filter"',
                                          "controller.terrain.estimate=false"]).controller
    R = Rotation.from_euler("ZYX", [0.0, 0.02, -0.03]).as_matrix()
    s = SENSORS.pack(dict(quat=[0.9, 0.3, 0.1, 0.3], gyro=np.zeros(3), acc=_specific_force(R),
                          q=np.tile([0.0, 0.8, -1.6], 4), dq=np.zeros(12), tau=np.zeros(12)))
    _, mpc_in, _, _, est = fn(initial_memory(cfg), s, [0, 0, 0], controller_params(cfg, robot))
    rpy = ESTIMATE.unpack(np.ravel(est))["rpy"]
    np.testing.assert_allclose(rpy, [-0.03, 0.02, 0.0], atol=1e-12)
    x0 = np.ravel(mpc_in)[MPC_INPUT.slice("x0")]
    np.testing.assert_allclose(x0[0:3], rpy, atol=1e-12)


def test_a_velocity_glitch_turns_the_estimate_slowly_and_nets_out():
    """A glitch of the velocity estimate (an apparent horizontal acceleration of 20 m/s^2 for
    30 ms, then -20 m/s^2 for 30 ms, as a slipping foot makes it): the tilt error is bounded by
    MAX_TILT_ERROR, so the estimate turns at most k_p 0.2 rad/s, and the clipped excess is
    carried over (with a leak), so the glitch nets out: the peak error stays a fifth of the
    unbounded filter's k_p dv / g (1.75 deg) and 3 s later it is gone."""
    from scalf_casadi.estimation.attitude import MAX_TILT_ERROR

    q, b = ca.SX.sym("q", 4), ca.SX.sym("b", 3)
    gyro, acc, a_W, carry = (ca.SX.sym(n, 3) for n in ("g", "acc", "aW", "carry"))
    pred = predict_attitude(q, b, 1, gyro, acc, DT)
    corr = correct_attitude(pred, acc, a_W, DT, 0.5, 0, carry)
    step = ca.Function("att", [q, b, gyro, acc, a_W, carry], [corr.quat, corr.bias, corr.carry])
    f = _specific_force(np.eye(3))
    q, b, c = np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    worst, peak = 0.0, 0.0
    for k in range(3000):
        a = [20.0 if k < 30 else -20.0 if k < 60 else 0.0, 0.0, 0.0]
        q_prev = q
        q, b, c = (np.ravel(v) for v in step(q, b, 0, f, a, c))
        worst = max(worst, np.abs(_rp(q)[:2] - _rp(q_prev)[:2]).max() / DT)
        peak = max(peak, np.abs(_rp(q)[:2]).max())
    assert worst <= 0.5 * MAX_TILT_ERROR * 1.01
    assert np.rad2deg(peak) < 0.35, np.rad2deg(peak)
    assert np.rad2deg(np.abs(_rp(q)[:2]).max()) < 0.05
