"""The operator's command over a run: zero while standing, then ramped to the scenario's target."""

from __future__ import annotations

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
