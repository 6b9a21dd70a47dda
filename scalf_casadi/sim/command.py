"""The operator's command over a run: zero while standing, then ramped to the scenario's target
(:class:`CommandSchedule`, from ``command.*``), or a function of the user's
(:class:`CommandSource`, ``simulate(cfg, command=fn)``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from scalf_casadi.config import ScenarioConfig

SETTLED_MARGIN_S = 1e-6
"""After the last ramp ends by more than this, s, the command is constant (see
:class:`CommandSchedule`)."""


def applied_command(cfg: ScenarioConfig, t: float) -> np.ndarray:
    """The operator's command at time ``t``: zero while standing, then ramped to the target;
    each later ``command.steps`` entry is ramped in from the previous target over ramp_time."""
    t_trot = t - cfg.controller.gait.stand_time
    if t_trot <= 0:
        return np.zeros(3)
    ramp = cfg.command.ramp_time

    def blend(t_since: float) -> float:
        return 1.0 if ramp <= 0 else min(1.0, t_since / ramp)

    out = blend(t_trot) * np.asarray(cfg.command.velocity)
    for step in sorted(cfg.command.steps, key=lambda s: s.time):
        if t >= step.time:
            out = out + blend(t - step.time) * (np.asarray(step.velocity) - out)
    return out


class CommandSchedule:
    """:func:`applied_command` of one scenario, the same values bit for bit, without the
    per-tick arithmetic where it is constant: zero while standing and, once every ramp is over
    (:data:`SETTLED_MARGIN_S` after the last one ends), the settled value computed once.

    ``schedule(t)`` returns (3,) [vx, vy, yaw_rate] (m/s, m/s, rad/s); do not modify it.
    """

    def __init__(self, cfg: ScenarioConfig) -> None:
        self.cfg = cfg
        self.t_stand = cfg.controller.gait.stand_time
        ramp = max(cfg.command.ramp_time, 0.0)
        ends = [self.t_stand + ramp, *(s.time + ramp for s in cfg.command.steps)]
        self.t_settled = max(ends) + SETTLED_MARGIN_S
        self._zero = np.zeros(3)
        self._settled = applied_command(cfg, self.t_settled)

    def __call__(self, t: float) -> np.ndarray:
        if t - self.t_stand <= 0:
            return self._zero
        if t >= self.t_settled:
            return self._settled
        return applied_command(self.cfg, t)


class CommandSource:
    """A command of the user's own in the loop's place of :class:`CommandSchedule`.

    Wraps ``fn(t) -> [vx, vy, yaw_rate]`` (t: the tick's start time, s; the command in the
    heading frame H, m/s, m/s, rad/s; any sequence of 3 finite numbers): each call returns a new
    float array (3,), so ``fn`` may reuse or modify its own buffer between calls.

    Raises (on the call that returns it):
        ValueError: ``fn`` returned something other than 3 finite numbers.
    """

    def __init__(self, fn: Callable[[float], Sequence[float] | np.ndarray]) -> None:
        if not callable(fn):
            raise TypeError(f"a command source must be callable as fn(t), got {fn!r}")
        self.fn = fn

    def __call__(self, t: float) -> np.ndarray:
        out = np.array(self.fn(t), dtype=float)
        if out.shape != (3,) or not np.all(np.isfinite(out)):
            raise ValueError(f"the command source returned {out!r} at t = {t:.3f} s; expected "
                             "3 finite numbers [vx, vy, yaw_rate] (m/s, m/s, rad/s)")
        return out
