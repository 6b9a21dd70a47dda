"""Where the package's data lives: the shipped scenarios and robot models."""

from __future__ import annotations

import importlib.resources
from pathlib import Path

PACKAGE_DIR = Path(str(importlib.resources.files("scalf_casadi")))
"""The installed package; the shipped scenarios, robot models and FMU sources are its data."""
REPO_ROOT = PACKAGE_DIR.parent
"""The folder holding the package: the source checkout (docs/, scripts/, tests/) when run from one
(see :func:`is_source_checkout`); ``site-packages`` when installed from a wheel."""
SCENARIO_DIR = PACKAGE_DIR / "scenarios"
MODEL_DIR = PACKAGE_DIR / "models"
