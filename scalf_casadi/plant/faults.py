"""Sensor faults injected on purpose (robustness): a NaN burst in every sensor, a one-leg dropout.

They corrupt only what the controller reads (the sensor frame), never the physics.
"""

from __future__ import annotations

import numpy as np

from scalf_casadi.config import FaultInjectionConfig
from scalf_casadi.conventions import JOINTS_PER_LEG, LEGS
from scalf_casadi.signals import SENSORS


def _active(t: float, start: float, duration: float) -> bool:
    return start >= 0.0 and start <= t < start + duration


def inject_sensor_faults(sensors: np.ndarray, t: float, cfg: FaultInjectionConfig) -> np.ndarray:
    """The sensor frame (SENSORS layout) with the configured faults at time ``t`` (s)."""
    burst = _active(t, cfg.nan_burst_start, cfg.nan_burst_duration)
    dropout = _active(t, cfg.dropout_start, cfg.dropout_duration)
    if not (burst or dropout):
        return sensors
    out = np.array(sensors, dtype=float)
    if burst:
        out[:] = np.nan
    if dropout:
        n = len(JOINTS_PER_LEG)
        leg = LEGS.index(cfg.dropout_leg)
        for block in ("q", "dq", "tau"):
            s = SENSORS.slice(block)
            out[s.start + n * leg:s.start + n * (leg + 1)] = np.nan
    return out
