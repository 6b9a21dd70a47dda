"""Pendulum-bob impacts (Sec. V-A): the bob strikes the trunk side at ~sqrt(2 g L), then is removed.

Measured (50 kg, 0.7 m, robot held by a joint PD, released at 0.3 s): first contact 0.48-0.50 s
after release at 3.70-3.71 m/s (sqrt(2 g L) = 3.706 m/s); the trunk velocity jumps by about
0.55 m/s towards the far side (inelastic: 185 N s / (304 + 50) kg = 0.52 m/s).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

MASS, LENGTH, RELEASE = 50.0, 0.7, 0.3
V_IMPACT = math.sqrt(2 * 9.81 * LENGTH)
PUSH = {"left": (0, -1), "right": (0, 1), "front": (-1, 0), "back": (1, 0)}
"""Direction (H axes) the trunk is pushed for the side the bob comes from."""


def _run(held, direction, yaw=0.0):
    h = held(pendulum=dict(mass=MASS, length=LENGTH,
                           impacts=[dict(time=RELEASE, direction=direction)]))
    p = h.plant
    if yaw:
        p.data.qpos[3:7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        mujoco.mj_forward(p.model, p.data)
    v, t, bob_contacts = [], [], []
    g = p.pendulum.geom[0]

    def record(plant):
        d = plant.data
        v.append(d.qvel[0:2].copy())
        t.append(plant.time)
        n = d.ncon
        bob_contacts.append(bool(n) and bool(np.any(d.contact.geom[:n] == g)))

    h.run_until(RELEASE + 1.2, record)
    return p, np.array(t), np.array(v), np.array(bob_contacts)


@pytest.mark.parametrize("direction, yaw", [("left", 0.0), ("right", 0.0), ("front", 0.0),
                                            ("back", 0.0), ("left", math.pi / 2)])
def test_bob_strikes_the_side_and_is_removed(held, direction, yaw):
    p, t, v, touching = _run(held, direction, yaw)
    rec = p.pendulum.records[0]
    assert rec.release_time == pytest.approx(RELEASE, abs=1e-3)
    fall = rec.hit_time - rec.release_time
    assert 0.4 < fall < 0.6, rec                             # at the bottom of the swing
    assert rec.hit_speed == pytest.approx(V_IMPACT, rel=0.10), rec
    # trunk velocity jump along the push direction (H axes turned by the yaw into W)
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = PUSH[direction]
    push_W = np.array([c * hx - s * hy, s * hx + c * hy])
    before = v[np.searchsorted(t, rec.hit_time) - 2] @ push_W
    after = v[np.searchsorted(t, rec.hit_time + 0.03)] @ push_W
    assert after - before > 0.3, (before, after)
    # removed 0.3 s after the hit: far away, not colliding, no contact afterwards
    assert rec.removed_time == pytest.approx(rec.hit_time + 0.3, abs=2e-3)
    assert touching[t < rec.removed_time].any()
    assert not touching[t > rec.removed_time + 2e-3].any()
    assert p.model.geom_contype[p.pendulum.geom[0]] == 0
    assert np.linalg.norm(p.data.mocap_pos[p.pendulum.mocap[0]]) > 100.0


def test_several_impacts_and_reset(held):
    h = held(pendulum=dict(impacts=[dict(time=0.2, direction="front"),
                                    dict(time=1.2, direction="right")]))
    h.run_until(2.2)
    recs = h.plant.pendulum.records
    assert all(r.hit_speed == pytest.approx(V_IMPACT, rel=0.10) for r in recs), recs
    assert recs[1].hit_time > recs[0].removed_time
    h.plant.reset()
    assert all(math.isnan(r.release_time) for r in h.plant.pendulum.records)


def test_no_impacts_no_bobs(held):
    p = held().plant
    assert p.pendulum is None and p.model.nmocap == 0 and p.model.nq == 19


def test_hit_after_a_payload_loaded_while_parked_is_not_a_fall(held):
    """mj_setConst (payload ramp) while the bob is parked must not filter it out for good."""
    h = held(payload=dict(mass=60.0, load_time=0.1),
             pendulum=dict(impacts=[dict(time=0.5, direction="right")]))
    falls = []
    h.run_until(1.5, lambda p: falls.append(p.trunk_touches_floor()))
    rec = h.plant.pendulum.records[0]
    assert rec.hit_speed == pytest.approx(V_IMPACT, rel=0.10), rec
    assert not any(falls)  # a bob on the trunk is not the trunk on the floor
