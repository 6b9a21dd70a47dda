"""Plant-test helpers: hold the robot on its home stance with a joint PD (no controller)."""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.config import config_from_dict
from scalf_casadi.conventions import JOINT_NAMES
from scalf_casadi.kinematics.robot import load_robot
from scalf_casadi.plant.scalf3 import Scalf3Plant

KP, KD = 5000.0, 150.0
"""Joint PD gains, N m/rad and N m s/rad (holds 400 kg with about 0.05 rad of knee sag)."""


@pytest.fixture(scope="session")
def q_home() -> np.ndarray:
    """(12,) IK joint angles of the 0.70 m home stance, rad."""
    return load_robot().home_joint_angles(0.70)


class Held:
    """A plant whose joints are held at ``q_home`` by a PD on the true joint sensors."""

    def __init__(self, plant: Scalf3Plant, q_home: np.ndarray) -> None:
        self.plant = plant
        self.q_home = q_home
        m = plant.model
        joints = [m.joint(name).id for name in JOINT_NAMES]
        self._qadr = m.jnt_qposadr[joints]
        self._vadr = m.jnt_dofadr[joints]

    def tau(self) -> np.ndarray:
        """PD torques (12,) on the true joint state (never on the noisy sensor frame), N m."""
        d = self.plant.data
        return KP * (self.q_home - d.qpos[self._qadr]) - KD * d.qvel[self._vadr]

    def run_until(self, t_end: float, each=None) -> None:
        """Step until ``plant.time >= t_end``; call ``each(plant)`` after every step."""
        p = self.plant
        while p.time < t_end - 1e-9:
            p.step(self.tau())
            if each is not None:
                each(p)


@pytest.fixture
def held(q_home):
    """Factory: ``held(**scenario_dict)`` -> :class:`Held` around ``Scalf3Plant.from_scenario``."""
    def make(**data) -> Held:
        return Held(Scalf3Plant.from_scenario(config_from_dict(data)), q_home)
    return make
