"""Save one run the way ``scalf run`` does: its resolved config, log, metrics, report and plots."""

from __future__ import annotations

from pathlib import Path

from scalf_casadi.config import ScenarioConfig, to_toml
from scalf_casadi.report.plots import plot_run
from scalf_casadi.report.run_report import write_run_report
from scalf_casadi.sim.log import RunLog
from scalf_casadi.sim.metrics import compute_metrics, write_metrics


def save_run(log: RunLog, cfg: ScenarioConfig, out_dir: Path | str, plots: bool = True) -> dict:
    """Write ``config.toml``, ``log.npz``, ``metrics.json``, ``report.md`` and (with ``plots``)
    the PNGs of :func:`~scalf_casadi.report.plots.plot_run` into ``out_dir`` (created).

    Args:
        log: the run's log (:func:`~scalf_casadi.sim.loop.simulate`).
        cfg: the config it ran (written resolved, every key).
        out_dir: the run's folder.
        plots: also write the plots (about 1-2 s).

    Returns:
        The metrics (:func:`~scalf_casadi.sim.metrics.compute_metrics`, NaN where a window is
        empty).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.toml").write_text(to_toml(cfg))
    log.save(out / "log.npz")
    metrics = compute_metrics(log, cfg)
    write_metrics(metrics, out / "metrics.json")
    write_run_report(metrics, cfg, out)
    if plots:
        plot_run(log, out, name=cfg.name)
    return metrics
