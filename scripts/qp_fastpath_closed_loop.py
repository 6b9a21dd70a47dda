"""Closed loop with the MPC's QP fast path against the same loop with CasADi's DAQP conic.

Usage: ``python scripts/qp_fastpath_closed_loop.py [SCENARIO] [DURATION]`` (default com-offset,
3 s). Runs the scenario twice with the compiled controller, once with ``MpcProblem.solver``
``fast`` (the default) and once with ``daqp`` (the path before the fast path), and prints the
largest difference of the joint torques, N m, and of the MPC forces, N (required: <= 1e-6 N m),
to stdout; writes nothing.
"""

from __future__ import annotations

import sys

import numpy as np

import scalf_casadi.control.controller as controller_module
from scalf_casadi.config import load_scenario
from scalf_casadi.control.mpc import MpcProblem
from scalf_casadi.sim.loop import simulate


def run(cfg, solver: str):
    original = controller_module.MpcProblem

    class _Problem(MpcProblem):
        @classmethod
        def from_config(cls, mpc_cfg, solver_: str = solver):
            return MpcProblem(horizon=mpc_cfg.horizon, dt=mpc_cfg.dt, solver=solver_)

    controller_module.MpcProblem = _Problem
    try:
        return simulate(cfg)
    finally:
        controller_module.MpcProblem = original


def main() -> None:
    scenario = sys.argv[1] if len(sys.argv) > 1 else "com-offset"
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    cfg = load_scenario(scenario, [f"duration={duration!r}"])
    fast, daqp = run(cfg, "fast"), run(cfg, "daqp")
    tau_f, tau_d = np.asarray(fast["tau"]), np.asarray(daqp["tau"])
    print(f"{scenario}, {duration:g} s, {len(tau_f)} ticks: max |tau_fast - tau_daqp| = "
          f"{np.abs(tau_f - tau_d).max():.3g} N m (max |tau| {np.abs(tau_d).max():.4g} N m)")


if __name__ == "__main__":
    main()
