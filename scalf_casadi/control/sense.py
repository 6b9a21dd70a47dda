"""The three tick functions' graphs: ``controller_sense`` and ``controller_actuate``."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.contact import (
    contact_update,
    foot_clearance,
    foot_resting,
    late_swing_time,
)
from scalf_casadi.control.gait import strike_shift, trot_phase
from scalf_casadi.control.layouts import _WRENCH_SHARED, AUX, CTRL_PARAMS, ESTIMATE, MEMORY
from scalf_casadi.control.stand import distribute_wrench, stand_wrench
from scalf_casadi.control.swing import (
    landing_point,
    swing_reference,
    velocity_integral,
    virtual_model_force,
)
from scalf_casadi.conventions import GRAVITY, N_JOINTS, N_LEGS, TROT_PAIRS
from scalf_casadi.estimation.attitude import correct_attitude, predict_attitude, trunk_acceleration
from scalf_casadi.estimation.com import clamp_com, update_c_x, update_c_y
from scalf_casadi.estimation.joint_velocity import difference_velocity
from scalf_casadi.estimation.payload import (
    COLLECTING,
    IDLE,
    SETTLING,
    eq24_solution,
    eq24_terms,
    settled_trigger,
)
from scalf_casadi.estimation.state_estimator import estimate_trunk, odometry_trust
from scalf_casadi.estimation.terrain import terrain_angles, terrain_rotation, terrain_step
from scalf_casadi.estimation.torque_offset import torque_offset_step
from scalf_casadi.estimation.wrench import (
    WRENCH_INPUT,
    WRENCH_MEMORY,
    WRENCH_OUTPUT,
    WRENCH_PARAMS,
    build_wrench_function,
)
from scalf_casadi.kinematics.leg import contact_point_forces_from_torques, leg_kinematics_function
from scalf_casadi.kinematics.leg_dynamics import leg_dynamics_function
from scalf_casadi.kinematics.robot import RobotDescription
from scalf_casadi.model.state import MPC_INPUT, TRUNK_STATE
from scalf_casadi.model.trunk import gravity_vector
from scalf_casadi.rotations import quat_to_rot, rot_to_rpy, rot_z
from scalf_casadi.signals import COMMAND, SENSORS


def build_sense_function(robot: RobotDescription, height: float) -> ca.Function:
    """``controller_sense``: estimation, gait, swing, stand, MPC input (see module doc).

    ``height`` (m) places the neutral footholds (feet under the thigh joints) of eq. 10.
    """
    mem = ca.SX.sym("mem", MEMORY.size)
    sens = ca.SX.sym("sensors", SENSORS.size)
    cmd_in = ca.SX.sym("command", COMMAND.size)
    par = ca.SX.sym("params", CTRL_PARAMS.size)
    M, P = MEMORY.unpack(mem), CTRL_PARAMS.unpack(par)
    # Fault: a NaN or Inf scalar is replaced by its last finite value (NaN fails the test).
    finite = ca.fabs(sens) < 1e300
    sens_ok = ca.if_else(finite, sens, M["last_sensors"])
    bad_frame = ca.sum1(finite) < SENSORS.size
    cmd_finite = ca.fabs(cmd_in) < 1e300
    bad_frame = ca.logic_or(bad_frame, ca.sum1(cmd_finite) < COMMAND.size)
    cmd = ca.if_else(cmd_finite, cmd_in, 0)
    S = SENSORS.unpack(sens_ok)
    dt, period = P["dt"], P["period"]
    leg_kin = leg_kinematics_function(robot)
    contact_point_forces = contact_point_forces_from_torques(robot)
    neutral_B = robot.home_foot_positions_B(height)

    t = M["t"] + dt
    use_filter = P["attitude_filter"] > 0.5
    R_pre = quat_to_rot(ca.if_else(use_filter, M["att_quat"], S["quat"]))
    # Trot clock, shifted ahead after a lateral strike (control/gait.py; the last tick's velocity
    # estimate in the heading frame of the current attitude).
    gait0 = trot_phase(t, period, P["stand_time"], M["gait_shift"])
    yaw_pre = ca.atan2(R_pre[1, 0], R_pre[0, 0])
    v_err_y = (rot_z(yaw_pre).T @ M["v"])[1] - cmd[1]
    gait_shift = strike_shift(M["gait_shift"], gait0.trotting, gait0.t_switch, gait0.t_swing,
                              v_err_y, P["strike_error"], P["strike_swing_min"],
                              P["strike_remaining"])
    gait = trot_phase(t, period, P["stand_time"], gait_shift)
    # Contact-aware stance (control/contact.py): a scheduled stance leg gets forces and odometry
    # weight once its foot is sensed down (kinematics, the last tick's height).
    kin_pre = leg_kin(S["q"])
    p_pre = ca.reshape(kin_pre[0], 3, N_LEGS).T
    stance_prev = ca.if_else(M["pair"] < 0, ca.DM.ones(N_LEGS),
                             ca.vertcat(*_stance_of_pair(M["pair"])))
    t_in_stance = period / 2 - gait.t_switch
    # Issue 8: attitude and joint velocities from the controller's own filters if selected.
    dq_diff = difference_velocity(S["q"], M["q_prev"], M["dq_est"], dt,
                                  P["joint_velocity_cutoff"], M["t"] < 0.5 * dt)
    dq = ca.if_else(P["joint_velocity_difference"] > 0.5, dq_diff, S["dq"])
    clearance = foot_clearance(p_pre, R_pre, M["p"][2], P["foot_radius"], M["terrain_n"])
    # Issue 10: a late foot at rest near the ground is down (uneven ground, control/contact.py).
    resting = foot_resting(p_pre, kin_pre[1], dq, R_pre, S["gyro"], M["v"], clearance,
                           P["contact_speed"], P["contact_reach"])
    contact = contact_update(M["contact"], gait.stance, stance_prev, gait.trotting, t_in_stance,
                             clearance, P["contact_aware"], P["contact_clearance"],
                             P["contact_timeout"], resting)
    late = gait.stance - contact          # scheduled stance, not yet in contact
    trust = odometry_trust(gait.stance, gait.trotting, t_in_stance, period / 2) * contact
    att = predict_attitude(M["att_quat"], M["gyro_bias"], M["att_ready"], S["gyro"], S["acc"],
                           dt)
    est = estimate_trunk(ca.if_else(use_filter, att.quat, S["quat"]),
                         ca.if_else(use_filter, att.w_B, S["gyro"]), S["acc"], S["q"], dq, trust,
                         M["p"], M["v"], leg_kin, dt, P["velocity_gain"], P["height_gain"],
                         P["foot_radius"], normal=M["terrain_n"])
    a_W, a_corr = trunk_acceleration(M["a_corr"], est.v_W, M["v"], est.R_WB, S["acc"], dt)
    att_next = correct_attitude(att, S["acc"], a_W, dt, P["attitude_gain"], 1 - gait.trotting,
                                M["att_carry"])
    R_WB, yaw = est.R_WB, est.rpy[2]
    tilted = ca.fmax(ca.fabs(est.rpy[0]), ca.fabs(est.rpy[1])) > P["safe_tilt"]
    safe_stop = ca.logic_or(M["safe_stop"] > 0.5, tilted)
    R_WH = rot_z(yaw)
    v_H_W = R_WH.T @ est.v_W   # heading frame of W (the logged estimate)
    # Issue 10, terrain (estimation/terrain.py): the ground plane through the stance feet. The
    # swing legs, the landing points and the MPC work in the terrain frame T (z along the
    # normal, R_WT = Ry(beta) Rx(alpha)) and its heading frame Ht = T turned by the trunk's yaw
    # in T; on flat ground (n = e_z) T = W and Ht = H.
    ter = terrain_step(M["terrain_n"], M["terrain_feet"], M["terrain_p"], M["terrain_ready"],
                       est.v_W, R_WB, est.p_BF, trust, dt, P["foot_radius"], P["terrain_tau"],
                       P["terrain_estimate"])
    alpha, beta = terrain_angles(ter.n)
    R_WT = terrain_rotation(ter.n)
    rpy_T = rot_to_rpy(R_WT.T @ R_WB)          # trunk attitude about the terrain
    R_TH = rot_z(rpy_T[2])
    R_WH = R_WT @ R_TH                          # Ht: the heading frame on the terrain
    R_HB = R_WH.T @ R_WB
    v_H = R_WH.T @ est.v_W
    w_T = R_WT.T @ est.w_W
    # Trunk reference: parallel to the terrain (follow 1) or level in W (follow 0), as roll and
    # pitch about T; the MPC and the stand see the attitude error against it.
    rp_level = rot_to_rpy(R_WT.T @ rot_z(yaw))[0:2]
    rpy_err = ca.vertcat(rpy_T[0] - (1 - P["follow_roll"]) * rp_level[0],
                         rpy_T[1] - (1 - P["follow_pitch"]) * rp_level[1], rpy_T[2])
    cmd_v = cmd[0:3]
    v_d_H = ca.vertcat(cmd_v[0], cmd_v[1], 0)
    height = est.p_W[2]
    (fa, ha), (fb, hb) = TROT_PAIRS
    touchdown = ca.logic_and(gait.trotting, gait.pair != M["pair"])
    # The legs' own dynamics (kinematics/leg_dynamics.py): tau = tau_leg - J^T F. Joint and trunk
    # angular accelerations neglected (measured: models/scalf3/README.md, "Prototype variant").
    zero12, zero3 = ca.DM.zeros(N_JOINTS), ca.DM.zeros(3)
    # dq and w_B: the selected joint velocities and the (bias-corrected) angular velocity.
    tau_leg = P["leg_dynamics"] * leg_dynamics_function(robot)(S["q"], dq, zero12, est.w_B,
                                                                 zero3, S["acc"])
    # Sensing only (the feed-forward keeps ddq = 0): the joint accelerations by a filtered
    # difference of dq, M(q) ddq added to tau_leg (the swing leg's inertial torque, the stance
    # leg's touchdown deceleration; docs/robots.md).
    ddq = difference_velocity(dq, M["dq_sel_prev"], M["ddq_est"], dt, P["ddq_cutoff"],
                              M["t"] < 0.5 * dt)
    tau_leg_s = P["leg_dynamics"] * leg_dynamics_function(robot)(
        S["q"], dq, P["leg_acceleration"] * ddq, est.w_B, zero3, S["acc"])
    S_net = dict(S, tau=S["tau"] - tau_leg_s)  # eq. 20 then reads F = -J^-T (tau - tau_leg)
    # Issue 10, slopes: eq. 20 at the contact point, the foot radius along the estimated ground
    # normal below each sphere centre (kinematics/leg.py contact_point_forces_from_torques; at
    # the centre a 15 deg slope's tangential forces read as +1.7 % of vertical support).
    d_B = ca.repmat(-P["foot_radius"] * (R_WB.T @ ter.n), N_LEGS, 1)

    def contact_forces(q, tau):
        return contact_point_forces(q, tau, d_B)

    ce = _com_and_payload(M, P, S_net, gait, R_WB, R_WH, v_H, cmd[0:3], t, touchdown, contact_forces)
    wr = _wrench_estimate(M, P, S, S_net["tau"], gait, contact, est, t, contact_forces, dq,
                          normal_W=ter.n)
    # controller.com.method selects the CoM and the mass (0 paper: eq. 17-24, 1 wrench; the
    # if_else keeps the paper's values bit for bit). The wrench estimator's values reach the
    # MPC only with controller.adapt_com (else the nominal CoM [0, 0, c_z]) and
    # controller.identify_payload (else the nominal mass trunk_mass, no payload); its filters
    # run whatever (logs, ESTIMATE's wrench_* outputs).
    use_wrench = P["com_method"] > 0.5
    wr_com = ca.if_else(P["adapt_com"] > 0.5, wr["r_com"], ca.vertcat(0, 0, P["wrench_c_z"]))
    wr_ident = P["identify_payload"] > 0.5
    r_com_B = ca.if_else(use_wrench, wr_com, ce["r_com"])
    m_r_sel = ca.if_else(use_wrench, ca.if_else(wr_ident, wr["m_r"], P["trunk_mass"]), ce["m_r"])
    m_pyl_sel = ca.if_else(use_wrench, ca.if_else(wr_ident, wr["m_pyl"], 0), ce["m_pyl"])
    c_xy_H = (R_HB @ r_com_B)[0:2]
    # The foothold's velocity integral runs with the wrench estimator only: the paper's eq. 17 is
    # itself an integral of the lateral velocity error, and two integrators of one error would
    # split the foothold offset between them and bias its c_y.
    v_int = velocity_integral(M["v_int"], v_H[0:2] - v_d_H[0:2], gait.trotting * (1 - safe_stop),
                              P["dt"], P["k_i"] * use_wrench, P["i_limit"], P["i_error_max"])

    # Issue 10: on inclined ground the gravity line through the trunk centre meets the ground
    # h tan(slope) downhill of the point under it; a diagonal stance pair balances only if
    # that point lies on its diagonal, so the footholds are centred on it (Fig. 3's compensation
    # with the CoM's projection along gravity; 0 on flat ground), Ht axes.
    G_H = R_TH.T @ gravity_vector(alpha, beta)
    c_terrain = -P["height"] * G_H[0:2] / G_H[2]

    # Swing legs: eq. 10 landing point, eq. 11 reference, VMC force -> torques.
    tau_free = ca.SX.zeros(N_JOINTS)
    foot_ref_next = ca.SX.zeros(3 * N_LEGS)
    land_H = []
    new_swing = []
    for i in range(N_LEGS):
        hip_H = R_HB @ ca.DM(neutral_B[i])
        land = landing_point(hip_H, v_H, v_d_H, w_T[2], cmd_v[2], period, P["k_v"],
                             c_xy_H + v_int + c_terrain,
                             P["k_cp"], P["cp_dead_zone"], P["height"])
        land_H.append(land)
        p_F_H = R_HB @ est.p_BF[i, :].T
        v_F_H = R_HB @ (ca.cross(est.w_B, est.p_BF[i, :].T) + est.v_BF[i, :].T)
        was_stance = ca.if_else(M["pair"] < 0, 1, _stance_of_pair(M["pair"])[i])
        lifted = ca.logic_and(gait.stance[i] < 0.5, was_stance > 0.5)
        new_swing.append(lifted)
        xy_prev = ca.if_else(lifted, p_F_H[0:2], M["foot_ref"][3 * i:3 * i + 2])
        # A late stance leg (scheduled, no contact yet) goes on with its swing, reaching down.
        t_sw = ca.if_else(late[i] > 0.5, late_swing_time(gait.t_switch, period), gait.t_swing)
        p_ref, v_ref = swing_reference(xy_prev, land, t_sw, period, dt, height,
                                       P["foot_radius"], P["step_height"])
        f_H = virtual_model_force(p_ref, v_ref, p_F_H, v_F_H, P["swing_kp"], P["swing_kd"])
        tau_i = est.J_B[i].T @ (R_HB.T @ f_H)
        # swing: J^T F_vmc + tau_leg; stance: tau_leg here, -J^T R^T F added by actuate
        tau_free[3 * i:3 * i + 3] = (1 - contact[i]) * tau_i + tau_leg[3 * i:3 * i + 3]
        foot_ref_next[3 * i:3 * i + 3] = ca.if_else(contact[i] > 0.5, p_F_H, p_ref)

    # Stance-force map tau = -J^T R_WB^T F (paper Sec. III), plus tau_leg held in tau_free.
    force_map = ca.SX.zeros(9 * N_LEGS)
    for i in range(N_LEGS):
        Mi = -est.J_B[i].T @ R_WB.T
        force_map[9 * i:9 * i + 9] = ca.reshape(Mi.T, 9, 1)

    # Foot positions relative to the trunk centre, W axes.
    r_W = ca.vertcat(*[(R_WB @ est.p_BF[i, :].T).T for i in range(N_LEGS)])
    r_com_W = R_WB @ r_com_B

    # Static distribution of a PD wrench over the scheduled stance feet: the four-foot stand
    # before the trot (all four stand then) and the fallback of a failed QP while trotting.
    mass = m_r_sel + m_pyl_sel
    wrench = stand_wrench(rpy_err, est.w_W, est.p_W, est.v_W, P["height"], mass, P["stand_kp"],
                          P["stand_kd"], P["stand_kp_rot"], P["stand_kd_rot"])
    static_forces = distribute_wrench(r_W - ca.repmat(r_com_W.T, N_LEGS, 1), gait.stance, wrench)

    # MPC input: current pair and the landing points of the next pair (eq. 10), terrain frame T
    # (W on flat ground); the MPC's forces come back in T (controller_actuate turns them to W).
    pair_now = ca.if_else(gait.trotting, gait.pair, 0)
    is_b = pair_now > 0.5
    r_T = r_W @ R_WT
    front, hind = ca.if_else(is_b, r_T[fb, :].T, r_T[fa, :].T), ca.if_else(is_b, r_T[hb, :].T,
                                                                            r_T[ha, :].T)
    ground_z = -height + P["foot_radius"]
    v_d_T = R_TH @ v_d_H

    def landing_T(leg):
        xy = land_H[leg]
        # Where the hip will be at touchdown: move along the command for the remaining time.
        return R_TH @ ca.vertcat(xy, 0) + v_d_T * gait.t_switch + ca.vertcat(0, 0, ground_z)

    nfront = ca.if_else(is_b, landing_T(fa), landing_T(fb))
    nhind = ca.if_else(is_b, landing_T(ha), landing_T(hb))
    # X(0) in the order of TRUNK_STATE, in T, with eq. 1's G(alpha, beta) of the estimated
    # terrain; the attitude as its error against the trunk reference (the MPC's reference
    # attitude is [0, 0, yaw]: parallel to T).
    x0 = ca.vertcat(rpy_err, R_WT.T @ est.p_W, w_T, R_WT.T @ est.v_W,
                    gravity_vector(alpha, beta))
    assert x0.numel() == TRUNK_STATE.size
    mpc_input = ca.vertcat(x0, cmd_v, P["height"] - P["foot_radius"], front, hind, nfront, nhind,
                           gait.t_switch, period / 2, r_com_B,
                           m_r_sel + m_pyl_sel - P["trunk_mass"])
    assert mpc_input.numel() == MPC_INPUT.size

    # A late foot that touches gets the held forces of its pair; solve again then.
    arrived = ca.sum1(contact * (1 - M["contact"]) * stance_prev) > 0.5
    due = ca.logic_and(gait.trotting, ca.logic_or(ca.logic_or(touchdown, arrived),
                                                  M["ticks_since_mpc"] + 1 >= P["decimation"]))

    forces_held = ca.if_else(gait.trotting, _mask_forces(M["forces"], gait.stance),
                             static_forces)
    faults = M["faults"] + ca.vertcat(bad_frame, 0, 0, ca.logic_and(tilted, M["safe_stop"] < 0.5))
    # Safe stop (latched): no stance forces, every joint damped.
    tau_free = ca.if_else(safe_stop, -P["safe_damping"] * dq, tau_free)
    stance_out = ca.if_else(safe_stop, ca.DM.zeros(N_LEGS), contact)
    due = ca.logic_and(due, 1 - safe_stop)
    mem_next = MEMORY.pack_sx(dict(
        t=t, p=est.p_W, v=est.v_W, foot_ref=foot_ref_next, forces=forces_held, pair=gait.pair,
        ticks_since_mpc=M["ticks_since_mpc"] + 1, last_sensors=sens_ok, faults=faults,
        safe_stop=safe_stop, swing_lead=M["swing_lead"], att_quat=att_next.quat,
        gyro_bias=att_next.bias, att_ready=att_next.ready, a_corr=a_corr,
        att_carry=att_next.carry, q_prev=S["q"], dq_est=dq_diff,
        **{k: ce[k] for k in _ESTIMATOR_MEMORY}, wrench=wr["mem"], wrench_m_r=wr["m_r"],
        tau_cmd=M["tau_cmd"], tau_model=wr["tau_model"], tau_offset=wr["tau_offset"],
        contact=contact, gait_shift=gait_shift, v_int=v_int, terrain_n=ter.n,
        terrain_feet=ter.feet, terrain_p=ter.p, terrain_ready=ter.ready,
        dq_sel_prev=dq, ddq_est=ddq))
    aux = AUX.pack_sx(dict(tau_free=tau_free, force_map=force_map, stance=stance_out,
                           fallback=static_forces))
    estimate = ESTIMATE.pack_sx(dict(
        rpy=est.rpy, v_H=v_H_W, height=height, stance=gait.stance, r_com=r_com_B,
        m_pyl=m_pyl_sel, m_r=m_r_sel, contact_fz=ce["contact_fz"], s_flag=ce["s_flag"],
        force_mass=ce["force_mass"], pyl_state=ce["pyl_state"], detected_at=ce["detected_at"],
        faults=faults, safe_stop=safe_stop, wrench_m=wr["out"]["m"],
        wrench_sigma_m=wr["out"]["sigma_m"], wrench_c=wr["out"]["c"],
        wrench_sigma_c=wr["out"]["sigma_c"], wrench_p_pyl=wr["out"]["p_pyl"],
        wrench_event=wr["out"]["event"], wrench_event_time=wr["out"]["event_time"],
        wrench_chi2=wr["out"]["chi2_h"], wrench_innov_z=wr["out"]["innov_z"],
        terrain_n=ter.n, terrain_angles=ca.vertcat(alpha, beta)))
    # cse: the leg Jacobians and their J^-T are built by the leg kinematics, eq. 20 (twice: the
    # paper's estimator reads the raw torques, the wrench estimator the offset-corrected ones)
    # and the leg dynamics; merging the identical subexpressions removes ~14 % of the tick's
    # instructions without changing a result.
    return ca.Function("controller_sense", [mem, sens, cmd_in, par],
                       [mem_next, mpc_input, due, aux, estimate],
                       ["mem", "sensors", "command", "params"],
                       ["mem_next", "mpc_input", "due", "aux", "estimate"], {"cse": True})


_ESTIMATOR_MEMORY = ("r_com", "m_pyl", "com_window", "com_index", "com_n", "m_r", "m_r_sum",
                     "m_r_count", "fz_sum", "fz_count", "force_mass", "force_ref", "detections",
                     "pyl_state", "pyl_sign", "pyl_timer", "c_old", "s_ab", "s_aa", "s_n",
                     "detected_at", "vz_start", "c_hist", "imp_sum", "vz_col_start", "m_ref", "cmd_prev", "cmd_steady",
                     "stl_count")


def _com_and_payload(M, P, S, gait, R_WB, R_WH, v_H, cmd_v, t, touchdown, contact_forces):
    v_z = v_H[2]
    """CoM estimation (eq. 17, 19-22) and mass / payload identification (eq. 20, 23-24).

    Returns the new values of the estimator memory fields (and a few outputs) by name.
    """
    dt = P["dt"]
    F_B = contact_forces(S["q"], S["tau"])                                   # eq. 20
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
                    P["dead_zone"][1], P["force_threshold"], adapt,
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
    # (estimated velocity) makes the mean exact even when the trunk bobs (beyond the paper).
    complete = ca.logic_and(touchdown, M["fz_count"] > 0)
    span = ca.fmax(M["fz_count"], 1) * dt
    dvz = v_z - M["vz_start"]
    force_mass = ca.if_else(complete, M["fz_sum"] * dt / (GRAVITY * span + dvz),
                            M["force_mass"])
    fz_sum = ca.if_else(touchdown, 0, M["fz_sum"]) + gait.trotting * fz_total
    fz_count = ca.if_else(touchdown, 0, M["fz_count"]) + gait.trotting
    force_ref = ca.if_else(M["force_ref"] > 0, M["force_ref"], m_r)
    change = force_mass - force_ref
    beyond = ca.fabs(change) > P["detect_mass"]
    detections = ca.if_else(complete, ca.if_else(beyond, M["detections"] + 1, 0),
                            M["detections"])
    state = M["pyl_state"]
    # Trotting reference of the supported mass: a slow average of the half-cycle masses while
    # nothing is being identified (the baseline the impulse mode subtracts).
    m_ref = ca.if_else(M["m_ref"] > 0, M["m_ref"], m_r)
    m_ref_next = ca.if_else(ca.logic_and(ca.logic_and(complete, state < 0.5), 1 - beyond),
                            m_ref + 0.2 * (force_mass - m_ref), m_ref)
    detect = ca.logic_and(ca.logic_and(complete, detections >= 2),
                          ca.logic_and(state < 0.5, ident))

    # Identification (eq. 24) from running sums. c_old is the estimate three touchdowns ago:
    # detection needs two loaded half-cycles, and the estimate starts moving with the load.
    settling, collecting = state == SETTLING, state == COLLECTING
    timer = ca.if_else(detect, 0, M["pyl_timer"] + dt)
    m_before = m_r + M["m_pyl"]
    ab, aa = eq24_terms(c_xy, M["c_old"], P["cabin"], m_before)
    s_ab = ca.if_else(detect, 0, M["s_ab"] + collecting * ab)
    s_aa = ca.if_else(detect, 0, M["s_aa"] + collecting * aa)
    s_n = ca.if_else(detect, 0, M["s_n"] + collecting)
    finish = ca.logic_and(collecting, s_n >= P["pyl_samples"])
    # "impulse" mode (beyond the paper): the same n samples, weighed by their vertical impulse.
    # Start of the n samples: after settle_time ('timer'), or ('settled') once the CoM estimate
    # has settled (a small change over a gait cycle at settled_stances touchdowns in a row), at the
    # latest after settle_timeout: eq. 24 needs the adapted estimate (the paper's Sec. IV-C).
    stl_count = settled_trigger(M["stl_count"], c_xy, M["c_hist"][2:4], touchdown, detect,
                                P["settled_change"])
    waited = timer >= P["settle_time"]
    settled = ca.logic_or(stl_count >= P["settled_stances"], timer >= P["settle_timeout"])
    start = ca.logic_and(settling, ca.if_else(P["pyl_start"] > 0.5,
                                              ca.logic_and(waited, settled), waited))
    imp = ca.if_else(start, 0, M["imp_sum"] + collecting * fz_total * dt)
    vz0 = ca.if_else(start, v_z, M["vz_col_start"])
    m_impulse = imp / (GRAVITY * ca.fmax(s_n, 1) * dt + (v_z - vz0)) - m_ref
    m_shift = eq24_solution(s_ab, s_aa, M["pyl_sign"])
    m_imp = ca.if_else(M["pyl_sign"] > 0, ca.fmax(m_impulse, 0), ca.fmin(m_impulse, 0))
    m_new = ca.if_else(P["pyl_method"] > 0.5, m_imp, m_shift)
    m_pyl = ca.if_else(finish, M["m_pyl"] + m_new, M["m_pyl"])
    new_state = ca.if_else(detect, SETTLING,
                           ca.if_else(start, COLLECTING, ca.if_else(finish, IDLE, state)))
    return dict(
        r_com=ca.vertcat(c_xy, 0), m_pyl=m_pyl, com_window=cx.window, com_index=cx.index,
        com_n=cx.n_sum, m_r=m_r, m_r_sum=m_r_sum, m_r_count=m_r_count, fz_sum=fz_sum,
        fz_count=fz_count, force_mass=force_mass,
        force_ref=ca.if_else(finish, force_mass, force_ref),
        detections=ca.if_else(detect, 0, detections), pyl_state=new_state,
        pyl_sign=ca.if_else(detect, ca.sign(change), M["pyl_sign"]), pyl_timer=timer,
        c_old=ca.if_else(detect, M["c_hist"][4:6], M["c_old"]), s_ab=s_ab, s_aa=s_aa, s_n=s_n,
        c_hist=ca.if_else(touchdown, ca.vertcat(c_xy, M["c_hist"][0:4]), M["c_hist"]),
        detected_at=ca.if_else(detect, t, M["detected_at"]), contact_fz=fz, s_flag=cx.s_flag,
        vz_start=ca.if_else(touchdown, v_z, M["vz_start"]), imp_sum=imp, vz_col_start=vz0,
        cmd_prev=cmd_v, cmd_steady=steady, stl_count=stl_count,
        m_ref=ca.if_else(finish, m_ref + m_new, m_ref_next))



def _wrench_estimate(M, P, S, tau_net, gait, contact, est, t, contact_forces, dq,
                     normal_W) -> dict:
    """The wrench estimator's tick inside ``controller_sense`` (issue 9; docs/theory.md recipe).

    ``tau_net`` (12,) N m: the measured torques with the legs' own dynamics removed (eq. 20).
    The torque-sensor offset (estimation/torque_offset.py) is subtracted here only. Returns by
    name: ``mem`` (WRENCH_MEMORY), ``out`` (WRENCH_OUTPUT unpacked), ``r_com`` (3,) B,
    ``m_r`` (mass before the first load/unload) and ``m_pyl`` (m - m_r), kg, and the offset
    calibration's ``tau_model``, ``tau_offset`` (12,) N m.
    """
    tau_corr, tau_model, tau_offset = torque_offset_step(
        tau_net, M["tau_cmd"], M["tau_model"], M["tau_offset"], P["dt"], P["actuator_lag"],
        P["torque_offset_time"], M["t"] < 0.5 * P["dt"])
    F_B = contact_forces(S["q"], tau_corr)                                   # eq. 20
    R_WB = est.R_WB
    # Ground forces of the stance feet in contact (a swing leg's, or a late stance leg's, J^-T tau
    # is its swing force, control/contact.py) and
    # the contact points (foot centre minus the foot radius along the ground normal), W axes.
    f_W = ca.vertcat(*[contact[i] * (R_WB @ F_B[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    # Switch guard: with an actuator lag the old pair unloads ~10-15 ms after the scheduled
    # switch, so for a moment the scheduled forces miss (or, with a force-based contact test,
    # double count) ~700 N; measured on trot-in-place (realistic plant) as a chi-square of
    # 260-680 at every switch (impact alarms). For SWITCH_GUARD_S after a switch the estimator
    # gets zero stance weights: no update, no event test (its low-passes keep running).
    since = P["period"] / 2 - gait.t_switch
    guard = ca.logic_and(gait.trotting, since < P["switch_guard"])
    # Split guard: the event tests keep switch_guard, the learning its own (learn_guard).
    learn_off = ca.logic_and(gait.trotting, since < P["learn_guard"])
    stance_w = contact * (1 - learn_off)
    # (issue 10: along the estimated ground normal ``normal_W`` (3,) W)
    r_W = ca.vertcat(*[R_WB @ est.p_BF[i, :].T - P["foot_radius"] * normal_W
                       for i in range(N_LEGS)])
    # Friction patterns (the friction-aware balance): eq. 20 of tanh(dq / v) and of dq (dq: the
    # selected joint velocities), for the feet in contact, W axes.
    P_c = contact_forces(S["q"], ca.tanh(dq / P["wrench_friction_velocity"]))
    P_v = contact_forces(S["q"], dq)
    phi_c_W = ca.vertcat(*[contact[i] * (R_WB @ P_c[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    phi_v_W = ca.vertcat(*[contact[i] * (R_WB @ P_v[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    inputs = WRENCH_INPUT.pack_sx(dict(t=t, stance=stance_w, f_W=f_W, r_W=r_W, acc=S["acc"],
                                       gyro=est.w_B, R_WB=ca.reshape(R_WB.T, 9, 1),
                                       phi_c_W=phi_c_W, phi_v_W=phi_v_W,
                                       event_guard=guard))
    # Issue 10, slopes: c_z of trunk + identified payload, the payload at payload_height (last
    # tick's masses). On inclined ground c_z x F is not ~0 and c_z unobservable (one gravity
    # direction): a c_z error dz biases c_x by dz tan(slope) (0.56 cm for V-E's 60 kg, 0.125 m
    # high, on 15 deg); on flat ground nothing changes.
    W0 = WRENCH_MEMORY.unpack(M["wrench"])
    _, m_pyl_prev = _robot_and_payload(W0["m"], W0["m_base"], W0["n_events"])
    m_prev = ca.fmax(W0["m"], 1.0)
    c_z = ((m_prev - m_pyl_prev) * P["wrench_c_z"] + m_pyl_prev * P["wrench_payload_height"]) \
        / m_prev
    values = {f.name: P[_WRENCH_SHARED.get(f.name, "wrench_" + f.name)]
              for f in WRENCH_PARAMS.fields}
    values["c_z"] = c_z
    params = WRENCH_PARAMS.pack_sx(values)
    mem_next, out = build_wrench_function()(M["wrench"], inputs, params)
    o = WRENCH_OUTPUT.unpack(out)
    W = WRENCH_MEMORY.unpack(mem_next)
    m_r, m_pyl = _robot_and_payload(o["m"], o["m_base"], W["n_events"])
    return dict(mem=mem_next, out=o, r_com=ca.vertcat(o["c"], c_z), m_r=m_r,
                m_pyl=m_pyl, tau_model=tau_model, tau_offset=tau_offset)


def _robot_and_payload(m, m_base, n_events):
    """(m_r, m_pyl) of the wrench estimator's total mass ``m`` (kg): m_r is the mass before the
    first load/unload, refined by the filter since (``m_base``; ``m`` itself before any change,
    counted in ``n_events`` [load, unload, impact]), and m_pyl = m - m_r."""
    m_r = ca.if_else((n_events[0] + n_events[1]) < 0.5, m, m_base)
    return m_r, m - m_r


def _stance_of_pair(pair) -> list:
    """Stance flags (4 expressions) of a pair index (0 A, 1 B)."""
    out = [0] * N_LEGS
    for p, legs in enumerate(TROT_PAIRS):
        for leg in legs:
            out[leg] = pair if p == 1 else 1 - pair
    return out


def _mask_forces(forces, stance) -> ca.SX:
    return ca.vertcat(*[forces[3 * i:3 * i + 3] * stance[i] for i in range(N_LEGS)])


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
    R_WT = terrain_rotation(M["terrain_n"])   # the MPC solved in the terrain frame T (issue 10)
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
