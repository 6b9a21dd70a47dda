"""The plant FMU survives a master that loads, instantiates, steps and frees it 1,500 times.

Before libmujoco was kept resident (``keep_mujoco_resident`` in ``fmu/sources/plant/model.c``)
the host aborted in cycle 1,022 ("__thread_specific_ptr construction failed"): each load of the
FMU's libmujoco took a thread-local key that no unload gave back. The cycles run in a child
process (``scripts/fmu_reload.py``, FMPy only, no mujoco import) so that an abort fails this test
instead of killing pytest.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from scalf_casadi.config import REPO_ROOT

pytestmark = pytest.mark.slow

CYCLES = 1500
SCRIPT = REPO_ROOT / "scripts" / "fmu_reload.py"


def test_plant_fmu_survives_1500_load_free_cycles(default_cfg, fmu_opt):
    from scalf_casadi.fmu.build import build_plant_fmu

    b = build_plant_fmu(default_cfg.plant, 2, opt_level=fmu_opt)
    proc = subprocess.run([sys.executable, str(SCRIPT), str(b.path), "--cycles", str(CYCLES),
                           "--steps", "2", "--every", "500"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, (f"exit {proc.returncode}\n{proc.stdout[-2000:]}"
                                  f"{proc.stderr[-2000:]}")
    assert f"completed {CYCLES} cycles" in proc.stdout
    # one libmujoco (the FMU's, resident), no FMU binary left mapped after the last free
    assert "mapped: 1 libmujoco, 0 scalf3_plant.so" in proc.stdout, proc.stdout
