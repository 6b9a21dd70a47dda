"""Stage ``terrain``: the ground plane through the stance feet (estimation/terrain.py) and the
frames on it. The swing legs, the landing points and the MPC work in the terrain frame T (z
along the normal, R_WT = Ry(beta) Rx(alpha)) and its heading frame Ht = T turned by the trunk's
yaw in T; on flat ground (n = e_z) T = W and Ht = H."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.control.stages import contact, trunk
from scalf_casadi.estimation.terrain import terrain_angles, terrain_rotation, terrain_step
from scalf_casadi.layout import Field, Layout
from scalf_casadi.rotations import rot_to_rpy, rot_z
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("terrain_output", [
    Field("n", 3, "1", "estimated unit normal of the ground plane, W"),
    Field("angles", 2, "rad", "alpha, beta of eq. 1 from that normal"),
    Field("R_WT", 9, "1", "terrain frame T in W (column-major)"),
    Field("R_TH", 9, "1", "heading frame on the terrain Ht in T (column-major)"),
    Field("R_WH", 9, "1", "Ht in W (column-major)"),
    Field("R_HB", 9, "1", "B in Ht (column-major)"),
    Field("v_H", 3, "m/s", "trunk velocity, Ht"),
    Field("w_T", 3, "rad/s", "angular velocity, T"),
    Field("rpy_err", 3, "rad", "attitude error against the trunk reference, about T"),
])


def _body(M, s, P):
    R_WB = ca.reshape(s["trunk.R_WB"], 3, 3)
    v_W, rpy = s["trunk.v_W"], s["trunk.rpy"]
    p_BF = ca.reshape(s["trunk.p_BF"], 3, 4).T
    ter = terrain_step(M["terrain_n"], M["terrain_feet"], M["terrain_p"], M["terrain_ready"],
                       v_W, R_WB, p_BF, s["contact.trust"], P["dt"], P["foot_radius"],
                       P["terrain_tau"], P["terrain_estimate"])
    alpha, beta = terrain_angles(ter.n)
    R_WT = terrain_rotation(ter.n)
    rpy_T = rot_to_rpy(R_WT.T @ R_WB)          # trunk attitude about the terrain
    R_TH = rot_z(rpy_T[2])
    R_WH = R_WT @ R_TH                          # Ht: the heading frame on the terrain
    R_HB = R_WH.T @ R_WB
    # Trunk reference: parallel to the terrain (follow 1) or level in W (follow 0), as roll and
    # pitch about T; the MPC and the stand see the attitude error against it.
    rp_level = rot_to_rpy(R_WT.T @ rot_z(rpy[2]))[0:2]
    rpy_err = ca.vertcat(rpy_T[0] - (1 - P["follow_roll"]) * rp_level[0],
                         rpy_T[1] - (1 - P["follow_pitch"]) * rp_level[1], rpy_T[2])
    return (dict(terrain_n=ter.n, terrain_feet=ter.feet, terrain_p=ter.p,
                 terrain_ready=ter.ready),
            dict(n=ter.n, angles=ca.vertcat(alpha, beta), R_WT=R_WT, R_TH=R_TH, R_WH=R_WH,
                 R_HB=R_HB, v_H=R_WH.T @ v_W, w_T=R_WT.T @ s["trunk.w_W"], rpy_err=rpy_err))


STAGE = Stage(
    "terrain", "ground plane through the stance feet; terrain and heading frames",
    "eq. 1 (G(alpha, beta))", _body, outputs=OUTPUTS,
    inputs=signals("terrain_inputs", [
        ("trunk", trunk.OUTPUTS, ["R_WB", "rpy", "w_W", "v_W", "p_BF"]),
        ("contact", contact.OUTPUTS, ["trust"])]),
    reads=pick(MEMORY, "terrain_reads", ["terrain_n", "terrain_feet", "terrain_p",
                                         "terrain_ready"]),
    memory=pick(MEMORY, "terrain_memory", ["terrain_n", "terrain_feet", "terrain_p",
                                           "terrain_ready"]),
    params=pick(CTRL_PARAMS, "terrain_params", ["dt", "foot_radius", "terrain_tau",
                                                "terrain_estimate", "follow_roll",
                                                "follow_pitch"]))
