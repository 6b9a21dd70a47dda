"""Shares of the wrench estimator's errors within 1 and 2 reported sigmas, from the runs of
``scripts/wrench_sigma_runs.py``, computed by sim/metrics.py's ``calibration_metrics`` (the
figures metrics.json reports).

Per run kind (a folder OUT/<kind>): per seed the share pooled over that seed's runs (every judged
sample of every case), per axis for the CoM; then the median and the range over the seeds (the
goal: 50-90 % within 1 sigma, >= 90 % within 2). With ``--model K_C S_C K_M
S_M`` the sigmas are rebuilt from the logged ones as a candidate reported sigma
sqrt(K^2 P + S^2) (P the filter's variance: the logged sigma^2 minus the floor the runs were
made with, ``--floor``), so a candidate can be judged on the tuning runs before it is built.
The payload's errors are judged against the sigma of the payload m - m_base (``--mass-sigma
payload``, ``wrench_sigma_pyl``) or, as before that was reported, of the mass m (``mass``).
Runs made with ``--set controller.wrench.sigma_scale=[1.0, 1.0] --set
controller.wrench.sigma_floor=[0.0, 0.0]`` log the filters' own sigmas (``--floor 0 0``).

    PYTHONPATH=$PWD python scripts/wrench_sigma_shares.py OUT [--kinds tuning,heldout-com,...]
        [--model K_C S_C K_M S_M] [--floor 2.0 0.003] [--mass-sigma payload|mass]
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from wrench_sigma_runs import runs

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.log import RunLog
from scalf_casadi.sim.metrics import (
    COM_BAND_M,
    COM_CHANGE_M,
    MASS_SETTLE_S,
    _settled_since,
    payload_sigma,
)


def _judged(log: RunLog, cfg) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Masks of the samples calibration_metrics judges (CoM, mass), or None."""
    t = log["t"]
    err = np.abs(log["est_com"] - log["truth_com"])
    true = log["truth_com"]
    moved = np.flatnonzero(np.any(np.abs(np.diff(true, axis=0)) > COM_CHANGE_M, axis=1))
    t_change = float(t[moved[-1] + 1]) if moved.size else 0.0
    conv = _settled_since(t, err, COM_BAND_M, t_change)
    wc = t >= t_change + conv if np.isfinite(conv) else None
    wm = None
    if cfg.payload.mass > 0:
        m = log["truth_m_pyl"]
        ch = np.flatnonzero(np.abs(np.diff(m)) > 1e-6)
        wm = t >= (float(t[ch[-1] + 1]) if ch.size else 0.0) + MASS_SETTLE_S
    return wc, wm


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--kinds", default="tuning,tuning-payload,heldout-com,heldout-payload")
    p.add_argument("--model", nargs=4, type=float, default=None)
    p.add_argument("--floor", nargs=2, type=float, default=(2.0, 0.003))
    p.add_argument("--mass-sigma", choices=("payload", "mass"), default="payload",
                   help="the payload's errors against the sigma of the payload m - m_base "
                        "(wrench_sigma_pyl, m_base's error included; default) or of the mass m "
                        "(wrench_sigma_m, the reported sigma before wrench_sigma_pyl)")
    a = p.parse_args()
    for kind in a.kinds.split(","):
        folder = Path(a.out) / kind
        if not folder.is_dir():
            continue
        cfgs = {rid: (sc, ov) for rid, sc, ov in runs(kind, tuple(range(100)))}
        # per seed: pooled counts [within 1, within 2, n] for c_x, c_y and the mass
        pooled: dict[int, np.ndarray] = defaultdict(lambda: np.zeros((3, 3)))
        per_run = []
        for f in sorted(folder.glob("*.npz")):
            rid = f.stem
            sc, ov = cfgs[rid]
            cfg = load_scenario(sc, ov)
            with np.load(f) as z:
                data = {k: z[k] for k in z.files if k != "fell"}
            log = RunLog._from_arrays(data, {}, {})
            sc_ = log["wrench_sigma_com"]
            sm_ = payload_sigma(log) if a.mass_sigma == "payload" else log["wrench_sigma_m"]
            if a.model is not None:
                kc, s_c, km, s_m = a.model
                pc = np.maximum(sc_ ** 2 - a.floor[1] ** 2, 0.0)
                pm = np.maximum(sm_ ** 2 - a.floor[0] ** 2, 0.0)
                sc_ = np.sqrt(kc ** 2 * pc + s_c ** 2)
                sm_ = np.sqrt(km ** 2 * pm + s_m ** 2)
            wc, wm = _judged(log, cfg)
            seed = int(re.search(r"\.s(\d+)$", rid).group(1))
            row = []
            if wc is not None:
                e = np.abs(log["est_com"] - log["truth_com"])[wc]
                for i in range(2):
                    pooled[seed][i] += [np.sum(e[:, i] < sc_[wc, i]),
                                        np.sum(e[:, i] < 2 * sc_[wc, i]), e.shape[0]]
                    row.append(np.mean(e[:, i] < sc_[wc, i]))
            if wm is not None and np.any(wm):
                e = np.abs(log["est_m_pyl"] - log["truth_m_pyl"])[wm]
                pooled[seed][2] += [np.sum(e < sm_[wm]), np.sum(e < 2 * sm_[wm]), e.size]
            per_run.append((rid, row))
        print(f"== {kind}: {len(per_run)} runs, seeds {sorted(pooled)}")
        for j, what in enumerate(("c_x", "c_y", "mass")):
            s1 = [c[j, 0] / c[j, 2] for c in pooled.values() if c[j, 2] > 0]
            s2 = [c[j, 1] / c[j, 2] for c in pooled.values() if c[j, 2] > 0]
            if not s1:
                continue
            print(f"  {what}: within 1 sigma median {100 * np.median(s1):.0f} %, seeds "
                  f"{100 * min(s1):.0f}-{100 * max(s1):.0f} % (per seed "
                  f"{', '.join(f'{100 * v:.0f}' for v in s1)}); within 2 sigma median "
                  f"{100 * np.median(s2):.0f} %, worst {100 * min(s2):.0f} % (per seed "
                  f"{', '.join(f'{100 * v:.0f}' for v in s2)})")


if __name__ == "__main__":
    main()
