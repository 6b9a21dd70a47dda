"""MuJoCo, Pinocchio and the CasADi leg kinematics agree on the Scalf-III MJCF.

The same file (``models/scalf3/scalf3.xml``, and the prototype variant
``scalf3_prototype.xml``) is loaded by both engines; masses, centres of mass and
inertias of every body, foot positions and foot Jacobians must agree to 1e-9 at random joint
angles (trunk at the identity pose, so B = W), and the CasADi ``leg_kinematics`` function must
agree with Pinocchio to 1e-9.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from mj_legs import foot_errors, mj_set_legs

from scalf_casadi import config, conventions
from scalf_casadi.kinematics.leg import leg_kinematics_function
from scalf_casadi.kinematics.robot import RobotDescription, load_robot

N_SAMPLES = 25
TOL = 1e-9
HOME_HEIGHT = 0.70  # trunk-centre height of the 'home' keyframe, m (README)


VARIANTS = {  # robot.variant -> (robot MJCF, scene, Table 1: trunk mass, leg mass)
    "simulation": ("scalf3.xml", "scene.xml", 300.0, 1.0),
    "prototype": ("scalf3_prototype.xml", "scene_prototype.xml", 275.0, 15.0),
}


@pytest.fixture(scope="module", params=list(VARIANTS))
def variant(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def robot(variant) -> RobotDescription:
    return load_robot(config.MODEL_DIR / "scalf3" / VARIANTS[variant][0])


@pytest.fixture(scope="module")
def mj_model(variant) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(config.MODEL_DIR / "scalf3" / VARIANTS[variant][0]))


@pytest.fixture(scope="module")
def samples(robot) -> np.ndarray:
    """(N_SAMPLES, 12) joint angles drawn uniformly inside the joint ranges."""
    rng = np.random.default_rng(20240611)
    lo, hi = robot.joint_lower.reshape(-1), robot.joint_upper.reshape(-1)
    return rng.uniform(lo, hi, size=(N_SAMPLES, conventions.N_JOINTS))


def test_description_read_from_mjcf(robot, variant):
    # Table 1 (the variant's column) and the README's choices, read back from the model
    m_trunk, m_leg = VARIANTS[variant][2:]
    assert robot.trunk_mass == pytest.approx(m_trunk, abs=1e-12)
    assert_allclose(robot.leg_masses, m_leg, atol=1e-12)
    assert robot.total_mass == pytest.approx(m_trunk + 4 * m_leg, abs=1e-12)
    assert_allclose(robot.link_masses.sum(axis=1), robot.leg_masses, atol=1e-12)
    assert_allclose(np.abs(robot.hip_to_thigh[:, 1]), 0.045, atol=1e-12)
    assert_allclose(-robot.thigh_to_calf[:, 2], 0.451, atol=1e-12)
    assert_allclose(-robot.calf_to_foot[:, 2], 0.405, atol=1e-12)
    # legs by name: left legs at +y, front legs at +x
    sx = np.array([1 if leg[0] == "F" else -1 for leg in conventions.LEGS])
    sy = np.array([1 if leg[1] == "L" else -1 for leg in conventions.LEGS])
    assert np.all(np.sign(robot.hip_positions_B[:, 0]) == sx)
    assert np.all(np.sign(robot.hip_positions_B[:, 1]) == sy)
    assert robot.foot_radius == pytest.approx(0.03, abs=1e-12)
    again = load_robot(robot.mjcf_path)
    assert robot == again and hash(robot) == hash(again)
    with pytest.raises(ValueError):
        robot.hip_positions_B[0, 0] = 1.0  # read-only


def test_masses_and_inertias_agree(robot, mj_model):
    m, pm = mj_model, robot.model
    total = 0.0
    for b in range(1, m.nbody):
        name = m.body(b).name
        fid = pm.getFrameId(name)
        joint = pm.frames[fid].parentJoint
        assert pm.frames[fid].type.name == "BODY" and pm.names[joint] != "universe"
        inertia = pm.inertias[joint]
        assert inertia.mass == pytest.approx(m.body_mass[b], abs=TOL), name
        assert_allclose(inertia.lever, m.body_ipos[b], atol=TOL, err_msg=name)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[b])
        R = R.reshape(3, 3)
        assert_allclose(inertia.inertia, R @ np.diag(m.body_inertia[b]) @ R.T, atol=TOL,
                        err_msg=name)
        total += m.body_mass[b]
    assert sum(pm.inertias[j].mass for j in range(1, pm.njoints)) == pytest.approx(total, abs=TOL)
    assert robot.total_mass == pytest.approx(total, abs=TOL)
    assert robot.trunk_mass == pytest.approx(m.body_mass[m.body("trunk").id], abs=TOL)
    assert_allclose(robot.trunk_inertia_diag, m.body_inertia[m.body("trunk").id], atol=TOL)


def test_joint_ranges_agree(robot, mj_model):
    for k, name in enumerate(conventions.JOINT_NAMES):
        rng = mj_model.jnt_range[mj_model.joint(name).id]
        assert robot.joint_lower.reshape(-1)[k] == pytest.approx(rng[0], abs=TOL)
        assert robot.joint_upper.reshape(-1)[k] == pytest.approx(rng[1], abs=TOL)


def test_foot_positions_and_jacobians_agree_with_mujoco(robot, mj_model, samples):
    m = mj_model

    def other_legs_still(k, foot, jacp):
        # the foot does not move with the other legs' joints
        others = [m.jnt_dofadr[m.joint(n).id] for n in conventions.JOINT_NAMES
                  if not n.startswith(conventions.LEGS[k] + "_")]
        assert np.abs(jacp[:, others]).max() == 0.0

    worst_p, worst_J = foot_errors(robot, m, samples, other_legs_still)
    assert worst_p < TOL, worst_p
    assert worst_J < TOL, worst_J


def test_casadi_leg_kinematics_agrees_with_pinocchio(robot, samples):
    f = leg_kinematics_function(robot)
    assert f.name() == "leg_kinematics"
    assert f.name_in() == ["q"] and f.name_out() == ["p_foot_B", "J_foot_B", "Jw_calf_B"]
    assert f.size_out(0) == (12, 1) and f.size_out(1) == (12, 3) and f.size_out(2) == (12, 3)
    assert f.is_a("SXFunction")
    for q12 in samples:
        p, J, _ = f(q12)
        assert_allclose(np.array(p).reshape(4, 3), robot.foot_positions_B(q12), rtol=0, atol=TOL)
        assert_allclose(np.array(J).reshape(4, 3, 3), robot.foot_jacobians_B(q12), rtol=0,
                        atol=TOL)


def test_casadi_jacobian_matches_finite_differences(robot, samples):
    f = leg_kinematics_function(robot)
    h = 1e-6
    for q12 in samples[:5]:
        _, J, _ = f(q12)
        J = np.array(J)
        for j in range(conventions.N_JOINTS):
            dq = np.zeros(conventions.N_JOINTS)
            dq[j] = h
            dp = (np.array(f(q12 + dq)[0]) - np.array(f(q12 - dq)[0])).ravel() / (2 * h)
            leg = j // 3
            assert_allclose(dp[3 * leg:3 * leg + 3], J[3 * leg:3 * leg + 3, j % 3], atol=1e-8)
            mask = np.ones(12, bool)
            mask[3 * leg:3 * leg + 3] = False
            assert np.abs(dp[mask]).max() == 0.0


def test_casadi_calf_angular_jacobian_agrees_with_pinocchio(robot, samples):
    """Jw_calf_B (used by leg odometry to remove foot rolling) equals Pinocchio's angular
    Jacobian of the calf body, trunk at identity (B = W)."""
    f = leg_kinematics_function(robot)
    model, data = robot.model, robot.model.createData()
    calf_frames = [model.getFrameId(f"{leg}_calf") for leg in conventions.LEGS]
    for q12 in samples:
        Jw = np.array(f(q12)[2])
        q = robot._q_full(q12)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for k, fid in enumerate(calf_frames):
            J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            assert_allclose(Jw[3 * k:3 * k + 3], J6[3:6, robot.v_index[k]], rtol=0, atol=TOL)


def test_leg_ik_round_trip(robot, samples):
    for q12 in samples:
        p = robot.foot_positions_B(q12)
        for k in range(conventions.N_LEGS):
            q_ik = robot.leg_ik(conventions.LEGS[k], p[k])
            assert_allclose(robot.foot_positions_B(np.tile(q_ik, 4))[k], p[k], atol=1e-12)
            # below the hip axis the solution inside the joint ranges is unique
            below = (p[k] - robot.hip_positions_B[k])[2] < -0.1
            if below:
                assert_allclose(q_ik, q12[3 * k:3 * k + 3], atol=1e-9)
    with pytest.raises(ValueError):
        robot.leg_ik("FL", robot.hip_positions_B[0] + [0.0, 0.0, -2.0])


def test_home_pose(robot, variant):
    q = robot.home_joint_angles(HOME_HEIGHT)
    p = robot.foot_positions_B(q)
    assert_allclose(p[:, :2], (robot.hip_positions_B + robot.hip_to_thigh)[:, :2], atol=1e-12)
    assert_allclose(p[:, 2], -(HOME_HEIGHT - robot.foot_radius), atol=1e-12)
    assert np.all(q >= robot.joint_lower.reshape(-1)) and np.all(q <= robot.joint_upper.reshape(-1))
    # the scene's 'home' keyframe is this stance (written with 3-4 decimals)
    m = mujoco.MjModel.from_xml_path(str(config.MODEL_DIR / "scalf3" / VARIANTS[variant][1]))
    key = m.key("home")
    assert key.qpos[2] == pytest.approx(HOME_HEIGHT, abs=1e-12)
    q_key = [key.qpos[m.jnt_qposadr[m.joint(n).id]] for n in conventions.JOINT_NAMES]
    assert_allclose(q_key, q, atol=5e-4)


def test_prototype_model_is_generated_from_the_simulation_model():
    """scalf3_prototype.xml and scene_prototype.xml are what scripts/gen_prototype_model.py
    writes from scalf3.xml and scene.xml (one source for the geometry)."""
    import runpy

    script = runpy.run_path(str(config.REPO_ROOT / "scripts" / "gen_prototype_model.py"))
    assert script["main"](["--check"]) == 0


def test_prototype_shares_the_geometry():
    sim = load_robot(config.MODEL_DIR / "scalf3" / "scalf3.xml")
    proto = load_robot(config.MODEL_DIR / "scalf3" / "scalf3_prototype.xml")
    for name in ("hip_positions_B", "hip_to_thigh", "thigh_to_calf", "calf_to_foot",
                 "joint_axes", "joint_lower", "joint_upper", "torque_limits", "armature"):
        assert_allclose(getattr(proto, name), getattr(sim, name), rtol=0, atol=0, err_msg=name)
    assert proto.foot_radius == sim.foot_radius


def test_robot_description_follows_the_variant():
    from scalf_casadi.kinematics.robot import robot_description

    for variant, (mjcf, scene, m_trunk, _) in VARIANTS.items():
        cfg = config.config_from_dict({"robot": {"variant": variant}})
        assert cfg.plant.scene == f"scalf3/{scene}"
        robot = robot_description(cfg)
        assert robot.mjcf_path.name == mjcf
        assert robot.trunk_mass == pytest.approx(m_trunk) == cfg.plant.trunk_mass
        # the controller's single rigid body carries trunk and legs (prototype: 275 + 60 kg)
        assert cfg.controller.trunk_mass == pytest.approx(
            300.0 if variant == "simulation" else robot.total_mass)
        assert cfg.controller.leg_dynamics == (variant == "prototype")
        assert cfg.controller.body_inertia == ("trunk" if variant == "simulation" else "robot")
    # explicit keys win over the preset
    cfg = config.config_from_dict({"robot": {"variant": "prototype"},
                                   "controller": {"trunk_mass": 320.0, "leg_dynamics": False}})
    assert cfg.controller.trunk_mass == 320.0 and not cfg.controller.leg_dynamics
    assert cfg.plant.trunk_mass == 275.0


def test_composite_inertia_agrees_with_mujoco(robot, mj_model, samples):
    """RobotDescription.composite_inertia_B (the MPC's body inertia with body_inertia = 'robot')
    equals the sum of MuJoCo's body inertias about the common CoM (parallel axes)."""
    m = mj_model
    d = mujoco.MjData(m)
    for q12 in [robot.home_joint_angles(HOME_HEIGHT), *samples[:5]]:
        mj_set_legs(m, d, q12)
        mass = m.body_mass[1:]
        com = (mass[:, None] * d.xipos[1:]).sum(axis=0) / mass.sum()
        total = np.zeros((3, 3))
        for b in range(1, m.nbody):
            R = d.ximat[b].reshape(3, 3)
            r = d.xipos[b] - com
            total += R @ np.diag(m.body_inertia[b]) @ R.T + m.body_mass[b] * (
                r @ r * np.eye(3) - np.outer(r, r))
        assert_allclose(robot.composite_inertia_B(q12), total, rtol=0, atol=TOL)
