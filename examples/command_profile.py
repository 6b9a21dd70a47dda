"""A command schedule of one's own: a velocity profile written in Python drives the trot.

Run:  python examples/command_profile.py [--duration 10] [--out DIR]

``simulate(cfg, command=profile)`` calls ``profile(t)`` at every controller tick (t in s) in
place of the scenario's ``command.*`` schedule; it returns [vx, vy, yaw_rate] in the heading
frame H (m/s, m/s, rad/s). This one stands for 0.5 s, then walks forward at 0.4 m/s, turns
left at 0.25 rad/s while walking from 4 s, and sidesteps at 0.15 m/s from 7 s, each change
ramped over 0.8 s (the segments are cut to the duration). The log's ``command`` channel holds
what the profile returned, and the printed table compares it with the robot's true velocity
(``truth_v_H``, ``truth_yaw_rate``) over the second half of each segment.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scalf_casadi import load_scenario, save_run, simulate

SEGMENTS = ((0.5, (0.4, 0.0, 0.0)), (4.0, (0.4, 0.0, 0.25)), (7.0, (0.0, 0.15, 0.0)))
"""(start time [s], [vx, vy, yaw_rate] [m/s, m/s, rad/s]); zero before the first."""
RAMP_S = 0.8


def profile(t: float) -> np.ndarray:
    """The command at time ``t`` (s): each segment's target ramped in from the previous one."""
    out = np.zeros(3)
    for start, target in SEGMENTS:
        if t >= start:
            out = out + min(1.0, (t - start) / RAMP_S) * (np.asarray(target) - out)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0, help="simulated time, s")
    p.add_argument("--scenario", default="trot-in-place", help="shipped scenario or TOML file")
    p.add_argument("--out", type=Path, help="save the run there (config, log, metrics, plots)")
    args = p.parse_args()

    cfg = load_scenario(args.scenario, [f"duration={args.duration}"])
    log = simulate(cfg, command=profile)
    if args.out:
        save_run(log, cfg, args.out)
    t, cmd = log["t"], log["command"]
    v = np.column_stack([log["truth_v_H"][:, :2], log["truth_yaw_rate"]])
    print(f"{cfg.name} with a command profile of its own, {t[-1]:.1f} s simulated, "
          f"{'FELL' if log.meta['fell'] else 'no fall'}")
    print("segment from [s]   command [vx, vy, wz]      measured mean [vx, vy, wz]")
    ends = [s for s, _ in SEGMENTS[1:]] + [float(t[-1])]
    for (start, _), end in zip(SEGMENTS, ends):
        w = (t >= (start + end) / 2) & (t <= end)
        if not w.any():
            continue
        c, m = cmd[w].mean(axis=0), v[w].mean(axis=0)
        print(f"{start:15.1f}   [{c[0]:5.2f}, {c[1]:5.2f}, {c[2]:5.2f}]"
              f"      [{m[0]:6.3f}, {m[1]:6.3f}, {m[2]:6.3f}]")


if __name__ == "__main__":
    main()
