"""Terrain estimator (issue 10, estimation/terrain.py): plane fit, angles, eq. 1's G."""

import math

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.conventions import GRAVITY
from scalf_casadi.estimation.terrain import (fit_plane_normal, terrain_angles, terrain_rotation,
                                             terrain_step)
from scalf_casadi.model.trunk import gravity_vector
from scalf_casadi.plant.terrain import terrain_angles as np_angles
from scalf_casadi.plant.terrain import tilt_rotation


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def test_plane_fit_recovers_the_normal():
    rng = np.random.default_rng(0)
    n = unit([0.15, -0.25, 1.0])
    xy = (np.array([[0.6, 0.27], [0.6, -0.27], [-0.6, 0.27], [-0.6, -0.27]])
          + rng.normal(0, 0.05, (4, 2)))
    z = 0.3 - (n[0] * xy[:, 0] + n[1] * xy[:, 1]) / n[2]
    got = np.array(ca.DM(fit_plane_normal(ca.DM(np.column_stack([xy, z]))))).ravel()
    np.testing.assert_allclose(got, n, atol=1e-5)   # the fit's 1e-6 m^2 regularisation


@pytest.mark.parametrize("n", [unit([0.2, -0.1, 0.97]), unit([-0.26, 0, 0.97]), [0, 0, 1.0]])
def test_angles_and_rotation_match_the_plant_side(n):
    a, b = terrain_angles(ca.DM(n))
    assert float(a) == pytest.approx(np_angles(n)[0], abs=1e-12)
    assert float(b) == pytest.approx(np_angles(n)[1], abs=1e-12)
    np.testing.assert_allclose(np.array(ca.DM(terrain_rotation(ca.DM(n)))), tilt_rotation(n),
                               atol=1e-12)


@pytest.mark.parametrize("n", [unit([-math.sin(0.26), 0, math.cos(0.26)]),
                               unit([0, -math.sin(0.17), math.cos(0.17)])])
def test_eq1_gravity_is_gravity_in_the_terrain_frame(n):
    """For a slope along or across the x axis eq. 1's G(alpha, beta) is exactly R_WT^T g."""
    a, b = terrain_angles(ca.DM(n))
    G = np.array(ca.DM(gravity_vector(a, b))).ravel()
    np.testing.assert_allclose(G, tilt_rotation(n).T @ [0, 0, -GRAVITY], atol=1e-12)


def test_step_initialises_then_low_passes():
    n_true = unit([-0.2, 0.1, 1.0])
    R = tilt_rotation(n_true)   # trunk parallel to the ground
    p_BF = np.array([[0.6, 0.27, -0.67], [0.6, -0.27, -0.67], [-0.6, 0.27, -0.67],
                     [-0.6, -0.27, -0.67]])
    args = dict(v_W=ca.DM.zeros(3), R_WB=ca.DM(R), p_BF=ca.DM(p_BF), dt=0.001, foot_radius=0.03,
                time_constant=0.15, enabled=1)
    est = terrain_step(ca.DM([0, 0, 1.0]), ca.DM.zeros(12), ca.DM.zeros(3), 0,
                       weight=ca.DM.ones(4), **args)
    n0 = np.array(ca.DM(est.n)).ravel()
    np.testing.assert_allclose(n0, n_true, atol=1e-5)   # the first tick takes the fit
    # a swing pair (weight 0) keeps its footholds; disabled: flat
    est2 = terrain_step(est.n, est.feet, est.p, est.ready, weight=ca.DM([1, 0, 0, 1]), **args)
    f1, f2 = np.array(ca.DM(est.feet)).ravel(), np.array(ca.DM(est2.feet)).ravel()
    np.testing.assert_array_equal(f2[3:9], f1[3:9])          # FR, RL: not standing, kept
    off = terrain_step(est.n, est.feet, est.p, est.ready, weight=ca.DM.ones(4),
                       **{**args, "enabled": 0})
    np.testing.assert_array_equal(np.array(ca.DM(off.n)).ravel(), [0, 0, 1.0])
