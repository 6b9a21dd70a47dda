"""Strict config loading: defaults, shipped scenarios, every kind of bad value, TOML round trip."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib

import pytest

from scalf_casadi import config as C
from scalf_casadi.config import ConfigError, ScenarioConfig, load_scenario

SHIPPED = ("trot-forward", "trot-in-place", "trot-sideways", "turn")


def test_defaults_load_and_pass_their_own_checks():
    cfg = C.config_from_dict({})
    assert cfg == ScenarioConfig()
    assert cfg.controller.mpc.horizon == 10 and cfg.plant.timestep == 0.001


def test_every_field_is_documented():
    for key, _, doc in C.describe():
        assert doc.strip(), f"{key} has no documentation"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_load(name):
    cfg = load_scenario(name)
    assert cfg.name == name and cfg.description and cfg.duration > 0


def test_shipped_scenarios_are_listed_and_hold_only_non_defaults():
    assert set(SHIPPED) <= set(C.scenario_names())
    defaults = C.to_dict(ScenarioConfig())
    for name in SHIPPED:
        data = tomllib.loads((C.SCENARIO_DIR / f"{name}.toml").read_text())

        def walk(d, ref, prefix=""):
            for k, v in d.items():
                if isinstance(v, dict):
                    walk(v, ref[k], f"{prefix}{k}.")
                elif k not in ("name", "description", "duration", "seed"):
                    assert v != ref[k], f"{name}: {prefix}{k} repeats its default"

        walk(data, defaults)


def test_commands_of_shipped_scenarios():
    assert load_scenario("trot-in-place").duration == 20.0
    assert load_scenario("trot-forward").command.velocity == (0.5, 0.0, 0.0)
    assert load_scenario("trot-sideways").command.velocity == (0.0, 0.2, 0.0)
    assert load_scenario("turn").command.velocity == (0.0, 0.0, 0.3)
    for name in ("trot-forward", "trot-sideways", "turn"):
        assert load_scenario(name).duration == 12.0


def test_overrides_apply():
    cfg = load_scenario("trot-forward", ["controller.mpc.horizon=12", "command.velocity=[0.3,0,0]",
                                         "name=my-run"])
    assert cfg.controller.mpc.horizon == 12
    assert cfg.command.velocity == (0.3, 0.0, 0.0)
    assert cfg.name == "my-run"


@pytest.mark.parametrize("override, key, words", [
    ("controller.mpc.horizonn=10", "controller.mpc.horizonn", "unknown key"),
    ("bogus=1", "bogus", "unknown key"),
    ("controller.mpc.horizon=1.5", "controller.mpc.horizon", "integer"),
    ("controller.mpc.horizon=true", "controller.mpc.horizon", "expected"),
    ("duration=fast", "duration", "expected a number"),
    ("command.velocity=[0.5,0]", "command.velocity", "array of 3"),
    ("command=1", "command", "table"),
    ("controller.mpc.horizon=0", "controller.mpc.horizon", "out of range"),
    ("plant.trunk_mass=-1", "plant.trunk_mass", "out of range"),
    ("controller.mpc.mu=0", "controller.mpc.mu", "out of range"),
    ("command.velocity=[0.5,0,9]", "command.velocity[2]", "out of range"),
    ("duration=nan", "duration", "finite"),
    ("duration=inf", "duration", "finite"),
    ("controller.rate_hz=300", "controller.rate_hz", "divisor"),
])
def test_bad_values_raise_naming_the_key(override, key, words):
    with pytest.raises(ConfigError) as e:
        load_scenario("trot-in-place", [override])
    msg = str(e.value)
    assert msg.startswith(key + ":") or f"{key}:" in msg, msg
    assert words in msg, msg


@pytest.mark.parametrize("text", ["duration", "=5", "duration=", "duration=[1,",
                                  "a..b=1", "duration=NaN"])
def test_malformed_overrides_raise(text):
    with pytest.raises(ConfigError, match="--set|duration"):
        load_scenario("trot-in-place", [text])


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="no such shipped scenario"):
        load_scenario("no-such-scenario")
    with pytest.raises(ConfigError, match="does not exist"):
        load_scenario(str(tmp_path / "missing.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = [1,\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_scenario(str(bad))
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00duration")
    with pytest.raises(ConfigError):
        load_scenario(str(binary))


def test_a_folder_named_like_a_scenario_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "trot-forward").mkdir()
    assert load_scenario("trot-forward").command.velocity == (0.5, 0.0, 0.0)


def test_file_name_is_the_default_name(tmp_path):
    f = tmp_path / "my-scenario.toml"
    f.write_text("duration = 2.0\n")
    assert load_scenario(str(f)).name == "my-scenario"


@pytest.mark.parametrize("name", SHIPPED)
def test_to_toml_round_trip_is_equal(name):
    cfg = load_scenario(name, ["controller.mpc.dt=0.0333", "plant.com_offset=[0.01,-0.02,0]"])
    back = C.config_from_dict(tomllib.loads(C.to_toml(cfg)))
    assert back == cfg
    assert dataclasses.asdict(back) == dataclasses.asdict(cfg)


def test_config_reference_is_current():
    """docs/config-reference.md is generated from describe(): regenerate it when config changes."""
    script = C.REPO_ROOT / "scripts" / "gen_config_doc.py"
    r = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
