"""The URDF quadrupeds of example-robot-data (``robot.name``): Pinocchio on the URDF, MuJoCo on the
generated MJCF and the CasADi leg kinematics agree (masses, feet, foot Jacobians at random poses,
1e-9), the committed models are the generator's output, and ``robot.toml`` holds the URDF's
masses and a source for every value.

The same checks as tests/kinematics/test_model_agreement.py (Scalf-III's MJCF on both sides), with
the URDF's names on the Pinocchio side and ``conventions`` names on the MuJoCo side.
"""

from __future__ import annotations

import tomllib

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from mj_legs import foot_errors, mj_set_legs

from scalf_casadi import config, conventions
from scalf_casadi.kinematics.leg import leg_kinematics_function
from scalf_casadi.kinematics.robot import (RobotDescription, load_robot, load_robot_spec,
                                           robot_description, robot_names)
from scalf_casadi.plant.urdf_model import readme, robot_mjcf, scene_mjcf

N_SAMPLES = 25
TOL = 1e-9
ROBOTS = robot_names()


EXAMPLE_ROBOT_DATA_QUADRUPEDS = {"a1", "anymal_b", "anymal_c", "b1", "b1-z1", "go1", "go2", "hyq",
                                 "laikago", "solo12"}


def test_every_quadruped_of_example_robot_data_is_there():
    assert set(ROBOTS) == EXAMPLE_ROBOT_DATA_QUADRUPEDS
    assert set(config.ROBOT_NAMES) == {"scalf3", *ROBOTS}


@pytest.fixture(scope="module", params=ROBOTS)
def name(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def robot(name) -> RobotDescription:
    return load_robot(spec=load_robot_spec(name))


@pytest.fixture(scope="module")
def mj_model(name) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(config.MODEL_DIR / name / "scene.xml"))


@pytest.fixture(scope="module")
def samples(robot) -> np.ndarray:
    """(N_SAMPLES, 12) joint angles drawn uniformly inside the joint ranges."""
    rng = np.random.default_rng(20261215)
    lo, hi = robot.joint_lower.reshape(-1), robot.joint_upper.reshape(-1)
    return rng.uniform(lo, hi, size=(N_SAMPLES, conventions.N_JOINTS))


def test_committed_models_are_the_generators_output(name, robot):
    spec = load_robot_spec(name)
    for fname, text in (("robot.xml", robot_mjcf(spec, robot)),
                        ("scene.xml", scene_mjcf(spec, robot)),
                        ("README.md", readme(spec, robot))):
        committed = (config.MODEL_DIR / name / fname).read_text(encoding="utf-8")
        assert committed == text, f"models/{name}/{fname}: run scripts/gen_robot_models.py"


SOURCE_KINDS = ("URDF", "MJCF", "chosen:", "assumed:", "data sheet:", "paper:")
"""How a robot.toml value's source begins: the URDF, another model, a paper or data sheet, or a
choice / an assumption stated as such."""
DERIVED = ("trunk_mass", "leg_mass", "total_mass", "height", "gait_frequency", "natural_speed",
           "cabin")
"""What urdf_values derives: robot.toml must not repeat it."""


def test_robot_toml_keeps_only_what_no_urdf_says_each_with_a_source(name):
    data = tomllib.loads((config.MODEL_DIR / name / "robot.toml").read_text(encoding="utf-8"))
    for table in ("values", "realistic", "realistic_controller"):
        for key, entry in data.get(table, {}).items():
            assert set(entry) == {"value", "source"} and entry["source"].strip(), key
            assert entry["source"].startswith(SOURCE_KINDS), (key, entry["source"])
    assert not set(DERIVED) & set(data["values"])
    assert data["actuation"]["kind"] == ("hydraulic" if name == "hyq" else "electric")
    assert set(config.robot_sources(name)) == set(config.robot_values(name))


def test_derived_masses_match_the_urdf(name, robot):
    v = config.robot_values(name)
    spec = load_robot_spec(name)
    full = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
    assert v["total_mass"] == pytest.approx(sum(i.mass for i in full.inertias), abs=1e-9)
    assert v["trunk_mass"] == pytest.approx(robot.trunk_mass, abs=1e-12)
    legs = [sum(full.inertias[full.getJointId(spec.joint_name(k, j))].mass for j in range(3))
            for k in range(conventions.N_LEGS)]
    assert v["leg_mass"] == pytest.approx(np.mean(legs), abs=1e-9)
    if not spec.locked_joints:  # the trunk is everything the legs are not
        assert v["trunk_mass"] == pytest.approx(v["total_mass"] - sum(legs), abs=1e-9)


def _sagittal_reach(robot: RobotDescription, spec, leg: int) -> float:
    """Largest thigh-joint-to-foot distance in the x-z plane over the knee's angle (Pinocchio,
    the URDF's own frames): the leg's full extension."""
    model, data = robot.model, robot.model.createData()
    thigh = model.getJointId(spec.joint_name(leg, 1))
    best = 0.0
    for a in np.linspace(-np.pi, np.pi, 3601):
        q12 = np.zeros(conventions.N_JOINTS)
        q12[3 * leg + 2] = a
        pin.framesForwardKinematics(model, data, robot._q_full(q12))
        d = data.oMf[robot.foot_frame_ids[leg]].translation - data.oMi[thigh].translation
        best = max(best, float(np.hypot(d[0], d[2])))
    return best


def test_standing_height_and_gait_follow_the_legs_geometry(name, robot):
    """Every robot stands as bent as Scalf-III (0.70 m = foot radius 0.03 m + 78.3 % of its
    0.451 + 0.405 m leg, Table 1) and trots at Scalf-III's Froude number (1.5 Hz at 0.70 m)."""
    v = config.robot_values(name)
    spec = load_robot_spec(name)
    share = (0.70 - 0.03) / (0.451 + 0.405)
    reach = np.mean([_sagittal_reach(robot, spec, k) for k in range(conventions.N_LEGS)])
    depth = -np.mean([robot.model.jointPlacements[robot.model.getJointId(spec.joint_name(k, 0))]
                      .translation[2] for k in range(conventions.N_LEGS)])
    hip_drop = -np.mean(robot.hip_to_thigh[:, 2])
    assert v["height"] == pytest.approx(depth + hip_drop + share * reach + robot.foot_radius,
                                        abs=2e-4)
    assert v["gait_frequency"] == pytest.approx(1.5 * np.sqrt(0.70 / v["height"]), rel=1e-12)
    assert v["natural_speed"] == pytest.approx(np.sqrt(v["height"] / 0.70), rel=1e-12)
    assert 0.2 < v["height"] < 0.7


def test_trunk_box_cabin_and_limits_come_from_the_urdf_unless_given(name, robot, mj_model):
    v = config.robot_values(name)
    spec = load_robot_spec(name)
    box = mj_model.geom_size[mj_model.geom("trunk").id]
    assert_allclose(2 * box, v["trunk_box"], atol=1e-12)
    assert_allclose(v["cabin"], [0.375 * v["trunk_box"][0], 0.35 * v["trunk_box"][1]],
                    rtol=1e-12)
    full = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
    effort = [full.effortLimit[full.idx_vs[full.getJointId(spec.joint_name(k, j))]]
              for k in range(conventions.N_LEGS) for j in range(3)]
    expected = np.tile(spec.torque_limits, 4) if spec.torque_limits is not None else effort
    assert_allclose(robot.torque_limits, expected, rtol=0, atol=0)
    lower = [full.lowerPositionLimit[full.idx_qs[full.getJointId(spec.joint_name(k, j))]]
             for k in range(conventions.N_LEGS) for j in range(3)]
    assert_allclose(robot.joint_lower.reshape(-1), lower, rtol=0, atol=0)


def test_masses_and_inertias_agree(robot, mj_model, name):
    m, pm = mj_model, robot.model
    spec = load_robot_spec(name)
    pairs = [("trunk", pm.getJointId("root_joint"))]
    for k, leg in enumerate(conventions.LEGS):
        for j, kind in enumerate(conventions.JOINTS_PER_LEG):
            pairs.append((f"{leg}_{kind}", pm.getJointId(spec.joint_name(k, j))))
    for body, jid in pairs:
        b = m.body(body).id
        inertia = pm.inertias[jid]
        assert m.body_mass[b] == pytest.approx(inertia.mass, abs=TOL), body
        assert_allclose(m.body_ipos[b], inertia.lever, atol=TOL, err_msg=body)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[b])
        R = R.reshape(3, 3)
        assert_allclose(R @ np.diag(m.body_inertia[b]) @ R.T, inertia.inertia, atol=TOL,
                        err_msg=body)
    assert m.nbody - 1 == len(pairs)  # world + the trunk and twelve links, nothing else
    assert float(np.sum(m.body_mass)) == pytest.approx(robot.total_mass, abs=TOL)


def test_joint_ranges_and_torque_limits_agree(robot, mj_model):
    for k, joint in enumerate(conventions.JOINT_NAMES):
        rng = mj_model.jnt_range[mj_model.joint(joint).id]
        assert rng[0] == pytest.approx(robot.joint_lower.reshape(-1)[k], abs=TOL)
        assert rng[1] == pytest.approx(robot.joint_upper.reshape(-1)[k], abs=TOL)
        ctrl = mj_model.actuator_ctrlrange[mj_model.actuator(conventions.ACTUATOR_NAMES[k]).id]
        assert_allclose(ctrl, [-robot.torque_limits[k], robot.torque_limits[k]], atol=TOL)


def test_foot_positions_and_jacobians_agree_with_mujoco(robot, mj_model, samples):
    m = mj_model

    def foot_radius(k, foot, jacp):
        assert m.geom_size[m.geom(foot).id][0] == pytest.approx(robot.foot_radius)

    worst_p, worst_J = foot_errors(robot, m, samples, foot_radius)
    assert worst_p < TOL, worst_p
    assert worst_J < TOL, worst_J


def test_casadi_leg_kinematics_agrees_with_pinocchio(robot, samples, name):
    """The folded trunk-parallel chain (HyQ's joints turn about rotated z axes) is exact."""
    f = leg_kinematics_function(robot)
    model, data = robot.model, robot.model.createData()
    spec = load_robot_spec(name)
    calves = [model.getJointId(spec.joint_name(k, 2)) for k in range(conventions.N_LEGS)]
    for q12 in samples:
        p, J, Jw = (np.array(x) for x in f(q12))
        assert_allclose(p.reshape(4, 3), robot.foot_positions_B(q12), rtol=0, atol=TOL)
        assert_allclose(J.reshape(4, 3, 3), robot.foot_jacobians_B(q12), rtol=0, atol=TOL)
        pin.computeJointJacobians(model, data, robot._q_full(q12))
        for k, jid in enumerate(calves):
            J6 = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
            assert_allclose(Jw[3 * k:3 * k + 3], J6[3:6, robot.v_index[k]], rtol=0, atol=TOL)


def test_leg_ik_round_trip(robot, samples):
    for q12 in samples:
        p = robot.foot_positions_B(q12)
        for k in range(conventions.N_LEGS):
            q_ik = robot.leg_ik(k, p[k])
            assert_allclose(robot.foot_positions_B(np.tile(q_ik, 4))[k], p[k], atol=1e-12)


def test_home_keyframe_stands_at_the_nominal_height(robot, mj_model, name):
    height = config.robot_values(name)["height"]
    m = mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    assert d.qpos[2] == pytest.approx(height, abs=1e-12)
    for foot in conventions.FOOT_NAMES:  # the foot spheres touch the floor (z = 0)
        assert d.site_xpos[m.site(foot).id][2] == pytest.approx(robot.foot_radius, abs=1e-9)
    q = robot.home_joint_angles(height)
    assert np.all(q >= robot.joint_lower.reshape(-1)) and np.all(q <= robot.joint_upper.reshape(-1))


def test_scene_steps_without_warnings(mj_model):
    m = mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    for _ in range(200):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert np.isfinite(d.qpos).all()


def test_robot_preset(robot, name):
    """robot.name fills the plant's scene and masses, the controller's single rigid body
    (total mass, legs' dynamics removed), height and gait; explicit keys win."""
    cfg = config.config_from_dict({"robot": {"name": name}})
    v = config.robot_values(name)
    assert cfg.plant.scene == f"{name}/scene.xml"
    assert robot_description(cfg) == robot
    assert cfg.plant.trunk_mass == pytest.approx(robot.trunk_mass, abs=1e-6)
    assert cfg.controller.trunk_mass == pytest.approx(robot.total_mass, abs=1e-6)
    assert cfg.controller.leg_dynamics and cfg.controller.body_inertia == "robot"
    assert cfg.controller.height == v["height"]
    assert cfg.controller.gait.frequency_hz == v["gait_frequency"]
    # half a gait cycle over the horizon, as Scalf-III's 10 x 1/30 s at 1.5 Hz
    assert cfg.controller.mpc.dt * cfg.controller.mpc.horizon == pytest.approx(
        0.5 / v["gait_frequency"], rel=1e-12)
    lam = v["height"] / config.SCALF3_HEIGHT
    mu = v["total_mass"] / config.SCALF3_MASS
    ref = config.ScenarioConfig().controller
    assert_allclose(cfg.controller.stand.kp, np.array(ref.stand.kp) * mu / lam, rtol=1e-12)
    assert cfg.controller.mpc.fz_max == pytest.approx(ref.mpc.fz_max * mu, rel=1e-12)
    cfg = config.config_from_dict({"robot": {"name": name}, "controller": {"height": 0.5}})
    assert cfg.controller.height == 0.5
    with pytest.raises(config.ConfigError, match="robot.variant"):
        config.config_from_dict({"robot": {"name": name, "variant": "prototype"}})


def test_scalf3_preset_is_empty():
    assert config.robot_preset("scalf3") == {}
    assert config.config_from_dict({"robot": {"name": "scalf3"}}) == config.config_from_dict({})


def test_realistic_preset_resolves_for_every_robot(name):
    """plant.realism = "realistic": the robot's own actuator and sensor values (robot.toml
    [realistic]), its kind's preset and Scalf-III's realistic controller settings scaled; an
    explicit key still wins."""
    spec = load_robot_spec(name)
    cfg = config.config_from_dict({"robot": {"name": name}, "plant": {"realism": "realistic"}})
    a, s = cfg.plant.actuators, cfg.plant.sensors
    for key, value in spec.realistic.items():
        got = getattr(s, key) if hasattr(s, key) else getattr(a, key)
        assert got == value, key
    assert a.time_constant > 0 and s.encoder_resolution > 0 and s.gyro_noise_density > 0
    assert not s.orientation and not s.joint_velocity
    if spec.actuation == "electric":
        assert a.rate_limit == 0.0  # the current loop is the lag; no flow limit
    ref = config.REALISM_PRESETS["realistic"]["controller"]
    v = config.robot_values(name)
    mu, lam = v["total_mass"] / config.SCALF3_MASS, v["height"] / config.SCALF3_HEIGHT
    assert cfg.controller.wrench.sigma_force == pytest.approx(ref["wrench"]["sigma_force"] * mu)
    assert cfg.controller.wrench.sigma_moment == pytest.approx(
        ref["wrench"]["sigma_moment"] * mu * lam)
    assert cfg.controller.estimator.attitude == "filter"
    # The robot's own controller settings (robot.toml [realistic_controller]), each with a
    # source; the others keep the realistic preset's value.
    for key, value in spec.realistic_controller.items():
        node = cfg.controller
        for part in key.split("."):
            node = getattr(node, part)
        assert node == value, key
        assert spec.sources[f"realistic_controller.{key}"], key
    if "friction.swing" not in spec.realistic_controller:
        assert cfg.controller.friction.swing == 0.0
    ideal = config.config_from_dict({"robot": {"name": name}})
    assert ideal.controller.friction.swing == 0.0  # the ideal plant has no friction to feed
    cfg = config.config_from_dict({"robot": {"name": name}, "plant": {
        "realism": "realistic", "sensors": {"torque_noise": 0.0}}})
    assert cfg.plant.sensors.torque_noise == 0.0


def test_scalf3_realistic_preset_is_unchanged():
    assert config.realism_preset("realistic", "scalf3") is config.REALISM_PRESETS["realistic"]


def test_switch_guard_default_is_the_controllers_constant():
    from scalf_casadi.control.controller import SWITCH_GUARD_S

    assert config.ScenarioConfig().controller.wrench.switch_guard == SWITCH_GUARD_S
    cfg = config.config_from_dict({"robot": {"name": "b1"},
                                   "controller": {"wrench": {"switch_guard": 0.0}}})
    from scalf_casadi.control.controller import CTRL_PARAMS, controller_params
    from scalf_casadi.kinematics.robot import robot_description as describe

    params = CTRL_PARAMS.unpack(controller_params(cfg.controller, describe(cfg)))
    assert float(params["switch_guard"][0]) == 0.0
