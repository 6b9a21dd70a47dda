"""Plant disturbances of Sec. V (``payload``, ``pendulum``, ``moving_load``, ``noise``).

Realised by the plant layer only (scalf_casadi/plant/: payload.py, pendulum.py, moving_load.py,
noise.py); the controller never sees these sections. Frame B = trunk frame at the trunk-box
centre (conventions.py); the trunk box is 1.36 x 0.57 x 0.25 m (Table 1, models/scalf3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from scalf_casadi.config.base import ConfigError, spec

TRUNK_HALF_LENGTH = 0.68
"""Half the trunk length L_b / 2 (Table 1), m: the footprint bound on x in B."""
TRUNK_HALF_WIDTH = 0.285
"""Half the trunk width W_b / 2 (Table 1), m: the footprint bound on y in B."""
PAYLOAD_RAMP_S = 0.2
"""The payload mass ramps in (out) over this time after load_time (unload_time), s."""


@dataclass(frozen=True)
class PayloadConfig:
    """Payload loaded into / unloaded from the cabin while trotting (Sec. V-E, eq. 23)."""

    mass: float = spec(0.0, "payload mass m_pyl, kg (0 = no payload)", ge=0.0, le=500.0)
    position: tuple[float, float] = spec(
        (0.51, 0.20), "payload CoM [x, y] in the trunk frame B relative to the trunk centre, m "
        "(the cabin of Sec. V-E; on the trunk's top face, z = +0.125 m); inside the trunk "
        "footprint abs(x) <= 0.68, abs(y) <= 0.285", length=2, ge=-TRUNK_HALF_LENGTH,
        le=TRUNK_HALF_LENGTH)
    load_time: float = spec(0.0, "time the payload starts loading, s; 0 = loaded from the start "
                            "(no ramp), otherwise its mass ramps in over 0.2 s", ge=0.0,
                            le=3600.0)
    unload_time: float = spec(-1.0, "time the payload starts unloading (mass ramps out over "
                              "0.2 s), s; negative = never", le=3600.0)


@dataclass(frozen=True)
class PendulumImpact:
    """One pendulum impact (Sec. V-A)."""

    time: float = spec(1.0, "release time of the bob (from horizontal, at rest), s; it strikes "
                       "about 0.5 s later", ge=0.0, le=3600.0)
    direction: str = spec("left", "side of the trunk the bob comes FROM, in the trunk's heading "
                          "frame H ('left' = +y, pushes the trunk to -y)",
                          choices=("left", "right", "front", "back"))


@dataclass(frozen=True)
class PendulumConfig:
    """Pendulum-bob impacts on the trunk side (Sec. V-A: 50 kg bob, 0.7 m string)."""

    mass: float = spec(50.0, "bob mass, kg", gt=0.0, le=500.0)
    length: float = spec(0.7, "string length, pivot to bob centre, m (strike speed "
                         "sqrt(2 g L) = 3.7 m/s for 0.7 m)", ge=0.2, le=3.0)
    impacts: tuple[PendulumImpact, ...] = spec(
        (), "impacts, TOML array of tables [[pendulum.impacts]] with time and direction "
        "(none by default)")


@dataclass(frozen=True)
class MovingLoadConfig:
    """A load driven over the trunk through waypoints (the manipulator of Sec. V-D, Fig. 9)."""

    enabled: bool = spec(False, "add the driven load (its 2-axis stage is not in the controller)")
    mass: float = spec(50.0, "load mass, kg (added to the robot; the trunk mass is unchanged)",
                       gt=0.0, le=500.0)
    waypoints: tuple[tuple[float, float], ...] = spec(
        ((0.0, 0.0), (0.4, 0.0), (0.4, 0.2), (-0.3, 0.2), (-0.3, -0.2), (0.0, 0.0)),
        "load CoM waypoints [[x, y], ...] in the trunk frame B, m (default O-1-2-3-4-O of "
        "Fig. 9, numbers chosen: the paper gives none); inside abs(x) <= 0.68, abs(y) <= 0.285",
        ge=-TRUNK_HALF_LENGTH, le=TRUNK_HALF_LENGTH)
    dwell: float = spec(5.0, "rest at each waypoint (first one from t = 0), s", ge=0.0,
                        le=3600.0)
    move_time: float = spec(3.0, "minimum-jerk move between waypoints, s", gt=0.0, le=3600.0)
    height: float = spec(0.15, "load CoM above the trunk's top face, m", ge=0.0, le=1.0)


@dataclass(frozen=True)
class NoiseConfig:
    """Gaussian sensor noise of Sec. V-C / Table 2 on foot positions and contact forces."""

    position_std: float = spec(0.0, "std of the foot-position noise, per axis, B axes, m "
                               "(realised as joint-angle noise J^-1 p_noise)", ge=0.0, le=0.05)
    force_mean: float = spec(0.0, "mean of the contact-force noise, along z of B, per foot, N "
                             "(realised as joint-torque noise -J^T f_noise)", ge=-2000.0,
                             le=2000.0)
    force_std: float = spec(0.0, "std of the contact-force noise, per axis, B axes, N", ge=0.0,
                            le=2000.0)


def _check_disturbances(cfg: Any) -> None:
    """Cross-field rules of the disturbance sections (footprint, event order)."""
    p = cfg.payload
    if abs(p.position[1]) > TRUNK_HALF_WIDTH:
        raise ConfigError(f"payload.position[1]: {p.position[1]!r} is outside the trunk "
                          f"footprint (allowed: |y| <= {TRUNK_HALF_WIDTH})")
    if p.unload_time >= 0.0 and p.unload_time < p.load_time + PAYLOAD_RAMP_S:
        raise ConfigError(f"payload.unload_time: {p.unload_time!r} s must be negative (never) or "
                          f">= load_time + {PAYLOAD_RAMP_S} s = {p.load_time + PAYLOAD_RAMP_S:g}")
    w = cfg.moving_load.waypoints
    if not w:
        raise ConfigError("moving_load.waypoints: needs at least one [x, y] waypoint")
    for i, (_, y) in enumerate(w):
        if abs(y) > TRUNK_HALF_WIDTH:
            raise ConfigError(f"moving_load.waypoints[{i}][1]: {y!r} is outside the trunk "
                              f"footprint (allowed: |y| <= {TRUNK_HALF_WIDTH})")
