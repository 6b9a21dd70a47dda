"""``scalf sweep GRID.toml``: a grid of config values of the user's own, run on Dask.

A sweep file (TOML) names a scenario and the config keys to vary::

    scenario = "trot-in-place"     # a shipped scenario or a TOML file (relative to GRID.toml)
    samples = 6                    # optional: a seeded random sample of the grid's points
    seed = 0                       # optional: the sample's seed (default 0)
    keep_logs = false              # optional: also keep each run's log.npz (default false)
    plots = ["roll_deg.rms"]       # optional: the metrics to plot (default: every one that varies)

    [set]                          # optional: fixed overrides of every run
    duration = 3.0

    [grid]                         # dotted config keys, each with a list of values
    "controller.mpc.horizon" = [8, 10, 12]
    "payload.mass" = [0.0, 40.0]

:func:`points` is the product of the ``[grid]`` lists (in the file's key order, the last key
varying fastest), or with ``samples = N`` a seeded sample of N of those points without
replacement (kept in product order). Each point's config is the scenario with ``[set]`` and then
the point's values applied (``load_scenario``'s overrides). A point whose config does not
validate (a value out of range, a cross-field rule broken) is an error row; the other runs go
on. The rest run on Dask (:mod:`~scalf_casadi.report.cluster`, the machinery of
``scalf reproduce``: a local cluster of ``workers`` processes or an existing ``scheduler``).

Each run is keyed by a hash of its resolved config (:func:`run_id`) and keeps its folder
``DIR/runs/<id>/``: ``config.toml``, ``run.json`` (ok, error, the worker ``host:pid`` that ran
it, its wall time), ``metrics.json`` (written last, atomically: the run is done), ``log.npz``
(with ``keep_logs``) or ``error.txt``. Re-running the sweep into the same
``DIR`` skips every run whose ``metrics.json`` is there, and retries the failed ones. The results:
``DIR/results.csv`` (one row per grid point: ``point``, ``run``, ``status`` ok / fell / error,
``error``, the swept keys, then every scalar of ``metrics.json`` flattened with dotted names,
list entries as ``name[i]``), ``DIR/plots/<metric>.png`` (the metric against each swept key;
``name[i]`` as ``name.i.png``; by default every numeric metric that varies over the rows, or
the ``plots`` named, those that exist) and
``DIR/sweep.toml`` (the sweep as read).

A bad sweep file (an unknown top-level or config key, a value of the wrong type, an empty list,
a key both in ``[set]`` and ``[grid]``, a ``[set]`` the scenario rejects) raises
:class:`~scalf_casadi.config.ConfigError` naming the key before anything runs.
"""

from __future__ import annotations

import csv
import difflib
import hashlib
import itertools
import json
import math
import os
import random
import socket
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scalf_casadi.config import ConfigError, ScenarioConfig, describe, load_scenario, to_toml
from scalf_casadi.report import cluster

SWEEP_KEYS = ("scenario", "grid", "set", "samples", "seed", "keep_logs", "plots")
"""The top-level keys of a sweep file."""
STATUS_OK, STATUS_FELL, STATUS_ERROR = "ok", "fell", "error"
"""``status`` of a row: the run completed (or was stopped) without a fall / it fell / it did
not run (its config is invalid, or the simulation raised)."""
FIXED_COLUMNS = ("point", "run", "status", "error")
"""The first columns of ``results.csv``, before the swept keys and the metrics."""


# --------------------------------------------------------------------------------------------
# The sweep file


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: the scenario, the grid, the fixed overrides and how to sample.

    Attributes:
        scenario: a shipped scenario name or a TOML path.
        grid: (dotted key, its values) in the file's order.
        fixed: (dotted key, value) applied to every run before the grid's values.
        samples: run a seeded random sample of this many points (None: every point).
        seed: the sample's seed.
        keep_logs: also write each run's ``log.npz``.
        plots: the metrics to plot (None: every numeric metric that varies over the rows).
        source: where it was read from (for messages).
    """

    scenario: str
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    samples: int | None = None
    seed: int = 0
    keep_logs: bool = False
    plots: tuple[str, ...] | None = None
    source: str = "<sweep>"

    @property
    def keys(self) -> tuple[str, ...]:
        """The swept keys, in order."""
        return tuple(k for k, _ in self.grid)

    @property
    def size(self) -> int:
        """Points of the full product."""
        return math.prod(len(v) for _, v in self.grid)


@dataclass(frozen=True)
class SweepPoint:
    """One point of the grid.

    Attributes:
        index: its position in the full product (0-based).
        values: (key, value) per swept key.
    """

    index: int
    values: tuple[tuple[str, Any], ...]


def config_keys() -> set[str]:
    """Every dotted key a scenario accepts (a list of tables, e.g. ``command.steps``, is one
    key: its whole list is the value)."""
    return {key for key, _, _ in describe() if "[]" not in key}


def _flatten_table(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, value) of a TOML table whose keys may be dotted or nested tables."""
    out = []
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flatten_table(v, key + ".")
        else:
            out.append((key, v))
    return out


def _check_key(key: str, where: str, known: set[str]) -> None:
    if key in known:
        return
    close = difflib.get_close_matches(key, sorted(known), n=3, cutoff=0.6)
    hint = f" (did you mean {', '.join(close)}?)" if close else (
        " (see docs/config-reference.md for the keys)")
    raise ConfigError(f"{where} {key}: no such config key{hint}")


def sweep_from_dict(data: Mapping[str, Any], source: str = "<sweep>",
                    base_dir: Path | None = None) -> SweepSpec:
    """The checked :class:`SweepSpec` of a parsed sweep file.

    Args:
        data: the parsed TOML.
        source: its name, in error messages.
        base_dir: the folder a relative scenario path is read from (the sweep file's).

    Raises:
        ConfigError: naming the key and what is allowed.
    """
    def err(msg: str) -> ConfigError:
        return ConfigError(f"{source}: {msg}")

    unknown = [k for k in data if k not in SWEEP_KEYS]
    if unknown:
        raise err(f"{unknown[0]}: unknown key (allowed: {', '.join(SWEEP_KEYS)})")
    scenario = data.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise err(f"scenario: needs a scenario name or TOML path (a string), got {scenario!r}")
    if base_dir is not None and (base_dir / scenario).is_file():
        scenario = str(base_dir / scenario)
    grid_table = data.get("grid")
    if not isinstance(grid_table, dict) or not grid_table:
        raise err("grid: needs a table [grid] of dotted config keys, each with a list of "
                  "values, e.g. \"controller.mpc.horizon\" = [8, 10]")
    grid = []
    for key, values in _flatten_table(grid_table):
        if not isinstance(values, list):
            raise err(f"[grid] {key}: needs a non-empty list of values, got {values!r}")
        grid.append((key, tuple(values)))
    set_table = data.get("set", {})
    if not isinstance(set_table, dict):
        raise err(f"set: needs a table [set] of dotted config keys and values, got "
                  f"{set_table!r}")
    samples = data.get("samples")
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int)):
        raise err(f"samples: needs a whole number >= 1, got {samples!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise err(f"seed: needs a whole number, got {seed!r}")
    keep_logs = data.get("keep_logs", False)
    if not isinstance(keep_logs, bool):
        raise err(f"keep_logs: needs true or false, got {keep_logs!r}")
    plots = data.get("plots")
    if plots is not None and (not isinstance(plots, list)
                              or not all(isinstance(p, str) for p in plots)):
        raise err(f"plots: needs a list of metric names (strings), got {plots!r}")
    return check_sweep(SweepSpec(
        scenario=scenario, grid=tuple(grid), fixed=tuple(_flatten_table(set_table)),
        samples=samples, seed=seed, keep_logs=keep_logs,
        plots=tuple(plots) if plots is not None else None, source=source))


def check_sweep(spec: SweepSpec) -> SweepSpec:
    """Check a sweep built in Python as :func:`sweep_from_dict` checks a file: every key is a
    config key, no key is both fixed and swept, no list is empty, ``samples`` fits the grid and
    the scenario accepts the fixed overrides. Returns ``spec``.

    Raises:
        ConfigError: naming the key.
    """
    def err(msg: str) -> ConfigError:
        return ConfigError(f"{spec.source}: {msg}")

    known = config_keys()
    if not spec.grid:
        raise err("grid: needs at least one key with a list of values")
    for key, values in spec.grid:
        _check_key(key, f"{spec.source}: [grid]", known)
        if not isinstance(values, (list, tuple)) or not values:
            raise err(f"[grid] {key}: needs a non-empty list of values, got {values!r}")
    if len(set(spec.keys)) != len(spec.keys):
        raise err("[grid]: a key is given twice")
    for key, _ in spec.fixed:
        _check_key(key, f"{spec.source}: [set]", known)
        if key in spec.keys:
            raise err(f"[set] {key}: is also a [grid] key (give it in one of them)")
    if spec.samples is not None and spec.samples < 1:
        raise err(f"samples: needs a whole number >= 1, got {spec.samples!r}")
    if spec.samples is not None and spec.samples > spec.size:
        raise err(f"samples: {spec.samples} is more than the grid's {spec.size} points")
    try:
        load_scenario(spec.scenario, [override_text(k, v) for k, v in spec.fixed])
    except ConfigError as e:
        raise err(f"scenario {spec.scenario!r} with [set]: {e}") from None
    return spec


def load_sweep(path: Path | str) -> SweepSpec:
    """Read and check a sweep file (see the module docstring).

    Raises:
        ConfigError: the file is missing, malformed, or a key or value is wrong (named).
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"sweep file '{path}' does not exist") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: malformed TOML ({e})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot be read ({e})") from None
    return sweep_from_dict(data, source=str(path), base_dir=path.parent)


def toml_value(value: Any) -> str:
    """``value`` as inline TOML (numbers, booleans, strings, lists, tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(f"{value!r} ({type(value).__name__}) has no TOML form")


def override_text(key: str, value: Any) -> str:
    """The ``KEY=VALUE`` override of ``load_scenario`` for a Python value, e.g.
    ``override_text("command.velocity", [0.5, 0, 0])`` -> ``"command.velocity=[0.5, 0, 0]"``."""
    return f"{key}={toml_value(value)}"


def points(spec: SweepSpec) -> list[SweepPoint]:
    """The points the sweep runs: the product of the grid, or a seeded sample of it."""
    keys = spec.keys
    indices: Iterable[int] = range(spec.size)
    if spec.samples is not None:
        indices = sorted(random.Random(spec.seed).sample(range(spec.size), spec.samples))
    combos = list(itertools.product(*(v for _, v in spec.grid)))
    return [SweepPoint(i, tuple(zip(keys, combos[i]))) for i in indices]


def point_overrides(spec: SweepSpec, point: SweepPoint) -> list[str]:
    """The overrides of one point: ``[set]`` first, then the point's values."""
    return [override_text(k, v) for k, v in (*spec.fixed, *point.values)]


def run_id(cfg: ScenarioConfig) -> str:
    """The run's key: the first 12 hex digits of the SHA-256 of its resolved config's TOML."""
    return hashlib.sha256(to_toml(cfg).encode()).hexdigest()[:12]


def _invalid_id(overrides: Sequence[str]) -> str:
    return "invalid-" + hashlib.sha256("\n".join(overrides).encode()).hexdigest()[:8]


# --------------------------------------------------------------------------------------------
# One run (a Dask task)


def run_point(cfg: ScenarioConfig, keep_log: bool = False) -> dict:
    """Simulate one resolved config (in a worker) and return what the sweep keeps.

    Returns:
        ``ok`` (False: the simulation raised), ``error`` (one line, or None), ``metrics``
        (``compute_metrics`` with NaN as None; also of the partial log of a run that raised,
        or None), ``log_npz`` (the log file's bytes with ``keep_log``, else None),
        ``wall_time_s`` (the task's, s) and ``worker`` (``host:pid`` of the process that ran
        it).
    """
    from scalf_casadi.sim.loop import SimulationError, simulate
    from scalf_casadi.sim.metrics import compute_metrics, nan_to_none

    t0 = time.perf_counter()
    out: dict[str, Any] = {"ok": True, "error": None, "metrics": None, "log_npz": None,
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    log = None
    try:
        log = simulate(cfg, progress=False)
    except SimulationError as e:
        out.update(ok=False, error=cluster.one_line(e.__cause__ or e))
        log = e.log
    except Exception as e:  # noqa: BLE001 - an error row; the other runs go on
        out.update(ok=False, error=cluster.one_line(e))
    if log is not None and log.n:
        out["metrics"] = nan_to_none(compute_metrics(log, cfg))
        if keep_log:
            with tempfile.TemporaryDirectory() as tmp:
                log.save(Path(tmp) / "log.npz")
                out["log_npz"] = (Path(tmp) / "log.npz").read_bytes()
    out["wall_time_s"] = time.perf_counter() - t0
    return out


# --------------------------------------------------------------------------------------------
# Rows, the CSV and the plots


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Every scalar of a metrics dict by dotted name; list entries as ``name[i]`` (lists of
    tables, such as ``events``, are left out)."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_metrics(v, name + "."))
        elif isinstance(v, (list, tuple)):
            if all(x is None or isinstance(x, (int, float, str)) for x in v):
                out.update({f"{name}[{i}]": x for i, x in enumerate(v)})
        else:
            out[name] = v
    return out


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple, Mapping)):
        return toml_value(value)
    return str(value)


def write_csv(rows: Sequence[Mapping[str, Any]], path: Path, keys: Sequence[str]) -> list[str]:
    """Write the rows as CSV (columns :data:`FIXED_COLUMNS`, ``keys``, then every metric in
    first-seen order; an empty cell for a missing value); returns the columns."""
    columns = [*FIXED_COLUMNS, *keys]
    for row in rows:
        columns += [c for c in row if c not in columns]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([_cell(row.get(c)) for c in columns])
    os.replace(tmp, path)
    return columns


def _numeric(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def plotted_metrics(rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> list[str]:
    """The metrics plotted by default: numeric, finite in some result row, not constant."""
    done = [r for r in rows if r["status"] != STATUS_ERROR]
    names: list[str] = []
    for r in done:
        names += [c for c in r if c not in names and c not in FIXED_COLUMNS and c not in keys]
    out = []
    for name in names:
        vals = [r.get(name) for r in done]
        nums = [v for v in vals if _numeric(v)]
        if nums and len(nums) == sum(v is not None for v in vals) and len(set(nums)) > 1:
            out.append(name)
    return out


def _file_name(metric: str) -> str:
    return metric.replace("[", ".").replace("]", "") + ".png"


def plot_metrics(rows: Sequence[Mapping[str, Any]], keys: Sequence[str], out_dir: Path,
                 metrics: Sequence[str] | None = None) -> list[Path]:
    """One PNG per metric into ``out_dir``: the metric against each swept key (one panel per
    key; a run that fell is a red cross; error rows are left out). Returns the files."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    done = [r for r in rows if r["status"] != STATUS_ERROR]
    present = {c for r in done for c in r}
    names = plotted_metrics(rows, keys) if metrics is None else [m for m in metrics
                                                                  if m in present]
    written = []
    for name in names:
        fig = Figure(figsize=(3.6 * len(keys), 3.0), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, len(keys), squeeze=False)[0]
        for ax, key in zip(axes, keys):
            values = [r.get(key) for r in done]
            categorical = not all(_numeric(v) for v in values)
            labels = sorted({_cell(v) for v in values}) if categorical else []
            for status, style in ((STATUS_OK, dict(marker="o", color="tab:blue")),
                                  (STATUS_FELL, dict(marker="x", color="tab:red"))):
                pts = [(labels.index(_cell(r.get(key))) if categorical else r.get(key), r[name])
                       for r in done if r["status"] == status and _numeric(r.get(name))]
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, linestyle="none", label=status, **style)
            if categorical:
                ax.set_xticks(range(len(labels)), labels, rotation=30, fontsize=7)
            ax.set_xlabel(key)
            ax.grid(alpha=0.3)
        axes[0].set_ylabel(name)
        fig.suptitle(name, fontsize=9)
        path = out_dir / _file_name(name)
        fig.savefig(path, dpi=90)
        written.append(path)
    return written


# --------------------------------------------------------------------------------------------
# The sweep


@dataclass
class SweepResult:
    """What :func:`sweep` did.

    Attributes:
        rows: one dict per point (the columns of ``results.csv``: :data:`FIXED_COLUMNS`, the
            swept keys, the flattened metrics).
        csv_path: ``DIR/results.csv``.
        plots: the PNGs written.
        n_ok, n_fell, n_error: rows by status.
        n_skipped: runs not simulated because their folder already held ``metrics.json``.
        n_simulated: runs simulated now.
        wall_time_s: the sweep's wall time, s (controller builds included).
        where: the cluster it ran on (None: nothing was submitted).
    """

    rows: list[dict] = field(default_factory=list)
    csv_path: Path | None = None
    plots: list[Path] = field(default_factory=list)
    n_ok: int = 0
    n_fell: int = 0
    n_error: int = 0
    n_skipped: int = 0
    n_simulated: int = 0
    wall_time_s: float = 0.0
    where: str | None = None


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _read_done(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _spec_toml(spec: SweepSpec) -> str:
    lines = [f"scenario = {toml_value(spec.scenario)}"]
    if spec.samples is not None:
        lines += [f"samples = {spec.samples}", f"seed = {spec.seed}"]
    lines.append(f"keep_logs = {toml_value(spec.keep_logs)}")
    if spec.plots is not None:
        lines.append(f"plots = {toml_value(list(spec.plots))}")
    lines += ["", "[set]", *(f"{json.dumps(k)} = {toml_value(v)}" for k, v in spec.fixed)]
    lines += ["", "[grid]", *(f"{json.dumps(k)} = {toml_value(list(v))}" for k, v in spec.grid)]
    return "\n".join(lines) + "\n"


def _row(point: SweepPoint, rid: str, status: str, error: str | None,
         metrics: Mapping[str, Any] | None) -> dict:
    row = {"point": point.index, "run": rid, "status": status, "error": error,
           **dict(point.values)}
    if metrics:
        row.update({k: v for k, v in flatten_metrics(metrics).items() if k not in row})
    return row


def _status(metrics: Mapping[str, Any]) -> str:
    return STATUS_FELL if metrics.get("fell") else STATUS_OK


def sweep(spec: SweepSpec | str | Path, out_dir: Path | str, workers: int | None = None,
          scheduler: str | None = None, progress: bool = True,
          log: Callable[[str], None] | None = print) -> SweepResult:
    """Run a sweep on Dask and write ``results.csv``, the per-run folders and the plots.

    Args:
        spec: the sweep, or the path of its file (:func:`load_sweep`).
        out_dir: output folder (created).
        workers: worker processes of the local cluster (default 2); ignored with ``scheduler``.
        scheduler: address of an existing Dask scheduler (e.g. ``tcp://127.0.0.1:8786``).
        progress: show a progress bar.
        log: where the one-line status messages go (None: nowhere).

    Returns:
        The :class:`SweepResult`.

    Raises:
        ConfigError: a bad sweep file.
        OSError: the scheduler cannot be reached, or ``out_dir`` cannot be written.
    """
    wall0 = time.perf_counter()
    say = log or (lambda _msg: None)
    spec = check_sweep(spec) if isinstance(spec, SweepSpec) else load_sweep(spec)
    out_dir = Path(out_dir)
    runs_dir = out_dir / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    _write_atomic(out_dir / "sweep.toml", _spec_toml(spec))
    pts = points(spec)

    resolved: dict[int, tuple[str, ScenarioConfig | None, str | None]] = {}
    for p in pts:
        overrides = point_overrides(spec, p)
        try:
            cfg = load_scenario(spec.scenario, overrides)
        except ConfigError as e:
            rid = _invalid_id(overrides)
            folder = runs_dir / rid
            folder.mkdir(exist_ok=True)
            _write_atomic(folder / "error.txt", "\n".join([*overrides, "", str(e), ""]))
            resolved[p.index] = (rid, None, f"ConfigError: {' '.join(str(e).split())}")
        else:
            resolved[p.index] = (run_id(cfg), cfg, None)

    done: dict[str, dict] = {}
    todo: dict[str, ScenarioConfig] = {}
    for rid, cfg, _ in resolved.values():
        if cfg is None or rid in done or rid in todo:
            continue
        folder = runs_dir / rid
        metrics = _read_done(folder)
        if metrics is not None:
            done[rid] = metrics
            continue
        folder.mkdir(exist_ok=True)
        (folder / "error.txt").unlink(missing_ok=True)
        _write_atomic(folder / "config.toml", to_toml(cfg))
        todo[rid] = cfg
    n_invalid = sum(1 for _, cfg, _ in resolved.values() if cfg is None)
    say(f"scalf sweep {spec.source}: {len(pts)} of {spec.size} grid points of "
        f"{spec.scenario} ({', '.join(spec.keys)}): {len(todo)} to run, {len(done)} done "
        f"earlier, {n_invalid} invalid")

    skipped = set(done)
    errors: dict[str, str] = {}
    where = None
    if todo:
        built = cluster.warm_up(todo.values())
        say(f"controller built ({', '.join(sorted(set(built)))}) in "
            f"{time.perf_counter() - wall0:.1f} s")

        def keep(rid: str, result: dict) -> None:
            folder = runs_dir / rid
            _write_atomic(folder / "run.json", json.dumps(
                {k: result.get(k) for k in ("ok", "error", "worker", "wall_time_s")},
                indent=2) + "\n")
            if result.get("log_npz"):
                (folder / "log.npz").write_bytes(result["log_npz"])
            if result.get("ok") and result.get("metrics") is not None:
                _write_atomic(folder / "metrics.json",
                              json.dumps(result["metrics"], indent=2, allow_nan=False) + "\n")
                done[rid] = result["metrics"]
            else:
                errors[rid] = str(result.get("error") or "no result")
                _write_atomic(folder / "error.txt", errors[rid] + "\n")
                if result.get("metrics") is not None:  # what the partial log held
                    _write_atomic(folder / "partial_metrics.json",
                                  json.dumps(result["metrics"], indent=2) + "\n")

        order = sorted(todo, key=lambda r: -todo[r].duration)
        with cluster.dask_client(workers, scheduler) as info:
            where = info.where
            say(f"running {len(todo)} run(s) on a {where}")
            cluster.run_tasks(info.client, run_point,
                              [(rid, (todo[rid], spec.keep_logs)) for rid in order], "sweep",
                              progress, on_result=keep)

    result = SweepResult(where=where, n_simulated=len(todo))
    for p in pts:
        rid, cfg, error = resolved[p.index]
        if cfg is not None and rid in done:
            row = _row(p, rid, _status(done[rid]), None, done[rid])
        else:
            row = _row(p, rid, STATUS_ERROR, error or errors.get(rid, "no result"), None)
        result.rows.append(row)
    result.n_ok = sum(r["status"] == STATUS_OK for r in result.rows)
    result.n_fell = sum(r["status"] == STATUS_FELL for r in result.rows)
    result.n_error = sum(r["status"] == STATUS_ERROR for r in result.rows)
    result.n_skipped = len(skipped)
    result.csv_path = out_dir / "results.csv"
    write_csv(result.rows, result.csv_path, spec.keys)
    result.plots = plot_metrics(result.rows, spec.keys, out_dir / "plots", spec.plots)
    result.wall_time_s = time.perf_counter() - wall0
    say(f"wrote {result.csv_path} ({len(result.rows)} rows: {result.n_ok} ok, {result.n_fell} "
        f"fell, {result.n_error} error; {result.n_simulated} simulated now, "
        f"{result.n_skipped} done earlier) and {len(result.plots)} plot(s) in "
        f"{out_dir / 'plots'}/ in {result.wall_time_s:.1f} s")
    return result
