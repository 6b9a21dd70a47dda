"""The paper's CoM and mass estimator (eq. 17, 19-24) as one stage of ``controller_sense``.

- CoM, eq. 17 (c_y from the lateral velocity and acceleration errors) and eq. 19-22 (c_x from
  the front/hind vertical force difference of the stance pair): :mod:`~scalf_casadi.estimation.com`.
- Robot mass m_r while standing, load / unload detection on half-cycle force means, and the
  payload's mass by eq. 23-24 (or by its vertical impulse): :mod:`~scalf_casadi.estimation.payload`.

The ground forces come from eq. 20 (J^-T of the measured torques, the legs' own dynamics
removed), computed by the tick's ``legs`` stage. Same interface as the wrench estimator
(:mod:`~scalf_casadi.estimation.wrench`): its own memory (:data:`PAPER_MEMORY`) and parameters
(:data:`PAPER_PARAMS`), out :data:`~scalf_casadi.estimation.mass_com.MASS_COM` and its
diagnostics (:data:`PAPER_DIAGNOSTICS`).
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca

from scalf_casadi.conventions import GRAVITY, N_LEGS, TROT_PAIRS
from scalf_casadi.estimation.com import WINDOW_MAX, clamp_com, update_c_x, update_c_y
from scalf_casadi.estimation.mass_com import MASS_COM, TICK_PARAMS
from scalf_casadi.estimation.payload import (
    COLLECTING,
    HALF_CYCLES,
    IDLE,
    SETTLING,
    cycle_settled,
    cycles_c_old,
    eq24_solution,
    eq24_terms,
    half_cycle_count,
    half_cycle_update,
    settled_trigger,
)
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import COMMAND, SENSORS
from scalf_casadi.stage import Stage, pick

PAPER_MEMORY = Layout("paper_memory", [
    Field("r_com", 3, "m", "CoM offset estimate, B"),
    Field("m_pyl", 1, "kg", "payload mass estimate"),
    Field("com_window", WINDOW_MAX, "1", "eq. 21 ring buffer of S_flag"),
    Field("com_index", 1, "", "next slot of the ring buffer"),
    Field("com_n", 1, "count", "N_{k-1} of eq. 21-22"),
    Field("m_r", 1, "kg", "robot mass m_r (measured while standing)"),
    Field("m_r_sum", 1, "N", "sum of total vertical force over the stand window"),
    Field("m_r_count", 1, "ticks", "samples in m_r_sum"),
    Field("fz_sum", 1, "N", "sum of total vertical force over the current half-cycle"),
    Field("fz_count", 1, "ticks", "samples in fz_sum"),
    Field("force_mass", 1, "kg", "mean total vertical force / g of the last half-cycle"),
    Field("force_ref", 1, "kg", "force_mass after the last identification (0: use m_r)"),
    Field("detections", 1, "", "consecutive half-cycles beyond the detection threshold, "
          "signed (> 0 rises, < 0 drops)"),
    Field("pyl_state", 1, "", "0 idle, 1 settling, 2 collecting (eq. 24)"),
    Field("pyl_sign", 1, "", "+1 load, -1 unload"),
    Field("pyl_timer", 1, "s", "time since the detection"),
    Field("c_old", 2, "m", "CoM estimate before the load/unload, B"),
    Field("s_ab", 1, "kg m^2", "eq. 24 running sum m_r (c_old - c_j).(c_j - c_pyl)"),
    Field("s_aa", 1, "m^2", "eq. 24 running sum |c_j - c_pyl|^2"),
    Field("s_n", 1, "ticks", "samples in the sums"),
    Field("detected_at", 1, "s", "time of the last load/unload detection (-1 none)"),
    Field("vz_start", 1, "m/s", "vertical velocity at the start of the half-cycle"),
    Field("c_hist", 6, "m", "CoM estimate at the last three touchdowns (newest first), B"),
    Field("imp_sum", 1, "N s", "vertical impulse over the collection window (impulse mode)"),
    Field("vz_col_start", 1, "m/s", "vertical velocity when the collection started"),
    Field("m_ref", 1, "kg", "trotting average of the half-cycle masses (0: use m_r)"),
    Field("cmd_prev", 3, "m/s, rad/s", "command of the previous tick"),
    Field("cmd_steady", 1, "s", "time since the command last changed"),
    Field("stl_count", 1, "stances", "stances in a row with a settled CoM estimate (eq. 24's "
          "'settled' sampling trigger)"),
    Field("hc_sum", 2, "m", "sum of the CoM estimate over the current stance, B (eq. 24, "
          "sampling 'cycles')"),
    Field("hc_count", 1, "ticks", "samples in hc_sum"),
    Field("hc_means", 2 * HALF_CYCLES, "m", "mean CoM estimate of the last stances, newest "
          "first, [c_x, c_y] pairs, B"),
    Field("col_td", 1, "touchdowns", "touchdowns since eq. 24's samples started"),
])
"""What the paper's estimator remembers from one tick to the next (fields of the controller
memory)."""

PAPER_PARAMS = Layout("paper_params", [
    Field("adapt_com", 1, "1", "1: estimate and compensate the CoM (eq. 17-22)"),
    Field("identify_payload", 1, "1", "1: measure m_r and identify payloads (eq. 23-24)"),
    Field("k_py", 1, "1/s", "eq. 17 velocity gain"),
    Field("k_dy", 1, "s^-1 s", "eq. 17 acceleration gain"),
    Field("k_px", 1, "m/s", "eq. 22 gain on N"),
    Field("k_dx", 1, "m", "eq. 22 gain on the change of N"),
    Field("window", 1, "ticks", "eq. 21 sliding window"),
    Field("dead_zone", 2, "N", "[eta, xi] of eq. 19"),
    Field("force_threshold", 2, "N", "[F_f^th, F_h^th] of eq. 19-20"),
    Field("stance_window", 2, "1", "part of the stance phase where eq. 19 compares forces"),
    Field("steady_time", 1, "s", "eq. 19 compares forces only this long after a command change"),
    Field("pyl_samples", 1, "ticks", "n of eq. 24"),
    Field("cabin", 2, "m", "c_pyl, B"),
    Field("detect_mass", 1, "kg", "load/unload detection threshold"),
    Field("settle_time", 1, "s", "wait before sampling the CoM"),
    Field("stand_window", 1, "s", "m_r measured over the end of the stand"),
    Field("pyl_method", 1, "", "0: eq. 24 least squares on the CoM shift; 1: vertical impulse"),
    Field("pyl_start", 1, "", "0: sample after settle_time; 1: once the CoM estimate settled"),
    Field("settled_stances", 1, "stances", "settled: quiet stances in a row"),
    Field("settled_change", 1, "m", "settled: largest change of the estimate per gait cycle"),
    Field("settle_timeout", 1, "s", "settled: latest start after the detection"),
    Field("pyl_sampling", 1, "", "eq. 24 sampling: 0 'touchdown', 1 'cycles' (whole gait "
          "cycles, Sec. V-E)"),
    Field("pyl_cycles", 1, "cycles", "n of eq. 24 in whole gait cycles (sampling 'cycles')"),
    Field("old_cycles", 1, "cycles", "c_old averaged over this many whole gait cycles "
          "(sampling 'cycles')"),
    Field("detect_velocity", 1, "1", "1: the detection's half-cycle means remove the vertical "
          "momentum change (beyond the paper); 0: the plain mean"),
])
"""The paper's estimator's own parameters (fields of the controller parameters)."""

PAPER_DIAGNOSTICS = Layout("paper_diagnostics", [
    Field("contact_fz", N_LEGS, "N", "vertical ground force on each foot from J^-T tau (eq. 20)"),
    Field("s_flag", 1, "", "S_flag of eq. 19"),
    Field("force_mass", 1, "kg", "mean total vertical force / g of the last half-cycle"),
    Field("pyl_state", 1, "", "payload identification state"),
    Field("detected_at", 1, "s", "time of the last load/unload detection (-1 none)"),
])
"""What the paper's estimator reports besides :data:`MASS_COM` (the estimate, logs)."""

PAPER_INPUTS = Layout("paper_inputs", [
    Field("inputs.sensors", SENSORS.size, "", "the sensor frame (acc: IMU specific force, B)"),
    Field("inputs.command", COMMAND.size, "m/s, rad/s", "command [vx, vy, yaw_rate]"),
    Field("gait.t", 1, "s", "controller time"),
    Field("gait.trotting", 1, "1", "1 while trotting"),
    Field("gait.pair", 1, "", "standing pair (0 A, 1 B; -1 four feet)"),
    Field("gait.t_switch", 1, "s", "time until the standing pair lifts off"),
    Field("gait.touchdown", 1, "1", "1 at the tick a new pair touches down"),
    Field("trunk.R_WB", 9, "1", "trunk attitude R_WB (column-major)"),
    Field("terrain.R_WH", 9, "1", "heading frame on the terrain, R_WH (column-major)"),
    Field("terrain.v_H", 3, "m/s", "trunk velocity, heading frame on the terrain"),
    Field("legs.F_B", 3 * N_LEGS, "N", "ground force on each foot from eq. 20, B"),
])
"""What the paper's estimator reads from the earlier stages of the tick."""


def _paper_body(M, s, P):
    """One tick: CoM estimation (eq. 17, 19-22) and mass / payload identification (eq. 23-24)
    from the ground forces of eq. 20; the new memory and the outputs by name."""
    S = SENSORS.unpack(s["inputs.sensors"])
    cmd_v = s["inputs.command"][0:3]
    R_WB = ca.reshape(s["trunk.R_WB"], 3, 3)
    R_WH = ca.reshape(s["terrain.R_WH"], 3, 3)
    v_H, t, touchdown = s["terrain.v_H"], s["gait.t"], s["gait.touchdown"]
    gait = SimpleNamespace(pair=s["gait.pair"], trotting=s["gait.trotting"],
                           t_switch=s["gait.t_switch"])
    F_B = s["legs.F_B"]                                                      # eq. 20
    v_z = v_H[2]
    dt = P["dt"]
    fz = ca.vertcat(*[(R_WB @ F_B[3 * i:3 * i + 3])[2] for i in range(N_LEGS)])
    (fa, ha), (fb, hb) = TROT_PAIRS
    pair_b = gait.pair > 0.5
    adapt = P["adapt_com"] * gait.trotting
    half = P["period"] / 2
    phase = (half - gait.t_switch) / half          # 0 at touchdown, 1 at lift-off
    # While the command changes the MPC accelerates the trunk: its front/hind split then says
    # nothing about the CoM, so eq. 19 waits steady_time after the last change.
    changed = ca.mmax(ca.fabs(cmd_v - M["cmd_prev"])) > 1e-9
    steady = ca.if_else(changed, 0, M["cmd_steady"] + dt)
    a_H = R_WH.T @ (R_WB @ S["acc"] + ca.vertcat(0, 0, -GRAVITY))
    c_y = update_c_y(M["r_com"][1], v_H[1] - cmd_v[1], a_H[1], dt, P["k_py"], P["k_dy"], adapt)
    cx = update_c_x(M["r_com"][0], ca.if_else(pair_b, fz[fb], fz[fa]),
                    ca.if_else(pair_b, fz[hb], fz[ha]), M["com_window"], M["com_index"],
                    M["com_n"], P["window"], dt, P["k_px"], P["k_dx"], P["dead_zone"][0],
                    P["dead_zone"][1], P["force_threshold"][0], P["force_threshold"][1], adapt,
                    settled=ca.logic_and(ca.logic_and(phase >= P["stance_window"][0],
                                                      phase <= P["stance_window"][1]),
                                         steady >= P["steady_time"]))
    c_xy = ca.vertcat(clamp_com(cx.c_xy), clamp_com(c_y))

    # m_r: mean total vertical force over the end of the four-foot stand.
    ident = P["identify_payload"] > 0.5
    fz_total = ca.sum1(fz)
    in_window = ca.logic_and(1 - gait.trotting, t > P["stand_time"] - P["stand_window"])
    m_r_sum = M["m_r_sum"] + in_window * fz_total
    m_r_count = M["m_r_count"] + in_window
    m_r = ca.if_else(ca.logic_and(ident, m_r_count > 0),
                     m_r_sum / (ca.fmax(m_r_count, 1) * GRAVITY), P["trunk_mass"])

    # Load / unload detection on half-cycle means of the total vertical force.
    # Impulse over the half-cycle = m (g T + delta v_z): removing the vertical-momentum change
    # (estimated velocity) makes the mean exact even when the trunk bobs (beyond the paper;
    # detect_velocity 0: the plain mean).
    complete = ca.logic_and(touchdown, M["fz_count"] > 0)
    span = ca.fmax(M["fz_count"], 1) * dt
    dvz = P["detect_velocity"] * (v_z - M["vz_start"])
    force_mass = ca.if_else(complete, M["fz_sum"] * dt / (GRAVITY * span + dvz),
                            M["force_mass"])
    fz_sum = ca.if_else(touchdown, 0, M["fz_sum"]) + gait.trotting * fz_total
    fz_count = ca.if_else(touchdown, 0, M["fz_count"]) + gait.trotting
    force_ref = ca.if_else(M["force_ref"] > 0, M["force_ref"], m_r)
    change = force_mass - force_ref
    beyond = ca.fabs(change) > P["detect_mass"]
    # Eq. 23's rule, a change beyond detect_mass on two half-cycles in a row, counted with its
    # sign (a load is two rises in a row, an unload two drops: the trot start's alternating
    # half-cycle means, -18 / +11 / -15 kg, read as a load before, and eq. 24 then took the CoM
    # estimate's own convergence for a 43.8 kg payload), and only once armed, two gait cycles
    # into the trot (the stand-to-trot transient, a 12-15 kg phantom payload under realistic
    # sensing).
    armed = t > P["stand_time"] + 2 * P["period"]
    detections = half_cycle_count(M["detections"], change, P["detect_mass"], complete, armed)
    state = M["pyl_state"]
    # Trotting reference of the supported mass: a slow average of the half-cycle masses while
    # nothing is being identified (the baseline the impulse mode subtracts).
    m_ref = ca.if_else(M["m_ref"] > 0, M["m_ref"], m_r)
    m_ref_next = ca.if_else(ca.logic_and(ca.logic_and(complete, state < 0.5), 1 - beyond),
                            m_ref + 0.2 * (force_mass - m_ref), m_ref)
    # (A count of 2 holds only armed: it restarts at every unarmed half-cycle.)
    detect = ca.logic_and(ca.logic_and(complete, ca.fabs(detections) >= 2),
                          ca.logic_and(state < 0.5, ident))

    # Identification (eq. 24) from running sums. Sampling 'touchdown': c_old is the estimate
    # three touchdowns ago (detection needs two loaded half-cycles, and the estimate starts
    # moving with the load), n ticks from the start. Sampling 'cycles' (Sec. V-E): c_old the
    # mean over old_cycles whole gait cycles before the load, n whole gait cycles from a
    # touchdown once the whole-cycle mean has settled (estimation/payload.py).
    cycles = P["pyl_sampling"] > 0.5
    hc_sum, hc_count, hc_means = half_cycle_update(c_xy, M["hc_sum"], M["hc_count"],
                                                   M["hc_means"], touchdown, gait.trotting)
    c_old = ca.if_else(cycles, cycles_c_old(hc_means, P["old_cycles"]), M["c_hist"][4:6])
    settling, collecting = state == SETTLING, state == COLLECTING
    timer = ca.if_else(detect, 0, M["pyl_timer"] + dt)
    m_before = m_r + M["m_pyl"]
    ab, aa = eq24_terms(c_xy, M["c_old"], P["cabin"], m_before)
    s_ab = ca.if_else(detect, 0, M["s_ab"] + collecting * ab)
    s_aa = ca.if_else(detect, 0, M["s_aa"] + collecting * aa)
    s_n = ca.if_else(detect, 0, M["s_n"] + collecting)
    col_td = ca.if_else(ca.logic_and(collecting, touchdown), M["col_td"] + 1, M["col_td"])
    finish = ca.logic_and(collecting, ca.if_else(
        cycles, ca.logic_and(touchdown, col_td >= 2 * P["pyl_cycles"]),
        s_n >= P["pyl_samples"]))
    # "impulse" mode (beyond the paper): the same n samples, weighed by their vertical impulse.
    # Start of the n samples: after settle_time ('timer'), or ('settled') once the CoM estimate
    # has settled (a small change over a gait cycle at settled_stances touchdowns in a row), at the
    # latest after settle_timeout: eq. 24 needs the adapted estimate (the paper's Sec. IV-C).
    stl_count = ca.if_else(
        cycles, cycle_settled(M["stl_count"], hc_means, touchdown, detect, P["settled_change"]),
        settled_trigger(M["stl_count"], c_xy, M["c_hist"][2:4], touchdown, detect,
                        P["settled_change"]))
    waited = timer >= P["settle_time"]
    settled = ca.logic_or(stl_count >= P["settled_stances"], timer >= P["settle_timeout"])
    start = ca.logic_and(settling, ca.if_else(P["pyl_start"] > 0.5,
                                              ca.logic_and(waited, settled), waited))
    start = ca.logic_and(start, ca.logic_or(1 - cycles, touchdown))  # 'cycles': at a touchdown
    col_td = ca.if_else(start, 0, col_td)
    imp = ca.if_else(start, 0, M["imp_sum"] + collecting * fz_total * dt)
    vz0 = ca.if_else(start, v_z, M["vz_col_start"])
    m_impulse = imp / (GRAVITY * ca.fmax(s_n, 1) * dt + (v_z - vz0)) - m_ref
    m_shift = eq24_solution(s_ab, s_aa, M["pyl_sign"])
    m_imp = ca.if_else(M["pyl_sign"] > 0, ca.fmax(m_impulse, 0), ca.fmin(m_impulse, 0))
    m_new = ca.if_else(P["pyl_method"] > 0.5, m_imp, m_shift)
    m_pyl = ca.if_else(finish, M["m_pyl"] + m_new, M["m_pyl"])
    new_state = ca.if_else(detect, SETTLING,
                           ca.if_else(start, COLLECTING, ca.if_else(finish, IDLE, state)))
    mem_next = dict(
        r_com=ca.vertcat(c_xy, 0), m_pyl=m_pyl, com_window=cx.window, com_index=cx.index,
        com_n=cx.n_sum, m_r=m_r, m_r_sum=m_r_sum, m_r_count=m_r_count, fz_sum=fz_sum,
        fz_count=fz_count, force_mass=force_mass,
        force_ref=ca.if_else(finish, force_mass, force_ref),
        # The count restarts with a new reference too (an identification's end): the
        # half-cycles counted against the old one would make a single half-cycle beyond the
        # new reference a detection, where eq. 23's rule asks for two in a row.
        detections=ca.if_else(ca.logic_or(detect, finish), 0, detections), pyl_state=new_state,
        pyl_sign=ca.if_else(detect, ca.sign(change), M["pyl_sign"]), pyl_timer=timer,
        c_old=ca.if_else(detect, c_old, M["c_old"]), s_ab=s_ab, s_aa=s_aa, s_n=s_n,
        c_hist=ca.if_else(touchdown, ca.vertcat(c_xy, M["c_hist"][0:4]), M["c_hist"]),
        detected_at=ca.if_else(detect, t, M["detected_at"]),
        vz_start=ca.if_else(touchdown, v_z, M["vz_start"]), imp_sum=imp, vz_col_start=vz0,
        cmd_prev=cmd_v, cmd_steady=steady, stl_count=stl_count, hc_sum=hc_sum,
        hc_count=hc_count, hc_means=hc_means, col_td=col_td,
        m_ref=ca.if_else(finish, m_ref + m_new, m_ref_next))
    out = dict(r_com=mem_next["r_com"], m_pyl=m_pyl, m_r=m_r, contact_fz=fz, s_flag=cx.s_flag,
               force_mass=force_mass, pyl_state=new_state,
               detected_at=mem_next["detected_at"])
    return mem_next, out


PAPER_STAGE = Stage(
    "paper", "the paper's CoM (eq. 17, 19-22) and mass / payload (eq. 23-24) estimator",
    "eq. 17, 19-24", _paper_body,
    outputs=Layout("paper_output", [*MASS_COM.fields, *PAPER_DIAGNOSTICS.fields]),
    inputs=PAPER_INPUTS, reads=PAPER_MEMORY, memory=PAPER_MEMORY,
    params=Layout("paper_stage_params", [*pick(TICK_PARAMS, "tick", ("dt", "period",
                                                                      "stand_time",
                                                                      "trunk_mass")).fields,
                                         *PAPER_PARAMS.fields]))
"""The paper's estimator as a stage of ``controller_sense``."""
