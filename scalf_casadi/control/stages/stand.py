"""Stage ``stand``: the static distribution of a PD wrench over the scheduled stance feet
(control/stand.py): the four-foot stand before the trot (all four stand then) and the fallback
of a failed QP while trotting."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS
from scalf_casadi.control.stages import com, gait, terrain, trunk
from scalf_casadi.control.stand import distribute_wrench, stand_wrench
from scalf_casadi.conventions import N_LEGS
from scalf_casadi.layout import Field, Layout
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("stand_output", [
    Field("fallback", 3 * N_LEGS, "N", "static distribution of the weight, W"),
])


def feet_W(R_WB, p_BF) -> ca.SX:
    """(4, 3) foot positions relative to the trunk centre, W axes (rows: legs)."""
    return ca.vertcat(*[(R_WB @ p_BF[3 * i:3 * i + 3]).T for i in range(N_LEGS)])


def _body(M, s, P):
    R_WB = ca.reshape(s["trunk.R_WB"], 3, 3)
    r_W = feet_W(R_WB, s["trunk.p_BF"])
    r_com_W = R_WB @ s["com.r_com"]
    mass = s["com.m_r"] + s["com.m_pyl"]
    wrench = stand_wrench(s["terrain.rpy_err"], s["trunk.w_W"], s["trunk.p_W"], s["trunk.v_W"],
                          P["height"], mass, P["stand_kp"], P["stand_kd"], P["stand_kp_rot"],
                          P["stand_kd_rot"])
    static_forces = distribute_wrench(r_W - ca.repmat(r_com_W.T, N_LEGS, 1), s["gait.stance"],
                                      wrench)
    return {}, dict(fallback=static_forces)


STAGE = Stage(
    "stand", "static distribution of a PD wrench over the stance feet (stand, QP fallback)", "",
    _body, outputs=OUTPUTS,
    inputs=signals("stand_inputs", [
        ("gait", gait.OUTPUTS, ["stance"]),
        ("trunk", trunk.OUTPUTS, ["R_WB", "w_W", "p_W", "v_W", "p_BF"]),
        ("terrain", terrain.OUTPUTS, ["rpy_err"]),
        ("com", com.STAGE.outputs, ["r_com", "m_pyl", "m_r"])]),
    params=pick(CTRL_PARAMS, "stand_params", ["height", "stand_kp", "stand_kd", "stand_kp_rot",
                                              "stand_kd_rot"]))
