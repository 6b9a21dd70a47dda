"""The operator's velocity command (``command.*``)."""

from __future__ import annotations

from dataclasses import dataclass

from scalf_casadi.config.base import spec


@dataclass(frozen=True)
class CommandStep:
    """A change of the commanded velocity during the run."""

    time: float = spec(0.0, "time from which this velocity is commanded, s", ge=0.0, le=3600.0)
    velocity: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "[vx, vy, yaw_rate] in the heading frame H, m/s and rad/s", length=3,
        ge=-3.0, le=3.0)


@dataclass(frozen=True)
class CommandConfig:
    """The operator's velocity command."""

    velocity: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "[vx, vy, yaw_rate] in the heading frame H, m/s and rad/s", length=3,
        ge=-3.0, le=3.0)
    ramp_time: float = spec(1.0, "time to ramp the command from zero after the trot starts, s",
                            ge=0.0, le=60.0)
    steps: tuple[CommandStep, ...] = spec(
        (), "later changes of the command, TOML array of tables [[command.steps]] with time and "
        "velocity; each change is ramped over ramp_time (none by default)")
