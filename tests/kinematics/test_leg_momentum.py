"""The legs' mass moment and momentum relative to the trunk (kinematics/leg_momentum.py) agree
with Pinocchio's centre of mass and centroidal momentum to 1e-9.

With the trunk at rest at the identity pose, Pinocchio's whole-robot CoM gives the legs' mass
moment s = m c - m_trunk c_trunk, its CoM velocity the legs' linear momentum l = m v_c, and its
centroidal angular momentum (about the CoM) the angular momentum about the trunk origin
k = h_G + c x l.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from scalf_casadi import config
from scalf_casadi.kinematics.leg_momentum import leg_momentum_function
from scalf_casadi.kinematics.robot import load_robot

TOL = 1e-9
VARIANTS = {"simulation": config.MODEL_DIR / "scalf3" / "scalf3.xml",
            "prototype": config.MODEL_DIR / "scalf3" / "scalf3_prototype.xml"}


@pytest.mark.parametrize("variant", VARIANTS)
def test_leg_momentum_agrees_with_pinocchio(variant):
    robot = load_robot(VARIANTS[variant])
    f = leg_momentum_function(robot)
    assert f.name() == "leg_momentum" and f.is_a("SXFunction")
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(3)
    lo, hi = robot.joint_lower.reshape(-1), robot.joint_upper.reshape(-1)
    vi = robot.v_index.reshape(-1)
    m = robot.total_mass
    scale = 0.0
    for _ in range(20):
        q12 = rng.uniform(lo, hi)
        dq12 = rng.normal(size=12) * 3.0
        q = robot._q_full(q12)
        v = np.zeros(model.nv)
        v[vi] = dq12
        c = pin.centerOfMass(model, data, q, v)
        pin.computeCentroidalMomentum(model, data, q, v)
        h_lin, h_ang = data.hg.linear, data.hg.angular
        s, l, k = (np.array(x).ravel() for x in f(q12, dq12))
        assert_allclose(s, m * c - robot.trunk_mass * robot.trunk_com_B, rtol=0, atol=TOL)
        assert_allclose(l, h_lin, rtol=0, atol=TOL)
        assert_allclose(l, m * data.vcom[0], rtol=0, atol=TOL)
        assert_allclose(k, h_ang + np.cross(c, h_lin), rtol=0, atol=TOL)
        scale = max(scale, np.abs(h_ang).max(), np.abs(h_lin).max())
    assert scale > 0.1  # the comparison is not between zeros
