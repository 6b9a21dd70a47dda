"""``controller.com.method``: the "paper" preset (the paper's free parameters, our additions off),
"paper-tuned" (our defaults), explicit keys win, dimensional values scale to other robots, and the
new keys' errors name the key."""

from __future__ import annotations

import pytest

from scalf_casadi.config import ConfigError, load_scenario
from scalf_casadi.config.presets import METHOD_PRESETS, ROBOT_SCALING, method_preset

PAPER = METHOD_PRESETS["paper"]["controller"]


def test_paper_fills_its_values_and_switches_our_additions_off():
    c = load_scenario("com-offset").controller  # the shipped scenario sets method = "paper"
    assert c.com.method == "paper"
    for key, value in PAPER["com"].items():
        got = getattr(c.com, key)
        assert (list(got) if isinstance(got, tuple) else got) == value, key
    assert c.com.stance_window == (0.0, 1.0) and c.com.steady_time == 0.0
    assert c.payload_id.method == "com-shift" and c.payload_id.sampling == "cycles"
    assert not c.payload_id.detect_velocity
    assert c.swing.k_cp == (0.0, 0.0) and not c.gait.contact_aware
    assert c.gait.strike_error == 10.0


def test_paper_tuned_keeps_the_defaults_and_explicit_keys_win():
    c = load_scenario("com-offset", ['controller.com.method="paper-tuned"']).controller
    assert c.com.stance_window == (0.3, 0.7) and c.com.steady_time == 1.0
    assert c.payload_id.method == "impulse" and c.payload_id.sampling == "touchdown"
    assert c.gait.contact_aware and c.swing.k_cp == (0.0, 0.25)
    c = load_scenario("com-offset", ["controller.com.k_px=0.002",
                                     "controller.com.force_threshold=[100.0, 300.0]"]).controller
    assert c.com.k_px == 0.002 and c.com.force_threshold == (100.0, 300.0)
    assert c.com.steady_time == 0.0  # the rest of the preset still applies


def test_the_preset_scales_like_the_defaults_for_another_robot():
    scaled = load_scenario("com-offset", ['robot.name="go2"']).controller
    default = load_scenario("trot-in-place", ['robot.name="go2"',
                                              'controller.com.method="paper-tuned"']).controller
    # dead_zone and force_threshold scale with the mass (ROBOT_SCALING); the default 25 N and
    # 200 N scale to default.*, the preset's to the same factor times its own.
    assert ROBOT_SCALING["controller.com.dead_zone"] == (0, 1, 0)
    factor = default.com.force_threshold[0] / 200.0
    assert factor < 0.5
    assert scaled.com.dead_zone == pytest.approx([v * factor for v in PAPER["com"]["dead_zone"]])
    assert scaled.com.force_threshold == pytest.approx(
        [v * factor for v in PAPER["com"]["force_threshold"]])
    assert scaled.gait.strike_error == 10.0  # "off" is not scaled
    assert method_preset("paper", "scalf3") == METHOD_PRESETS["paper"]


@pytest.mark.parametrize(("override", "words"), [
    ('controller.com.method="tuned"', "controller.com.method"),
    ("controller.com.force_threshold=200.0", "controller.com.force_threshold"),
    ("controller.com.force_threshold=[200.0, -1.0]", "controller.com.force_threshold[1]"),
    ("controller.com.window=401", "controller.com.window"),
    ("controller.com.dead_zone=[30.0, -30.0]", "controller.com.dead_zone"),
    ('controller.payload_id.sampling="ticks"', "controller.payload_id.sampling"),
    ("controller.payload_id.cycles=0", "controller.payload_id.cycles"),
    ("controller.payload_id.old_cycles=9", "controller.payload_id.old_cycles"),
    ("controller.payload_id.detect_velocity=1", "controller.payload_id.detect_velocity"),
])
def test_bad_values_name_the_key(override, words):
    with pytest.raises(ConfigError, match=words.replace("[", r"\[").replace("]", r"\]")):
        load_scenario("com-offset", [override])


def test_realistic_sensing_keeps_the_contact_aware_stance_and_gates_the_height_integral():
    # The paper's column under realistic sensing: the contact-aware stance (the clock's stance
    # fell with the actuator lag), and the MPC's height integral with the wrench estimator only.
    from scalf_casadi.control.params import controller_params
    from scalf_casadi.control.layouts import CTRL_PARAMS
    from scalf_casadi.kinematics.robot import load_robot

    robot = load_robot()
    gains = {}
    for method in ("paper", "paper-tuned", "wrench"):
        cfg = load_scenario("com-offset", ['plant.realism="realistic"',
                                           f'controller.com.method="{method}"'])
        c = cfg.controller
        assert c.gait.contact_aware, method
        assert c.mpc.height_integral == 2.0, method
        gains[method] = float(CTRL_PARAMS.unpack(controller_params(c, robot))["height_ki"][0])
    assert gains == {"paper": 0.0, "paper-tuned": 0.0, "wrench": 2.0}
    ideal = load_scenario("com-offset").controller
    assert not ideal.gait.contact_aware  # the ideal plant runs the paper's clock
