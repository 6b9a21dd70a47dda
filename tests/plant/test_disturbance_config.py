"""The disturbance sections of the scenario config: TOML in, bad values out, lists of tables."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from scalf_casadi import config as C
from scalf_casadi.config import ConfigError, load_scenario

TOML = """
seed = 11

[payload]
mass = 60.0
position = [0.4, -0.1]
load_time = 4.0
unload_time = 9.0

[pendulum]
mass = 40.0
length = 0.8

[[pendulum.impacts]]
time = 2.0
direction = "left"

[[pendulum.impacts]]
time = 5.5
direction = "back"

[moving_load]
enabled = true
waypoints = [[0.0, 0.0], [0.3, 0.1]]
dwell = 2.0

[noise]
position_std = 0.002
force_mean = 100.0
force_std = 300.0
"""


def test_sections_load_from_toml(tmp_path):
    f = tmp_path / "disturbed.toml"
    f.write_text(TOML)
    cfg = load_scenario(str(f))
    assert cfg.payload == C.PayloadConfig(mass=60.0, position=(0.4, -0.1), load_time=4.0,
                                          unload_time=9.0)
    assert cfg.pendulum.impacts == (C.PendulumImpact(2.0, "left"), C.PendulumImpact(5.5, "back"))
    assert cfg.pendulum.mass == 40.0 and cfg.pendulum.length == 0.8
    assert cfg.moving_load.waypoints == ((0.0, 0.0), (0.3, 0.1))
    assert cfg.moving_load.enabled and cfg.moving_load.move_time == 3.0
    assert cfg.noise == C.NoiseConfig(0.002, 100.0, 300.0)
    back = C.config_from_dict(tomllib.loads(C.to_toml(cfg)))  # lists of tables round-trip
    assert back == cfg


def test_defaults():
    cfg = C.ScenarioConfig()
    assert cfg.payload.mass == 0.0 and cfg.payload.position == (0.51, 0.20)
    assert cfg.payload.unload_time < 0 and cfg.pendulum.impacts == ()
    assert (cfg.pendulum.mass, cfg.pendulum.length) == (50.0, 0.7)
    assert not cfg.moving_load.enabled and len(cfg.moving_load.waypoints) == 6
    assert cfg.moving_load.waypoints[0] == cfg.moving_load.waypoints[-1] == (0.0, 0.0)
    assert (cfg.moving_load.dwell, cfg.moving_load.move_time) == (5.0, 3.0)
    assert cfg.noise == C.NoiseConfig(0.0, 0.0, 0.0)
    fields = [f.name for f in dataclasses.fields(C.ScenarioConfig)]
    assert fields.index("plant") + 1 == fields.index("payload")


def test_impacts_override_as_inline_tables():
    cfg = load_scenario("trot-in-place", ['pendulum.impacts=[{time=3.0, direction="front"}]'])
    assert cfg.pendulum.impacts == (C.PendulumImpact(3.0, "front"),)


@pytest.mark.parametrize("override, key, words", [
    ("payload.mass=-1", "payload.mass", "out of range"),
    ("payload.position=[0.9,0.0]", "payload.position[0]", "out of range"),
    ("payload.position=[0.5,0.3]", "payload.position[1]", "footprint"),
    ("payload.position=[0.5]", "payload.position", "array of 2"),
    ("payload.load_time=-2", "payload.load_time", "out of range"),
    ("payload.unload_time=0.1", "payload.unload_time", "load_time"),
    ("pendulum.mass=0", "pendulum.mass", "out of range"),
    ("pendulum.length=0.1", "pendulum.length", "out of range"),
    ('pendulum.impacts=[{time=1.0, direction="up"}]', "pendulum.impacts[0].direction",
     "not one of"),
    ('pendulum.impacts=[{time=-1.0}]', "pendulum.impacts[0].time", "out of range"),
    ('pendulum.impacts=[{time=1.0, side="left"}]', "pendulum.impacts[0].side", "unknown key"),
    ("pendulum.impacts=[1.0]", "pendulum.impacts[0]", "table"),
    ("pendulum.impacts=1.0", "pendulum.impacts", "list"),
    ("moving_load.mass=-5", "moving_load.mass", "out of range"),
    ("moving_load.enabled=1", "moving_load.enabled", "true or false"),
    ("moving_load.waypoints=[[0.0,0.0],[0.8,0.0]]", "moving_load.waypoints[1][0]", "out of range"),
    ("moving_load.waypoints=[[0.0,0.3]]", "moving_load.waypoints[0][1]", "footprint"),
    ("moving_load.waypoints=[[0.0,0.0,0.0]]", "moving_load.waypoints[0]", "array of 2"),
    ("moving_load.waypoints=[]", "moving_load.waypoints", "at least one"),
    ("moving_load.move_time=0", "moving_load.move_time", "out of range"),
    ("noise.position_std=-0.001", "noise.position_std", "out of range"),
    ("noise.force_std=-1", "noise.force_std", "out of range"),
    ("noise.force_mean=nan", "noise.force_mean", "finite"),
    ("noise.bias=1", "noise.bias", "unknown key"),
])
def test_bad_values_raise_naming_the_key(override, key, words):
    with pytest.raises(ConfigError) as e:
        load_scenario("trot-in-place", [override])
    msg = str(e.value)
    assert msg.startswith(key + ":"), msg
    assert words in msg, msg


def test_list_element_sections_are_described():
    rows = {key: doc for key, _, doc in C.describe()}
    assert "pendulum.impacts" in rows
    assert rows["pendulum.impacts[].direction"] and rows["pendulum.impacts[].time"]
    assert C.list_element_section(tuple[C.PendulumImpact, ...]) is C.PendulumImpact
    assert C.list_element_section(tuple[float, float]) is None
