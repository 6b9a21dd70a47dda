"""Shared fixtures: a synthetic RunLog whose metrics are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.sim.log import RunLog

NOMINAL_HEIGHT = 0.7


def synthetic_log(duration: float = 4.0, rate_hz: float = 1000.0, **meta) -> RunLog:
    """A RunLog filled with known signals (answers in ``tests/sim/test_metrics.py``).

    Before 1 s (2 s for velocity) every signal is far off, so a metric that ignored its window
    would be visibly wrong. From the window on (t = k / rate_hz, 1 Hz sines over whole periods):

    * roll = 2 deg sin(2 pi t), pitch = -1.5 deg;
    * height = 0.7 + 0.02 sin(2 pi t) m;
    * v_H = [0.5 + 0.1 sin(2 pi t), 0.2, 0] m/s, yaw rate 0.25 rad/s, command [0.5, 0, 0.3];
    * est_v_H = truth + [0.03, -0.04, 0], est_height = truth + 0.01;
    * tick_us = 1..100 repeated, plant_us = 11, mpc_solve_us = 1..(n / 10), one every 10 ticks;
    * meta: nominal 0.7 m, sim 4 s, wall 0.5 s, no fall, completed.
    """
    n = int(round(duration * rate_hz))
    log = RunLog(capacity=n)
    t = np.arange(n) / rate_hz
    s = np.sin(2 * np.pi * t)
    early, early_v = t < 1.0, t < 2.0
    D = log.data
    D["t"][:] = t
    D["truth_rpy"][:] = 0.0
    D["truth_rpy"][:, 0] = np.where(early, np.radians(30.0), np.radians(2.0) * s)
    D["truth_rpy"][:, 1] = np.where(early, np.radians(10.0), np.radians(-1.5))
    D["truth_rpy"][:, 2] = 0.1 * t
    D["truth_height"][:] = np.where(early, 0.4, NOMINAL_HEIGHT + 0.02 * s)
    D["truth_p_W"][:] = 0.0
    D["truth_p_W"][:, 2] = D["truth_height"]
    D["truth_v_H"][:] = 0.0
    D["truth_v_H"][:, 0] = np.where(early_v, -1.0, 0.5 + 0.1 * s)
    D["truth_v_H"][:, 1] = np.where(early_v, 1.0, 0.2)
    D["truth_yaw_rate"][:] = np.where(early_v, 2.0, 0.25)
    D["command"][:] = np.where(early_v[:, None], 0.0, [0.5, 0.0, 0.3])
    D["est_rpy"][:] = D["truth_rpy"]
    D["est_v_H"][:] = D["truth_v_H"] + np.where(early[:, None], 5.0, [0.03, -0.04, 0.0])
    D["est_height"][:] = D["truth_height"] + np.where(early, 1.0, 0.01)
    stance = (np.floor(t * 3.0) % 2).astype(float)  # 1.5 Hz trot: pairs swap every 1/3 s
    D["stance"][:] = np.stack([stance, 1 - stance, 1 - stance, stance], axis=1)
    D["truth_fz"][:] = 1500.0 * D["stance"]
    D["force_cmd_W"][:] = 0.0
    D["force_cmd_W"][:, :, 2] = 1450.0 * D["stance"]
    D["tau"][:] = 0.0
    D["tick_us"][:] = np.arange(n) % 100 + 1.0
    D["plant_us"][:] = 11.0
    log.n = n
    n_solves = n // 10
    log.solves["mpc_t"] = list(t[::10][:n_solves])
    log.solves["mpc_solve_us"] = list(np.arange(1.0, n_solves + 1.0))
    log.meta.update(nominal_height=NOMINAL_HEIGHT, sim_time_s=duration, wall_time_s=0.5,
                    fell=False, fall_time_s=float("nan"), completed=True,
                    reason="duration reached")
    log.meta.update(meta)
    return log


@pytest.fixture
def make_log():
    """Factory of :func:`synthetic_log`."""
    return synthetic_log
