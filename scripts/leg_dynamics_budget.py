"""How large are the terms the controller's leg dynamics neglects (prototype)?

Runs a scenario in closed loop and, at every tick, evaluates ``leg_dynamics`` at the sensor
frame's state with the joint and trunk angular accelerations of that same MuJoCo step (qacc)
and without them (what the controller does), and maps the difference to a foot force
``J^-T d_tau`` (B axes). Also closes eq. 20 with the full model against MuJoCo's contact forces.
Usage: ``PYTHONPATH=$PWD python scripts/leg_dynamics_budget.py [--set KEY=VALUE ...]``. Prints the
force errors per foot and the neglected torque (stdout; writes nothing; quoted in
``scalf_casadi/models/scalf3/README.md``, "Prototype variant").
"""

from __future__ import annotations

import argparse
import sys

import mujoco
import numpy as np

from scalf_casadi import conventions
from scalf_casadi.config import load_scenario
from scalf_casadi.kinematics.leg import contact_forces_from_torques
from scalf_casadi.kinematics.leg_dynamics import leg_dynamics_function
from scalf_casadi.kinematics.robot import robot_description
from scalf_casadi.signals import SENSORS
from scalf_casadi.sim.loop import simulate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="trot-forward")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--cutoff-hz", type=float, default=100.0,
                    help="low-pass of the differenced joint velocities")
    args = ap.parse_args(argv)
    cfg = load_scenario(args.scenario, ["robot.variant=prototype", "duration=6", *args.set])
    robot = robot_description(cfg)
    f_dyn = leg_dynamics_function(robot)
    f_con = contact_forces_from_torques(robot, damping=0.0)
    rows = []
    dt = cfg.plant.timestep
    alpha = 1.0 - np.exp(-2 * np.pi * args.cutoff_hz * dt)
    prev = {}

    def observer(plant) -> None:
        m, d = plant.model, plant.data
        S = SENSORS.unpack(plant.sensors())
        # filtered difference of the sensed joint velocities and gyro (one tick late)
        x = np.concatenate([S["dq"], S["gyro"]])
        if "x" in prev:
            prev["a"] = prev["a"] + alpha * ((x - prev["x"]) / dt - prev["a"])
        else:
            prev["a"] = np.zeros_like(x)
        prev["x"] = x
        if d.time < 1.5:
            return
        dofs = [m.jnt_dofadr[m.joint(n).id] for n in conventions.JOINT_NAMES]
        ddq, dw = d.qacc[dofs], d.qacc[3:6]
        full = np.array(f_dyn(S["q"], S["dq"], ddq, S["gyro"], dw, S["acc"])).ravel()
        ctrl = np.array(f_dyn(S["q"], S["dq"], 0 * ddq, S["gyro"], 0 * dw, S["acc"])).ravel()
        F_full = np.array(f_con(S["q"], S["tau"] - full)).reshape(4, 3)
        F_ctrl = np.array(f_con(S["q"], S["tau"] - ctrl)).reshape(4, 3)
        F_none = np.array(f_con(S["q"], S["tau"])).reshape(4, 3)
        diff = np.array(f_dyn(S["q"], S["dq"], prev["a"][:12], S["gyro"], prev["a"][12:],
                              S["acc"])).ravel()
        F_diff = np.array(f_con(S["q"], S["tau"] - diff)).reshape(4, 3)
        fz = plant.foot_forces_z()
        rows.append(np.concatenate([fz, F_full[:, 2], F_ctrl[:, 2], F_none[:, 2], F_diff[:, 2],
                                    np.abs(full - ctrl).reshape(4, 3).max(axis=1)]))

    log = simulate(cfg, observer=observer)
    R = np.array(rows)
    fz, full, ctrl, none, diff, dtau = (R[:, 4 * i:4 * i + 4] for i in range(6))
    stance = fz > 200.0
    swing = fz == 0.0
    # settled stance: in contact for at least 60 ms (the touchdown impact is over)
    since = np.zeros_like(fz)
    for k in range(1, len(fz)):
        since[k] = np.where(fz[k] > 0, since[k - 1] + 1, 0)
    settled = stance & (since * dt >= 0.06)
    print(f"{cfg.name} prototype, fell={log.meta['fell']}, {len(R)} ticks after 1.5 s "
          f"(stance: MuJoCo fz > 200 N; swing: no contact)")
    for name, est in (("full RNEA (true ddq, dw)", full), ("controller (ddq = dw = 0)", ctrl),
                      ("none (plain J^-T tau)", none),
                      (f"filtered difference {args.cutoff_hz:g} Hz", diff)):
        e_st, e_sw, e_se = (est - fz)[stance], (est - fz)[swing], (est - fz)[settled]
        print(f"  {name:28s} fz error stance rms {np.sqrt(np.mean(e_st ** 2)):7.1f} N, mean "
              f"{np.mean(e_st):7.1f} N | settled stance rms {np.sqrt(np.mean(e_se ** 2)):6.1f} "
              f"N, mean {np.mean(e_se):6.1f} N | swing rms {np.sqrt(np.mean(e_sw ** 2)):7.1f} N, mean "
              f"{np.mean(e_sw):6.1f} N")
    print(f"  neglected ddq/dw torque: settled stance p50 {np.median(dtau[settled]):.2f} p99 "
          f"{np.percentile(dtau[settled], 99):.2f} N m; swing p50 {np.median(dtau[swing]):.2f} "
          f"p99 {np.percentile(dtau[swing], 99):.2f} N m (max over the leg's joints)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
