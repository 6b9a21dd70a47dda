"""Sensor noise of Sec. V-C / Table 2: Gaussian noise on foot positions and contact forces.

The controller reads foot positions and contact forces only through the joint sensors (forward
kinematics of ``q`` and eq. 20, ``F = -J^-T tau``), so the noise of Table 2 is realised on them.
Per leg, with ``J`` the 3x3 Jacobian of the foot-site position in B with respect to the leg's
joints (MuJoCo's ``mj_jacSite`` at the state the sensor frame was computed at, rotated to B)::

    p_noise ~ N(0, position_std^2 I)                 (B axes, m)
    f_noise ~ N(force_mean e_z, force_std^2 I)       (B axes, N; the mean is along z of B)
    q_meas   = q   + J^-1 p_noise                    (FK(q_meas) = FK(q) + p_noise + O(p^2))
    tau_meas = tau - J^T f_noise                     (-J^-T tau_meas = -J^-T tau + f_noise)

Every leg gets fresh draws in each sensor frame (four feet, swing or stance alike). The draws come
from a numpy ``Generator`` seeded with ``[seed, NOISE_STREAM]`` (the scenario ``seed``), so a run
is reproducible and this stream is independent of other draws from the same seed. Only the
returned sensor frame is perturbed, never the physics.
"""

from __future__ import annotations

import mujoco
import numpy as np

from scalf_casadi.config import NoiseConfig
from scalf_casadi.conventions import FOOT_NAMES, JOINT_NAMES, N_LEGS
from scalf_casadi.signals import SENSORS

NOISE_STREAM = 0x5E1505
"""Second word of the noise generator's seed (keeps it apart from other uses of ``seed``)."""


class SensorNoise:
    """Draws the Table 2 noise for one sensor frame.

    Args:
        cfg: noise section.
        model: the compiled model.
        trunk: body id of the trunk.
        seed: the scenario seed.
    """

    def __init__(self, cfg: NoiseConfig, model: mujoco.MjModel, trunk: int, seed: int) -> None:
        self.cfg = cfg
        self.model = model
        self.trunk = trunk
        self.seed = seed
        self.sites = [model.site(name).id for name in FOOT_NAMES]
        dofs = np.array([model.jnt_dofadr[model.joint(n).id] for n in JOINT_NAMES])
        self.leg_dofs = dofs.reshape(N_LEGS, 3)
        self._jacp = np.zeros((3, model.nv))
        self.rng = np.random.default_rng([seed, NOISE_STREAM])

    @property
    def active(self) -> bool:
        c = self.cfg
        return c.position_std > 0.0 or c.force_std > 0.0 or c.force_mean != 0.0

    def reset(self) -> None:
        """Restart the random stream (same seed, same draws)."""
        self.rng = np.random.default_rng([self.seed, NOISE_STREAM])

    def foot_jacobians_B(self, data: mujoco.MjData) -> np.ndarray:
        """Foot-site Jacobians (4, 3, 3) in B w.r.t. each leg's joints, m/rad, at ``data``."""
        R_WB = data.xmat[self.trunk].reshape(3, 3)
        J = np.empty((N_LEGS, 3, 3))
        for leg, site in enumerate(self.sites):
            mujoco.mj_jacSite(self.model, data, self._jacp, None, site)
            J[leg] = R_WB.T @ self._jacp[:, self.leg_dofs[leg]]
        return J

    def draw(self, data: mujoco.MjData) -> np.ndarray:
        """Additive noise (SENSORS.size,) for the frame computed at ``data``'s last forward pass.

        Zero except in the ``q`` (rad) and ``tau`` (N m) blocks.
        """
        c = self.cfg
        J = self.foot_jacobians_B(data)
        p = c.position_std * self.rng.standard_normal((N_LEGS, 3))
        f = c.force_std * self.rng.standard_normal((N_LEGS, 3))
        f[:, 2] += c.force_mean
        out = np.zeros(SENSORS.size)
        out[SENSORS.slice("q")] = np.linalg.solve(J, p[..., None])[..., 0].ravel()
        out[SENSORS.slice("tau")] = -np.einsum("kij,ki->kj", J, f).ravel()
        return out
