"""Trunk model (eq. 1-4) against a hand-written numpy model, hand computations and scipy's expm."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

from scalf_casadi.conventions import GRAVITY
from scalf_casadi.model.state import TRUNK_INPUT, TRUNK_STATE
from scalf_casadi.model.trunk import (
    gravity_vector,
    rot_z,
    rpy_to_rot,
    skew,
    trunk_continuous,
    trunk_discrete,
    trunk_matrices,
)

INERTIA = np.array([9.684375, 47.795833, 54.360833])  # models/scalf3/scalf3.xml, kg m^2
MASS = 300.0
DT = 1.0 / 30.0


def _rz(psi: float) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def xdot_numpy(x, u, r_f, r_h, r_com_B, mass, inertia_B, yaw) -> np.ndarray:
    """Independent numpy implementation of eq. 1 (with the yaw-linearised dTheta/dt)."""
    st, ui = TRUNK_STATE, TRUNK_INPUT
    omega, v, g = st.get(x, "omega"), st.get(x, "v"), st.get(x, "g")
    f_f, f_h = ui.get(u, "f_front"), ui.get(u, "f_hind")
    rz = _rz(yaw)
    i_w = rz @ np.diag(inertia_B) @ rz.T
    r_com_w = rz @ r_com_B
    torque = np.cross(r_f - r_com_w, f_f) + np.cross(r_h - r_com_w, f_h)
    out = np.zeros(st.size)
    out[st.slice("theta")] = rz.T @ omega
    out[st.slice("p")] = v
    out[st.slice("omega")] = np.linalg.solve(i_w, torque)
    out[st.slice("v")] = (f_f + f_h) / mass + g
    return out


def random_case(rng: np.random.Generator) -> dict:
    return dict(
        x=rng.normal(size=TRUNK_STATE.size),
        u=np.r_[rng.uniform(-300, 300, 2), rng.uniform(0, 3000), rng.uniform(-300, 300, 2),
                rng.uniform(0, 3000)],
        r_f=np.array([0.6, 0.265, -0.67]) + rng.uniform(-0.1, 0.1, 3),
        r_h=np.array([-0.6, -0.265, -0.67]) + rng.uniform(-0.1, 0.1, 3),
        r_com_B=rng.uniform(-0.1, 0.1, 3),
        mass=MASS + rng.uniform(0, 100),
        inertia_B=INERTIA * rng.uniform(0.8, 1.2, 3),
        yaw=rng.uniform(-np.pi, np.pi),
    )


PARAMS = ("r_f", "r_h", "r_com_B", "mass", "inertia_B", "yaw")


def _params(case: dict) -> list:
    return [case[k] for k in PARAMS]


def test_function_signatures():
    f = trunk_continuous()
    assert f.name() == "trunk_continuous"
    assert f.name_in() == ["x", "u", *PARAMS] and f.name_out() == ["xdot"]
    assert f.size1_out(0) == TRUNK_STATE.size
    m = trunk_matrices()
    assert m.name() == "trunk_matrices" and m.name_out() == ["A_c", "B_c"]
    d = trunk_discrete(DT)
    assert d.name() == "trunk_discrete" and d.name_in() == list(PARAMS)
    assert d.name_out() == ["Ad", "Bd"]
    with pytest.raises(ValueError):
        trunk_discrete(0.0)


@pytest.mark.parametrize("seed", range(5))
def test_continuous_matches_numpy(seed):
    case = random_case(np.random.default_rng(seed))
    got = trunk_continuous()(case["x"], case["u"], *_params(case)).full().ravel()
    assert_allclose(got, xdot_numpy(**case), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_jacobians_match_finite_differences(seed):
    """A_c = dxdot/dx, B_c = dxdot/du, d xdot / d r_f: central differences of the numpy model."""
    case = random_case(np.random.default_rng(100 + seed))
    a_c, b_c = (m.full() for m in trunk_matrices()(*_params(case)))

    def fd(name: str, h: float) -> np.ndarray:
        base = np.atleast_1d(np.asarray(case[name], dtype=float))
        cols = []
        for i in range(base.size):
            plus, minus = dict(case), dict(case)
            e = np.zeros(base.size)
            e[i] = h
            plus[name], minus[name] = base + e, base - e
            cols.append((xdot_numpy(**plus) - xdot_numpy(**minus)) / (2 * h))
        return np.column_stack(cols)

    # xdot is affine in x and u: central differences are exact up to rounding.
    assert_allclose(a_c, fd("x", 1e-3), rtol=0, atol=1e-9)
    assert_allclose(b_c, fd("u", 1e-1), rtol=0, atol=1e-9)
    # Symbolic Jacobian w.r.t. the moment arm against finite differences (bilinear in r_f, u).
    x, u = ca.SX.sym("x", 15), ca.SX.sym("u", 6)
    syms = [ca.SX.sym(k, np.size(case[k])) for k in PARAMS]
    xdot = trunk_continuous()(x, u, *syms)
    jac = ca.Function("j", [x, u, *syms], [ca.jacobian(xdot, syms[0])])
    got = jac(case["x"], case["u"], *_params(case)).full()
    assert_allclose(got, fd("r_f", 1e-4), rtol=1e-7, atol=1e-7)


def test_single_vertical_force_under_offset_com():
    """Hand computation: F = (0, 0, 1000) N on the front foot, CoM 0.1 m ahead of the centre."""
    f = trunk_continuous()
    x = TRUNK_STATE.pack({"g": [0.0, 0.0, -GRAVITY]}, default=0.0)
    u = np.array([0.0, 0.0, 1000.0, 0.0, 0.0, 0.0])
    r_f, r_h, r_com = [0.6, 0.265, -0.67], [-0.6, -0.265, -0.67], [0.1, 0.0, 0.0]
    xdot = f(x, u, r_f, r_h, r_com, MASS, INERTIA, 0.0).full().ravel()
    # arm = r_f - r_com = (0.5, 0.265, -0.67); arm x F = (0.265 * 1000, -0.5 * 1000, 0).
    assert_allclose(TRUNK_STATE.get(xdot, "omega"),
                    [265.0 / INERTIA[0], -500.0 / INERTIA[1], 0.0], rtol=1e-12, atol=1e-12)
    assert_allclose(TRUNK_STATE.get(xdot, "v"), [0.0, 0.0, 1000.0 / MASS - GRAVITY], atol=1e-12)
    # At yaw = 90 deg: r_com_W = (0, 0.1, 0), arm = (0.6, 0.165, -0.67), torque (165, -600, 0);
    # I_W = Rz I_B Rz^T swaps the x and y principal inertias.
    xdot = f(x, u, r_f, r_h, r_com, MASS, INERTIA, np.pi / 2).full().ravel()
    assert_allclose(TRUNK_STATE.get(xdot, "omega"),
                    [165.0 / INERTIA[1], -600.0 / INERTIA[0], 0.0], rtol=1e-12, atol=1e-12)
    # dTheta/dt = Rz^T omega: a world-x angular velocity is a negative pitch rate at yaw 90 deg.
    x_w = TRUNK_STATE.pack({"omega": [1.0, 0.0, 0.0]}, default=0.0)
    xdot = f(x_w, np.zeros(6), r_f, r_h, r_com, MASS, INERTIA, np.pi / 2).full().ravel()
    assert_allclose(TRUNK_STATE.get(xdot, "theta"), [0.0, -1.0, 0.0], atol=1e-15)


def test_a_cubed_is_structurally_zero():
    """A_c^3 = 0 for every parameter value: the product's sparsity pattern is empty."""
    syms = [ca.SX.sym(k, 3 if k not in ("mass", "yaw") else 1) for k in PARAMS]
    a_c, _ = trunk_matrices()(*syms)
    assert ca.mtimes([a_c, a_c]).nnz() > 0
    assert ca.mtimes([a_c, a_c, a_c]).nnz() == 0


@pytest.mark.parametrize("seed", range(4))
def test_exact_discretisation_equals_expm(seed):
    case = random_case(np.random.default_rng(200 + seed))
    a_c, b_c = (m.full() for m in trunk_matrices()(*_params(case)))
    assert np.abs(np.linalg.matrix_power(a_c, 3)).max() == 0.0
    nx, nu = b_c.shape
    aug = np.zeros((nx + nu, nx + nu))
    aug[:nx, :nx], aug[:nx, nx:] = a_c, b_c
    e = expm(aug * DT)
    ad, bd = (m.full() for m in trunk_discrete(DT)(*_params(case)))
    assert_allclose(ad, e[:nx, :nx], rtol=0, atol=1e-10)
    assert_allclose(bd, e[:nx, nx:], rtol=0, atol=1e-10)


def test_helpers():
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=3), rng.normal(size=3)
    assert_allclose(skew(ca.DM(a)).full() @ b, np.cross(a, b), atol=1e-14)
    assert_allclose(rot_z(0.3).full(), _rz(0.3), atol=1e-15)
    rpy = np.array([0.1, -0.2, 0.7])
    r = rpy_to_rot(ca.DM(rpy)).full()
    cx, sx, cy, sy = np.cos(rpy[0]), np.sin(rpy[0]), np.cos(rpy[1]), np.sin(rpy[1])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    assert_allclose(r, _rz(rpy[2]) @ ry @ rx, atol=1e-15)
    assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
    # Generic: SX and MX in, same type out, structural zeros kept.
    assert isinstance(rot_z(ca.SX.sym("p")), ca.SX) and rot_z(ca.SX.sym("p")).nnz() == 5
    assert isinstance(skew(ca.MX.sym("v", 3)), ca.MX) and skew(ca.MX.sym("v", 3)).nnz() == 6
    # Gravity term of eq. 1.
    assert_allclose(gravity_vector(0.0, 0.0).full().ravel(), [0, 0, -GRAVITY], atol=1e-15)
    al, be = 0.1, -0.05
    assert_allclose(gravity_vector(al, be).full().ravel(),
                    GRAVITY * np.array([np.cos(al) * np.sin(be), -np.sin(al) * np.cos(be),
                                        -np.cos(al) * np.cos(be)]), atol=1e-15)
