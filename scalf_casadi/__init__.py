"""scalf_casadi: convex-MPC trot of the Scalf-III quadruped with online CoM and payload estimation.

Layers (dependencies point one way, see ``tests/test_layers.py``):
``model`` and ``kinematics`` (CasADi / Pinocchio math) <- ``control`` and ``estimation`` (the
controller, CasADi functions with explicit state) <- ``plant`` (MuJoCo) <- ``sim`` (the loop) <- ``cli``.

The Python API (``docs/python-api.md``): the names of :data:`__all__` are importable from here,
e.g. ``from scalf_casadi import load_scenario, simulate, compute_metrics``. Each is imported from
its own module on first use (:data:`_API`, a module ``__getattr__``), so ``import scalf_casadi``
(which every ``import scalf_casadi.control...`` runs first) loads neither MuJoCo nor the loop:
only ``plant/``, ``sim/`` and the CLI import mujoco. Type checkers read ``__init__.pyi``.
"""

from __future__ import annotations

import importlib as _importlib
import os as _os
from typing import Any as _Any

# Offscreen rendering (``scalf run --video``) needs an OpenGL platform chosen before mujoco is first
# imported; there is no display, and EGL renders in software without a GPU. An explicit setting
# (e.g. MUJOCO_GL=osmesa) is kept.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

_API: dict[str, str] = {
    # Scenarios and their configuration
    "load_scenario": "scalf_casadi.config",
    "scenario_names": "scalf_casadi.config",
    "config_from_dict": "scalf_casadi.config",
    "to_dict": "scalf_casadi.config",
    "to_toml": "scalf_casadi.config",
    "ScenarioConfig": "scalf_casadi.config",
    "ConfigError": "scalf_casadi.config",
    "override_text": "scalf_casadi.report.sweep",
    # Simulating
    "simulate": "scalf_casadi.sim.loop",
    "SimulationError": "scalf_casadi.sim.loop",
    "applied_command": "scalf_casadi.sim.command",
    # The log and its channels
    "RunLog": "scalf_casadi.sim.log",
    "CHANNELS": "scalf_casadi.sim.channels",
    # Metrics, saving and plotting
    "compute_metrics": "scalf_casadi.sim.metrics",
    "write_metrics": "scalf_casadi.sim.metrics",
    "save_run": "scalf_casadi.report.save",
    "plot_run": "scalf_casadi.report.plots",
    # Sweeps
    "SweepSpec": "scalf_casadi.report.sweep",
    "SweepResult": "scalf_casadi.report.sweep",
    "load_sweep": "scalf_casadi.report.sweep",
    "sweep_from_dict": "scalf_casadi.report.sweep",
    "sweep": "scalf_casadi.report.sweep",
}
"""Public name -> the module that defines it (imported on first access)."""

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> _Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'scalf_casadi' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
