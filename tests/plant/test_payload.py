"""Payload loading and unloading (Sec. V-E, eq. 23): mass, CoM and ground force follow the cabin.

Measured (40 kg at [0.51, 0.20] m, trunk CoM offset [0.05, -0.03, 0] m, held by a joint PD, 1 s
windows): ground-force rise 391.8 N against m_pyl g = 392.4 N (-0.15 %), back to within 0.2 % of
m_pyl g after unloading (100 kg: -0.06 %, 0.1 %); CoM equal to eq. 23 to 1e-12 m.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scalf_casadi.config import PAYLOAD_RAMP_S

M_R = 300.0        # trunk mass m_r, kg
M_PYL = 40.0       # payload, kg
C_PYL = np.array([0.51, 0.20])
COM_OFFSET = np.array([0.05, -0.03, 0.0])
LOAD_T, UNLOAD_T = 1.5, 3.5  # the PD-held stance sways for ~1.5 s after the keyframe start
Z_TOP = 0.125      # payload CoM on the trunk's top face, B, m
G = 9.81


def _scenario(**payload):
    return dict(plant=dict(com_offset=list(COM_OFFSET)),
                payload=dict(mass=M_PYL, position=list(C_PYL), **payload))


def test_mass_change_reaches_subtree_com_and_gravity(held):
    """MuJoCo really sees the run-time mass: mj_forward moves subtree_com and the weight."""
    p = held(**_scenario(load_time=LOAD_T)).plant
    m, d = p.model, p.data
    trunk = p.trunk_id
    mujoco.mj_forward(m, d)
    com0, w0 = d.subtree_com[trunk].copy(), d.qfrc_bias[2]  # at rest: qfrc_bias = gravity load
    M0 = m.body_subtreemass[trunk]
    d.time = LOAD_T + PAYLOAD_RAMP_S
    p.payload.update(d)
    mujoco.mj_forward(m, d)
    p_pyl_W = d.xpos[trunk] + d.xmat[trunk].reshape(3, 3) @ [*C_PYL, Z_TOP]
    assert d.qfrc_bias[2] - w0 == pytest.approx(-m.opt.gravity[2] * M_PYL, rel=1e-12)
    np.testing.assert_allclose(d.subtree_com[trunk], (M0 * com0 + M_PYL * p_pyl_W) / (M0 + M_PYL),
                               atol=1e-12)
    assert m.body_subtreemass[trunk] == pytest.approx(M0 + M_PYL)  # mj_setConst ran
    # the trunk's own CoM offset is still honoured (body_sameframe recomputed, not "same frame")
    np.testing.assert_allclose(d.xipos[trunk] - d.xpos[trunk], COM_OFFSET, atol=1e-12)


def test_ramp_is_a_smooth_step(held):
    pay = held(**_scenario(load_time=LOAD_T, unload_time=UNLOAD_T)).plant.payload
    assert pay.scale(0.0) == 0.0 and pay.scale(LOAD_T) == 0.0
    assert pay.scale(LOAD_T + PAYLOAD_RAMP_S / 2) == pytest.approx(0.5)
    assert pay.scale(LOAD_T + PAYLOAD_RAMP_S) == 1.0 and pay.scale(UNLOAD_T) == 1.0
    assert pay.scale(UNLOAD_T + PAYLOAD_RAMP_S) == 0.0 and pay.scale(1e3) == 0.0
    assert held(**_scenario()).plant.payload.scale(0.0) == 1.0  # load_time 0: from the start


def test_load_and_unload_while_standing(held):
    h = held(**_scenario(load_time=LOAD_T, unload_time=UNLOAD_T))
    p = h.plant
    windows = {"before": (1.0, 1.5), "loaded": (2.5, 3.5), "after": (4.5, 5.5)}
    fz = {k: [] for k in windows}
    state = {}

    def record(plant):
        t = plant.time
        for k, (a, b) in windows.items():
            if a <= t < b:
                fz[k].append(plant.foot_forces_z().sum())
            if abs(t - b) < 5e-4:
                state[k] = (plant.true_supported_mass(), plant.true_payload_mass(),
                            plant.true_com_B())

    h.run_until(5.5, record)
    F = {k: float(np.mean(v)) for k, v in fz.items()}
    rise, weight = F["loaded"] - F["before"], M_PYL * G
    assert rise == pytest.approx(weight, rel=0.02), F
    assert abs(F["after"] - F["before"]) < 0.02 * weight, F

    c_r = COM_OFFSET
    c_new = (M_R * c_r + M_PYL * np.array([*C_PYL, Z_TOP])) / (M_R + M_PYL)  # eq. 23 (+ z)
    for k, (mass, pyl, com) in state.items():
        loaded = k == "loaded"
        assert mass == pytest.approx(M_R + M_PYL if loaded else M_R, abs=1e-9)
        assert pyl == pytest.approx(M_PYL if loaded else 0.0, abs=1e-9)
        np.testing.assert_allclose(com, c_new if loaded else c_r, atol=1e-12)
    assert p.true_payload_mass() == 0.0


def test_no_payload_leaves_the_scene_unchanged(held):
    p = held().plant
    assert p.payload is None and p.true_payload_mass() == 0.0
    assert p.true_supported_mass() == M_R
    names = [p.model.body(i).name for i in range(p.model.nbody)]
    assert "payload" not in names and p.model.nq == 19
