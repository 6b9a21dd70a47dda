"""Closed-loop figures of robot.variant = "prototype", with and without leg dynamics.

Usage: ``PYTHONPATH=$PWD python scripts/prototype_eval.py [CASE ...] [--set KEY=VALUE ...]``
prints one line per case: fall, roll / pitch rms (deg), mean velocity against the command, CoM
estimate error (cm, against the trunk CoM and the whole robot's), payload error, and the error of
the controller's eq. 20 vertical forces against MuJoCo's contact forces (stance feet, after 1 s).
Writes nothing; the figures are quoted in ``scalf_casadi/models/scalf3/README.md``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics

CASES = {
    "in-place": ("trot-in-place", []),
    "forward": ("trot-forward", []),
    "sideways": ("trot-sideways", []),
    "turn": ("turn", []),
    "com-offset": ("com-offset", []),
    "payload": ("payload", []),
}


def stance_phase(log) -> np.ndarray:
    """(n, 4) phase of each foot's scheduled stance, 0 at touchdown, 1 at lift-off (NaN in
    swing), from the logged schedule (half a gait cycle per stance)."""
    st = log["stance"] > 0.5
    dt = float(np.median(np.diff(log["t"])))
    phase = np.full(st.shape, np.nan)
    for leg in range(st.shape[1]):
        start = None
        run = np.zeros(st.shape[0])
        for k in range(st.shape[0]):
            if st[k, leg]:
                start = k if (start is None or not st[k - 1, leg]) else start
                run[k] = (k - start + 1) * dt
            else:
                start = None
        phase[:, leg] = np.where(st[:, leg], run, np.nan)
    return phase


def force_error(log, half_period: float) -> tuple[float, float, float]:
    """Eq. 20's vertical force against MuJoCo's: (rms, mean) of est_fz - truth_fz over the
    stance feet in the settled part of the stance (phase 0.2-0.8) after 1.5 s, and the rms of
    est_fz of the swing feet (true force 0), N."""
    t = log["t"]
    ph = stance_phase(log) / half_period
    late = (t >= 1.5)[:, None]
    settled = late & (ph >= 0.2) & (ph <= 0.8)
    e = (log["est_fz"] - log["truth_fz"])[settled]
    swing = late & np.isnan(ph) & (log["truth_fz"] == 0.0)
    return (float(np.sqrt(np.mean(e ** 2))), float(np.mean(e)),
            float(np.sqrt(np.mean(log["est_fz"][swing] ** 2))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("cases", nargs="*", default=list(CASES))
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    for name in args.cases:
        scen, sets = CASES[name]
        cfg = load_scenario(scen, [*sets, *args.set])
        robot_com = []

        def observer(plant) -> None:
            robot_com.append(plant.true_robot_com_B())

        log = simulate(cfg, observer=observer)
        late = log["t"] >= log["t"][-1] - 2.0
        whole = np.mean(np.asarray(robot_com)[late], axis=0)[:2]
        m = compute_metrics(log, cfg)
        v = m["velocity_mps"]["mean"]
        cmd = cfg.command.velocity
        rms_f, mean_f, swing_f = force_error(log, 0.5 / cfg.controller.gait.frequency_hz)
        com = m["com"]
        line = (f"{name:11s} fell={m['fell']} roll={m['roll_deg']['rms']:.3f} "
                f"pitch={m['pitch_deg']['rms']:.3f} v=[{v[0]:.3f},{v[1]:.3f}] "
                f"yaw_rate={m['yaw_rate_radps']['mean']:.3f} (cmd {list(cmd)}) "
                f"h={m['height_m']['mean']:.4f} fz_err stance rms={rms_f:.1f} mean={mean_f:.1f} swing rms={swing_f:.1f} N "
                f"m_r={log['est_m_r'][-1]:.1f}")
        if any(cfg.plant.com_offset):
            line += (f" com est={np.round(com['estimate_m'], 4).tolist()} "
                     f"err={np.round(com['error_cm'], 2).tolist()} cm "
                     f"conv={com['convergence_time_s']:.2f} s; whole-robot CoM "
                     f"{np.round(whole, 4).tolist()} err "
                     f"{np.round(100 * np.abs(np.asarray(com['estimate_m']) - whole), 2).tolist()}"
                     " cm")
        if cfg.payload.mass > 0:
            p = m["payload"]
            line += f" payload est={p['estimate_kg']:.1f} true={p['true_kg']:.1f} kg " \
                    f"err={p['error_pct']:.1f} %"
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
