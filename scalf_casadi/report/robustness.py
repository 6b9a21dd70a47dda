"""Robustness campaign: a 10-minute soak and 100 seeded pendulum pushes.

``run_campaign(out_dir)`` writes ``robustness.md`` and ``robustness.json``:

- Soak: 10 min of simulated trot (in place, then 0.5 m/s from 5 min on) with the true CoM at
  [0.1, -0.05, 0] m and adaptation on; no fall, no fault, and the CoM estimate within 1 cm of
  the truth throughout the last 9 minutes.
- Pushes: ``n`` runs per push seed, each struck once by a pendulum bob of 50-100 kg from a
  random side at a random gait phase (seeded); a run survives if it does not fall within 3 s of
  the release. The seeds come in named sets (:data:`PUSH_SEED_SETS`): ``tuning`` (the only
  seeds any push-recovery gain was tuned on) and ``held-out`` (never run while tuning), reported
  apart, per side and per bob-mass bin.

``KEY=VALUE`` overrides (e.g. ``plant.realism="realistic"``) apply to the soak and every push.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.metrics import compute_metrics, metrics_json

SOAK_OVERRIDES = ("plant.com_offset=[0.1, -0.05, 0.0]",
                  "command.steps=[{time=300.0, velocity=[0.5, 0.0, 0.0]}]")
SOAK_SETTLE_S = 60.0
"""The soak's CoM check covers everything after the first minute (the last 9 minutes)."""
PUSH_MASS_KG = (50.0, 100.0)
PUSH_DIRECTIONS = ("left", "right", "front", "back")
PUSH_RELEASE_S = 3.0
"""Earliest release; a random fraction of a gait cycle is added (random phase)."""
PUSH_AFTER_S = 3.0
"""Simulated time after the release."""
LATERAL = ("left", "right")
MASS_BINS = ((50.0, 75.0), (75.0, 100.0))
"""Bob-mass bins of the report, kg (the upper bound of the last bin is included)."""
TUNING_SET, HELD_OUT_SET = "tuning", "held-out"
PUSH_SEED_SETS: dict[str, tuple[int, ...]] = {TUNING_SET: (0, 1, 3),
                                              HELD_OUT_SET: (10, 11, 12, 13, 14)}
"""Named push-seed sets. Gains of the push recovery are tuned on ``tuning`` only (seeds 0, 1, 3:
those of the earlier campaigns); ``held-out`` is never run while tuning."""
PUSHES_PER_SEED = 80
"""Push cases per seed (the first ``n`` draws of the seed's generator)."""
REQUIRED_LATERAL_PCT = 98.0
"""Push recovery: required share of lateral 50-100 kg pushes to survive on held-out seeds, %."""


def soak(duration: float = 600.0, progress: bool = True, overrides: tuple[str, ...] = ()) -> dict:
    """The soak run; returns its figures (and the metrics of the run)."""
    from scalf_casadi.sim.loop import simulate

    cfg = load_scenario("trot-in-place",
                        [*overrides, f"duration={duration}", *SOAK_OVERRIDES])
    log = simulate(cfg, progress=progress)
    m = compute_metrics(log, cfg)
    t = log["t"]
    late = t >= SOAK_SETTLE_S
    err = np.abs(log["est_com"][late] - log["truth_com"][late])
    return {
        "duration_s": float(t[-1]) if t.size else 0.0, "fell": m["fell"], "faults": m["faults"],
        "com_true_m": m["com"]["true_m"],
        "com_error_max_cm_after_60s": (100 * err.max(axis=0)).tolist() if err.size else None,
        "com_error_median_cm_after_60s": (100 * np.median(err, axis=0)).tolist()
        if err.size else None,
        "roll_rms_deg": m["roll_deg"]["rms"], "pitch_rms_deg": m["pitch_deg"]["rms"],
        "velocity_mean_mps": m["velocity_mps"]["mean"],
        "real_time_factor": m["real_time_factor"],
    }


def push_cases(n: int, seed: int) -> list[dict]:
    """The seeded push cases: bob mass, side and release time (gait phase)."""
    rng = np.random.default_rng(seed)
    period = 1.0 / load_scenario("trot-in-place").controller.gait.frequency_hz
    cases = []
    for i in range(n):
        cases.append({
            "case": i, "seed": seed, "mass_kg": float(np.round(rng.uniform(*PUSH_MASS_KG), 1)),
            "direction": PUSH_DIRECTIONS[int(rng.integers(len(PUSH_DIRECTIONS)))],
            "release_s": float(np.round(PUSH_RELEASE_S + rng.uniform(0.0, period), 3)),
        })
    return cases


def push_overrides(case: dict) -> list[str]:
    """The ``KEY=VALUE`` overrides of one push case (on top of ``trot-in-place``)."""
    return [f"duration={case['release_s'] + PUSH_AFTER_S}",
            f"pendulum.mass={case['mass_kg']}",
            f'pendulum.impacts=[{{time={case["release_s"]}, direction="{case["direction"]}"}}]']


def run_push(case: dict, overrides: tuple[str, ...] = ()) -> dict:
    """One push run (a worker process); ``overrides`` go before the case's own keys."""
    from scalf_casadi.sim.loop import simulate

    cfg = load_scenario("trot-in-place", [*overrides, *push_overrides(case)])
    log = simulate(cfg)
    m = compute_metrics(log, cfg)
    return {**case, "fell": m["fell"], "fall_time_s": m["fall_time_s"],
            "roll_max_deg": m["roll_deg"]["max_abs"], "pitch_max_deg": m["pitch_deg"]["max_abs"]}


def _run_push(args: tuple[dict, tuple[str, ...]]) -> dict:
    return run_push(*args)


def pushes(n: int = PUSHES_PER_SEED, seed: int | tuple[int, ...] = 0, workers: int = 2,
           overrides: tuple[str, ...] = (), directions: tuple[str, ...] = PUSH_DIRECTIONS
           ) -> list[dict]:
    """The push runs of one seed or several (``n`` cases each, those of ``directions``), in
    parallel processes, with ``overrides`` applied to every run."""
    from scalf_casadi.control.controller import ControllerProblem
    from scalf_casadi.sim.backends import build_controller

    seeds = (seed,) if isinstance(seed, int) else tuple(seed)
    cases = [c for s in seeds for c in push_cases(n, s) if c["direction"] in directions]
    build_controller(ControllerProblem.from_scenario(
        load_scenario("trot-in-place", list(overrides))))  # build the C once
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_run_push, [(c, tuple(overrides)) for c in cases]))


def survival(runs: list[dict]) -> dict:
    """Survived / total over ``runs``: all, lateral (left + right), per side and per mass bin."""
    def count(sel):
        return [sum(not c["fell"] for c in sel), len(sel)]

    out = {"all": count(runs),
           "lateral": count([c for c in runs if c["direction"] in LATERAL])}
    for d in PUSH_DIRECTIONS:
        out[d] = count([c for c in runs if c["direction"] == d])
    for lo, hi in MASS_BINS:
        out[f"{lo:.0f}-{hi:.0f} kg"] = count([c for c in runs if lo <= c["mass_kg"] < hi
                                              or (hi == PUSH_MASS_KG[1] and c["mass_kg"] == hi)])
        out[f"{lo:.0f}-{hi:.0f} kg lateral"] = count(
            [c for c in runs if c["direction"] in LATERAL
             and (lo <= c["mass_kg"] < hi or (hi == PUSH_MASS_KG[1] and c["mass_kg"] == hi))])
    return out


def run_campaign(out_dir: Path, soak_s: float = 600.0, n_pushes: int = PUSHES_PER_SEED,
                 sets: dict[str, tuple[int, ...]] | None = None, workers: int = 2,
                 overrides: tuple[str, ...] = (), progress: bool = True) -> dict:
    """Soak and pushes; writes ``robustness.json`` and ``robustness.md`` into ``out_dir``.

    Args:
        n_pushes: push cases per seed. sets: named seed sets (default :data:`PUSH_SEED_SETS`),
            reported apart. overrides: ``KEY=VALUE`` applied to the soak and every push (e.g.
            ``plant.realism="realistic"``). soak_s: 0 skips the soak.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sets = dict(PUSH_SEED_SETS if sets is None else sets)
    t0 = time.perf_counter()
    result = {"overrides": list(overrides), "pushes_per_seed": n_pushes,
              "soak": soak(soak_s, progress, overrides) if soak_s > 0 else None, "sets": {}}
    for name, seeds in sets.items():
        runs = pushes(n_pushes, tuple(seeds), workers, overrides)
        result["sets"][name] = {"seeds": list(seeds), "survival": survival(runs), "runs": runs}
    result["wall_time_s"] = time.perf_counter() - t0
    (out_dir / "robustness.json").write_text(metrics_json(result))
    (out_dir / "robustness.md").write_text(_markdown(result))
    return result


def _pct(v: list[int]) -> str:
    return f"{v[0]} / {v[1]} ({100 * v[0] / v[1]:.1f} %)" if v[1] else "0 / 0"


def _markdown(r: dict) -> str:
    s = r["soak"]
    lines = ["# Robustness campaign", "",
             f"Generated by `scalf robustness` in {r['wall_time_s']:.0f} s of wall time"
             + (f", with overrides `{' '.join(r['overrides'])}`" if r["overrides"] else
                " (the shipped defaults, `plant.realism = \"ideal\"`)") + ".", ""]
    if s is not None:
        lines += [
            "## Soak", "",
            f"{s['duration_s']:.0f} s of simulated trot: in place, then 0.5 m/s from 300 s on; "
            f"true CoM {s['com_true_m']} m, adaptation on.", "",
            "| figure | value | required |", "|---|---|---|",
            f"| fell | {s['fell']} | no |",
            f"| faults | {s['faults']} | none |",
            f"| max CoM error after 60 s [cm] (x, y) | {_fmt(s['com_error_max_cm_after_60s'])} "
            "| < 1 |",
            f"| median CoM error after 60 s [cm] (x, y) | "
            f"{_fmt(s['com_error_median_cm_after_60s'])} | |",
            f"| roll / pitch rms [deg] | {s['roll_rms_deg']:.3f} / {s['pitch_rms_deg']:.3f} | |",
            f"| real-time factor | {s['real_time_factor']:.1f} | |", ""]
    sets = r["sets"]
    lines += [
        "## Pendulum pushes", "",
        f"{r['pushes_per_seed']} runs per push seed, each struck once by a bob of 50-100 kg on a "
        "0.7 m string released from horizontal, from a random side (left, right, front, back) "
        "at a random gait phase; a run survives if it does not fall within "
        f"{PUSH_AFTER_S:.0f} s of the release. The seeds come in named sets: any gain or "
        f"threshold of the push recovery was tuned on the `{TUNING_SET}` seeds only; the "
        f"`{HELD_OUT_SET}` seeds were never run while tuning. Required: at least "
        f"{REQUIRED_LATERAL_PCT:g} % of the lateral pushes survived on the held-out seeds.", "",
        "| set | seeds | all | lateral (left + right) | left | right | front | back |",
        "|---|---|---|---|---|---|---|---|"]
    for name, st in sets.items():
        v = st["survival"]
        lines.append(f"| {name} | {', '.join(map(str, st['seeds']))} | {_pct(v['all'])} | "
                     f"**{_pct(v['lateral'])}** | " + " | ".join(
                         _pct(v[d]) for d in PUSH_DIRECTIONS) + " |")
    lines += ["", "| set | " + " | ".join(f"{lo:.0f}-{hi:.0f} kg (all / lateral)"
                                          for lo, hi in MASS_BINS) + " |",
              "|---|" + "---|" * len(MASS_BINS)]
    for name, st in sets.items():
        v = st["survival"]
        lines.append(f"| {name} | " + " | ".join(
            f"{_pct(v[f'{lo:.0f}-{hi:.0f} kg'])} / {_pct(v[f'{lo:.0f}-{hi:.0f} kg lateral'])}"
            for lo, hi in MASS_BINS) + " |")
    lines.append("")
    for name, st in sets.items():
        fell = [c for c in st["runs"] if c["fell"]]
        if fell:
            lines += [f"Runs of the `{name}` set that fell:", "",
                      "| seed | case | bob [kg] | from | release [s] | fell at [s] |",
                      "|---|---|---|---|---|---|"]
            lines += [f"| {c['seed']} | {c['case']} | {c['mass_kg']} | {c['direction']} | "
                      f"{c['release_s']} | {c['fall_time_s']:.2f} |" for c in fell]
            lines.append("")
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    return "n/a" if v is None else "[" + ", ".join(f"{x:.2f}" for x in v) + "]"


if __name__ == "__main__":  # pragma: no cover - `scalf robustness` is the entry point
    import sys

    out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/robustness")
    print(json.dumps({k: v["survival"] for k, v in run_campaign(out)["sets"].items()}, indent=1))
