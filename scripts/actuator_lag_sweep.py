"""Actuator-lag sweep (realistic sensing and actuation): how much torque lag the trot tolerates.

Runs ``trot-in-place``, ``trot-forward`` (0.5 m/s) and ``com-offset`` (Sec. V-A) for each
actuator time constant (``plant.actuators.time_constant``, default 0, 5, ..., 30 ms) with a
transport delay (``plant.actuators.delay``, default 2 ms) and any further ``--set`` keys (e.g.
``--set plant.realism=realistic`` for the whole realistic plant; the sweep's time constant and
delay win), on 2 worker processes. Prints a table, writes ``sweep.csv`` and ``sweep.png`` into
``--out`` (default ``results/actuator-lag-sweep``; the committed copy, with its README, is
``docs/results/actuator-lag-sweep/``), and names the largest lag at which all three still walk.

"Walks": no fall, roll and pitch rms (truth, after 1 s) < 1.5 deg, and for ``trot-forward`` the
mean forward velocity (after 2 s) within 15 % of the command (the walking criteria).

    PYTHONPATH=$PWD python scripts/actuator_lag_sweep.py --out results/lag-sweep
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

SCENARIOS = {"trot-in-place": 10.0, "trot-forward": 10.0, "com-offset": 12.0}
"""Swept scenarios and their default durations, s."""
RMS_LIMIT_DEG = 1.5
VELOCITY_TOLERANCE = 0.15


def run_one(job: tuple[str, float, float, float, tuple[str, ...], bool]) -> dict:
    """One closed-loop run; returns the row of the table."""
    from scalf_casadi.config import load_scenario
    from scalf_casadi.sim.loop import simulate
    from scalf_casadi.sim.metrics import compute_metrics

    name, tau_ms, delay, duration, overrides, lead = job
    lead_set = [f"controller.swing.lead_lag={tau_ms / 1000.0 + delay}"] if lead else []
    cfg = load_scenario(name, [*overrides, f"duration={duration}",
                               f"plant.actuators.time_constant={tau_ms / 1000.0}",
                               f"plant.actuators.delay={delay}", *lead_set])
    log = simulate(cfg)
    m = compute_metrics(log, cfg)
    cmd = np.asarray(cfg.command.velocity[:2])
    v = np.asarray(m["velocity_mps"]["mean"])
    v_err = float(np.hypot(*(v - cmd)))
    speed = float(np.hypot(*cmd))
    rel = v_err / speed if speed > 0 else math.nan
    com_err = m["com"]["error_cm"] if cfg.plant.com_offset != (0.0, 0.0, 0.0) else [math.nan] * 2
    conv = m["com"]["convergence_time_s"] if cfg.plant.com_offset != (0.0, 0.0, 0.0) else math.nan
    roll, pitch = m["roll_deg"]["rms"], m["pitch_deg"]["rms"]
    walks = (not m["fell"] and roll < RMS_LIMIT_DEG and pitch < RMS_LIMIT_DEG
             and (speed == 0 or rel <= VELOCITY_TOLERANCE))
    return {"scenario": name, "tau_ms": tau_ms, "delay_ms": delay * 1000.0,
            "fell": bool(m["fell"]), "fall_time_s": m["fall_time_s"],
            "roll_rms_deg": roll, "pitch_rms_deg": pitch,
            "vx_mean": float(v[0]), "vy_mean": float(v[1]), "v_err_mps": v_err,
            "v_err_rel": rel, "com_err_x_cm": float(com_err[0] if com_err[0] is not None
                                                    else math.nan),
            "com_err_y_cm": float(com_err[1] if com_err[1] is not None else math.nan),
            "com_conv_s": float(conv) if conv is not None else math.nan,
            "walks": bool(walks), "rtf": m["real_time_factor"]}


def _fmt(x: float, spec: str = ".2f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def print_table(rows: list[dict]) -> None:
    head = ("scenario", "tau ms", "fell", "roll rms", "pitch rms", "v err m/s", "v err %",
            "CoM err x/y cm", "conv s", "walks")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        fell = f"at {r['fall_time_s']:.1f} s" if r["fell"] else "no"
        print(f"| {r['scenario']} | {r['tau_ms']:.0f} | {fell} | "
              f"{_fmt(r['roll_rms_deg'], '.3f')} | {_fmt(r['pitch_rms_deg'], '.3f')} | {_fmt(r['v_err_mps'], '.3f')} | "
              f"{_fmt(100 * r['v_err_rel'], '.1f')} | {_fmt(r['com_err_x_cm'])} / "
              f"{_fmt(r['com_err_y_cm'])} | {_fmt(r['com_conv_s'], '.1f')} | "
              f"{'yes' if r['walks'] else 'NO'} |")


def largest_walking_lag(rows: list[dict]) -> float | None:
    """Largest time constant, ms, up to which (every smaller one included) all scenarios walk."""
    best = None
    for tau in sorted({r["tau_ms"] for r in rows}):
        if all(r["walks"] for r in rows if r["tau_ms"] == tau):
            best = tau
        else:
            break
    return best


def plot(rows: list[dict], path: Path, title: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 2).ravel()
    for name in SCENARIOS:
        rs = sorted((r for r in rows if r["scenario"] == name), key=lambda r: r["tau_ms"])
        if not rs:
            continue
        tau = np.array([r["tau_ms"] for r in rs])
        fell = np.array([r["fell"] for r in rs])
        for i, key in enumerate(("roll_rms_deg", "pitch_rms_deg")):
            y = np.array([r[key] for r in rs])
            ax[i].plot(tau, y, "o-", label=name)
            ax[i].plot(tau[fell], y[fell], "x", color="k", ms=10)
        if name == "trot-forward":
            ax[2].plot(tau, [100 * r["v_err_rel"] for r in rs], "o-",
                       label="trot-forward |v - cmd| / |cmd|")
        if name == "com-offset":
            ax[3].plot(tau, [r["com_err_x_cm"] for r in rs], "o-", label="c_x error")
            ax[3].plot(tau, [r["com_err_y_cm"] for r in rs], "s-", label="c_y error")
            ax[3].plot(tau[fell], np.zeros(fell.sum()), "x", color="k", ms=10, label="fell")
    ax[0].set_ylabel("roll rms [deg]")
    ax[1].set_ylabel("pitch rms [deg]")
    for a in ax[:2]:
        a.axhline(RMS_LIMIT_DEG, color="r", ls=":", lw=1, label="1.5 deg")
    ax[2].axhline(100 * VELOCITY_TOLERANCE, color="r", ls=":", lw=1, label="15 %")
    ax[2].set_ylabel("velocity error [%]")
    ax[3].set_ylabel("final CoM error [cm] (median, last 2 s)")
    for i, a in enumerate(ax):
        a.set_xlabel("actuator time constant [ms]")
        a.set_yscale("log" if i < 3 else "linear")
        a.legend(fontsize="small")
        a.grid(True, which="both", alpha=0.3)
    fig.suptitle(title + " (x: fell)")
    fig.savefig(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lags-ms", default="0,5,10,15,20,25,30",
                    help="actuator time constants, ms, comma separated")
    ap.add_argument("--delay", type=float, default=0.002, help="transport delay, s")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="further config overrides for every run (repeatable)")
    ap.add_argument("--duration", type=float, default=None,
                    help="duration of every run, s (default: 10 s, com-offset 12 s)")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--lead", action="store_true",
                    help="let the controller pre-compensate the swing torques for the lag "
                         "(controller.swing.lead_lag = time constant + delay of each run)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("results/actuator-lag-sweep"))
    args = ap.parse_args(argv)
    lags = [float(x) for x in args.lags_ms.split(",") if x.strip()]
    names = [s for s in args.scenarios.split(",") if s.strip()]
    jobs = [(name, tau, args.delay, args.duration or SCENARIOS.get(name, 10.0), tuple(args.set),
             args.lead) for tau in lags for name in names]

    # Compile the controller once here so that the workers find it built.
    from scalf_casadi.config import load_scenario
    from scalf_casadi.control.controller import ControllerProblem
    from scalf_casadi.sim.backends import build_controller

    build_controller(ControllerProblem.from_config(load_scenario(names[0], list(args.set)).controller))
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run_one, jobs))
    rows.sort(key=lambda r: (list(SCENARIOS).index(r["scenario"])
                             if r["scenario"] in SCENARIOS else 99, r["tau_ms"]))
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    extra = " ".join([*args.set, *(["swing lead compensation"] if args.lead else [])])
    extra = extra or "ideal sensors"
    print(f"actuator-lag sweep, delay {args.delay * 1000:.1f} ms, {extra}")
    print_table(rows)
    best = largest_walking_lag(rows)
    print(f"largest time constant at which all of {', '.join(names)} walk: "
          f"{'none' if best is None else f'{best:.0f} ms'}")
    plot(rows, args.out / "sweep.png",
         f"actuator-lag sweep, delay {args.delay * 1000:.0f} ms, {extra}")
    print(f"wrote {args.out / 'sweep.csv'} and {args.out / 'sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
