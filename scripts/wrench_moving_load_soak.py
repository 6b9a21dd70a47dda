"""The 10-minute trot with the moving load: zero false events (wrench estimator).

The V-D scenario (``moving-load``: a 50 kg load driven over the trunk, trotting at 0.2 m/s)
under ``plant.realism = "realistic"`` with ``controller.com.method = "wrench"``, the waypoints
O-1-2-3-4 repeated for the whole duration (5 s dwell, 3 s moves), so the load keeps moving for
10 minutes. A moving load is not a payload change and not an impact: every event is false.
Prints one line (events, false events, CoM error over the run, fell) and writes nothing.

    PYTHONPATH=$PWD python scripts/wrench_moving_load_soak.py [duration_s] [seed]
"""

from __future__ import annotations

import sys

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics

LOOP = ((0.0, 0.0), (0.4, 0.0), (0.4, 0.2), (-0.3, 0.2), (-0.3, -0.2))
"""O-1-2-3-4 (the default waypoints of config/disturbances.py without the closing O), B, m."""


def main(duration: float = 600.0, seed: int = 0) -> dict:
    n = int(np.ceil(duration / (5.0 + 3.0))) + 1
    wps = [LOOP[k % len(LOOP)] for k in range(n)]
    text = "[" + ", ".join(f"[{x!r}, {y!r}]" for x, y in wps) + "]"
    cfg = load_scenario("moving-load", ['plant.realism="realistic"',
                                        'controller.com.method="wrench"',
                                        f"moving_load.waypoints={text}", f"seed={seed}",
                                        f"duration={duration!r}"])
    log = simulate(cfg, progress=False)
    m = compute_metrics(log, cfg)
    t = log["t"]
    err = np.abs(log["est_com"] - log["truth_com"])[t >= 5.0]
    kinds = [e["kind"] for e in m["events"]]
    out = {"duration_s": float(t[-1]), "fell": m["fell"], "events": len(kinds),
           "false_events": len(m["false_events"]), "kinds": sorted(set(kinds)),
           "com_error_median_cm": (100 * np.median(err, axis=0)).round(2).tolist(),
           "com_error_p99_cm": (100 * np.percentile(err, 99, axis=0)).round(2).tolist()}
    print(out, flush=True)
    return out


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 600.0,
         int(sys.argv[2]) if len(sys.argv) > 2 else 0)
