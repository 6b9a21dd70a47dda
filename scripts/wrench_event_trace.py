"""Trace of the wrench estimator's event test in one run (a diagnostic; prints, and writes
``--out`` if given).

Usage: PYTHONPATH=$PWD python scripts/wrench_event_trace.py RUN_ID [--set K=V ...] [--out F.npz]

RUN_ID: a run id of the report's plan or of scripts/wrench_subset.py's tuning draws. Records per
tick the controller's wrench memory (WRENCH_MEMORY: cusum, suspect, e_base, ...) and the estimate
channels (innov_z, chi2), next to the log's truth (``truth_m_pyl``: diagnosis only), and prints
the events and the suspicions raised (time, sign, CUSUM, truth). The run is the loop of
``scalf run`` (:func:`~scalf_casadi.sim.closed_loop.run_loop` over
:func:`~scalf_casadi.sim.backends.python_backends`) with an observer that reads the controller's
memory after each tick. Output: stdout; ``--out``: an ``.npz`` with one array per traced signal.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from scalf_casadi.control.controller import ESTIMATE, MEMORY
from scalf_casadi.estimation.wrench import WRENCH_MEMORY
from scalf_casadi.sim.backends import python_backends
from scalf_casadi.sim.closed_loop import run_loop, substeps_of
from scalf_casadi.sim.log import RunLog


def trace(exp, extra=()):
    cfg = dataclasses.replace(exp, overrides=(*exp.overrides, *extra)).config()
    plant, ctrl = python_backends(cfg)
    substeps = substeps_of(cfg)
    log = RunLog(capacity=int(round(cfg.duration / (substeps * cfg.plant.timestep))))
    log.meta.update(plant_realism=bool(plant.realistic))

    rows = []
    ws, est_s = MEMORY.slice("wrench"), ESTIMATE.slice("wrench_innov_z")
    chi_s = ESTIMATE.slice("wrench_chi2")

    def obs(tick):
        rows.append(np.concatenate([[tick.t_end], np.asarray(ctrl.mem)[ws],
                                    tick.estimate[est_s], tick.estimate[chi_s]]))

    log = run_loop(cfg, plant, ctrl, log, [obs], substeps=substeps)
    a = np.array(rows)
    W = {f.name: a[:, 1 + WRENCH_MEMORY.slice(f.name).start:1 + WRENCH_MEMORY.slice(f.name).stop]
         for f in WRENCH_MEMORY.fields}
    W["t"] = a[:, 0]
    W["innov_z"] = a[:, -2]
    W["chi2"] = a[:, -1]
    n = min(len(W["t"]), log.n)
    W["truth_m_pyl"] = np.asarray(log["truth_m_pyl"])[:n]
    W["event"] = np.asarray(log["wrench_event"])[:n]
    W["event_time"] = np.asarray(log["wrench_event_time"])[:n]
    W["wrench_m"] = np.asarray(log["wrench_m"])[:n]
    W["stance"] = np.asarray(log["stance"])[:n]
    return {k: v[:n] for k, v in W.items()}, cfg


def main(argv=None):
    from scripts.wrench_subset import PLAN, _tune_runs
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    seeds = [0, 1, 2, 3, 4]
    sel = [e for e in (*PLAN, *_tune_runs("pyl", seeds)) if e.id == a.run]
    if not sel:
        sys.exit(f"{a.run}: no such run")
    W, cfg = trace(sel[0], a.set)
    t = W["t"]
    print(f"payload {cfg.payload.mass} kg load {cfg.payload.load_time} unload "
          f"{cfg.payload.unload_time}")
    for k in np.flatnonzero(W["event"] > 0):
        print(f"event {int(W['event'][k])} at {t[k]:.3f} onset {W['event_time'][k]:.3f} "
              f"m={W['wrench_m'][k]:.1f} truth_pyl={W['truth_m_pyl'][k]:.1f}")
    s = W["suspect"][:, 0]
    for k in np.flatnonzero(np.diff(s) != 0) + 1:
        print(f"suspect {s[k - 1]:+.0f}->{s[k]:+.0f} at {t[k]:.3f} onset "
              f"{W['suspect_onset'][k, 0]:.3f} m={W['m'][k, 0]:.1f} "
              f"sigma_m={np.sqrt(W['P_m'][k, 0]):.2f} truth={W['truth_m_pyl'][k]:.1f}")
    if a.out:
        np.savez(a.out, **W)


if __name__ == "__main__":
    main()
