"""Moving load (Sec. V-D, Fig. 9): the CoM of trunk + load follows the waypoints.

Measured (50 kg, default waypoints, dwell 0.4 s, moves of 1.0 s, robot held by a joint PD): at the
end of every dwell the CoM equals m_load * waypoint / (m_r + m_load) within 3e-5 m (defaults
5 s / 3 s: 2e-6 m); the stage joints agree with MuJoCo's body CoM (xipos) to 1e-6 m.
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.config import MovingLoadConfig
from scalf_casadi.plant.moving_load import min_jerk, reference

M_R, M_LOAD = 300.0, 50.0
DWELL, MOVE = 0.4, 1.0
Z_LOAD = 0.125 + 0.15      # trunk top face + default height, B, m
WAYPOINTS = MovingLoadConfig().waypoints


def test_reference_profile():
    assert min_jerk(0.0) == (0.0, 0.0) and min_jerk(1.0) == (1.0, 0.0)
    assert min_jerk(0.5) == pytest.approx((0.5, 1.875))
    cfg = MovingLoadConfig(enabled=True, dwell=DWELL, move_time=MOVE)
    w = np.asarray(WAYPOINTS)
    for k in range(len(w)):
        x, v = reference(cfg, k * (DWELL + MOVE) + DWELL / 2)
        np.testing.assert_array_equal(x, w[k])
        assert not v.any()
    x, _ = reference(cfg, DWELL + MOVE / 2)
    np.testing.assert_allclose(x, (w[0] + w[1]) / 2)
    np.testing.assert_array_equal(reference(cfg, 1e3)[0], w[-1])


def test_com_follows_the_waypoints(held):
    h = held(moving_load=dict(enabled=True, mass=M_LOAD, dwell=DWELL, move_time=MOVE))
    p = h.plant
    ends = [k * (DWELL + MOVE) + DWELL for k in range(len(WAYPOINTS))]
    got, xipos = [], []

    def record(plant):
        if any(abs(plant.time - t) < 5e-4 for t in ends):
            got.append(plant.true_com_B())
            d, tr, ld = plant.data, plant.trunk_id, plant.moving_load.body
            R = d.xmat[tr].reshape(3, 3)
            xipos.append(R.T @ (d.xipos[ld] - d.xpos[tr]))  # MuJoCo's load CoM, B

    h.run_until(ends[-1] + 1e-3, record)
    assert len(got) == len(WAYPOINTS)
    for k, (wp, com, load_B) in enumerate(zip(WAYPOINTS, got, xipos)):
        expected = M_LOAD * np.array([*wp, Z_LOAD]) / (M_R + M_LOAD)  # trunk CoM at the centre
        np.testing.assert_allclose(com, expected, atol=1e-3, err_msg=f"waypoint {k}")
        np.testing.assert_allclose(load_B, [*wp, Z_LOAD], atol=1e-3, err_msg=f"waypoint {k}")
    assert p.model.body_mass[p.trunk_id] == M_R
    assert p.true_supported_mass() == pytest.approx(M_R + M_LOAD)
    assert p.true_payload_mass() == 0.0


def test_disabled_by_default(held):
    p = held().plant
    assert p.moving_load is None and p.model.nu == 12
    np.testing.assert_array_equal(p.true_com_B(), [0.0, 0.0, 0.0])
