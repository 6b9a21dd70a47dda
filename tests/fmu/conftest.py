"""FMU fixtures: both FMUs built once per session, at -O1 to keep CI's compile time down.

The controller's generated C (~1 MB) is compiled once at -O1 (about 10 s on this machine) and
linked into the FMI 2.0 and the FMI 3.0 binary; the build folders are reused while their hash
holds (``build/fmu-<hash>/``).
"""

from __future__ import annotations

import pytest

from scalf_casadi.config import ScenarioConfig, load_scenario

TEST_OPT = "-O1"
"""Optimisation of the FMUs built by the tests."""


@pytest.fixture(scope="session")
def fmu_opt() -> str:
    return TEST_OPT


@pytest.fixture(scope="session")
def default_cfg() -> ScenarioConfig:
    return load_scenario("trot-in-place")


@pytest.fixture(scope="session")
def fmus(default_cfg):
    """{(which, fmi_version): FmuBuild} for the controller and the plant, FMI 2 and 3."""
    from scalf_casadi.fmu.build import build_controller_fmu, build_plant_fmu

    out = {}
    for v in (2, 3):
        out["controller", v] = build_controller_fmu(default_cfg.controller, v, opt_level=TEST_OPT)
        out["plant", v] = build_plant_fmu(default_cfg.plant, v, opt_level=TEST_OPT)
    return out
