"""Joint actuator dynamics between the controller's torque command and the joint (plant only).

Per joint ``j`` and physics step ``k`` (time step ``dt``), with the command ``tau_cmd[k]``
(N m) and ``T`` = ``plant.actuators.time_constant``::

    u[k]   = tau_cmd[k - d]                     transport delay, d = round(delay / dt) steps
    dy[k]  = (1 - exp(-dt / T)) (u[k] - y[k-1])  first-order lag, exact for a zero-order-hold u
    dy[k]  = clip(dy[k], +- r tau_max dt)         torque-rate limit, r = rate_limit (1/s)
    y[k]   = clip(y[k-1] + dy[k], ctrlrange)      the joint's torque limit (MJCF ``ctrlrange``)

``y[k]`` is written to ``data.ctrl`` and acts on the joint during step ``k`` (the lag's value at
the end of the step: with ``T = 0`` the chain is the identity, a step of the command reaches
``1 - exp(-(n + 1) dt / T)`` of its height in the ``n``-th step after the delay). The torque
sensor (``jointactuatorfrc``, a load cell on the cylinder) reads ``y``. The lag state is the
output itself, so the rate limit and the torque limit saturate it (no wind-up).

Coulomb and viscous joint friction are not part of this chain: :func:`apply_joint_friction`
writes them into the model (``dof_frictionloss``, ``dof_damping``), where MuJoCo applies them as
passive and constraint forces that ``jointactuatorfrc`` does not include.

The first command after :meth:`ActuatorDynamics.reset` fills the delay line and the lag state
(the robot starts as if it had held that command), so a run starts without a torque transient.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from scalf_casadi.config import ActuatorConfig
from scalf_casadi.conventions import JOINT_NAMES


def has_dynamics(cfg: ActuatorConfig) -> bool:
    """Whether ``cfg`` asks for any torque dynamics (delay, lag or rate limit)."""
    return cfg.time_constant > 0.0 or cfg.delay > 0.0 or cfg.rate_limit > 0.0


FRICTION_SOLREF_STEPS = 2.0
"""Time constant of MuJoCo's dry-friction constraint, in physics steps (the least MuJoCo advises).

MuJoCo's ``frictionloss`` is a soft constraint: with its default 20 ms time constant the friction
force on these joints grows like a steep viscous law and reaches the Coulomb value only above
about 0.5 rad/s; at 2 steps (2 ms) it is saturated from about 0.1 rad/s on (measured on the held
robot, ``tests/plant/test_realism.py``)."""


def apply_joint_friction(cfg: ActuatorConfig, model: mujoco.MjModel) -> None:
    """Add Coulomb (``dof_frictionloss``, N m) and viscous (``dof_damping``, N m s/rad) friction
    to every leg joint of ``model`` (in place; nothing changes where both values are 0). Set
    ``model.opt.timestep`` first (the dry friction's constraint time constant follows it)."""
    dofs = np.array([model.jnt_dofadr[model.joint(name).id] for name in JOINT_NAMES])
    if cfg.coulomb_friction > 0.0:
        model.dof_frictionloss[dofs] = cfg.coulomb_friction
        model.dof_solref[dofs, 0] = FRICTION_SOLREF_STEPS * model.opt.timestep
    if cfg.viscous_friction > 0.0:
        model.dof_damping[dofs] += cfg.viscous_friction


class ActuatorDynamics:
    """Delay, first-order lag, rate limit and torque limit of the 12 joint actuators.

    Args:
        cfg: the actuator section.
        dt: physics time step, s.
        ctrl_range: (12, 2) torque limits [low, high] per joint, N m (``JOINT_NAMES`` order).
    """

    def __init__(self, cfg: ActuatorConfig, dt: float, ctrl_range: np.ndarray) -> None:
        self.cfg = cfg
        self.dt = dt
        self.lo = np.asarray(ctrl_range[:, 0], dtype=float).copy()
        self.hi = np.asarray(ctrl_range[:, 1], dtype=float).copy()
        limit = np.maximum(np.abs(self.lo), np.abs(self.hi))
        self.n_delay = int(round(cfg.delay / dt))
        self.gain = 1.0 - math.exp(-dt / cfg.time_constant) if cfg.time_constant > 0 else 1.0
        self.max_step = cfg.rate_limit * limit * dt if cfg.rate_limit > 0 else None
        self.reset()

    def reset(self) -> None:
        """Forget the delay line and the lag state (the next command primes both)."""
        self._buffer = np.zeros((max(self.n_delay, 1), self.lo.size))
        self._head = 0
        self.output = np.zeros(self.lo.size)
        """(12,) actuator torque acting on the joints in the last step, N m (a buffer
        overwritten by every step)."""
        self._dy = np.zeros(self.lo.size)
        self._neg_max_step = None if self.max_step is None else -self.max_step
        self._primed = False

    def step(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Advance one physics step with the command ``tau_cmd`` (12, N m); returns the output
        (12, N m) to apply during this step (:attr:`output`, overwritten by the next step).

        In-place ufuncs (no temporaries; the same operations in the same order as the equations
        of the module docstring, so the same values bit for bit)."""
        cmd = np.asarray(tau_cmd, dtype=float)
        out, dy = self.output, self._dy
        if not self._primed:
            self._buffer[:] = cmd
            np.maximum(np.minimum(cmd, self.hi), self.lo, out=out)
            self._primed = True
        if self.n_delay:
            row = self._buffer[self._head]  # the command of n_delay steps ago
            np.subtract(row, out, out=dy)
            row[:] = cmd
            self._head = (self._head + 1) % self.n_delay
        else:
            np.subtract(cmd, out, out=dy)
        np.multiply(self.gain, dy, out=dy)
        if self.max_step is not None:  # np.minimum/maximum: a third of np.clip's cost here
            np.minimum(dy, self.max_step, out=dy)
            np.maximum(dy, self._neg_max_step, out=dy)
        np.add(out, dy, out=out)
        np.minimum(out, self.hi, out=out)
        np.maximum(out, self.lo, out=out)
        return out
