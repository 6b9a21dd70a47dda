"""Landing point: eq. 10 and the capture-point term beyond its dead zone."""

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.control.swing import landing_point
from scalf_casadi.conventions import GRAVITY

HIP = [0.6, -0.3, 0.0]
PERIOD = 1 / 1.5
K_V = [0.2, 0.25]
C_XY = [0.01, -0.02]
H = 0.7


def land(v, v_d=(0.0, 0.0), k_cp=(0.0, 0.0), dead=(0.5, 0.5), yaw_rate=0.0):
    f = landing_point(ca.DM(HIP), ca.DM([*v, 0.0]), ca.DM([*v_d, 0.0]), yaw_rate, yaw_rate,
                      PERIOD, ca.DM(K_V), ca.DM(C_XY), ca.DM(k_cp), ca.DM(dead), H)
    return np.asarray(ca.DM(f)).ravel()


@pytest.mark.parametrize("v", [(0.0, 0.0), (0.3, -0.4), (-0.5, 0.5)])
def test_eq10_inside_the_dead_zone(v):
    v_d = (0.1, 0.0)
    expected = np.array(HIP[:2]) + PERIOD / 4 * np.array(v_d) + np.array(K_V) * (
        np.array(v) - v_d) + C_XY
    np.testing.assert_allclose(land(v, v_d), expected, atol=1e-12)
    np.testing.assert_allclose(land(v, v_d, k_cp=(0.4, 0.4), dead=(0.6, 0.6)), expected,
                               atol=1e-12)


@pytest.mark.parametrize("vy", [0.9, -1.2])
def test_capture_point_term_beyond_the_dead_zone(vy):
    base = land((0.0, vy))
    with_cp = land((0.0, vy), k_cp=(0.0, 0.25), dead=(0.5, 0.5))
    extra = 0.25 * np.sqrt(H / GRAVITY) * np.sign(vy) * (abs(vy) - 0.5)
    np.testing.assert_allclose(with_cp - base, [0.0, extra], atol=1e-12)
    assert np.sign(with_cp[1] - base[1]) == np.sign(vy)  # the foot steps towards the push


def test_velocity_integral_integrates_clips_and_holds():
    from scalf_casadi.control.swing import velocity_integral

    def step(v_int, err, on=1.0, k_i=(0.5, 0.5), limit=(0.05, 0.05), err_max=0.2):
        out = velocity_integral(ca.DM(v_int), ca.DM(err), on, 0.001, ca.DM(k_i), ca.DM(limit),
                                err_max)
        return np.asarray(ca.DM(out)).ravel()

    np.testing.assert_allclose(step([0.0, 0.01], [0.1, -0.04]), [5e-5, 0.01 - 2e-5], atol=1e-15)
    # a push's error is clipped at 0.2 m/s, the offset at its bound
    np.testing.assert_allclose(step([0.0, 0.0], [3.0, -3.0]), [1e-4, -1e-4], atol=1e-15)
    np.testing.assert_allclose(step([0.05, -0.05], [0.1, -0.1]), [0.05, -0.05], atol=1e-15)
    # held while not trotting, and k_i = 0 is eq. 10 alone
    np.testing.assert_allclose(step([0.02, 0.03], [0.1, 0.1], on=0.0), [0.02, 0.03], atol=1e-15)
    np.testing.assert_allclose(step([0.0, 0.0], [0.1, 0.1], k_i=(0.0, 0.0)), [0.0, 0.0])
