"""MuJoCo side of the Pinocchio agreement tests (test_model_agreement.py, test_robots.py)."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import mujoco
import numpy as np

from scalf_casadi import conventions


def mj_set_legs(m: mujoco.MjModel, d: mujoco.MjData, q12: np.ndarray) -> None:
    """Trunk at the identity pose, leg joints by name, then kinematics (no dynamics)."""
    adr = m.jnt_qposadr[m.joint("root").id]
    d.qpos[:] = m.qpos0
    d.qpos[adr:adr + 7] = [0, 0, 0, 1, 0, 0, 0]
    for name, q in zip(conventions.JOINT_NAMES, q12):
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)


def foot_errors(robot, m: mujoco.MjModel, samples: Iterable[np.ndarray],
                per_foot: Callable[[int, str, np.ndarray], None] | None = None
                ) -> tuple[float, float]:
    """Worst |p_MuJoCo - p_Pinocchio| (m) and |J_MuJoCo - J_Pinocchio| (m/rad) of the foot sites
    (B = W at the identity trunk pose) over the joint samples (each (12,), rad);
    ``per_foot(k, foot, jacp)`` is called with each foot's full (3, nv) MuJoCo Jacobian."""
    d = mujoco.MjData(m)
    jacp = np.zeros((3, m.nv))
    worst_p = worst_J = 0.0
    for q12 in samples:
        mj_set_legs(m, d, q12)
        p_pin = robot.foot_positions_B(q12)
        J_pin = robot.foot_jacobians_B(q12)
        for k, foot in enumerate(conventions.FOOT_NAMES):
            site = m.site(foot).id
            mujoco.mj_jacSite(m, d, jacp, None, site)
            cols = [m.jnt_dofadr[m.joint(n).id] for n in conventions.JOINT_NAMES[3 * k:3 * k + 3]]
            worst_p = max(worst_p, np.abs(d.site_xpos[site] - p_pin[k]).max())
            worst_J = max(worst_J, np.abs(jacp[:, cols] - J_pin[k]).max())
            if per_foot is not None:
                per_foot(k, foot, jacp)
    return worst_p, worst_J
