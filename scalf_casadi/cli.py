"""Command line: ``scalf list | run | bench | codegen | plot | reproduce | sweep | robustness | fmu |
cosim``.

``scalf list``
    The shipped scenarios (``scenarios/*.toml``) with their descriptions.
``scalf run SCENARIO [--set KEY=VALUE]... [--out DIR] [--video] [--quiet]``
    Load the scenario (a shipped name or a TOML path), apply the overrides, simulate the closed
    loop and write ``DIR/config.toml`` (the resolved config), ``DIR/log.npz``, ``DIR/metrics.json``
    and the PNG plots; ``DIR`` defaults to ``results/<scenario name>/`` under the working folder.
    The rows are written as the run goes (``DIR/log.npz.parts/``, every 2 s simulated) and every
    exit path (an exception, a fall, Ctrl-C, SIGTERM, SIGHUP) still writes ``log.npz`` and
    ``metrics.json`` with ``"completed": false`` and the ``reason``. ``--video`` also writes
    ``DIR/video.mp4`` (MuJoCo offscreen, 30 fps, 640 x 480) and ``DIR/snapshots.png``.
``scalf bench [--duration S] [--set KEY=VALUE]...``
    Run ``trot-in-place`` quietly (10 s by default) and print the timings of the run against the
    budgets below. Writes no files.
``scalf bench --solvers [--duration S] [--set KEY=VALUE]...``
    Record the MPC inputs of a trot-forward run and of a pendulum impact (S seconds of QPs each
    with ``--duration``) and time, on the same QPs, the generated C MPC step (our QP solver: the
    fast path, then the dual active set) against the reference solvers: the generated C with
    CasADi's DAQP conic, DAQP and qpOASES through CasADi, proxsuite and OSQP
    (``codegen/bench.py``): median, p99, speed-ups over qpOASES in the same run, max errors
    against qpOASES and DAQP, the share of QPs that left the fast path for the constrained
    solver, per QP set. Writes no files.
``scalf bench --fmu ...``, ``scalf fmu controller|plant ...``, ``scalf cosim ...``
    The FMUs and the FMPy co-simulation (``cli_fmu.py``): the controller-FMU doStep time and the
    co-simulation real-time factor; FMI 2.0 / 3.0 FMUs into ``build/fmu-<hash>/``.
``scalf codegen [--out DIR] [--scenario NAME] [--set KEY=VALUE]... [--opt LEVEL] [--no-build]``
    Export the controller of NAME (``trot-forward``) as a self-contained C folder with a tick API
    (``codegen/export.py``; default ``build/codegen-<hash>/``, reused while the hash holds) and
    ticks recorded from the Python controller in a closed-loop pendulum impact, then build it
    with ``make`` and run ``make check`` (``scalf_step`` over the recorded ticks). The folder,
    its builds (cross, CMake, sanitizers), the runtime ``scalf_rt`` and the rehearsal
    ``scalf run NAME --controller c-process``: ``docs/deployment.md``.
``scalf plot LOG.npz|RUN_DIR [--out DIR]``
    Re-plot a saved log (into the log's folder by default), also the log of an unfinished run
    (its ``log.npz.parts/``).
``scalf reproduce [--out DIR] [--workers N | --scheduler ADDRESS] [--quick] [--columns C...]``
``[--seeds N] [--quiet]``
    Run every experiment of the paper's Sec. V and the held-out set (``report/experiments.py``)
    in parallel on Dask (a local cluster of N worker processes, 2 by default, or the existing
    scheduler at ADDRESS) in the columns C (``ideal realistic prototype`` by default), the
    noisy runs over N seeds (5), and write ``DIR/report.md``, ``DIR/summary.json`` and the
    figures, side by side with the paper's numbers; ``DIR`` defaults to ``results/reproduce``.
    ``--quick``: a few short cases, one seed (CI). The estimated cost is printed first. A run
    that fails is reported in the report; the command still exits 0 once the report is
    written. ``--duration-scale F`` multiplies every duration (and convergence horizon) by F (a
    fast check of the whole path; the report says so).
``scalf sweep GRID.toml [--out DIR] [--workers N | --scheduler ADDRESS] [--quiet]``
    Run a grid of config values of the user's own (``report/sweep.py``: ``scenario``,
    ``[grid]`` of dotted keys with lists of values, optional ``[set]``, ``samples`` and
    ``seed``) on Dask and write ``DIR/results.csv`` (one row per point: its keys, status,
    error, every scalar metric), ``DIR/runs/<hash>/`` per run and ``DIR/plots/*.png``; ``DIR``
    defaults to ``results/sweep-<GRID name>``. Runs already done in DIR are skipped; a run
    that fails is an error row and the command still exits 0; a bad GRID.toml exits 2.

Exit codes: 0 success; 1 the simulation failed (partial results are still written); 2 bad input
(a configuration error, a malformed ``--set``, a missing file, an unwritable output folder),
reported as one line ``scalf: error: <message>`` on stderr; 130 interrupted (SIGINT), 143
terminated (SIGTERM), 129 hung up (SIGHUP).
"""

from __future__ import annotations

import argparse
import sys
import zipfile
from pathlib import Path
from typing import Any, NoReturn

from scalf_casadi.cli_common import LOG, RunFailure, UsageError, setup_logging
from scalf_casadi.cli_common import one_line as _one_line  # the shared helpers, old names
from scalf_casadi.cli_common import prepare_out_dir as _prepare_out_dir
from scalf_casadi.cli_common import summary as _summary
from scalf_casadi.cli_common import write_results as _write_results
from scalf_casadi.config import ConfigError, load_scenario, scenario_names, to_toml
from scalf_casadi.report.experiments import COLUMNS, SEEDS

MPC_BUDGET_US = 500.0
"""Wall-time budget of one MPC solve, us."""
RTF_REQUIREMENT = 10.0
"""Closed-loop real-time factor the design requires."""
RTF_GOAL = 20.0
"""Closed-loop real-time factor the design aims for."""
BENCH_SCENARIO = "trot-in-place"
BENCH_DURATION_S = 10.0


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (raised, reported by :func:`main`)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{message} (see '{self.prog} --help')")


# --------------------------------------------------------------------------------------------
# Helpers


def _import_simulate() -> Any:
    try:
        from scalf_casadi.sim.loop import simulate
    except ImportError as e:
        raise RunFailure(f"the closed loop scalf_casadi.sim.loop cannot be imported "
                         f"({_one_line(e)})") from None
    return simulate


def _output_names() -> tuple[str, ...]:
    from scalf_casadi.report.plots import PLOT_FILES, REALISM_PLOT_FILES
    return ("config.toml", "log.npz", "metrics.json", *PLOT_FILES, *REALISM_PLOT_FILES,
            "video.mp4", "snapshots.png")


# --------------------------------------------------------------------------------------------
# Commands


def _cmd_list(args: argparse.Namespace) -> int:
    names = scenario_names()
    width = max((len(n) for n in names), default=0)
    for name in names:
        print(f"{name:<{width}}  {load_scenario(name).description}")
    return 0


def _empty_log(cfg: Any, reason: str) -> Any:
    """A log of no ticks for a run that ended (or is yet to start) before its first tick."""
    from scalf_casadi.sim.log import RunLog

    log = RunLog(capacity=0)
    log.meta.update(nominal_height=cfg.controller.height, fell=False, fall_time_s=float("nan"),
                    completed=False, reason=reason, scenario=cfg.name, sim_time_s=0.0)
    return log


NOT_EXITED = "running, or ended without a clean exit (killed hard or crashed)"
"""``reason`` of the metrics.json a run writes before it starts (replaced on every clean exit)."""


def _video_recorder() -> Any:
    """The frame recorder of ``--video``, after checking offscreen rendering and ffmpeg work."""
    from scalf_casadi.sim.video import FrameRecorder, RenderError, check_video

    try:
        check_video()
    except RenderError as e:
        raise RunFailure(f"--video: {_one_line(e)}") from None
    return FrameRecorder()


def _write_video(recorder: Any, log: Any, cfg: Any, out: Path, quiet: bool) -> str:
    """Write video.mp4 and snapshots.png; returns a line for the summary.

    Raises:
        RenderError: rendering or encoding failed.
    """
    from scalf_casadi.sim.video import SNAPSHOT_FILE, VIDEO_FILE, write_snapshots, write_video

    n = write_video(recorder, out / VIDEO_FILE, progress=not quiet)
    write_snapshots(recorder, log, out / SNAPSHOT_FILE, start_s=cfg.controller.gait.stand_time,
                    title=cfg.name)
    return f"  video {out / VIDEO_FILE} ({n} frames at {recorder.fps:g} fps), {out / SNAPSHOT_FILE}"


def _cmd_run(args: argparse.Namespace) -> int:
    cfg = load_scenario(args.scenario, args.set or [])
    out = Path(args.out) if args.out else Path("results") / cfg.name
    _prepare_out_dir(out)
    simulate = _import_simulate()
    recorder = _video_recorder() if args.video else None
    from scalf_casadi.sim.exits import TerminationSignals, signals_deferred
    from scalf_casadi.sim.log import LogStream
    from scalf_casadi.sim.metrics import compute_metrics, nan_to_none, write_metrics

    for name in _output_names():  # never leave a previous run's files next to this config
        (out / name).unlink(missing_ok=True)
    (out / "config.toml").write_text(to_toml(cfg))
    with TerminationSignals() as signals:
        write_metrics(compute_metrics(_empty_log(cfg, NOT_EXITED), cfg), out / "metrics.json")
        stream = LogStream(out / "log.npz")
        try:
            process = _process_options(args)
            # Real-time: no log parts written during the run (a write stalls the plant side
            # past scalf_rt's watchdog); the log is written at the end, or when it fails.
            realtime = process is not None and process.realtime
            log = simulate(cfg, progress=not args.quiet,
                           checkpoint=None if realtime else stream.write, observer=recorder,
                           process=process)
        except (Exception, KeyboardInterrupt) as exc:
            _keep_partial(exc, cfg, out, stream, recorder, signals, args.quiet)
        try:
            with signals_deferred():
                metrics, _ = _write_results(log, cfg, out)
                stream.close()
            print(_summary(nan_to_none(metrics), cfg, out))
            if recorder is not None:
                from scalf_casadi.sim.video import RenderError
                try:
                    print(_write_video(recorder, log, cfg, out, args.quiet))
                except RenderError as e:
                    raise RunFailure(f"--video: {_one_line(e)} (the run's other results are in "
                                     f"{out}/)") from None
        except KeyboardInterrupt:
            raise RunFailure(f"{signals.reason or 'interrupted'} after the run had finished; its "
                             f"results are in {out}/" + (" (no video)" if recorder else ""),
                             code=signals.exit_code) from None
    return 0


def _process_options(args: argparse.Namespace) -> Any:
    """``--controller c-process`` [``--realtime``, ``--mpc-thread``]: how ``scalf_rt`` runs
    (None: the controller in this process)."""
    if args.controller != "c-process":
        if args.realtime or args.mpc_thread or args.stale:
            raise UsageError("--realtime, --mpc-thread and --stale need --controller c-process")
        return None
    if args.stale and not args.realtime:
        raise UsageError("--stale needs --realtime")
    from scalf_casadi.sim.c_process import ProcessOptions

    return ProcessOptions(realtime=args.realtime, mpc_thread=args.mpc_thread,
                          hold_stale=args.stale != "step")


def _keep_partial(exc: BaseException, cfg: Any, out: Path, stream: Any, recorder: Any,
                  signals: Any, quiet: bool) -> NoReturn:
    """Write what a failed or stopped run recorded, then raise the :class:`RunFailure`."""
    from scalf_casadi.sim.exits import signals_deferred

    stopped = isinstance(exc, KeyboardInterrupt) or signals.received is not None
    partial = getattr(exc, "log", None)
    if stopped:
        reason = signals.reason or "interrupted"
    elif partial is not None:
        reason = str(partial.meta.get("reason") or f"{type(exc).__name__}: {_one_line(exc)}")
    else:
        reason = f"{type(exc).__name__}: {_one_line(exc)} (before the first tick)"
    if partial is None:
        partial = _empty_log(cfg, reason)
    partial.meta.update(completed=False, reason=reason)
    with signals_deferred():
        _, failures = _write_results(partial, cfg, out, strict=False)
        if (out / "log.npz").is_file():
            stream.close()
        elif stream.parts:
            failures.append(f"the rows written so far are in {stream.dir}/")
    if recorder is not None and not stopped and len(recorder):
        from scalf_casadi.sim.video import RenderError
        try:
            _write_video(recorder, partial, cfg, out, quiet)
        except RenderError as e:
            failures.append(f"video: {_one_line(e)}")
    note = f"partial results in {out}/" + (f" ({'; '.join(failures)})" if failures else "")
    if stopped:
        raise RunFailure(f"{reason}; {note}", code=signals.exit_code) from None
    code = 2 if isinstance(exc, ConfigError) else 1
    raise RunFailure(f"simulation failed: {type(exc).__name__}: {_one_line(exc)}; {note}",
                     code=code) from None


def _bench_rows(m: dict, cfg: Any, n_ticks: int = 0, cpu_s: float | None = None
                ) -> list[tuple[str, ...]]:
    """Rows (quantity, value, reference, ratio, verdict) of the bench table."""
    tick_period_us = 1e6 / cfg.controller.rate_hz
    step_us = 1e6 * cfg.plant.timestep
    rtf = m["real_time_factor"]

    def us(x: float) -> str:
        return f"{x:.1f} us"

    def ratio(x: float, ref: float, what: str) -> str:
        return f"{x / ref:.2f} x {what}"

    def verdict(ok: bool) -> str:
        return "ok" if ok else "MISSED"

    mpc, tick, plant = m["mpc_solve_us"], m["controller_tick_us"], m["plant_step_us"]
    # The whole loop's time per tick: wall time, and this process's CPU time (what the loop
    # costs when other processes share the cores).
    wall_tick = 1e6 * m["wall_time_s"] / max(n_ticks, 1)
    cpu_tick = 1e6 * cpu_s / max(n_ticks, 1) if cpu_s is not None else float("nan")
    rows = [
        ("MPC solve, median", us(mpc["median"]), f"budget {MPC_BUDGET_US:.0f} us",
         ratio(mpc["median"], MPC_BUDGET_US, "budget"), verdict(mpc["median"] <= MPC_BUDGET_US)),
        ("MPC solve, p99", us(mpc["p99"]), f"budget {MPC_BUDGET_US:.0f} us",
         ratio(mpc["p99"], MPC_BUDGET_US, "budget"), verdict(mpc["p99"] <= MPC_BUDGET_US)),
        ("controller tick, median", us(tick["median"]), f"tick period {tick_period_us:.0f} us",
         ratio(tick["median"], tick_period_us, "period"), ""),
        ("controller tick, p99", us(tick["p99"]), f"tick period {tick_period_us:.0f} us",
         ratio(tick["p99"], tick_period_us, "period"), ""),
        ("MuJoCo step, median", us(plant["median"]), f"physics step {step_us:.0f} us",
         f"{step_us / plant['median']:.1f} x real time", ""),
        ("closed-loop tick (wall)", us(wall_tick), "MuJoCo step, median",
         f"{wall_tick / plant['median']:.2f} x step", ""),
        ("closed-loop tick (CPU)", us(cpu_tick), "MuJoCo step, median",
         f"{cpu_tick / plant['median']:.2f} x step", ""),
        ("closed-loop real-time factor", f"{rtf:.1f} x", f"requirement {RTF_REQUIREMENT:.0f} x",
         ratio(rtf, RTF_REQUIREMENT, "requirement"), verdict(rtf >= RTF_REQUIREMENT)),
        ("", "", f"goal {RTF_GOAL:.0f} x", ratio(rtf, RTF_GOAL, "goal"),
         verdict(rtf >= RTF_GOAL)),
    ]
    return rows


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(tuple("-" * w for w in widths)), *map(line, rows)])


def _cmd_bench(args: argparse.Namespace) -> int:
    args.duration_given = args.duration is not None
    if args.solvers:
        return _cmd_bench_solvers(args)
    if args.tick:
        return _cmd_bench_tick(args)
    if args.duration is None:
        args.duration = BENCH_DURATION_S
    cfg = load_scenario(BENCH_SCENARIO, [f"duration={args.duration!r}", *(args.set or [])])
    simulate = _import_simulate()
    try:
        log = simulate(cfg, progress=not args.quiet)
    except KeyboardInterrupt:
        raise RunFailure("interrupted", code=130) from None
    except Exception as exc:  # noqa: BLE001 - reported on one line
        partial = getattr(exc, "log", None)
        if partial is not None and partial.meta.get("reason") == "interrupted":
            raise RunFailure("interrupted", code=130) from None
        raise RunFailure(f"simulation failed: {type(exc).__name__}: {_one_line(exc)}",
                         code=2 if isinstance(exc, ConfigError) else 1) from None

    from scalf_casadi.sim.metrics import compute_metrics
    m = compute_metrics(log, cfg)
    n_solves = len(log["mpc_solve_us"])
    print(f"scalf bench: {cfg.name}, {m['sim_time_s']:.1f} s simulated, {log.n} controller ticks "
          f"at {cfg.controller.rate_hz:g} Hz, {n_solves} MPC solves")
    if m["fell"] or not m["completed"]:
        LOG.warning(f"the run did not complete ({log.meta.get('reason', 'no reason given')}); "
                    "the timings cover a partial run")
    print(_table(("quantity", "value", "reference", "ratio", ""),
                 _bench_rows(m, cfg, log.n, log.meta.get("cpu_time_s"))))
    if getattr(args, "fmu", False):  # the same run co-simulated as FMUs (cli_fmu.py)
        from scalf_casadi.cli_fmu import bench_fmu
        bench_fmu(cfg, quiet=args.quiet)
    return 0


def _cmd_bench_solvers(args: argparse.Namespace) -> int:
    """``scalf bench --solvers``: the QP solvers on the MPC inputs of recorded runs, per QP set
    (trot, pendulum impact; ``codegen.bench.BENCH_SOURCES``)."""
    from dataclasses import replace

    from scalf_casadi.codegen.bench import (
        BENCH_SOURCES,
        REFERENCE,
        TABLE_HEADER,
        bench_solvers,
        fast_path_stats,
        record_qp_set,
        table_rows,
        verdict_lines,
    )
    from scalf_casadi.codegen.build import CompilerNotFound
    from scalf_casadi.control.controller import Controller, ControllerProblem

    for name, src in BENCH_SOURCES.items():
        if args.duration_given:  # --duration S: S seconds of QPs from each set's start
            src = replace(src, overrides=(*src.overrides,
                                          f"duration={src.t_start + args.duration!r}"))
        src = replace(src, overrides=(*src.overrides, *(args.set or [])))
        try:
            qps = record_qp_set(name, src)
            cfg = load_scenario(src.scenario, list(src.overrides))
            ctl = Controller(ControllerProblem.from_scenario(cfg), backend="casadi")
            results = bench_solvers(ctl, qps.inputs, qps.params)
            stats = fast_path_stats(ctl.mpc.problem, qps)
        except KeyboardInterrupt:
            raise RunFailure("interrupted", code=130) from None
        except CompilerNotFound as e:
            raise RunFailure(f"the generated C rows need a C compiler ({_one_line(e)})"
                             ) from None
        except ImportError as e:
            raise RunFailure(f"{_one_line(e)}; install the solvers with pip install -e "
                             "'.[bench]'") from None
        except RuntimeError as e:
            raise RunFailure(_one_line(e)) from None
        pb = ctl.mpc.problem
        print(f"scalf bench --solvers [{name}]: {len(qps)} QPs recorded from {src.scenario} "
              f"(t = {qps.times[0]:.2f}..{qps.times[-1]:.2f} s), horizon {pb.horizon}: "
              f"{pb.n_u} variables, {pb.n_con} rows; one timed call per QP; err = max |U - U_ref| "
              f"over the whole force sequence, N, reference {REFERENCE}; x qpOASES = speed-up "
              "over qpOASES in this run")
        print(_table(TABLE_HEADER, table_rows(results)))
        print(f"fast path: {int(stats.path.sum())} of {len(qps)} QPs took the constrained path "
              f"({100 * stats.fallback_share:.1f} %), at most {int(stats.n_active.max())} active "
              f"constraints; KKT-certified (outside the timing): {int((stats.kkt == 0).sum())} "
              f"of {len(qps)}")
        for line in verdict_lines(results, name):
            print(line)
        print()
    return 0


CODEGEN_SCENARIO = "trot-forward"


def _export(scenario: str, sets: list[str], out: Path | None, opt: str):
    """``scalf codegen``'s folder of ``scenario``'s controller (an ExportResult)."""
    from scalf_casadi.codegen.export import ExportError, export_codegen
    from scalf_casadi.control.controller import Controller, ControllerProblem
    from scalf_casadi.sim.tick_record import check_scenario, record_ticks

    cfg = load_scenario(scenario, sets)
    check_cfg = check_scenario(cfg)
    ctl = Controller(ControllerProblem.from_scenario(cfg), backend="casadi")

    def recording():
        rec = record_ticks(check_cfg, backend="casadi")
        if rec.fell:
            raise RunFailure(f"the check's run ({rec.provenance}) fell")
        return rec

    try:
        return cfg, export_codegen(ctl, recording, to_toml(check_cfg), out, opt_level=opt)
    except ExportError as e:
        raise UsageError(str(e)) from None


def _cmd_bench_tick(args: argparse.Namespace) -> int:
    """``scalf bench --tick``: the exported C tick's median, p99 and max beside a bare MuJoCo
    step measured in the same run (``sim/tick_bench.py``)."""
    from scalf_casadi.sim.tick_bench import MUJOCO_STEPS, bench_tick

    cfg, res = _export(CODEGEN_SCENARIO, args.set or [], None, "-O2")
    try:
        b = bench_tick(res.folder, cfg, ticks=args.ticks)
    except RuntimeError as e:
        raise RunFailure(_one_line(e)) from None
    print(f"scalf bench --tick: {b.ticks} ticks of scalf_step at -O2 ({res.folder}/; the check's "
          f"closed-loop run replayed, {b.constrained} constrained solves), the step's own "
          f"CLOCK_MONOTONIC timing; yardstick: {MUJOCO_STEPS} bare mj_step calls of the scene "
          "in the same run (timed from Python); ratio = C tick / MuJoCo step")
    print(_table(("quantity", "C tick, us", "MuJoCo step, us", "ratio"), b.rows()))
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    from scalf_casadi.codegen.build import CompilerNotFound
    from scalf_casadi.codegen.export import build_export

    out = _prepare_out_dir(Path(args.out)) if args.out else None
    _, res = _export(args.scenario, args.set or [], out, f"-{args.opt}")
    print(f"{'up to date' if res.reused else 'wrote'}: {res.folder}/ (hash {res.digest})")
    if args.no_build:
        return 0
    try:
        rep = build_export(res.folder)
    except CompilerNotFound as e:
        LOG.warning(f"{_one_line(e)}; the folder is written but not built")
        return 0
    except RuntimeError as e:
        raise RunFailure(f"building or checking {res.folder} failed: {_one_line(e)}") from None
    print(f"make: {rep.seconds:.1f} s; make check: {rep.check_line}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from scalf_casadi.report.plots import plot_run
    from scalf_casadi.sim.log import RunLog, find_log, parts_dir

    given = Path(args.log)
    path = find_log(given)
    if path is None:
        raise UsageError(f"log '{given}' does not exist (give a log.npz written by 'scalf run', "
                         f"its {parts_dir(Path('log.npz')).name}/ folder, or the run's folder)")
    try:
        log = RunLog.load(path)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise UsageError(f"'{given}' is not a scalf run log ({_one_line(e)}; expected a "
                         "log.npz written by 'scalf run')") from None
    out = Path(args.out) if args.out else path.parent
    _prepare_out_dir(out)
    written = plot_run(log, out, name=_log_name(path))
    if "parts" in log.meta:
        LOG.info(f"read {log.meta['parts']} parts of an unfinished run ({log.n} ticks, "
                 f"{log.meta.get('reason', '')})")
    print(f"wrote {', '.join(p.name for p in written)} to {out}/")
    return 0


def _seed_list(text: str) -> list[int]:
    """``--seeds N``: the seeds 0 .. N-1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"needs at least 1 seed, got {n}")
    return list(range(n))


def _cmd_reproduce(args: argparse.Namespace) -> int:
    _check_cluster_args(args)
    if not args.duration_scale > 0:
        raise UsageError(f"--duration-scale must be > 0, got {args.duration_scale}")
    out = _prepare_out_dir(Path(args.out))
    try:
        from scalf_casadi.report.reproduce import reproduce
    except ImportError as e:
        raise RunFailure(f"the reproduction needs dask[distributed] ({_one_line(e)})") from None
    try:
        reproduce(out, workers=args.workers, scheduler=args.scheduler,
                  progress=not args.quiet, log=None if args.quiet else LOG.info,
                  quick=args.quick, columns=tuple(args.columns), seeds=tuple(args.seeds),
                  duration_scale=args.duration_scale)
    except KeyboardInterrupt:
        raise RunFailure("interrupted", code=130) from None
    except OSError as e:  # e.g. an unreachable scheduler
        raise RunFailure(f"reproduction failed: {_one_line(e)}") from None
    if args.quiet:
        print(f"wrote {out / 'report.md'}")
    return 0


def _check_cluster_args(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers and --scheduler exclude each other (the workers of an "
                         "existing scheduler are its own)")
    if args.scheduler is not None and not args.scheduler.strip():
        raise UsageError("--scheduler needs an address such as tcp://127.0.0.1:8786")


def _cmd_sweep(args: argparse.Namespace) -> int:
    _check_cluster_args(args)
    from scalf_casadi.report.sweep import load_sweep, sweep

    spec = load_sweep(args.grid)  # a bad sweep file: ConfigError, exit 2, before any run
    out = _prepare_out_dir(Path(args.out) if args.out else
                           Path("results") / f"sweep-{Path(args.grid).stem}")
    try:
        res = sweep(spec, out, workers=args.workers, scheduler=args.scheduler,
                    progress=not args.quiet, log=None if args.quiet else LOG.info)
    except KeyboardInterrupt:
        raise RunFailure("interrupted (the runs done so far are kept in their folders)",
                         code=130) from None
    except OSError as e:  # e.g. an unreachable scheduler
        raise RunFailure(f"sweep failed: {_one_line(e)}") from None
    print(f"{res.csv_path}: {len(res.rows)} rows ({res.n_ok} ok, {res.n_fell} fell, "
          f"{res.n_error} error), {len(res.plots)} plots in {out / 'plots'}/, "
          f"{res.wall_time_s:.1f} s")
    return 0


def _cmd_robustness(args: argparse.Namespace) -> int:
    if args.pushes < 1 or args.workers < 1 or args.soak < 0:
        raise UsageError("--pushes and --workers must be at least 1 and --soak not negative")
    from scalf_casadi.report.robustness import PUSH_SEED_SETS

    names = args.sets.split(",") if args.sets else list(PUSH_SEED_SETS)
    unknown = [n for n in names if n not in PUSH_SEED_SETS]
    if unknown:
        raise UsageError(f"--sets: unknown set(s) {', '.join(unknown)} (known: "
                         f"{', '.join(PUSH_SEED_SETS)})")
    sets = {n: PUSH_SEED_SETS[n] for n in names}
    if args.seed is not None:
        sets = {f"seed {args.seed}": (args.seed,)}
    overrides = tuple(args.set or ())
    load_scenario("trot-in-place", list(overrides))  # a bad --set is reported before any run
    out = _prepare_out_dir(Path(args.out))
    from scalf_casadi.report.robustness import run_campaign

    r = run_campaign(out, soak_s=args.soak, n_pushes=args.pushes, sets=sets,
                     workers=args.workers, overrides=overrides, progress=not args.quiet)
    soak = r["soak"]
    if soak is not None:
        print(f"soak: fell {soak['fell']}, faults {soak['faults']}, max CoM error after "
              f"60 s {soak['com_error_max_cm_after_60s']} cm")
    for name, st in r["sets"].items():
        v = st["survival"]
        print(f"pushes {name} (seeds {st['seeds']}): {v['all'][0]} of {v['all'][1]} survived; "
              f"lateral {v['lateral'][0]} of {v['lateral'][1]} (left {v['left'][0]}/"
              f"{v['left'][1]}, right {v['right'][0]}/{v['right'][1]})")
    print(f"wrote {out / 'robustness.md'}")
    return 0


def _log_name(path: Path) -> str:
    """Scenario name of a saved log: from the config.toml beside it, else the folder name."""
    import tomllib

    try:
        return str(tomllib.loads((path.parent / "config.toml").read_text())["name"])
    except (OSError, KeyError, ValueError):
        return path.resolve().parent.name


# --------------------------------------------------------------------------------------------
# Entry point


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="scalf", description="Convex-MPC trot of the Scalf-III quadruped in MuJoCo.",
                epilog="Exit codes: 0 ok, 1 simulation failed, 2 bad input, 130 interrupted.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("list", help="list the shipped scenarios")
    s.set_defaults(func=_cmd_list)

    set_help = ("override a config key, VALUE in TOML syntax (e.g. duration=5, "
                "command.velocity=[0.5,0,0]); repeatable")
    s = sub.add_parser("run", help="simulate a scenario and write config, log, metrics, plots")
    s.add_argument("scenario", metavar="SCENARIO", help="shipped scenario name or TOML file")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help=set_help)
    s.add_argument("--out", metavar="DIR", help="output folder (default results/<name>/)")
    s.add_argument("--video", action="store_true", help="also write video.mp4 (MuJoCo "
                   "offscreen, 30 fps, 640x480) and snapshots.png (six frames, leg phases)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--controller", choices=("in-process", "c-process"), default="in-process",
                   help="c-process: the controller as the exported C folder's scalf_rt in its "
                   "own process, over UDP on loopback (lock-step: one tick per sensor packet)")
    s.add_argument("--realtime", action="store_true", help="with --controller c-process: the "
                   "plant against the wall clock at the controller's rate, scalf_rt on its "
                   "own timer")
    s.add_argument("--mpc-thread", action="store_true", help="with --controller c-process: "
                   "scalf_rt solves the MPC in a thread of its own (the tick uses the newest "
                   "plan)")
    s.add_argument("--stale", choices=("hold", "step"), help="with --realtime: what a timer "
                   "tick of scalf_rt without new sensors does: hold (default) resends the last "
                   "torques, the controller's clock follows the plant's frames; step runs the "
                   "controller on the last sensors, its clock the wall clock (a plant that falls "
                   "behind the wall clock then falls)")
    s.set_defaults(func=_cmd_run)

    s = sub.add_parser("bench", help=f"time a {BENCH_SCENARIO} run against the budgets")
    s.add_argument("--duration", type=float, default=None, metavar="S",
                   help=f"simulated time, s (default {BENCH_DURATION_S:g}; with --solvers: "
                   "seconds of QPs recorded per QP set)")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help=set_help)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--solvers", action="store_true",
                   help="time the generated C MPC step (our QP solver) against DAQP, qpOASES, "
                   "proxsuite and OSQP on the QPs recorded from a trot and a pendulum run")
    s.add_argument("--tick", action="store_true", help="time the exported C tick (scalf_step, "
                   "built at -O2) beside a bare MuJoCo step measured in the same run")
    s.add_argument("--ticks", type=int, default=100_000, metavar="N",
                   help="with --tick: ticks timed (default 100000)")
    s.add_argument("--fmu", action="store_true", help="also co-simulate the run as FMUs: "
                   "controller-FMU doStep time, co-simulation real-time factor")
    s.set_defaults(func=_cmd_bench)

    s = sub.add_parser("codegen", help="export the MPC step and the controller as a "
                       "self-contained C folder, build and check it")
    s.add_argument("--out", metavar="DIR", help="output folder (default codegen-<hash>/ in the "
                   "build folder: $SCALF_BUILD_DIR, build/ of a source checkout or the user "
                   "cache)")
    s.add_argument("--scenario", default=CODEGEN_SCENARIO, metavar="NAME",
                   help=f"scenario whose controller is exported (default {CODEGEN_SCENARIO}); "
                   "the check's ticks are recorded with it in a pendulum-impact run")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help=set_help)
    s.add_argument("--opt", default="O2", choices=["O0", "O1", "O2", "O3", "Os"],
                   help="the Makefile's optimisation level (default O2)")
    s.add_argument("--no-build", action="store_true", help="write the folder, do not run make")
    s.set_defaults(func=_cmd_codegen)

    s = sub.add_parser("plot", help="re-plot a saved log")
    s.add_argument("log", metavar="LOG.npz", help="log written by 'scalf run' (or its .parts "
                   "folder, or the run's folder)")
    s.add_argument("--out", metavar="DIR", help="output folder (default: the log's folder)")
    s.set_defaults(func=_cmd_plot)

    s = sub.add_parser("reproduce", help="run the paper's Sec. V experiments on Dask and write "
                       "the report")
    s.add_argument("--out", metavar="DIR", default="results/reproduce",
                   help="output folder (default results/reproduce)")
    s.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local Dask cluster (default 2)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    s.add_argument("--quick", action="store_true",
                   help="a few short cases, one seed (CI; not a reproduction)")
    s.add_argument("--columns", nargs="+", choices=COLUMNS, default=list(COLUMNS),
                   metavar="COLUMN", help="columns to run: ideal realistic prototype (default "
                   "all)")
    s.add_argument("--seeds", type=_seed_list, default=list(SEEDS), metavar="N",
                   help="number of seeds of the noisy runs (default 5)")
    s.add_argument("--duration-scale", type=float, default=1.0, metavar="F",
                   help="multiply every duration and convergence horizon by F (default 1; a "
                   "fast check of the whole path, not a reproduction)")
    s.add_argument("--quiet", action="store_true", help="no progress bar or status lines")
    s.set_defaults(func=_cmd_reproduce)

    s = sub.add_parser("sweep", help="run a grid of config values (GRID.toml) on Dask: "
                       "results.csv, per-run folders, a plot per metric")
    s.add_argument("grid", metavar="GRID.toml", help="the sweep: scenario, [grid] of dotted "
                   "keys with lists of values, optional [set], samples, seed (docs/user-guide.md)")
    s.add_argument("--out", metavar="DIR", help="output folder (default results/sweep-<GRID "
                   "name>); runs already done there are skipped")
    s.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local Dask cluster (default 2)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    s.add_argument("--quiet", action="store_true", help="no progress bar or status lines")
    s.set_defaults(func=_cmd_sweep)

    s = sub.add_parser("robustness", help="the robustness campaign: a 10-minute soak and "
                       "seeded pendulum pushes")
    s.add_argument("--out", metavar="DIR", default="results/robustness",
                   help="output folder (default results/robustness)")
    s.add_argument("--soak", type=float, default=600.0, metavar="S",
                   help="simulated soak time, s (default 600; 0: no soak)")
    s.add_argument("--pushes", type=int, default=80, metavar="N",
                   help="push runs per seed (default 80)")
    s.add_argument("--sets", metavar="NAMES", help="comma-separated push-seed sets "
                   "(default: tuning,held-out; see report/robustness.py PUSH_SEED_SETS)")
    s.add_argument("--seed", type=int, help="one push seed instead of the named sets")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help=set_help)
    s.add_argument("--workers", type=int, default=2, metavar="N",
                   help="worker processes (default 2)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_robustness)

    from scalf_casadi.cli_fmu import add_commands as add_fmu_commands
    add_fmu_commands(sub, set_help)  # scalf fmu controller|plant, scalf cosim
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the ``scalf`` command line; returns the exit code. Status messages and errors go to
    stderr through ``logging`` (``cli_common.setup_logging``)."""
    setup_logging()
    try:
        args = _parser().parse_args(argv)
        return args.func(args)
    except (ConfigError, UsageError) as e:
        LOG.error(_one_line(e))
        return 2
    except RunFailure as e:
        LOG.error(_one_line(e))
        return e.code
    except KeyboardInterrupt as e:  # outside a run's own handling, e.g. while loading
        LOG.error(_one_line(e) if str(e) else "interrupted")
        return 128 + getattr(e, "signum", 2)


if __name__ == "__main__":
    sys.exit(main())
