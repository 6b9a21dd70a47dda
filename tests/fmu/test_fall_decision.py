"""One loop, one fall test: ``scalf run``, the MPC recorder and ``scalf cosim`` agree on a fall.

The case: the plant's trunk is 400 kg (the controller assumes its configured mass) with its CoM
0.3 m ahead of the trunk centre, and the CoM adaptation is off, so the robot pitches forward
and falls within a few seconds. All three runs use the one closed loop
(``sim/closed_loop.py``) and its one fall test (``sim/exits.has_fallen``); the recorder and the
Python run share the backends, the co-simulation runs the same controller C and the same MuJoCo
model as FMUs.
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.config import load_scenario

pytestmark = pytest.mark.slow

FALLING = ["duration=3.0", "plant.com_offset=[0.3, 0.0, 0.0]", "plant.trunk_mass=400",
           "controller.adapt_com=false"]
TICK_S = 1e-3
FALL_TIME_TOL_S = 0.05
"""The co-simulation's plant is the plant FMU (MuJoCo's C from another build); it may drift
from the Python plant by rounding, so its fall time may differ by this much, s."""


@pytest.fixture(scope="module")
def cfg():
    return load_scenario("com-offset", FALLING)


def test_run_recorder_and_cosim_give_the_same_fall_decision(cfg, fmu_opt):
    from scalf_casadi.sim.cosim import check_cosim_scenario, cosimulate
    from scalf_casadi.sim.loop import simulate
    from scalf_casadi.sim.record import record_mpc_inputs

    check_cosim_scenario(cfg)  # a case the plant FMU can run
    run = simulate(cfg)
    rec = record_mpc_inputs(cfg)
    cos = cosimulate(cfg, 2, opt_level=fmu_opt)
    assert run.meta["fell"] and rec.fell and cos.meta["fell"]
    t_fall = run.meta["fall_time_s"]
    assert t_fall < cfg.duration - 0.5
    assert run.meta["reason"] == cos.meta["reason"] == "fell"
    # the recorder stopped at the same tick: its last solve is the run's last solve
    assert rec.times[-1] == pytest.approx(run["mpc_t"][-1], abs=1e-12)
    assert len(rec) == len(run["mpc_t"])
    assert abs(cos.meta["fall_time_s"] - t_fall) <= FALL_TIME_TOL_S
    # and the falls are falls: low trunk, large pitch or trunk on the floor at the last tick
    for log in (run, cos):
        last = log.n - 1
        assert (log["truth_height"][last] < 0.35
                or np.abs(log["truth_rpy"][last, :2]).max() > np.deg2rad(45.0)
                or log.n < int(round(cfg.duration / TICK_S)))
