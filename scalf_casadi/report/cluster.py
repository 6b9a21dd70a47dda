"""The Dask machinery that ``scalf reproduce`` and ``scalf sweep`` share.

:func:`dask_client` opens a client on a local cluster (``workers`` processes of one thread each)
or on an existing scheduler (``scheduler``, e.g. ``tcp://host:8786``, whose workers need this
package installed), and closes both again. :func:`run_tasks` submits one task per item, shows a
progress bar over the finished ones and collects every result by key; a task whose future
raises (a lost worker, an unpicklable result) becomes an error result, the other tasks go on.
:func:`warm_up` builds the controller of every distinct controller config once in this process,
so that local workers load the generated C from ``build/`` instead of compiling it
concurrently.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from scalf_casadi.config import ScenarioConfig

DEFAULT_WORKERS = 2
"""Worker processes of the local cluster."""


@dataclass(frozen=True)
class ClusterInfo:
    """An open Dask client and where it runs.

    Attributes:
        client: the ``distributed.Client``.
        where: one line for the user ("LocalCluster of 2 worker process(es), 1 thread each").
        n_workers: workers it had when opened.
    """

    client: Any
    where: str
    n_workers: int


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None
                ) -> Iterator[ClusterInfo]:
    """A Dask client on ``scheduler`` or on a new local cluster, closed on exit.

    Args:
        workers: worker processes of the local cluster (default :data:`DEFAULT_WORKERS`);
            ignored with ``scheduler``.
        scheduler: address of an existing scheduler (e.g. ``tcp://127.0.0.1:8786``).

    Raises:
        ValueError: ``workers`` < 1.
        OSError: the scheduler cannot be reached.
    """
    from distributed import Client, LocalCluster

    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    cluster = None
    if scheduler:
        client = Client(scheduler)
        n_workers = len(client.scheduler_info().get("workers", {}))
        where = f"scheduler {scheduler} ({n_workers} workers)"
    else:
        n_workers = workers or DEFAULT_WORKERS
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        where = f"LocalCluster of {n_workers} worker process(es), 1 thread each"
    try:
        yield ClusterInfo(client, where, n_workers)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def one_line(e: BaseException) -> str:
    """``Type: message`` of ``e`` on one line."""
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def run_tasks(client: Any, fn: Callable[..., dict], items: Sequence[tuple[str, tuple]],
              desc: str, progress: bool = True,
              on_result: Callable[[str, dict], None] | None = None) -> dict[str, dict]:
    """Submit ``fn(*args)`` for every ``(key, args)`` of ``items`` and collect the results.

    Args:
        client: a ``distributed.Client``.
        fn: the task (module-level, importable by the workers); it returns a dict with an
            ``ok`` entry (False: the task failed and ``error`` says why).
        items: (key, args) in submission order (longest first finishes together); keys unique.
        desc: title of the progress bar (and in the Dask task keys: ``scalf-<desc>-<key>``).
        progress: show the progress bar.
        on_result: called with (key, result) as each task finishes (e.g. to write its files).

    Returns:
        key -> ``fn``'s dict, or for a future that raised ``{"ok": False, "error", "traceback",
        "wall_time_s": None}``.
    """
    from distributed import as_completed
    from tqdm import tqdm

    futures = {client.submit(fn, *args, key=f"scalf-{desc}-{key}", pure=False): key
               for key, args in items}
    results: dict[str, dict] = {}
    bar = tqdm(total=len(futures), desc=desc, unit="run", disable=not progress)
    try:
        for fut in as_completed(futures):
            key = futures[fut]
            try:
                results[key] = fut.result()
            except Exception as e:  # noqa: BLE001 - a lost worker, an unpicklable result...
                results[key] = {"ok": False, "error": one_line(e), "wall_time_s": None,
                                "traceback": traceback.format_exc()}
            if on_result is not None:
                on_result(key, results[key])
            bar.update(1)
            if not results[key].get("ok"):
                bar.write(f"{key}: failed: {results[key].get('error')}")
    finally:
        bar.close()
    return results


def controller_key(cfg: ScenarioConfig) -> tuple:
    """What the controller's generated functions depend on (the robot: the scene's robot MJCF;
    the estimator sources and the robot variant): configs with one key share one build."""
    cc = cfg.controller
    return (cc.mpc, cc.height, cc.backend, cc.estimator, cfg.robot, cfg.plant.scene)


def warm_up(configs: Iterable[ScenarioConfig]) -> list[str]:
    """Build the controller of every distinct :func:`controller_key` once, in this process.

    The generated C lands in ``build/<name>-<hash>/``; workers on this machine then load it
    instead of compiling concurrently. Returns the backends built (one per distinct key).
    """
    from scalf_casadi.control.controller import ControllerProblem
    from scalf_casadi.sim.backends import build_controller

    seen, built = set(), []
    for cfg in configs:
        key = controller_key(cfg)
        if key in seen:
            continue
        seen.add(key)
        built.append(build_controller(ControllerProblem.from_scenario(cfg)).backend)
    return built
