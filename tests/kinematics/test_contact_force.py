"""Eq. 20's ``F = -J^-T tau`` against MuJoCo's contact forces on a standing robot.

The robot starts in the scene's ``home`` keyframe, the joints hold the IK stance with a PD
controller for 1 s, and then the ``contact_forces`` function (joint-position and actuator-torque
sensors only) must match MuJoCo's contact force on each foot, rotated into B with the true trunk
orientation, within 2 % of the foot's vertical force. Measured: about 0.34 % without any
correction; the remainder is explained by the 1 kg legs (leg gravity torques, about 0.2 %) and by
the ground force acting at the contact point 0.03 m below the sphere centre (about 0.15 %): with
both terms added back the error drops below 1e-3 (measured 6e-5).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from scalf_casadi import config, conventions
from scalf_casadi.kinematics.leg import contact_forces_from_torques
from scalf_casadi.kinematics.robot import load_robot

HEIGHT = 0.70       # home trunk height, m
KP, KD = 5000.0, 150.0  # joint PD gains, N m/rad and N m s/rad
SETTLE_STEPS = 1000     # 1 s at 1 ms


def _sensor(m, d, name):
    s = m.sensor(name).id
    return d.sensordata[m.sensor_adr[s]:m.sensor_adr[s] + m.sensor_dim[s]]


@pytest.fixture(scope="module")
def standing():
    """Robot standing after 1 s of PD on the home stance: measurements and MuJoCo's truth."""
    robot = load_robot()
    m = mujoco.MjModel.from_xml_path(str(config.MODEL_DIR / "scalf3" / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in conventions.JOINT_NAMES])
    vadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in conventions.JOINT_NAMES])
    act = np.array([m.actuator(n).id for n in conventions.ACTUATOR_NAMES])
    q_home = robot.home_joint_angles(HEIGHT)
    d.qpos[qadr] = q_home
    for _ in range(SETTLE_STEPS):
        d.ctrl[act] = KP * (q_home - d.qpos[qadr]) - KD * d.qvel[vadr]
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)  # sensors and contacts of the final state

    names = [f"{leg}_{j}" for leg in conventions.LEGS for j in conventions.JOINTS_PER_LEG]
    q = np.array([_sensor(m, d, f"{n}_q")[0] for n in names])
    tau = np.array([_sensor(m, d, f"{n}_tau")[0] for n in names])

    floor = m.geom("floor").id
    F_W = np.zeros((conventions.N_LEGS, 3))
    for i in range(d.ncon):
        con = d.contact[i]
        f6 = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, f6)
        f_W = con.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2, world axes
        for k, foot in enumerate(conventions.FOOT_NAMES):
            g = m.geom(foot).id
            if {con.geom1, con.geom2} == {g, floor}:
                F_W[k] += f_W if con.geom2 == g else -f_W
    R_WB = d.xmat[m.body("trunk").id].reshape(3, 3).copy()
    quat_WB = d.qpos[3:7].copy()
    return dict(robot=robot, q=q, tau=tau, F_B=F_W @ R_WB, R_WB=R_WB, quat_WB=quat_WB,
                qvel=d.qvel.copy(), total_weight=-m.opt.gravity[2] * np.sum(m.body_mass))


def test_robot_stands_still(standing):
    assert np.abs(standing["qvel"]).max() < 0.05
    # every foot carries load and the feet carry the weight
    assert np.all(standing["F_B"][:, 2] > 500.0)
    assert standing["F_B"][:, 2].sum() == pytest.approx(standing["total_weight"], rel=0.01)


def test_contact_forces_match_mujoco(standing):
    f = contact_forces_from_torques(standing["robot"])
    assert f.name() == "contact_forces" and f.name_out() == ["F_foot_B"]
    F = np.array(f(standing["q"], standing["tau"])).reshape(4, 3)
    F_true = standing["F_B"]
    rel = np.abs(F - F_true) / F_true[:, 2:3]
    assert np.all(F[:, 2] > 0.0)  # the sign of eq. 20: the ground pushes the feet up
    assert rel.max() < 0.02, rel
    assert rel.max() < 0.006, rel  # measured 0.34 %: a regression guard, not a requirement


def test_residual_is_leg_gravity_and_contact_point(standing):
    """Adding back leg gravity and the contact-point moment leaves < 1e-3 (the model is right)."""
    robot = standing["robot"]
    model, data = robot.model, robot.model.createData()
    w, x, y, z = standing["quat_WB"]
    qf = pin.neutral(model)
    qf[3:7] = [x, y, z, w]  # pinocchio quaternions are xyzw
    qf[robot.q_index.reshape(-1)] = standing["q"]
    g = pin.computeGeneralizedGravity(model, data, qf)[robot.v_index.reshape(-1)]
    pin.computeJointJacobians(model, data, qf)
    pin.updateFramePlacements(model, data)
    f = contact_forces_from_torques(robot)
    F_true = standing["F_B"]
    for k, foot in enumerate(conventions.FOOT_NAMES):
        fid = model.getFrameId(foot)
        J_w = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[3:, robot.v_index[k]]
        offset_W = np.array([0.0, 0.0, -robot.foot_radius])  # contact point below the centre
        moment_W = np.cross(offset_W, standing["R_WB"] @ F_true[k])
        tau = np.zeros(conventions.N_JOINTS)
        sl = slice(3 * k, 3 * k + 3)
        tau[sl] = standing["tau"][sl] - g[sl] + J_w.T @ moment_W
        F_k = np.array(f(standing["q"], tau)).reshape(4, 3)[k]
        assert np.abs(F_k - F_true[k]).max() / F_true[k, 2] < 1e-3


def test_damping_guards_the_singularity():
    robot = load_robot()
    f = contact_forces_from_torques(robot, damping=1e-3)
    q = robot.home_joint_angles(HEIGHT)
    q[2::3] = 0.0  # knees straight: J singular
    F = np.array(f(q, np.full(12, 100.0)))
    assert np.all(np.isfinite(F)) and np.abs(F).max() <= 100.0 * np.sqrt(3) / (2 * 1e-3)
    with pytest.raises(ValueError):
        contact_forces_from_torques(robot, damping=-1.0)


def test_contact_point_force_reads_a_tangential_force_at_the_contact_point():
    """Issue 10: a force F (15 deg off the leg's vertical, a slope's stance) applied at the
    contact point d = -r n below the sphere centre gives tau = -J^T F - Jw^T (d x F) (Pinocchio's
    calf angular Jacobian); ``contact_point_forces`` (no damping) returns F within 1e-6 relative, the
    centre's eq. 20 misreads it by the moment d x F (> 0.5 % of F here), and with d = 0 the two
    functions agree."""
    from scalf_casadi.kinematics.leg import contact_point_forces_from_torques

    robot = load_robot()
    model = robot.model
    data = model.createData()
    q = robot.home_joint_angles(HEIGHT)
    qf = pin.neutral(model)
    qf[robot.q_index.reshape(-1)] = q
    pin.computeJointJacobians(model, data, qf)
    pin.updateFramePlacements(model, data)
    n = np.array([-np.sin(np.radians(15.0)), 0.0, np.cos(np.radians(15.0))])  # uphill along +x
    d = -robot.foot_radius * n
    F = np.array([0.0, 0.0, 1500.0])                       # vertical in W = 15 deg off n
    tau = np.zeros(conventions.N_JOINTS)
    for k, foot in enumerate(conventions.FOOT_NAMES):
        J6 = pin.getFrameJacobian(model, data, model.getFrameId(foot), pin.LOCAL_WORLD_ALIGNED)
        Jv, Jw = J6[:3, robot.v_index[k]], J6[3:, robot.v_index[k]]
        tau[3 * k:3 * k + 3] = -Jv.T @ F - Jw.T @ np.cross(d, F)
    exact = contact_point_forces_from_torques(robot, damping=0.0)   # the DLS bias is ~2e-5
    at_point = np.array(exact(q, tau, np.tile(d, 4))).reshape(4, 3)
    centre = np.array(contact_forces_from_torques(robot, damping=0.0)(q, tau)).reshape(4, 3)
    np.testing.assert_allclose(at_point, np.tile(F, (4, 1)), rtol=0, atol=1e-6 * 1500.0)
    assert np.abs(centre - F).max(axis=1).min() > 0.005 * 1500.0
    zero = np.array(contact_point_forces_from_torques(robot)(q, tau, np.zeros(12)))
    np.testing.assert_allclose(zero, np.array(contact_forces_from_torques(robot)(q, tau)),
                               rtol=0, atol=1e-9)
