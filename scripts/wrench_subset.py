"""The wrench estimator's own criteria on a subset of the report's runs (no full report).

Usage (from the worktree root; ``SCALF_OPT=-O1`` while developing)::

    PYTHONPATH=$PWD python scripts/wrench_subset.py SET [SET ...] [--jobs N] [--set KEY=VALUE]
                                                    [--seeds 0,1,2] [--out results.json]

SET is a named group of runs (:data:`GROUPS`), a run id of the report's plan
(``vew-c2-m20.realistic.s0``) or a case id (``va-wrench``, every column and seed of the plan).
Every run gets the ``--set`` overrides on top of its own. The runs go through the report's own
machinery (:func:`~scalf_casadi.report.reproduce.run_experiment`, then the wrench checks of
:mod:`~scalf_casadi.report.analysis`), one process per job; the kind (d) checks and a line per
run are printed, and ``--out`` keeps the results (JSON). The tables of ``docs/wrench-evaluation.md``
were measured with it.

Tuning vs held-out (docs/wrench-evaluation.md): the ``tune-*`` groups are draws of the held-out
generators with seeds of their own (:data:`TUNE_SEED`), disjoint from the held-out draws;
``heldout-*`` groups (the report's held-out CoMs and the 0-150 kg payloads, seed 20260817; and
``heldout-150-fresh``, the fresh draw of seed 20260818 that judges the estimator since the seed
20260817 draw was looked at on 2026-12-15) run only with ``--heldout`` (run them once, after
tuning).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from scalf_casadi.report import analysis as A
from scalf_casadi.report.experiments import (HELDOUT_WIDE_MASS_KG, Experiment, _ho_com,
                                             _ho_wrench_pyl, heldout_coms, heldout_payloads,
                                             plan)
from scalf_casadi.report.reproduce import run_experiment
from scalf_casadi.sim.metrics import nan_to_none

TUNE_SEED = 4242
"""Seed of the tuning draws (CoMs and 0-150 kg payloads; the held-out draws use 20260815-17)."""
N_TUNE = 10
TUNE_SMALL_MASS_KG = (0.0, 20.0)
"""The small-payload tuning draw (seed TUNE_SEED + 3): the 0-150 kg tuning draw has none below
14.9 kg, where the detection floor is decided."""

PLAN = plan(("ideal", "realistic"))


def tune_small_draws() -> tuple[dict, ...]:
    """The small-payload tuning draw: :data:`N_TUNE` cases {mass, position, com}, seed
    TUNE_SEED + 3, masses in :data:`TUNE_SMALL_MASS_KG`."""
    return heldout_payloads(TUNE_SEED + 3, N_TUNE, TUNE_SMALL_MASS_KG)


def _tune_runs(kind: str, seeds: list[int]) -> list[Experiment]:
    out = []
    if kind == "com":
        cases = [dataclasses.replace(_ho_com(k, c, "wrench"), id=f"tune-com{k}-wrench",
                                     base=f"tune-com{k}-wrench", tags=("tuning",))
                 for k, c in enumerate(heldout_coms(TUNE_SEED, N_TUNE), start=1)]
    else:
        small = kind == "small"
        draws = (tune_small_draws() if small else
                 heldout_payloads(TUNE_SEED + 1, N_TUNE, HELDOUT_WIDE_MASS_KG))
        name = "tunesmall" if small else "tune150"
        cases = [dataclasses.replace(_ho_wrench_pyl(k, c, True), id=f"{name}-pyl{k}-wrench",
                                     base=f"{name}-pyl{k}-wrench", tags=("tuning", "wrench"))
                 for k, c in enumerate(draws, start=1)]
    for c in cases:
        out += [c.in_column("realistic", s) for s in seeds]
    return out


def _plan_runs(pred) -> list[Experiment]:
    return [e for e in PLAN if pred(e)]


def _seeded(pred, seeds):
    return lambda e: pred(e) and (e.column == "ideal" or e.seed in seeds)


GROUPS = {
    "va": lambda s: _plan_runs(_seeded(lambda e: e.base == "va-wrench"
                                       and e.column == "realistic", s)),
    "va-ideal": lambda s: _plan_runs(lambda e: e.base == "va-wrench" and e.column == "ideal"),
    "pendulum": lambda s: _plan_runs(_seeded(lambda e: e.base == "va-pendulum-wrench"
                                             and e.column == "realistic", s)),
    "push": lambda s: _plan_runs(_seeded(lambda e: e.base == "va-push100-wrench"
                                         and e.column == "realistic", s)),
    "moving": lambda s: _plan_runs(_seeded(lambda e: e.base == "vd-wrench-vx02"
                                           and e.column == "realistic", s)),
    "table3": lambda s: _plan_runs(_seeded(lambda e: e.base.startswith("vew-")
                                           and e.column == "realistic", s)),
    "table3-ideal": lambda s: _plan_runs(lambda e: e.base.startswith("vew-")
                                         and e.column == "ideal"),
    "vc-ideal": lambda s: _plan_runs(lambda e: e.base.startswith("vc-wrench-force")
                                     and e.column == "ideal"),
    "tune-com": lambda s: _tune_runs("com", s),
    "tune150": lambda s: _tune_runs("pyl", s),
    "tune-small": lambda s: _tune_runs("small", s),
    "heldout-com": lambda s: _plan_runs(_seeded(lambda e: e.base.startswith("ho-com")
                                                and e.method == "wrench"
                                                and e.column == "realistic", s)),
    "heldout-150": lambda s: _plan_runs(_seeded(lambda e: e.base.startswith("ho150-pyl")
                                                and e.method == "wrench"
                                                and e.column == "realistic", s)),
    "heldout-150-fresh": lambda s: _plan_runs(_seeded(lambda e: e.base.startswith("ho150f-pyl")
                                                      and e.column == "realistic", s)),
    "heldout-com-ideal": lambda s: _plan_runs(lambda e: e.base.startswith("ho-com")
                                              and e.method == "wrench" and e.column == "ideal"),
    "heldout-150-ideal": lambda s: _plan_runs(lambda e: e.base.startswith("ho150-pyl")
                                              and e.method == "wrench"
                                              and e.column == "ideal"),
}
"""Named groups: seeds -> runs."""


def _run(args):
    exp, extra = args
    return run_experiment(dataclasses.replace(exp, overrides=(*exp.overrides, *extra)))


def _line(e: Experiment, r: dict, cfg) -> str:
    if not A._ok(r):
        return f"{e.id:34s} FAILED {r.get('error')}"
    m = r["metrics"]
    com = A._com_run(r)
    s = (f"{e.id:34s} fell={int(bool(m['fell']))} band={A._fmt(com['convergence_s'])} "
         f"err=[{A._fmt(com['error_cm'][0])}, {A._fmt(com['error_cm'][1])}] "
         f"cal={com.get('calibration')}")
    if cfg.payload.mass > 0:
        pc = A.payload_case(r, cfg)
        s += (f" | {cfg.payload.mass:5.1f} kg id={A._fmt(pc.get('identified_kg'), '.1f')} "
              f"err%={A._fmt(pc.get('error_pct'), '.1f')} pos={A._fmt(pc.get('position_error_cm'))}"
              f" lat={A._fmt(pc.get('detection_delay_s'))}/"
              f"{A._fmt(pc.get('unload_detection_delay_s'))} "
              f"mcal={A._fmt(pc.get('mass_calibration'))}")
    ev = " ".join(f"{x['kind'][0]}@{x['time_s']:.2f}" for x in m.get("events") or [])
    fe = len(m.get("false_events") or [])
    return s + f" | ev[{ev}] false={fe}"


def summarize(exps: list[Experiment], results: dict[str, dict], extra: list[str]) -> None:
    """Print a line per run and the wrench criteria's (d) checks per group of runs."""
    cfgs = {e.id: dataclasses.replace(e, overrides=(*e.overrides, *extra)).config()
            for e in exps}
    for e in exps:
        print(_line(e, results[e.id], cfgs[e.id]))
    groups: dict[str, list[Experiment]] = {}
    for e in exps:
        key = (e.base.split("-pyl")[0] + "-pyl" if "-pyl" in e.base else
               "vew" if e.base.startswith("vew-") else
               e.base.split("-com")[0] + "-com" if e.base.startswith(("ho-com", "tune-com"))
               else e.base.split("-force")[0] + "-force" if "-force" in e.base else e.base)
        groups.setdefault(f"{key}.{e.column}", []).append(e)
    checks = []
    for key, runs in groups.items():
        res = [results[e.id] for e in runs]
        if any(cfgs[e.id].payload.mass > 0 for e in runs):
            cases = [A.payload_case(results[e.id], cfgs[e.id]) for e in runs]
            checks += A._wrench_payload_checks(cases, key, "V-E", "tuning")[1]
        if "pendulum" in key or "push" in key:
            checks += A._wrench_impact_checks(key, res)
        else:
            checks += A._wrench_com_checks("V-A", [A._com_run(r) for r in res], key, "tuning")
    print()
    for c in checks:
        ok = {True: "yes", False: "NO ", None: "n/a"}[c["ok"]]
        print(f"{ok} {c['claim']}: {c['ours']}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sets", nargs="+")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--heldout", action="store_true", help="allow the held-out groups")
    ap.add_argument("--out", help="write the results here (JSON)")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",")]
    exps: list[Experiment] = []
    for name in a.sets:
        if (name.startswith("heldout") or name.startswith("ho150f")) and not a.heldout:
            sys.exit(f"{name}: a held-out group; pass --heldout (only once tuning is done)")
        if name in GROUPS:
            exps += GROUPS[name](seeds)
        else:
            tune = (_tune_runs("com", seeds) + _tune_runs("pyl", seeds)
                    + _tune_runs("small", seeds))
            sel = [e for e in (*PLAN, *tune) if name in (e.id, e.base)]
            if not sel:
                sys.exit(f"{name}: neither a group ({', '.join(GROUPS)}) nor a run / case id")
            exps += sel
    print(f"{len(exps)} runs, {sum(e.duration for e in exps):.0f} s simulated; extra {a.set}",
          flush=True)
    t0 = time.perf_counter()
    work = [(e, tuple(a.set)) for e in exps]
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as pool:
            out = list(pool.map(_run, work))
    else:
        out = [_run(w) for w in work]
    results = {e.id: r for e, r in zip(exps, out)}
    print(f"ran in {time.perf_counter() - t0:.0f} s", flush=True)
    summarize(exps, results, a.set)
    if a.out:
        def plain(x):
            if isinstance(x, np.ndarray):
                return x.tolist()
            if isinstance(x, dict):
                return {k: plain(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [plain(v) for v in x]
            return x
        with open(a.out, "w") as f:
            json.dump(nan_to_none(plain({"extra": a.set, "results": results})), f)


if __name__ == "__main__":
    main()
