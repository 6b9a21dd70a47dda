"""One run (:class:`ScenarioConfig`): every section, and the faults injected on purpose."""

from __future__ import annotations

from dataclasses import dataclass

from scalf_casadi.config.base import section, spec
from scalf_casadi.config.command import CommandConfig
from scalf_casadi.config.controller import ControllerConfig
from scalf_casadi.config.disturbances import (
    MovingLoadConfig,
    NoiseConfig,
    PayloadConfig,
    PendulumConfig,
)
from scalf_casadi.config.plant import PlantConfig
from scalf_casadi.config.robot import RobotConfig
from scalf_casadi.config.terrain import TerrainConfig


@dataclass(frozen=True)
class FaultInjectionConfig:
    """Faults injected on purpose (robustness); times in s of simulated time, negative = never."""

    nan_burst_start: float = spec(-1.0, "start of a burst of NaN in every sensor, s", ge=-1.0)
    nan_burst_duration: float = spec(0.02, "length of the NaN burst, s", ge=0.0, le=10.0)
    dropout_leg: str = spec("FL", "leg whose joint sensors drop out (NaN)",
                            choices=("FL", "FR", "RL", "RR"))
    dropout_start: float = spec(-1.0, "start of the one-leg sensor dropout, s", ge=-1.0)
    dropout_duration: float = spec(0.05, "length of the dropout, s", ge=0.0, le=10.0)
    qp_failure_times: tuple[float, ...] = spec((), "times at which the next MPC solve is made "
                                               "to fail, s", ge=0.0)


@dataclass(frozen=True)
class ScenarioConfig:
    """One run: what to command, what the plant is, how the controller is set."""

    name: str = spec("custom", "scenario name")
    description: str = spec("", "one-line description")
    duration: float = spec(10.0, "simulated time, s", gt=0.0, le=3600.0)
    seed: int = spec(0, "seed of every random draw of the run", ge=0)
    command: CommandConfig = section(CommandConfig)
    robot: RobotConfig = section(RobotConfig)
    plant: PlantConfig = section(PlantConfig)
    payload: PayloadConfig = section(PayloadConfig)
    pendulum: PendulumConfig = section(PendulumConfig)
    moving_load: MovingLoadConfig = section(MovingLoadConfig)
    noise: NoiseConfig = section(NoiseConfig)
    terrain: TerrainConfig = section(TerrainConfig)
    controller: ControllerConfig = section(ControllerConfig)
    faults: FaultInjectionConfig = section(FaultInjectionConfig)
