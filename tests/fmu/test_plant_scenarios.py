"""The plant FMU carries every scenario: ``scalf cosim`` gives ``scalf run``'s result.

The plant FMU of a scenario holds the model the Python plant compiles (payload, moving-load and
pendulum bodies) and applies its parameters, schedules, actuation, sensor errors and numpy's
random draws with the Python plant's arithmetic, so on shortened Sec. V scenarios the
co-simulation follows ``scalf run`` tick for tick. The issue's envelope (no fall; CoM estimate
within 0.1 cm, payload estimate within 0.5 % of the loop's) is asserted, and the tick-by-tick
agreement of the ground truth to 1e-9 (in practice it is exact; the Table 2 noise, whose J
mapping uses our own LU, agrees to ~1e-13 over 3 s).
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.config import load_scenario

pytestmark = pytest.mark.slow

COM_TOL_M = 1e-3
"""CoM estimate within 0.1 cm of the loop's (issue 12)."""
PAYLOAD_TOL = 0.005
"""Payload estimate within 0.5 % of the loop's (of 1 kg at least)."""
TICK_TOL = 1e-9
"""Ground truth tick by tick, m and rad."""

CASES = {
    "payload": ["duration=3.0", "payload.load_time=1.0"],
    "pendulum": ["duration=2.5", 'pendulum.impacts=[{time = 1.0, direction = "left"}]'],
    "moving-load": ["duration=3.0", "moving_load.dwell=0.5", "moving_load.move_time=0.5"],
    "com-offset": ["duration=2.5"],
    "realistic": ["duration=2.5", "plant.realism=realistic"],
    "noise": ["duration=2.0", "noise.position_std=0.002", "noise.force_std=20.0",
              "noise.force_mean=5.0"],
}


def _scenario(case: str):
    name = case if case not in ("realistic", "noise") else "trot-in-place"
    return load_scenario(name, CASES[case])


@pytest.mark.parametrize("case", list(CASES))
def test_cosim_follows_scalf_run(case, fmu_opt):
    from scalf_casadi.sim.cosim import cosimulate
    from scalf_casadi.sim.loop import simulate

    cfg = _scenario(case)
    ref = simulate(cfg)
    log = cosimulate(cfg, 2, opt_level=fmu_opt)
    assert not ref.meta["fell"] and not log.meta["fell"] and log.meta["completed"]
    assert log.n == ref.n
    for ch in ("truth_p_W", "truth_rpy", "truth_com", "truth_m_pyl"):
        np.testing.assert_allclose(log[ch], ref[ch], rtol=0, atol=TICK_TOL, err_msg=ch)
    np.testing.assert_allclose(log["est_com"], ref["est_com"], rtol=0, atol=COM_TOL_M)
    m, m_ref = log["est_m_pyl"], ref["est_m_pyl"]
    assert np.all(np.abs(m - m_ref) <= PAYLOAD_TOL * np.maximum(1.0, np.abs(m_ref)))
    if case == "realistic":  # the realism channels come from the FMU too
        for ch in ("tau_actuator", "tau_measured", "imu_gyro_bias"):
            np.testing.assert_allclose(log[ch], ref[ch], rtol=0, atol=TICK_TOL, err_msg=ch)


def test_the_payload_is_loaded_in_the_fmu(fmu_opt):
    """The payload's mass ramps in over 0.2 s at load_time, in the FMU as in the loop."""
    from scalf_casadi.sim.cosim import cosimulate

    cfg = _scenario("payload")
    log = cosimulate(cfg, 2, opt_level=fmu_opt)
    t, m = log["t"], log["truth_m_pyl"]
    assert np.all(m[t < 1.0] == 0.0) and np.all(m[t > 1.21] == pytest.approx(60.0))
    # the CoM truth moves toward the payload at [0.51, 0.20] (trunk 300 kg at [0.09, -0.07])
    np.testing.assert_allclose(log["truth_com"][-1], [(300 * 0.09 + 60 * 0.51) / 360,
                                                      (300 * -0.07 + 60 * 0.20) / 360],
                               atol=1e-12)


def _plant_instance(cfg, opt):
    from scalf_casadi.fmu.build import build_plant_fmu
    from scalf_casadi.fmu.runner import FmuInstance

    b = build_plant_fmu(cfg, 2, opt_level=opt)
    return b, FmuInstance(b.path, "plant")


def test_external_wrench_is_the_trunks_xfrc_applied(fmu_opt):
    """The wrench input acts as MuJoCo's xfrc_applied on the trunk (W, at its CoM)."""
    import mujoco

    from scalf_casadi.plant.scalf3 import Scalf3Plant

    cfg = load_scenario("com-offset")
    wrench = np.array([800.0, -500.0, 300.0, 20.0, -40.0, 60.0])
    tau = np.zeros(12)
    py = Scalf3Plant.from_scenario(cfg)
    py.data.xfrc_applied[py.trunk_id] = wrench
    ref0 = Scalf3Plant.from_scenario(cfg)  # the same without the push
    b, fmu = _plant_instance(cfg, fmu_opt)
    with fmu:
        fmu.initialize()
        fmu.set(np.array(b.table.vrs("external_wrench"), dtype=np.uint32), wrench)
        fmu.set(np.array(b.table.vrs("actuators"), dtype=np.uint32), tau)
        for k in range(100):
            fmu.do_step(k * 1e-3, 1e-3)
            py.step(tau)
            ref0.step(tau)
        p_fmu = fmu.get(np.array(b.table.vrs("truth", "p_W"), dtype=np.uint32))
    np.testing.assert_allclose(p_fmu, py.data.qpos[:3], rtol=0, atol=1e-12)
    assert abs(p_fmu[0] - ref0.data.qpos[0]) > 1e-3  # it did push
    assert mujoco.mj_name2id(py.model, mujoco.mjtObj.mjOBJ_BODY, "trunk") == py.trunk_id


def test_parameters_change_the_plant_without_a_rebuild(fmu_opt):
    """The payload FMU set to 30 kg at [0.3, -0.1] from t = 0 carries 30 kg there."""
    cfg = load_scenario("payload")
    b, fmu = _plant_instance(cfg, fmu_opt)
    with fmu:
        fmu.initialize({"payload.mass": 30.0, "payload.load_time": 0.0,
                        "payload.position[0]": 0.3, "payload.position[1]": -0.1})
        extra = fmu.get(np.array(b.table.vrs("truth_extra"), dtype=np.uint32))
    from scalf_casadi.signals import TRUTH_EXTRA

    assert extra[TRUTH_EXTRA.index("m_pyl")] == 30.0
    np.testing.assert_allclose(extra[TRUTH_EXTRA.slice("com")],
                               [(300 * 0.09 + 30 * 0.3) / 330, (300 * -0.07 + 30 * -0.1) / 330],
                               atol=1e-12)


def test_a_payload_needs_an_fmu_built_with_one(fmu_opt):
    from scalf_casadi.fmu.runner import FmuError

    b, fmu = _plant_instance(load_scenario("trot-in-place"), fmu_opt)
    with fmu, pytest.raises(FmuError, match="without a payload body"):
        fmu.initialize({"payload.mass": 10.0})
    b, fmu = _plant_instance(load_scenario("trot-in-place"), fmu_opt)
    with fmu, pytest.raises(FmuError, match="pendulum bob"):
        fmu.initialize({"pendulum.impact_time[0]": 1.0})


def test_the_seed_is_a_parameter(fmu_opt):
    """Two seeds give other sensor errors; the same seed the same ones."""
    cfg = load_scenario("trot-in-place", ["plant.realism=realistic"])
    frames = []
    for seed in (0.0, 1.0, 0.0):
        b, fmu = _plant_instance(cfg, fmu_opt)
        with fmu:
            fmu.initialize({"plant_params.seed": seed})
            fmu.do_step(0.0, 1e-3)
            frames.append(fmu.get(np.array(b.table.vrs("sensors", "gyro"), dtype=np.uint32)))
    assert np.array_equal(frames[0], frames[2]) and not np.array_equal(frames[0], frames[1])


def _other_shipped():
    from scalf_casadi.config import scenario_names

    return [n for n in scenario_names() if n not in CASES]


@pytest.mark.parametrize("name", _other_shipped())
def test_every_other_shipped_scenario_cosimulates_like_scalf_run(name, fmu_opt):
    """``scalf cosim --scenario NAME`` for the undisturbed trots (1.5 s each)."""
    from scalf_casadi.sim.cosim import cosimulate
    from scalf_casadi.sim.loop import simulate

    cfg = load_scenario(name, ["duration=1.5"])
    ref, log = simulate(cfg), cosimulate(cfg, 2, opt_level=fmu_opt)
    assert not log.meta["fell"] and log.n == ref.n
    np.testing.assert_allclose(log["truth_p_W"], ref["truth_p_W"], rtol=0, atol=TICK_TOL)
    # on inclined ground (slope-*, ramp) the height is along the normal in both
    np.testing.assert_allclose(log["truth_height"], ref["truth_height"], rtol=0, atol=TICK_TOL)
    np.testing.assert_allclose(log["est_com"], ref["est_com"], rtol=0, atol=COM_TOL_M)
