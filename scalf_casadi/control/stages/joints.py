"""Stage ``joints``: joint velocities (sensors or the filtered difference of the angles) and
the joint accelerations of eq. 20's tau_leg (estimation/joint_velocity.py)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.control.stages import inputs
from scalf_casadi.conventions import N_JOINTS
from scalf_casadi.estimation.joint_velocity import difference_velocity
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("joints_output", [
    Field("dq", N_JOINTS, "rad/s", "the selected joint velocities"),
    Field("ddq", N_JOINTS, "rad/s^2", "filtered difference of the selected joint velocities"),
])


def _body(M, s, P):
    S = SENSORS.unpack(s["inputs.sensors"])
    dt = P["dt"]
    dq_diff = difference_velocity(S["q"], M["q_prev"], M["dq_est"], dt,
                                  P["joint_velocity_cutoff"], M["t"] < 0.5 * dt)
    dq = ca.if_else(P["joint_velocity_difference"] > 0.5, dq_diff, S["dq"])
    # Sensing only (the feed-forward keeps ddq = 0): the joint accelerations by a filtered
    # difference of dq, M(q) ddq added to tau_leg (the swing leg's inertial torque, the stance
    # leg's touchdown deceleration; docs/robots.md).
    ddq = difference_velocity(dq, M["dq_sel_prev"], M["ddq_est"], dt, P["ddq_cutoff"],
                              M["t"] < 0.5 * dt)
    return (dict(q_prev=S["q"], dq_est=dq_diff, dq_sel_prev=dq, ddq_est=ddq),
            dict(dq=dq, ddq=ddq))


STAGE = Stage(
    "joints", "joint velocities (sensors or differenced angles) and accelerations", "", _body,
    outputs=OUTPUTS,
    inputs=signals("joints_inputs", [("inputs", inputs.OUTPUTS, ["sensors"])]),
    reads=pick(MEMORY, "joints_reads", ["t", "q_prev", "dq_est", "dq_sel_prev", "ddq_est"]),
    memory=pick(MEMORY, "joints_memory", ["q_prev", "dq_est", "dq_sel_prev", "ddq_est"]),
    params=pick(CTRL_PARAMS, "joints_params", ["dt", "joint_velocity_difference",
                                               "joint_velocity_cutoff", "ddq_cutoff"]))
