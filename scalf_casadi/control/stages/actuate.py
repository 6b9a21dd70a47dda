"""``controller_actuate``: the MPC's new forces (if solved) -> stance torques
tau = -J^T R_WB^T F (forces held between solves), the swing torques' lead compensation of the
actuator lag, torque limits."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import AUX, CTRL_PARAMS, MEMORY
from scalf_casadi.conventions import N_LEGS, TROT_PAIRS
from scalf_casadi.estimation.terrain import terrain_rotation


def _swing_lead(tau_free, state, stance, safe_stop, P) -> tuple[ca.SX, ca.SX]:
    """Lead compensation of a first-order actuator lag on the swing-leg torques.

    The actuator's lag ``T = lead_lag`` is, per tick ``dt``, ``y[k] = a y[k-1] + (1 - a) u[k]``
    with ``a = exp(-dt / T)``. The lead ``D(z) = (1 - b) (1 - a z^-1) / ((1 - a) (1 - b z^-1))``,
    ``b = exp(-dt / T_e)`` with ``T_e = lead_target``, cancels that pole: actuator and lead
    together are the lag ``(1 - b) / (1 - b z^-1)`` of time constant ``T_e``. Split into a
    low-pass ``l[k] = l[k-1] + (1 - b) (u[k] - l[k-1])`` (state ``swing_lead``):
    ``out = u + g (u - l)``, ``g = (a - b) / (b (1 - a))`` (about ``T / T_e - 1``).
    Applied to swing legs only (stance torques come from the MPC forces, which step at every
    solve), not during the safe stop; ``T <= T_e`` leaves the torques unchanged, bit for bit.
    Returns (torques (12,), new state (12,)), N m.
    """
    T, Te = P["lead_lag"], P["lead_target"]
    on = T > Te
    a = ca.exp(-P["dt"] / ca.fmax(T, 1e-6))
    b = ca.exp(-P["dt"] / ca.fmax(Te, 1e-6))
    lp = state + (1 - b) * (tau_free - state)
    gain = ca.if_else(on, (a - b) / (b * (1 - a)), 0)
    swing = ca.vertcat(*[ca.repmat(1 - stance[i], 3, 1) for i in range(N_LEGS)]) * (1 - safe_stop)
    out = ca.if_else(on, tau_free + swing * gain * (tau_free - lp), tau_free)
    return out, lp


def build_actuate_function() -> ca.Function:
    """``controller_actuate``: new MPC forces (if solved) -> stance torques, limits."""
    mem = ca.SX.sym("mem", MEMORY.size)
    aux = ca.SX.sym("aux", AUX.size)
    u0 = ca.SX.sym("u0", 6)
    solved = ca.SX.sym("solved")
    par = ca.SX.sym("params", CTRL_PARAMS.size)
    M, A, P = MEMORY.unpack(mem), AUX.unpack(aux), CTRL_PARAMS.unpack(par)
    is_b = M["pair"] > 0.5
    (fa, ha), (fb, hb) = TROT_PAIRS
    new = ca.SX.zeros(3 * N_LEGS)
    R_WT = terrain_rotation(M["terrain_n"])   # the MPC solved in the terrain frame T
    for leg, (src_a, src_b) in {fa: (0, None), ha: (1, None), fb: (None, 0), hb: (None, 1)}.items():
        src = src_a if src_a is not None else src_b
        f = R_WT @ u0[3 * src:3 * src + 3]
        on = is_b if src_b is not None else 1 - is_b
        new[3 * leg:3 * leg + 3] = on * f
    # solved: 1 new forces, 0 no solve this tick (hold), -1 the QP failed (fallback).
    forces = ca.if_else(solved > 0.5, new, ca.if_else(solved < -0.5, A["fallback"], M["forces"]))
    tau_swing, lead_state = _swing_lead(A["tau_free"], M["swing_lead"], A["stance"],
                                        M["safe_stop"], P)
    tau = tau_swing
    for i in range(N_LEGS):
        Mi = ca.reshape(A["force_map"][9 * i:9 * i + 9], 3, 3).T
        tau[3 * i:3 * i + 3] += A["stance"][i] * (Mi @ forces[3 * i:3 * i + 3])
    clipped = ca.sum1(ca.fabs(tau) > P["tau_max"]) > 0
    tau = ca.fmin(ca.fmax(tau, -P["tau_max"]), P["tau_max"])
    ticks = ca.if_else(ca.fabs(solved) > 0.5, 0, M["ticks_since_mpc"])
    faults = M["faults"] + ca.vertcat(0, solved < -0.5, clipped, 0)
    fields = {f.name: M[f.name] for f in MEMORY.fields}
    fields.update(forces=forces, ticks_since_mpc=ticks, faults=faults, swing_lead=lead_state,
                  tau_cmd=tau)
    mem_next = MEMORY.pack_sx(fields)
    return ca.Function("controller_actuate", [mem, aux, u0, solved, par], [mem_next, tau],
                       ["mem", "aux", "u0", "solved", "params"], ["mem_next", "tau"])
