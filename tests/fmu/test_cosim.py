"""``scalf cosim``: the FMUs under FMPy trot in place like ``scalf run``.

The co-simulation runs the same generated controller C and the same MuJoCo model in the same
order as the Python loop, so the two runs agree far inside the issue's envelope (0.5 deg of
roll and pitch, 1 cm of height); in practice they agree to the last bit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.metrics import compute_metrics

pytestmark = pytest.mark.slow

DURATION_S = 10.0
ATTITUDE_TOL_DEG = 0.5
HEIGHT_TOL_M = 0.01


@pytest.fixture(scope="module")
def cfg():
    return load_scenario("trot-in-place", [f"duration={DURATION_S}"])


@pytest.fixture(scope="module")
def python_run(cfg):
    from scalf_casadi.sim.loop import simulate

    log = simulate(cfg)
    return log, compute_metrics(log, cfg)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_cosim_trots_in_place_like_scalf_run(cfg, python_run, fmi_version, fmu_opt):
    from scalf_casadi.sim.cosim import cosimulate

    log = cosimulate(cfg, fmi_version, opt_level=fmu_opt)
    m = compute_metrics(log, cfg)
    ref_log, ref = python_run
    assert not m["fell"] and m["completed"]
    assert m["sim_time_s"] == pytest.approx(DURATION_S)
    for key in ("roll_deg", "pitch_deg"):
        for stat in ("rms", "max_abs"):
            assert abs(m[key][stat] - ref[key][stat]) <= ATTITUDE_TOL_DEG, (key, stat)
    assert abs(m["height_m"]["mean"] - ref["height_m"]["mean"]) <= HEIGHT_TOL_M
    assert abs(m["height_m"]["max_abs_error"] - ref["height_m"]["max_abs_error"]) <= HEIGHT_TOL_M
    # tick by tick, too
    n = min(log.n, ref_log.n)
    assert n == ref_log.n
    drpy = np.degrees(np.abs(log["truth_rpy"][:n, :2] - ref_log["truth_rpy"][:n, :2])).max()
    dh = np.abs(log["truth_height"][:n] - ref_log["truth_height"][:n]).max()
    assert drpy <= ATTITUDE_TOL_DEG and dh <= HEIGHT_TOL_M
    t = log.meta["timing"]
    assert t["real_time_factor"] > 1.0
    assert np.isfinite(t["controller_step_us"]["median"])


def test_scalf_cosim_writes_the_run_files(tmp_path, capsys, monkeypatch, fmu_opt):
    from scalf_casadi.cli import main

    monkeypatch.setenv("SCALF_FMU_OPT", fmu_opt)
    out = tmp_path / "cosim"
    assert main(["cosim", "--duration", "1.5", "--out", str(out), "--quiet", "--fmi", "3"]) == 0
    for name in ("config.toml", "log.npz", "metrics.json", "cosim.json", "attitude.png"):
        assert (out / name).is_file(), name
    m = json.loads((out / "metrics.json").read_text())
    assert m["fell"] is False and m["mpc_solve_us"]["median"] is None
    assert "controller FMU doStep" in capsys.readouterr().out


def test_cosim_takes_every_shipped_scenario_and_refuses_injected_faults():
    from scalf_casadi.config import ConfigError, scenario_names
    from scalf_casadi.sim.cosim import check_cosim_scenario

    for name in scenario_names():
        check_cosim_scenario(load_scenario(name))
    with pytest.raises(ConfigError, match="faults"):
        check_cosim_scenario(load_scenario("trot-in-place", ["faults.nan_burst_start=1.0"]))
