"""Sensor errors of a real Scalf-III: torque load cells, a tactical-grade MEMS IMU, encoders.

Applied to MuJoCo's exact sensor frame (layout ``signals.SENSORS``) by
:meth:`~scalf_casadi.plant.scalf3.Scalf3Plant.sensors`; the physics is never changed. With the
ideal values of ``plant.sensors`` (the defaults) nothing is applied. Per physics step ``k``
(time step ``dt``, the IMU and the load cells sample at the plant rate):

    tau_meas = tau_act + b_tau + n_tau        n_tau ~ N(0, (torque_noise tau_max)^2), per joint
                                              b_tau ~ U(+- torque_bias tau_max), once per run
    w_meas   = w + b_g[k] + n_g               n_g ~ N(0, gyro_noise_density^2 / dt), B axes
    b_g[k+1] = b_g[k] + gyro_bias_walk sqrt(dt) N(0, 1)     b_g[0] ~ U(+- gyro_bias)
    a_meas   = a + b_a[k] + n_a               n_a ~ N(0, accel_noise_density^2 / dt), B axes
    b_a[k+1] = b_a[k] + accel_bias_walk sqrt(dt) N(0, 1)    b_a[0] ~ U(+- accel_bias)
    q_meas   = res round(q / res)             encoder counts, res = encoder_resolution
    quat     = [1, 0, 0, 0]                   if orientation = false (no AHRS output)
    dq       = 0                              if joint_velocity = false (no velocity sensors)

``tau_act`` is what ``jointactuatorfrc`` reads, the actuator's output (joint friction is not in
it, :mod:`scalf_casadi.plant.actuators`); ``tau_max`` is the joint's torque limit (MJCF
``ctrlrange``). A noise density ``D`` (unit/sqrt(Hz)) gives white samples of std
``D sqrt(1/dt)``; a random-walk density ``K`` (unit/sqrt(s)) grows the bias variance by ``K^2 dt``
per step. The values of the ``realistic`` preset and their sources: ``models/scalf3/README.md``,
"Realistic sensing and actuation".

Draws come from two numpy ``Generator`` streams, ``[seed, TORQUE_STREAM]`` (bias, then one
(12,) white sample per step) and ``[seed, IMU_STREAM]`` (initial biases, then one (12,) sample
per step: gyro and accelerometer white noise, gyro and accelerometer walk), drawn
:data:`BLOCK_STEPS` steps at a time, independent of the
Table 2 noise stream (:data:`scalf_casadi.plant.noise.NOISE_STREAM`) and of each other. Same seed,
same run; :meth:`SensorErrors.reset` restarts both.
"""

from __future__ import annotations

import math

import numpy as np

from scalf_casadi.config import SensorConfig
from scalf_casadi.signals import SENSORS

TORQUE_STREAM = 0x70AC5E
"""Second word of the torque-sensor generator's seed."""
IMU_STREAM = 0x1311A0
"""Second word of the IMU generator's seed."""
BLOCK_STEPS = 1000
"""Steps drawn per call of the generators (the same sequence as one draw per step)."""

_QUAT, _GYRO, _ACC = SENSORS.slice("quat"), SENSORS.slice("gyro"), SENSORS.slice("acc")
_Q, _DQ, _TAU = SENSORS.slice("q"), SENSORS.slice("dq"), SENSORS.slice("tau")
_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def has_errors(cfg: SensorConfig) -> bool:
    """Whether ``cfg`` differs from exact sensors anywhere."""
    return (cfg.torque_noise > 0 or cfg.torque_bias > 0 or cfg.gyro_noise_density > 0
            or cfg.gyro_bias_walk > 0 or cfg.gyro_bias > 0 or cfg.accel_noise_density > 0
            or cfg.accel_bias_walk > 0 or cfg.accel_bias > 0 or cfg.encoder_resolution > 0
            or not cfg.orientation or not cfg.joint_velocity)


class SensorErrors:
    """The errors of one run's sensors, advanced once per physics step.

    Args:
        cfg: the sensor section.
        dt: physics time step (the sample period), s.
        torque_limit: (12,) torque limit of each joint, N m (``JOINT_NAMES`` order).
        seed: the scenario seed.

    Attributes:
        torque_bias: (12,) bias of each torque sensor, N m (fixed per run).
        gyro_bias: (3,) gyro bias now, B axes, rad/s.
        accel_bias: (3,) accelerometer bias now, B axes, m/s^2.
    """

    def __init__(self, cfg: SensorConfig, dt: float, torque_limit: np.ndarray, seed: int) -> None:
        self.cfg = cfg
        self.dt = dt
        self.seed = seed
        self.torque_limit = np.asarray(torque_limit, dtype=float)
        c = cfg
        self._tau_std = c.torque_noise * self.torque_limit                       # (12,) N m
        self._imu_std = np.repeat([c.gyro_noise_density / math.sqrt(dt),         # rad/s
                                   c.accel_noise_density / math.sqrt(dt)], 3)    # m/s^2
        self._walk_std = np.repeat([c.gyro_bias_walk * math.sqrt(dt),            # rad/s
                                    c.accel_bias_walk * math.sqrt(dt)], 3)       # m/s^2
        self._counts_per_rad = 1.0 / c.encoder_resolution if c.encoder_resolution > 0 else 0.0
        self._q_tmp = np.zeros(_Q.stop - _Q.start)
        self.reset()

    def reset(self) -> None:
        """Restart both streams: same seed, same biases and draws."""
        c = self.cfg
        self._rng_tau = np.random.default_rng([self.seed, TORQUE_STREAM])
        self._rng_imu = np.random.default_rng([self.seed, IMU_STREAM])
        self.torque_bias = c.torque_bias * self.torque_limit * self._rng_tau.uniform(-1, 1, 12)
        b = self._rng_imu.uniform(-1.0, 1.0, 6)
        self._bias_next = np.concatenate([c.gyro_bias * b[:3], c.accel_bias * b[3:]])
        self._refill()

    @property
    def gyro_bias(self) -> np.ndarray:
        return self._bias[self._k, :3].copy()

    @property
    def accel_bias(self) -> np.ndarray:
        return self._bias[self._k, 3:].copy()

    @property
    def biases(self) -> np.ndarray:
        """(6,) gyro (rad/s) then accelerometer (m/s^2) bias now, B axes (a view: copy to keep)."""
        return self._bias[self._k]

    def _refill(self) -> None:
        """Draw the next :data:`BLOCK_STEPS` steps at once (numpy's per-call cost dominates
        12-value draws): white noise, bias walk, and the additive offset of each frame."""
        n = BLOCK_STEPS
        z_tau = self._rng_tau.standard_normal((n, 12))
        z_imu = self._rng_imu.standard_normal((n, 12))  # per step: 6 white, then 6 walk
        walk = self._walk_std * z_imu[:, 6:]
        self._bias = self._bias_next + np.cumsum(walk, axis=0) - walk  # b[k] = b0 + sum_{j<k}
        self._bias_next = self._bias[-1] + walk[-1]
        imu = self._bias + self._imu_std * z_imu[:, :6]
        off = np.zeros((n, SENSORS.size))
        off[:, _GYRO] = imu[:, :3]
        off[:, _ACC] = imu[:, 3:]
        off[:, _TAU] = self.torque_bias + self._tau_std * z_tau
        self._offset = off
        self._k = 0

    def advance(self) -> None:
        """One physics step: the biases walk, and the next frame's white noise applies."""
        self._k += 1
        if self._k == BLOCK_STEPS:
            self._refill()

    def apply(self, frame: np.ndarray) -> np.ndarray:
        """The measured frame (SENSORS.size,) from the exact ``frame`` (modified in place)."""
        c = self.cfg
        frame += self._offset[self._k]
        if c.encoder_resolution > 0:  # res * rint(q / res), in place
            q, tmp = frame[_Q], self._q_tmp
            np.multiply(q, self._counts_per_rad, out=tmp)
            np.rint(tmp, out=tmp)
            np.multiply(c.encoder_resolution, tmp, out=q)
        if not c.orientation:
            frame[_QUAT] = _IDENTITY_QUAT
        if not c.joint_velocity:
            frame[_DQ] = 0.0
        return frame
