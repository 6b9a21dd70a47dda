"""Closed-loop figures of controller.com.method = paper | wrench, side by side.

Usage: PYTHONPATH=$PWD python scripts/wrench_loop_eval.py [tuning|judged|all]

tuning: trot-in-place with CoM offsets away from the judged ones ([0.05, 0.04], [-0.12, 0.06]),
realistic plant, wrench method: torque-offset calibration off / on, sigma floor. judged:
com-offset (ideal, realistic), payload (60, 80 kg at the cabin), pendulum, paper vs wrench.
Prints one line per run: band time (paper's 0.6 / 0.5 cm band), final error, sigma, mass, events
(stdout; writes nothing). A diagnostic; the figures it gave are quoted in ``docs/theory.md``.
"""

from __future__ import annotations

import sys

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics


def run(name: str, sets: list[str], label: str) -> dict:
    cfg = load_scenario(name, sets)
    log = simulate(cfg)
    m = compute_metrics(log, cfg)
    t = log["t"]
    err = np.abs(log["est_com"] - log["truth_com"])
    late = t >= t[-1] - 2.0
    w_err = np.abs(log["wrench_com"] - log["truth_com"])
    cov = np.mean(np.all(w_err[t > 2.0] < 2 * log["wrench_sigma_com"][t > 2.0], axis=1))
    c, p = m["com"], m["payload"]
    ev = ", ".join(f"{e['kind']}@{e['time_s']:.2f}" for e in m["events"])
    print(f"{label:48s} fell={m['fell']!s:5s} band_t={c['convergence_time_s']!s:6.6} "
          f"err_cm=[{c['error_cm'][0]:.2f}, {c['error_cm'][1]:.2f}] "
          f"max_late_cm=[{100 * err[late, 0].max():.2f}, {100 * err[late, 1].max():.2f}] "
          f"sigma_cm={np.round(c['sigma_cm'], 3).tolist()} "
          f"wrench_m={log['wrench_m'][-1]:.2f} 2sig_cov={cov:.2f} "
          f"pyl={p['estimate_kg']:.2f}/{p['true_kg']:.1f} det={p['detected_at_s']:.3f} "
          f"pos_err={p['position_error_m']:.4f} events=[{ev}] false={len(m['false_events'])}",
          flush=True)
    return dict(m=m, log=log)


REALISTIC_WRENCH = ["controller.wrench.sigma_force=190.0", "controller.wrench.detect_mass=30.0",
                    "controller.wrench.sigma_moment=300.0"]
"""Wrench settings for the realistic plant, chosen on the tuning cases below only: sigma_force
190 N (chi-square median 1.3 instead of 33 on trot-in-place [0.05, 0.04] seed 1), detect_mass
30 kg (no false load suspicions: the vertical innovation's std is ~110 N), sigma_moment 300 N m
(30 and 100 let the estimate wander 0.6-0.7 cm; 300: within 0.27 / 0.48 cm over the last 2 s)."""


def tuning() -> None:
    # [-0.12, 0.06] (the brief's second tuning CoM) falls under the realistic plant with the
    # paper's method too (seed 1 at 3.05 s): [-0.06, 0.03] is used instead.
    for com in ("[0.05, 0.04, 0.0]", "[-0.06, 0.03, 0.0]"):
        base = ["duration=10", f"plant.com_offset={com}", 'plant.realism="realistic"',
                'controller.com.method="wrench"', *REALISTIC_WRENCH]
        for extra, lab in (([], "calib off"),
                           (["controller.wrench.torque_offset_time=2.0"], "calib T=2 s"),
                           (["controller.wrench.torque_offset_time=5.0"], "calib T=5 s"),
                           (["controller.wrench.sigma_floor=[2.0, 0.003]"], "floor 0.3 cm"),
                           (["controller.wrench.torque_offset_time=2.0",
                             "controller.wrench.sigma_floor=[2.0, 0.003]"],
                            "calib T=2 s + floor 0.3 cm")):
            for seed in (1, 2):
                run("trot-in-place", base + extra + [f"seed={seed}"],
                    f"tune {com} s{seed} {lab}")


def judged(extra_wrench: list[str], realisms=("ideal", "realistic"),
           methods=("paper", "wrench")) -> None:
    for realism in realisms:
        for method in methods:
            sets = [f'plant.realism="{realism}"', f'controller.com.method="{method}"']
            sets += extra_wrench if method == "wrench" else []
            run("com-offset", sets, f"com-offset {realism} {method}")
            for mass in (60.0, 80.0):
                run("payload", sets + [f"payload.mass={mass}"],
                    f"payload {mass:.0f} kg {realism} {method}")
            r = run("pendulum", sets, f"pendulum {realism} {method}")
            log = r["log"]
            t = log["t"]
            err = np.abs(log["est_com"] - log["truth_com"])
            out = np.any(err > np.array([0.006, 0.005]), axis=1)
            for t_rel in (8.0, 14.0):
                strike = t_rel + 0.4
                after = (t >= strike) & (t < strike + 3.0)
                if not after.any():
                    continue
                bad = np.flatnonzero(out & after)
                back = (t[bad[-1]] - strike + 0.001) if bad.size else 0.0
                print(f"    strike ~{strike:.1f} s: max err cm "
                      f"[{100 * err[after, 0].max():.2f}, {100 * err[after, 1].max():.2f}], "
                      f"last outside the band {back:.2f} s after", flush=True)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    args = sys.argv[2:]
    realisms = [a.split("=", 1)[1] for a in args if a.startswith("realism=")] or None
    methods = [a.split("=", 1)[1] for a in args if a.startswith("method=")] or None
    extra = [a for a in args if not a.startswith(("realism=", "method="))]
    if what in ("tuning", "all"):
        tuning()
    if what in ("judged", "all"):
        judged(extra, *([realisms or ("ideal", "realistic")]),
               methods or ("paper", "wrench"))
