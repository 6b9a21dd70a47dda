"""Type stubs of the lazily imported public API (``__init__.py``'s ``_API``; a test checks both
list the same names)."""

from scalf_casadi.config import (
    load_scenario as load_scenario,
    scenario_names as scenario_names,
    config_from_dict as config_from_dict,
    to_dict as to_dict,
    to_toml as to_toml,
    ScenarioConfig as ScenarioConfig,
    ConfigError as ConfigError,
)
from scalf_casadi.report.sweep import (
    override_text as override_text,
    SweepSpec as SweepSpec,
    SweepResult as SweepResult,
    load_sweep as load_sweep,
    sweep_from_dict as sweep_from_dict,
    sweep as sweep,
)
from scalf_casadi.sim.loop import (
    simulate as simulate,
    SimulationError as SimulationError,
)
from scalf_casadi.sim.command import (
    applied_command as applied_command,
)
from scalf_casadi.sim.log import (
    RunLog as RunLog,
)
from scalf_casadi.sim.channels import (
    CHANNELS as CHANNELS,
)
from scalf_casadi.sim.metrics import (
    compute_metrics as compute_metrics,
    write_metrics as write_metrics,
)
from scalf_casadi.report.save import (
    save_run as save_run,
)
from scalf_casadi.report.plots import (
    plot_run as plot_run,
)

__version__: str
__all__: list[str]
