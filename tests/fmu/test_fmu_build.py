"""Both FMUs, FMI 2.0 and 3.0: FMPy validates them with no problem and simulates them."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

pytestmark = pytest.mark.slow

CASES = [(w, v) for w in ("controller", "plant") for v in (2, 3)]


@pytest.mark.parametrize("which,fmi_version", CASES)
def test_fmu_validates_with_no_problem(fmus, which, fmi_version):
    from fmpy.validation import validate_fmu

    b = fmus[which, fmi_version]
    assert validate_fmu(str(b.path)) == []
    names = zipfile.ZipFile(b.path).namelist()
    plat = "linux64" if fmi_version == 2 else "x86_64-linux"
    assert f"binaries/{plat}/{b.identifier}.so" in names
    assert "sources/model.c" in names and "sources/config.h" in names
    assert "modelDescription.xml" in names
    if fmi_version == 3:
        assert "sources/buildDescription.xml" in names
    if which == "plant":
        assert "resources/scalf3/scene.xml" in names
        assert any(n.startswith(f"binaries/{plat}/libmujoco.so") for n in names)


@pytest.mark.parametrize("which,fmi_version", CASES)
def test_fmu_simulates_in_fmpy(fmus, which, fmi_version):
    from fmpy import simulate_fmu

    b = fmus[which, fmi_version]
    res = simulate_fmu(str(b.path), stop_time=0.2, step_size=1e-3, output_interval=1e-3,
                       fmi_type="CoSimulation")
    assert len(res) >= 200
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name
    if which == "controller":
        assert res["status.ticks"][-1] == 200
    else:
        # zero torques from the home keyframe: the trunk sinks, the sensors follow MuJoCo
        assert res["truth.height"][0] == pytest.approx(0.7, abs=0.05)
        assert res["truth.height"][-1] < res["truth.height"][0]


def test_plant_fmu_starts_where_the_python_plant_starts(fmus, default_cfg):
    from scalf_casadi.fmu.runner import FmuInstance
    from scalf_casadi.plant.scalf3 import Scalf3Plant

    py = Scalf3Plant.from_scenario(default_cfg)
    b = fmus["plant", 2]
    with FmuInstance(b.path) as f:
        f.initialize()
        sens = f.get(np.array(b.table.vrs("sensors"), dtype=np.uint32))
    np.testing.assert_allclose(sens, py.sensors(), rtol=0, atol=1e-12)


def test_controller_doStep_runs_several_ticks_on_held_inputs(fmus):
    from scalf_casadi.fmu.runner import FmuInstance

    b = fmus["controller", 3]
    with FmuInstance(b.path) as f:
        f.initialize()
        f.do_step(0.0, 0.005)
        ticks = f.get(f.refs(["status.ticks"]))[0]
    assert ticks == 5
