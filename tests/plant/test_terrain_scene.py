"""Inclined ground (issue 10): the scene built from ``terrain.*`` and its ground truth."""

import math

import mujoco
import numpy as np
import pytest

from scalf_casadi.config import ConfigError, TerrainConfig, load_scenario
from scalf_casadi.plant.disturbances import Disturbances, build_model
from scalf_casadi.plant.scalf3 import Scalf3Plant, scene_path
from scalf_casadi.plant.terrain import TerrainGeometry, terrain_angles, tilt_rotation

FOOT_RADIUS = 0.03


def plant_of(*overrides):
    return Scalf3Plant.from_scenario(load_scenario("trot-in-place", list(overrides)))


def ray_height(plant, xy):
    """Height of the first ground surface (geom group 0: not the robot) below (x, y, 5 m), by
    MuJoCo's ray cast, m."""
    geom = np.zeros(1, np.int32)
    groups = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
    d = mujoco.mj_ray(plant.model, plant.data, np.array([xy[0], xy[1], 5.0]),
                      np.array([0.0, 0.0, -1.0]), groups, 1, -1, geom)
    return 5.0 - d


def test_flat_scene_is_the_scene_file():
    """terrain.kind = 'flat' (the default) compiles the scene exactly as before."""
    scene = scene_path("scalf3/scene.xml")
    ref = mujoco.MjModel.from_xml_path(str(scene))
    for cfg in (None, TerrainConfig(), TerrainConfig(kind="slope", slope_deg=0.0)):
        m = build_model(scene, Disturbances(), cfg)
        assert m.ngeom == ref.ngeom and m.opt.noslip_iterations == ref.opt.noslip_iterations
        np.testing.assert_array_equal(m.key_qpos, ref.key_qpos)
        np.testing.assert_array_equal(m.geom_pos, ref.geom_pos)
        np.testing.assert_array_equal(m.geom_quat, ref.geom_quat)
    plant = plant_of()
    assert plant.terrain is None and plant.ground_geoms == [plant.floor_geom]


@pytest.mark.parametrize("heading", [0.0, 90.0, 30.0])
def test_slope_surface_and_home_pose(heading):
    plant = plant_of("terrain.kind=slope", "terrain.slope_deg=15", f"terrain.heading_deg={heading}")
    geo = plant.terrain
    for xy in ([0.0, 0.0], [1.0, 0.5], [-2.0, 1.0]):
        assert ray_height(plant, xy) == pytest.approx(float(geo.height(np.array(xy))), abs=1e-9)
    # uphill along the heading by tan(15 deg)
    u = geo.uphill
    assert float(geo.height(u)) == pytest.approx(math.tan(math.radians(15.0)), abs=1e-12)
    # home: every foot sphere touches the ground; trunk parallel to it at 0.7 m along the normal
    feet = plant.data.geom_xpos[plant.foot_geoms]
    np.testing.assert_allclose(geo.height_above(feet), FOOT_RADIUS, atol=2e-3)
    assert plant.truth().height == pytest.approx(0.7, abs=1e-9)
    R = plant.data.xmat[plant.trunk_id].reshape(3, 3)
    np.testing.assert_allclose(R[:, 2], geo.normal(np.zeros(2)), atol=1e-9)


def test_ramp_surface_is_continuous_at_the_kinks():
    plant = plant_of("terrain.kind=ramp", "terrain.slope_deg=12", "terrain.heading_deg=30",
                     "terrain.ramp_start_m=1.5", "terrain.ramp_length_m=1.5")
    geo = plant.terrain
    u, lat = geo.uphill, np.array([-geo.uphill[1], geo.uphill[0]])
    rise = 1.5 * math.tan(math.radians(12.0))
    for s in (0.5, 1.499, 1.501, 2.2, 2.999, 3.001, 5.0):
        for w in (-1.0, 0.0, 2.0):
            xy = s * u + w * lat
            assert ray_height(plant, xy) == pytest.approx(float(geo.height(xy)), abs=1e-6)
    assert float(geo.height(10 * u)) == pytest.approx(rise, abs=1e-12)
    # the robot starts on the lower flat part, as on the flat scene
    np.testing.assert_allclose(plant.data.qpos[0:7], [0, 0, 0.7, 1, 0, 0, 0], atol=1e-12)
    assert len(plant.ground_geoms) == 3


def test_inclined_scenes_run_the_no_slip_solver():
    """MuJoCo's soft friction creeps under a sustained tangential force (a robot standing on
    15 deg: 0.04 m/s); inclined scenes run the no-slip solver, flat ones keep the scene's."""
    plant = plant_of("terrain.kind=slope", "terrain.slope_deg=15")
    assert plant.model.opt.noslip_iterations > 0


def test_terrain_angles_convention():
    # uphill along +x: nose-up pitch is negative in R = Rz Ry Rx
    th = math.radians(15.0)
    a, b = terrain_angles(np.array([-math.sin(th), 0.0, math.cos(th)]))
    assert a == pytest.approx(0.0) and b == pytest.approx(-th)
    a, b = terrain_angles(np.array([0.0, -math.sin(th), math.cos(th)]))
    assert a == pytest.approx(th) and b == pytest.approx(0.0)
    n = np.array([0.2, -0.1, 0.97])
    n /= np.linalg.norm(n)
    np.testing.assert_allclose(tilt_rotation(n)[:, 2], n, atol=1e-12)


def test_plane_under_a_slope_is_the_slope():
    geo = TerrainGeometry(TerrainConfig(kind="slope", slope_deg=12.0, heading_deg=40.0))
    n = geo.plane_under(np.array([[1.0, 2.0, 0.7]]), np.array([0.7]))
    np.testing.assert_allclose(n[0], geo.normal(np.zeros(2)), atol=1e-12)


@pytest.mark.parametrize("key, value", [("terrain.kind", "stairs"), ("terrain.slope_deg", 45),
                                        ("terrain.ramp_start_m", 0.5), ("terrain.colour", 1)])
def test_terrain_config_is_strict(key, value):
    with pytest.raises(ConfigError, match="terrain"):
        load_scenario("trot-in-place", [f"{key}={value!r}" if isinstance(value, str)
                                        else f"{key}={value}"])
