"""Stage ``gait``: the trot clock, shifted ahead after a lateral strike (control/gait.py)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.gait import strike_shift, trot_phase
from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.control.stages import inputs
from scalf_casadi.conventions import N_LEGS
from scalf_casadi.layout import Field, Layout
from scalf_casadi.rotations import quat_to_rot, rot_z
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("gait_output", [
    Field("t", 1, "s", "controller time since start"),
    Field("stance", N_LEGS, "1", "legs standing by schedule"),
    Field("trotting", 1, "1", "1 while trotting, 0 while standing on four feet"),
    Field("pair", 1, "", "standing pair (0 A, 1 B; -1 four feet)"),
    Field("t_switch", 1, "s", "time until the standing pair lifts off (T/2 while standing)"),
    Field("t_swing", 1, "s", "time elapsed in the current swing of the other pair"),
    Field("touchdown", 1, "1", "1 at the tick a new pair touches down"),
])


def start_attitude(att_quat, quat, attitude_filter):
    """R_WB at the start of the tick: the attitude filter's of the last tick, or the IMU's."""
    return quat_to_rot(ca.if_else(attitude_filter > 0.5, att_quat, quat))


def _body(M, s, P):
    S = SENSORS.unpack(s["inputs.sensors"])
    cmd = s["inputs.command"]
    dt, period = P["dt"], P["period"]
    t = M["t"] + dt
    R_pre = start_attitude(M["att_quat"], S["quat"], P["attitude_filter"])
    # Trot clock, shifted ahead after a lateral strike (control/gait.py; the last tick's velocity
    # estimate in the heading frame of the current attitude).
    gait0 = trot_phase(t, period, P["stand_time"], M["gait_shift"])
    yaw_pre = ca.atan2(R_pre[1, 0], R_pre[0, 0])
    v_err_y = (rot_z(yaw_pre).T @ M["v"])[1] - cmd[1]
    gait_shift = strike_shift(M["gait_shift"], gait0.trotting, gait0.t_switch, gait0.t_swing,
                              v_err_y, P["strike_error"], P["strike_swing_min"],
                              P["strike_remaining"])
    gait = trot_phase(t, period, P["stand_time"], gait_shift)
    touchdown = ca.logic_and(gait.trotting, gait.pair != M["pair"])
    return (dict(t=t, gait_shift=gait_shift, pair=gait.pair),
            dict(t=t, stance=gait.stance, trotting=gait.trotting, pair=gait.pair,
                 t_switch=gait.t_switch, t_swing=gait.t_swing, touchdown=touchdown))


STAGE = Stage(
    "gait", "trot schedule; the clock jumps ahead after a lateral strike", "", _body,
    outputs=OUTPUTS,
    inputs=signals("gait_inputs", [("inputs", inputs.OUTPUTS, ["sensors", "command"])]),
    reads=pick(MEMORY, "gait_reads", ["t", "gait_shift", "pair", "v", "att_quat"]),
    memory=pick(MEMORY, "gait_memory", ["t", "gait_shift", "pair"]),
    params=pick(CTRL_PARAMS, "gait_params", ["dt", "period", "stand_time", "attitude_filter",
                                             "strike_error", "strike_swing_min",
                                             "strike_remaining"]))
