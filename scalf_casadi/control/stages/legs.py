"""Stage ``legs``: the legs' own dynamics (kinematics/leg_dynamics.py), the torque-sensor offset
(estimation/torque_offset.py) and the ground forces of eq. 20 both estimators read.

tau = tau_leg - J^T F: tau_leg is fed forward (swing and stance torques) and removed from the
measured torques before eq. 20 (F = -J_c^-T (tau - tau_leg), at the contact point, the foot
radius along the estimated ground normal below each sphere centre: at the centre a 15 deg
slope's tangential forces read as +1.7 % of vertical support). Joint and trunk angular
accelerations are neglected in the feed-forward (measured: models/scalf3/README.md,
"Prototype variant"); the sensing adds M(q) ddq (``leg_acceleration``). The legs' mass moment
and momenta relative to the trunk (kinematics/leg_momentum.py) go to the wrench balance.
"""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.control.stages import inputs, joints, terrain, trunk
from scalf_casadi.conventions import N_JOINTS, N_LEGS
from scalf_casadi.estimation.torque_offset import torque_offset_step
from scalf_casadi.kinematics.leg import contact_point_forces_from_torques
from scalf_casadi.kinematics.leg_dynamics import leg_dynamics_function
from scalf_casadi.kinematics.leg_momentum import leg_momentum_function
from scalf_casadi.kinematics.robot import RobotDescription
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("legs_output", [
    Field("tau_leg", N_JOINTS, "N m", "the legs' own dynamics fed forward (ddq = 0)"),
    Field("F_B", 3 * N_LEGS, "N", "ground force on each foot from eq. 20 of the measured "
          "torques, stacked by leg, B"),
    Field("F_corr", 3 * N_LEGS, "N", "the same of the offset-corrected torques, B"),
    Field("F_coulomb", 3 * N_LEGS, "N / (N m)", "eq. 20 of tanh(dq / friction_velocity), B"),
    Field("F_viscous", 3 * N_LEGS, "N / (N m s/rad)", "eq. 20 of dq, B"),
    Field("s_B", 3, "kg m", "the legs' mass moment sum m_j p_j about the trunk centre, B "
          "(kinematics/leg_momentum.py)"),
    Field("l_B", 3, "kg m/s", "the legs' linear momentum relative to the trunk, B"),
    Field("k_B", 3, "kg m^2/s", "the legs' angular momentum about the trunk centre relative "
          "to the trunk, B"),
])


def stage(robot: RobotDescription) -> Stage:
    leg_dynamics = leg_dynamics_function(robot)
    leg_momentum = leg_momentum_function(robot)
    contact_point_forces = contact_point_forces_from_torques(robot)

    def body(M, s, P):
        S = SENSORS.unpack(s["inputs.sensors"])
        dq, w_B = s["joints.dq"], s["trunk.w_B"]
        R_WB = ca.reshape(s["trunk.R_WB"], 3, 3)
        zero12, zero3 = ca.DM.zeros(N_JOINTS), ca.DM.zeros(3)
        # dq and w_B: the selected joint velocities and the (bias-corrected) angular velocity.
        tau_leg = P["leg_dynamics"] * leg_dynamics(S["q"], dq, zero12, w_B, zero3, S["acc"])
        tau_leg_s = P["leg_dynamics"] * leg_dynamics(
            S["q"], dq, P["leg_acceleration"] * s["joints.ddq"], w_B, zero3, S["acc"])
        tau_net = S["tau"] - tau_leg_s
        d_B = ca.repmat(-P["foot_radius"] * (R_WB.T @ s["terrain.n"]), N_LEGS, 1)

        def forces(tau):
            return contact_point_forces(S["q"], tau, d_B)

        # The torque-sensor offset is subtracted for the wrench estimator only. The calibration
        # compares the sensor with the command (which carries tau_leg as feed-forward), so it
        # reads the measured torques themselves: on tau - tau_leg it learnt -tau_leg as an
        # "offset" and put the legs' weight back into eq. 20 (heavy legs: the wrench c_x 0.7-1.2
        # cm off under the realistic plant, models/scalf3/README.md "Prototype variant").
        _, tau_model, tau_offset = torque_offset_step(
            S["tau"], M["tau_cmd"], M["tau_model"], M["tau_offset"], P["dt"], P["actuator_lag"],
            P["torque_offset_time"], M["t"] < 0.5 * P["dt"])
        tau_corr = tau_net - tau_offset
        # The legs' mass moment and momenta for the wrench balance (heavy legs).
        s_B, l_B, k_B = leg_momentum(S["q"], dq)
        return (dict(tau_model=tau_model, tau_offset=tau_offset),
                dict(tau_leg=tau_leg, F_B=forces(tau_net), F_corr=forces(tau_corr),
                     F_coulomb=forces(ca.tanh(dq / P["wrench_friction_velocity"])),
                     F_viscous=forces(dq), s_B=s_B, l_B=l_B, k_B=k_B))

    return Stage(
        "legs", "legs' own dynamics, torque-sensor offset, ground forces from the torques",
        "eq. 20", body, outputs=OUTPUTS,
        inputs=signals("legs_inputs", [
            ("inputs", inputs.OUTPUTS, ["sensors"]), ("joints", joints.OUTPUTS, ["dq", "ddq"]),
            ("trunk", trunk.OUTPUTS, ["R_WB", "w_B"]), ("terrain", terrain.OUTPUTS, ["n"])]),
        reads=pick(MEMORY, "legs_reads", ["t", "tau_cmd", "tau_model", "tau_offset"]),
        memory=pick(MEMORY, "legs_memory", ["tau_model", "tau_offset"]),
        params=pick(CTRL_PARAMS, "legs_params", ["dt", "foot_radius", "leg_dynamics",
                                                 "leg_acceleration", "actuator_lag",
                                                 "torque_offset_time",
                                                 "wrench_friction_velocity"]))
