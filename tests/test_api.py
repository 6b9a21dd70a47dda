"""The Python API of ``scalf_casadi``'s top level: every name resolves, the stubs list the same
names, and ``import scalf_casadi`` loads neither MuJoCo nor the loop (the layering holds)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import scalf_casadi

PKG = Path(scalf_casadi.__file__).resolve().parent


@pytest.mark.parametrize("name", scalf_casadi._API)
def test_every_public_name_resolves_to_its_module(name):
    value = getattr(scalf_casadi, name)
    module = sys.modules[scalf_casadi._API[name]]
    assert value is getattr(module, name)
    assert name in dir(scalf_casadi)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        scalf_casadi.nope  # noqa: B018


def test_the_stub_lists_the_same_names():
    tree = ast.parse((PKG / "__init__.pyi").read_text())
    stubbed = {a.asname or a.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
               for a in node.names}
    modules = {(node.module, a.name) for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) for a in node.names}
    assert stubbed == set(scalf_casadi._API)
    assert modules == {(m, n) for n, m in scalf_casadi._API.items()}
    assert set(scalf_casadi.__all__) == {"__version__", *scalf_casadi._API}


def test_importing_the_package_or_the_controller_loads_no_mujoco():
    code = ("import sys, scalf_casadi, scalf_casadi.control.controller, scalf_casadi.config\n"
            "bad = sorted(m for m in sys.modules if m == 'mujoco' or m.startswith('mujoco.')"
            " or m.startswith('scalf_casadi.sim') or m.startswith('scalf_casadi.plant'))\n"
            "print(bad)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=PKG.parent, check=True).stdout.strip()
    assert out == "[]"
    code = "import sys, scalf_casadi; scalf_casadi.simulate; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=PKG.parent, check=True).stdout.strip()
    assert out == "True"  # the loop is there once asked for


def test_override_text_round_trips_through_load_scenario():
    from scalf_casadi import load_scenario, override_text

    cfg = load_scenario("trot-in-place", [
        override_text("command.velocity", [0.3, 0, 0.1]), override_text("duration", 2.5),
        override_text("plant.realism", "realistic"),
        override_text("command.steps", [{"time": 2.0, "velocity": [0.1, 0.0, 0.0]}])])
    assert cfg.command.velocity == (0.3, 0.0, 0.1)
    assert cfg.duration == 2.5 and cfg.plant.realism == "realistic"
    assert cfg.command.steps[0].time == 2.0
