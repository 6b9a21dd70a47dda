"""The plant of a URDF robot (robot.name): its generated scene, its masses, plant.com_offset added
to the URDF trunk's own (off-centre) CoM, the legs counted in the CoM truth, and the fall height
relative to its nominal height."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose

from scalf_casadi import config
from scalf_casadi.kinematics.robot import robot_description
from scalf_casadi.plant.scalf3 import Scalf3Plant, scene_path
from scalf_casadi.sim.exits import FALL_HEIGHT_M, fall_height, has_fallen
from scalf_casadi.signals import TRUTH


@pytest.mark.parametrize("name", ["hyq", "go2"])
def test_com_offset_moves_the_urdf_trunk_com(name):
    offset = [0.02, -0.01, 0.0]
    cfg = config.config_from_dict({"robot": {"name": name}, "plant": {"com_offset": offset}})
    plant = Scalf3Plant.from_scenario(cfg)
    model = mujoco.MjModel.from_xml_path(str(scene_path(cfg.plant.scene)))
    trunk = model.body("trunk").id
    assert np.abs(model.body_ipos[trunk]).max() > 1e-3  # the URDF trunk's CoM is off-centre
    assert_allclose(plant.model.body_ipos[trunk], model.body_ipos[trunk] + offset, atol=1e-15)
    assert plant.model.body_mass[trunk] == pytest.approx(robot_description(cfg).trunk_mass)
    assert plant.legs_in_com_truth
    # standing at home, the truth is the whole robot's CoM (legs included)
    robot = robot_description(cfg)
    assert float(np.sum(plant.model.body_mass)) == pytest.approx(robot.total_mass, abs=1e-9)


def test_scalf3_com_offset_unchanged():
    cfg = config.config_from_dict({"plant": {"com_offset": [0.15, -0.08, 0.0]}})
    plant = Scalf3Plant.from_scenario(cfg)
    assert plant.model.body_ipos[plant.trunk_id].tolist() == [0.15, -0.08, 0.0]
    assert not plant.legs_in_com_truth


def test_fall_height_is_half_the_nominal_height():
    assert fall_height(config.ScenarioConfig().controller.height) == FALL_HEIGHT_M == 0.35
    truth = np.zeros(TRUTH.size)
    truth[TRUTH.index("height")] = 0.30
    assert has_fallen(truth)  # Scalf-III's 0.35 m
    go2 = config.config_from_dict({"robot": {"name": "go2"}}).controller.height
    assert not has_fallen(truth, fall_height(go2))  # Go2 stands at 0.36 m
