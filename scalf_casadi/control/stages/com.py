"""Stage ``com``: the CoM and mass the controller uses, from the estimator ``com_method``
selects (0 paper: eq. 17-24, 1 wrench; the if_else keeps the paper's values bit for bit).

The wrench estimator's values reach the MPC only with ``adapt_com`` (else the nominal CoM
[0, 0, c_z]) and ``identify_payload`` (else the nominal mass ``trunk_mass``, no payload); both
estimators run whatever (logs, the estimate's fields).
"""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS
from scalf_casadi.estimation.mass_com import MASS_COM
from scalf_casadi.estimation.paper import PAPER_STAGE
from scalf_casadi.estimation.wrench import WRENCH_STAGE
from scalf_casadi.stage import Stage, pick, signals


def _body(M, s, P):
    use_wrench = P["com_method"] > 0.5
    wr_com = ca.if_else(P["adapt_com"] > 0.5, s["wrench.r_com"],
                        ca.vertcat(0, 0, P["wrench_c_z"]))
    wr_ident = P["identify_payload"] > 0.5
    r_com_B = ca.if_else(use_wrench, wr_com, s["paper.r_com"])
    m_r = ca.if_else(use_wrench, ca.if_else(wr_ident, s["wrench.m_r"], P["trunk_mass"]),
                     s["paper.m_r"])
    m_pyl = ca.if_else(use_wrench, ca.if_else(wr_ident, s["wrench.m_pyl"], 0),
                       s["paper.m_pyl"])
    return {}, dict(r_com=r_com_B, m_pyl=m_pyl, m_r=m_r)


STAGE = Stage(
    "com", "CoM and mass used by the controller: the selected estimator's", "", _body,
    outputs=MASS_COM,
    inputs=signals("com_inputs", [(PAPER_STAGE.name, PAPER_STAGE.outputs, MASS_COM.names),
                                  (WRENCH_STAGE.name, WRENCH_STAGE.outputs, MASS_COM.names)]),
    params=pick(CTRL_PARAMS, "com_params", ["com_method", "adapt_com", "identify_payload",
                                            "wrench_c_z", "trunk_mass"]))
