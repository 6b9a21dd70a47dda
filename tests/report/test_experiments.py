"""The Sec. V experiment list is complete and every experiment's overrides load."""

from __future__ import annotations

import pytest
from numpy.testing import assert_allclose

from scalf_casadi.report import experiments as X
from scalf_casadi.report import paper


def test_ids_are_unique_and_sections_known():
    ids = [e.id for e in X.EXPERIMENTS]
    assert len(ids) == len(set(ids))
    assert {e.section for e in X.EXPERIMENTS} == set(X.SECTIONS)


@pytest.mark.parametrize("exp", X.EXPERIMENTS, ids=lambda e: e.id)
def test_every_experiment_loads(exp):
    cfg = exp.config()
    assert cfg.name == exp.scenario
    assert cfg.duration == exp.duration
    short = exp.config(duration_scale=0.1)
    assert_allclose(short.duration, 0.1 * exp.duration)


def test_va_has_the_with_and_without_pair_and_the_pendulum():
    with_, without = X.VA_ADAPT.config(), X.VA_NO_ADAPT.config()
    assert with_.plant.com_offset[:2] == without.plant.com_offset[:2] == X.VA_COM
    assert with_.controller.adapt_com and with_.controller.identify_payload
    assert not without.controller.adapt_com and not without.controller.identify_payload
    pend = X.VA_PENDULUM.config()
    assert pend.pendulum.mass == 50.0 and pend.pendulum.length == 0.7
    assert {i.direction for i in pend.pendulum.impacts} >= {"left", "front"}


def test_vb_runs_the_four_fig7_coms_with_a_minute_of_horizon():
    assert [e.config().plant.com_offset[:2] for e in X.VB] == list(X.VB_COMS)
    assert X.VB_COMS == ((0.15, -0.10), (0.08, 0.12), (-0.10, 0.07), (-0.18, -0.08))
    for e in X.VB:
        assert e.duration - e.horizon_start >= 60.0


def test_vc_runs_the_eight_table2_noise_levels():
    force = [e.config().noise for e in X.VC_FORCE]
    pos = [e.config().noise for e in X.VC_POSITION]
    assert [(n.force_mean, n.force_std, n.position_std) for n in force] == [
        (100.0, s, 0.0) for s in paper.TABLE2_FORCE_STD_N]
    assert [(n.force_mean, n.force_std) for n in pos] == [(0.0, 0.0)] * 4
    assert_allclose([1e3 * n.position_std for n in pos], paper.TABLE2_POSITION_STD_MM)
    for e in (*X.VC_FORCE, *X.VC_POSITION):
        assert e.config().plant.com_offset[:2] == X.VA_COM
        assert e.horizon_start is not None and e.horizon_start < e.duration


def test_vd_runs_the_moving_load_with_and_without():
    w, wo = X.VD_ADAPT.config(), X.VD_NO_ADAPT.config()
    assert w.moving_load.enabled and wo.moving_load.enabled
    assert w.controller.adapt_com and not wo.controller.adapt_com
    ml = w.moving_load
    # Every waypoint's dwell fits in the run.
    last_arrival = (len(ml.waypoints) - 1) * (ml.dwell + ml.move_time)
    assert w.duration >= last_arrival + ml.dwell


def test_ve_is_the_4_by_5_table3_grid():
    cases = {(e.config().plant.com_offset[:2], e.config().payload.mass) for e in X.VE}
    assert len(X.VE) == 20 and len(cases) == 20
    assert cases == {(c, m) for c in X.VE_COMS for m in X.VE_MASSES_KG}
    assert_allclose([[100 * v for v in c] for c in X.VE_COMS], paper.TABLE3_COMS_CM)
    for e in X.VE:
        cfg = e.config()
        assert cfg.payload.position == (0.51, 0.20)
        pid = cfg.controller.payload_id
        # Loading, detection (< 1 s), settling, n samples, and a margin fit in the run.
        assert cfg.duration >= cfg.payload.load_time + 1.0 + pid.settle_time + \
            pid.samples / cfg.controller.rate_hz + 2.0


def test_ve_paper_grid_is_the_same_cases_with_eq24():
    assert len(X.VE_PAPER) == 20
    for a, b in zip(X.VE, X.VE_PAPER):
        ca, cb = a.config(), b.config()
        assert (ca.plant.com_offset, ca.payload) == (cb.plant.com_offset, cb.payload)
        assert cb.controller.payload_id.method == "com-shift"
        assert ca.controller.payload_id.method != "com-shift"


def test_only_selects_and_rejects_unknown_ids():
    assert [e.id for e in X.experiments(["vb-com2", "va-adapt"])] == ["va-adapt", "vb-com2"]
    with pytest.raises(KeyError, match="nope"):
        X.experiments(["nope"])
    assert X.total_sim_time() == sum(e.duration for e in X.EXPERIMENTS)
