"""Runs for the wrench estimator's reported sigmas under ``plant.realism = "realistic"``: the
tuning cases (trot-in-place, CoM [0.05, 0.04] and [-0.06, 0.03] m, 10 s; the payload scenario
with 15, 20 and 60 kg loaded at 3 s and unloaded at 6.5 s, 9 s; seeds 1-3) or the held-out
runs of ``scalf reproduce``'s realistic column (the 10 held-out CoMs, 10 s, and the fresh 0-150 kg
payload draw, 9 s, of report/experiments.py) on seeds 0-4. Each run's estimator channels go to
``OUT/<id>.npz`` (t, the wrench estimates and sigmas, the truth); a run already there is skipped.
Read them with ``scripts/wrench_sigma_shares.py``.

    PYTHONPATH=$PWD python scripts/wrench_sigma_runs.py tuning|tuning-payload|heldout-com|heldout-payload OUT
        [--seeds 0,1,2,3,4] [--jobs 1] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
from multiprocessing import Pool
from pathlib import Path

import numpy as np

CHANNELS = ("t", "wrench_com", "wrench_sigma_com", "truth_com", "wrench_m", "wrench_sigma_m",
            "wrench_sigma_pyl", "truth_m_pyl", "est_m_pyl", "est_com", "wrench_event",
            "wrench_event_time", "stance")
TUNING_COMS = ((0.05, 0.04), (-0.06, 0.03))
TUNING_SEEDS = (1, 2, 3)
TUNING_DURATION_S = 10.0
TUNING_PAYLOADS_KG = (15.0, 20.0, 60.0)
"""The payload scenario's tuning loads (CoM [0.09, -0.07] m, the cabin), loaded at 3 s and
unloaded at 6.5 s (report/experiments.py TUNING_SET)."""


def runs(kind: str, seeds: tuple[int, ...]) -> list[tuple[str, str, list[str]]]:
    """(id, scenario, overrides) of every run of ``kind``."""
    from scalf_casadi.report import experiments as ex

    if kind == "tuning":
        return [(f"tune-com{k}.s{s}", "trot-in-place",
                 ["plant.realism=realistic", 'controller.com.method="wrench"',
                  f"plant.com_offset=[{c[0]!r}, {c[1]!r}, 0.0]", f"seed={s}",
                  f"duration={TUNING_DURATION_S!r}"])
                for k, c in enumerate(TUNING_COMS) for s in seeds]
    if kind == "tuning-payload":
        return [(f"tune-pyl{m:g}.s{s}", "payload",
                 ["plant.realism=realistic", 'controller.com.method="wrench"',
                  f"payload.mass={m!r}", f"payload.load_time={ex.WRENCH_LOAD_S!r}",
                  f"payload.unload_time={ex.WRENCH_UNLOAD_S!r}", f"seed={s}",
                  f"duration={ex.WRENCH_PAYLOAD_DURATION_S!r}"])
                for m in TUNING_PAYLOADS_KG for s in seeds]
    if kind == "heldout-com":
        cases = [e for e in ex.HO_COM if e.method == "wrench"]
    elif kind == "heldout-payload":
        cases = [e for e in ex.HO_PAYLOAD if "fresh" in e.tags]
    else:
        raise SystemExit(f"unknown kind {kind!r}")
    out = []
    for case in cases:
        for s in seeds:
            e = case.in_column("realistic", s)
            out.append((e.id, e.scenario, e.all_overrides()))
    return out


def job(args: tuple[str, str, list[str], str]) -> str:
    from scalf_casadi.config import load_scenario
    from scalf_casadi.sim.loop import simulate

    rid, scenario, overrides, out = args
    path = Path(out) / f"{rid}.npz"
    if path.exists():
        return f"{rid}: exists"
    log = simulate(load_scenario(scenario, overrides))
    np.savez_compressed(path, **{k: log[k] for k in CHANNELS if k in log.data},
                        fell=np.array(bool(log.meta.get("fell", False))))
    return f"{rid}: {log.n} ticks, fell {log.meta.get('fell')}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("kind")
    p.add_argument("out")
    p.add_argument("--seeds", default=None, help="comma-separated (tuning: 1,2,3; else 0-4)")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a further override of every run (e.g. a candidate's numbers)")
    a = p.parse_args()
    seeds = (tuple(int(s) for s in a.seeds.split(",")) if a.seeds else
             TUNING_SEEDS if a.kind.startswith("tuning") else (0, 1, 2, 3, 4))
    Path(a.out).mkdir(parents=True, exist_ok=True)
    todo = [(rid, sc, [*ov, *a.set], a.out) for rid, sc, ov in runs(a.kind, seeds)]
    if a.jobs > 1:
        with Pool(a.jobs) as pool:
            for line in pool.imap_unordered(job, todo):
                print(line, flush=True)
    else:
        for t in todo:
            print(job(t), flush=True)


if __name__ == "__main__":
    main()
