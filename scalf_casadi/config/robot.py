"""Which robot (``robot.*``): Scalf-III or a quadruped of example-robot-data."""

from __future__ import annotations

from dataclasses import dataclass

from scalf_casadi.config.base import spec
from scalf_casadi.config.paths import MODEL_DIR

ROBOT_NAMES: tuple[str, ...] = ("scalf3", *sorted(
    d.name for d in MODEL_DIR.iterdir() if (d / "robot.toml").is_file()))
"""``robot.name`` choices: Scalf-III and every ``models/<name>/robot.toml`` (a URDF quadruped
of example-robot-data)."""


@dataclass(frozen=True)
class RobotConfig:
    """Which robot description the plant and the controller share."""

    name: str = spec("scalf3", "the robot: 'scalf3' (Scalf-III, models/scalf3) or a quadruped "
                     "of example-robot-data with a models/<name>/robot.toml; another robot fills "
                     "plant.scene, the masses, controller.height, the gait timing and every gain "
                     "scaled from Scalf-III's defaults (ROBOT_SCALING, robot_preset) unless set",
                     choices=ROBOT_NAMES)

    variant: str = spec("simulation", "Scalf-III variant of Table 1: 'simulation' (trunk 300 kg, "
                        "legs 1 kg) or 'prototype' (trunk 275 kg, legs 15 kg; the controller "
                        "then removes the legs' own dynamics from J^-T tau and adds them to its "
                        "torques); fills plant.scene, plant.trunk_mass and "
                        "controller.trunk_mass from VARIANT_PRESETS unless they are set",
                        choices=("simulation", "prototype"))
