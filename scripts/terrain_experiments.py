"""Measurements on inclined ground; writes docs/figures/terrain-payload.png and
prints the tables of docs/terrain.md (and their JSON to results/terrain/summary.json).

1. The paper's motivation: 80 kg loaded on the 15 deg slope (scenario ``slope-payload``) with
   mass identification on vs off (``controller.identify_payload``): trunk height error, pitch
   error about the terrain, foot slip (truth), peak friction-cone use.
2. The three terrain scenarios (roll/pitch about the terrain, slope estimate error, velocity).
3. ``com-offset`` and ``payload`` on flat ground vs on the 15 deg slope (CoM and mass errors).

Each under ``plant.realism = "ideal"`` and ``"realistic"`` (seed 0), 1 and 3 with both CoM / mass
estimators (``controller.com.method`` ``paper``: eq. 17-24, ``wrench``); two runs at a time.

    PYTHONPATH=$PWD python scripts/terrain_experiments.py [--quick]
"""

from __future__ import annotations

import argparse
import json
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from scalf_casadi.config import REPO_ROOT, load_scenario
from scalf_casadi.plant.terrain import contact_stats, rot_to_rpy, rpy_to_rot
from scalf_casadi.sim.loop import simulate
from scalf_casadi.sim.metrics import compute_metrics
from scalf_casadi.sim.terrain_metrics import terrain_metrics, tilt_rotations, truth_normals

SLOPE = ["terrain.kind=slope", "terrain.slope_deg=15", "terrain.heading_deg=0"]
STANCE_FORCE_N = 300.0
"""Slip and cone use count a foot carrying at least this normal force (10 % of the weight):
a standing foot, not a touchdown's first milliseconds."""
SETTLED_TICKS = 20
"""...and has carried it for this many ticks (20 ms): the touchdown's impact step, where MuJoCo
still holds the foot's approach velocity, is not slip."""
FIGURE = REPO_ROOT / "docs" / "figures" / "terrain-payload.png"


def run_with_contacts(name: str, overrides: list[str]):
    """Run a scenario; per tick the truth's friction-cone use and slip of every foot."""
    cfg = load_scenario(name, overrides)
    rows = []
    loaded = np.zeros(4)

    def watch(plant) -> None:
        fn, use, slip = contact_stats(plant.model, plant.data, plant.foot_geoms,
                                      plant.cfg.friction, STANCE_FORCE_N)
        loaded[:] = np.where(fn > 0, loaded + 1, 0)
        settled = loaded >= SETTLED_TICKS
        rows.append(((use * settled).max(), (slip * settled).max()))

    log = simulate(cfg, observer=watch)
    rows = np.asarray(rows)
    return cfg, log, rows[:, 0], rows[:, 1]


METHODS = ("paper", "wrench")
"""``controller.com.method`` of the payload and estimator runs."""
TRANSIENT_S = 6.0
"""The payload table's second window: the first TRANSIENT_S after the load (detection and
identification under way), beside the script's original window (from load + 6 s on)."""


def payload_case(identify: bool, realism: str, method: str = "paper") -> dict:
    over = [f"controller.identify_payload={'true' if identify else 'false'}",
            f"plant.realism={realism}", f"controller.com.method={method}"]
    cfg, log, use, slip = run_with_contacts("slope-payload", over)
    t = log["t"]
    tm = terrain_metrics(log, cfg)
    load = cfg.payload.load_time
    after = t >= load + 6.0    # identification done (detection + settle + samples, ~5 s)
    dt = float(np.median(np.diff(t)))
    n = truth_normals(log, cfg)
    rpy_T = rot_to_rpy(np.einsum("nji,njk->nik", tilt_rotations(n),
                                 rpy_to_rot(log["truth_rpy"])))
    pitch_T = np.degrees(rpy_T[:, 1])
    h_err = log["truth_height"] - cfg.controller.height
    early = (t >= load) & (t < load + TRANSIENT_S)
    return dict(
        identify=identify, realism=realism, method=method, fell=bool(log.meta["fell"]),
        height_error_rms_transient_cm=100 * float(np.sqrt(np.mean(h_err[early] ** 2))),
        pitch_error_rms_transient_deg=float(np.sqrt(np.mean(pitch_T[early] ** 2))),
        pitch_error_mean_deg=float(pitch_T[after].mean()),
        m_pyl_estimate_kg=float(log["est_m_pyl"][-1]),
        height_error_mean_cm=100 * float(h_err[after].mean()),
        height_error_rms_cm=100 * float(np.sqrt(np.mean(h_err[after] ** 2))),
        pitch_error_rms_deg=float(np.sqrt(np.mean(pitch_T[after] ** 2))),
        pitch_error_max_deg=float(np.abs(pitch_T[t >= load]).max()),
        slip_distance_mm=1000 * float(slip[t >= load].sum() * dt),
        slip_speed_max_mps=float(slip[t >= load].max()),
        cone_use_peak=float(use[t >= load].max()),
        cone_use_p99=float(np.percentile(use[t >= load], 99)),
        slope_error_rms_deg=tm["slope_error_deg"]["rms"],
        series=dict(t=t, h=h_err, pitch=pitch_T, use=use, slip=slip),
    )


def scenario_case(name: str, realism: str) -> dict:
    cfg = load_scenario(name, [f"plant.realism={realism}"])
    log = simulate(cfg)
    tm = compute_metrics(log, cfg)["terrain"]
    return dict(name=name, realism=realism, fell=bool(log.meta["fell"]),
                roll_rms_deg=tm["roll_deg"]["rms"], pitch_rms_deg=tm["pitch_deg"]["rms"],
                slope_error_rms_deg=tm["slope_error_deg"]["rms"],
                slope_error_rms_sections_deg=tm["slope_error_deg"]["rms_sections"],
                slope_true_deg=tm["slope_deg"]["truth"], slope_est_deg=tm["slope_deg"]["estimate"],
                v_mean=tm["velocity_mps"]["mean"], v_cmd=tm["velocity_mps"]["command"],
                v_error_pct=100 * tm["velocity_mps"]["error_ratio"])


def estimator_case(name: str, slope: bool, realism: str, method: str = "paper") -> dict:
    over = [f"plant.realism={realism}", f"controller.com.method={method}",
            *(SLOPE if slope else [])]
    cfg = load_scenario(name, over)
    log = simulate(cfg)
    m = compute_metrics(log, cfg)
    return dict(name=name, slope=slope, realism=realism, method=method,
                fell=bool(log.meta["fell"]), com_error_cm=m["com"]["error_cm"], payload_error_pct=m["payload"]["error_pct"],
                payload_estimate_kg=m["payload"]["estimate_kg"])


def figure(cases: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(8, 5), sharex=True)
    for c in cases:
        if c["realism"] != "ideal":
            continue
        s = c["series"]
        label = f"{c['method']}, identification {'on' if c['identify'] else 'off'}"
        k = 50  # 50 ms moving max / mean for legibility
        t = s["t"][::k]
        axes[0, 0].plot(t, 100 * s["h"][::k], label=label)
        axes[0, 1].plot(t, s["pitch"][::k], label=label)
        use = s["use"][: len(s["use"]) // k * k].reshape(-1, k).max(axis=1)
        slip = s["slip"][: len(s["slip"]) // k * k].reshape(-1, k).max(axis=1)
        axes[1, 0].plot(t[: len(use)], use, label=label)
        axes[1, 1].plot(t[: len(slip)], 1000 * slip, label=label)
    for ax, title in zip(axes.ravel(), ["trunk height error [cm]", "pitch about the terrain [deg]",
                                        "peak friction-cone use |F_t| / (mu F_n)",
                                        "peak foot slip speed [mm/s]"]):
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.axvline(3.0, color="k", lw=0.6, ls=":")
    axes[1, 0].set_xlabel("t [s] (80 kg loaded at 3 s, dotted)")
    axes[1, 1].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("80 kg on the 15 deg slope, trot in place (ideal plant)", fontsize=10)
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=80)
    print(f"wrote {FIGURE}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="ideal only")
    ap.add_argument("--only", choices=("payload", "scenarios", "estimators"), default=None)
    args = ap.parse_args()
    realisms = ("ideal",) if args.quick else ("ideal", "realistic")
    out: dict = {}
    if args.only in (None, "payload"):
        with Pool(2) as pool:
            cases = pool.starmap(payload_case, [(on, r, m) for r in realisms for m in METHODS
                                                for on in (True, False)])
        figure(cases)
        print("\n| plant | method | identification | fell | m_pyl est. [kg] | height err mean / "
              "rms [cm] | pitch err rms / mean / max [deg] | first 6 s: height / pitch rms "
              "[cm, deg] | slip [mm] / max [m/s] | cone use peak / p99 |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for c in cases:
            print(f"| {c['realism']} | {c['method']} | {'on' if c['identify'] else 'off'} | "
                  f"{c['fell']} | "
                  f"{c['m_pyl_estimate_kg']:.1f} | {c['height_error_mean_cm']:.2f} / "
                  f"{c['height_error_rms_cm']:.2f} | {c['pitch_error_rms_deg']:.3f} / "
                  f"{c['pitch_error_mean_deg']:.3f} / "
                  f"{c['pitch_error_max_deg']:.2f} | {c['height_error_rms_transient_cm']:.2f} / "
                  f"{c['pitch_error_rms_transient_deg']:.3f} | {c['slip_distance_mm']:.2f} / "
                  f"{c['slip_speed_max_mps']:.3f} | {c['cone_use_peak']:.2f} / "
                  f"{c['cone_use_p99']:.2f} |")
        out["payload"] = [{k: v for k, v in c.items() if k != "series"} for c in cases]
    if args.only in (None, "scenarios"):
        with Pool(2) as pool:
            rows = pool.starmap(scenario_case, [(n, r) for r in realisms
                                                for n in ("slope-up", "slope-side", "ramp")])
        print("\n| plant | scenario | fell | roll / pitch rms about terrain [deg] | slope err rms "
              "(sections) [deg] | slope true / est. [deg] | velocity [m/s] (cmd) | error |")
        print("|---|---|---|---|---|---|---|---|")
        for c in rows:
            print(f"| {c['realism']} | `{c['name']}` | {c['fell']} | {c['roll_rms_deg']:.2f} / "
                  f"{c['pitch_rms_deg']:.2f} | {c['slope_error_rms_deg']:.2f} "
                  f"({c['slope_error_rms_sections_deg']:.2f}) | {c['slope_true_deg']:.2f} / "
                  f"{c['slope_est_deg']:.2f} | [{c['v_mean'][0]:.3f}, {c['v_mean'][1]:.3f}] "
                  f"([{c['v_cmd'][0]:.1f}, {c['v_cmd'][1]:.1f}]) | "
                  + (f"{c['v_error_pct']:.1f} % |" if np.isfinite(c['v_error_pct'])
                     else f"|v| {np.hypot(*c['v_mean']):.3f} m/s |"))
        out["scenarios"] = rows
    if args.only in (None, "estimators"):
        with Pool(2) as pool:
            rows = pool.starmap(estimator_case, [(n, s, r, m) for m in METHODS for r in realisms
                                                 for n in ("com-offset", "payload")
                                                 for s in (False, True)])
        print("\n| method | plant | scenario | ground | fell | CoM error [x, y] [cm] | payload est. "
              "[kg] | payload error [%] |")
        print("|---|---|---|---|---|---|---|---|")
        for c in rows:
            pe = c["payload_error_pct"]
            print(f"| {c['method']} | {c['realism']} | `{c['name']}` | "
                  f"{'15 deg slope' if c['slope'] else 'flat'}"
                  f" | {c['fell']} | [{c['com_error_cm'][0]:.2f}, {c['com_error_cm'][1]:.2f}] | "
                  + (f"{c['payload_estimate_kg']:.1f} | {pe:.1f} |" if np.isfinite(pe)
                     else "- | - |"))
        out["estimators"] = rows
    dest = REPO_ROOT / "results" / "terrain"
    dest.mkdir(parents=True, exist_ok=True)
    name = f"summary-{args.only}.json" if args.only else "summary.json"
    (dest / name).write_text(json.dumps(out, indent=1, default=float) + "\n")


if __name__ == "__main__":
    main()
