"""A scripted study: the same trot with two MPC horizons, compared in a table.

Run:  python examples/compare_horizons.py [--duration 6] [--horizons 6 10] [--out DIR]

Loads ``trot-forward`` (0.5 m/s) with each horizon (``controller.mpc.horizon``, steps of
``controller.mpc.dt`` = 1/30 s), simulates it, computes its metrics and prints one row per
horizon: attitude (truth, after 1 s), forward-velocity tracking (after 2 s, heading frame H),
the MPC's median solve time and the real-time factor. With ``--out`` each run is also saved
like ``scalf run`` does (config.toml, log.npz, metrics.json, report.md, plots). Each new horizon
generates and compiles its own controller once (about 12 s at SCALF_OPT=-O1, 40 s at -O2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from scalf_casadi import compute_metrics, load_scenario, save_run, simulate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=6.0, help="simulated time per run, s")
    p.add_argument("--horizons", type=int, nargs="+", default=[6, 10],
                   help="MPC horizons to compare, steps")
    p.add_argument("--scenario", default="trot-forward", help="shipped scenario or TOML file")
    p.add_argument("--out", type=Path, help="also save each run into OUT/h<horizon>/")
    args = p.parse_args()

    rows = []
    for horizon in args.horizons:
        cfg = load_scenario(args.scenario, [f"controller.mpc.horizon={horizon}",
                                            f"duration={args.duration}"])
        log = simulate(cfg)
        if args.out:
            m = save_run(log, cfg, args.out / f"h{horizon}", plots=False)
        else:
            m = compute_metrics(log, cfg)
        vx, _ = m["velocity_mps"]["mean"]
        ex, _ = m["velocity_mps"]["rms_error"]
        rows.append((f"{horizon}", f"{horizon * cfg.controller.mpc.dt:.3f}",
                     "yes" if m["fell"] else "no", f"{m['roll_deg']['rms']:.3f}",
                     f"{m['pitch_deg']['rms']:.3f}", f"{vx:.3f}", f"{ex:.3f}",
                     f"{m['mpc_solve_us']['median']:.0f}", f"{m['real_time_factor']:.1f}"))

    header = ("horizon", "span [s]", "fell", "roll rms [deg]", "pitch rms [deg]",
              "mean vx [m/s]", "vx rms err [m/s]", "MPC median [us]", "real-time x")
    print(f"{args.scenario}, {args.duration:g} s per run, command "
          f"{list(cfg.command.velocity)} (vx, vy m/s; yaw rate rad/s)")
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]
    for r in (header, tuple("-" * w for w in widths), *rows):
        print("  ".join(c.rjust(w) for c, w in zip(r, widths)))


if __name__ == "__main__":
    main()
