"""Stage ``leg_kinematics``: foot positions and leg Jacobians of the measured joint angles
(kinematics/leg.py), computed once for the stages that need them (contact, trunk, swing)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.stages import inputs
from scalf_casadi.conventions import N_JOINTS, N_LEGS
from scalf_casadi.kinematics.leg import leg_kinematics_function
from scalf_casadi.kinematics.robot import RobotDescription
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, signals

OUTPUTS = Layout("leg_kinematics_output", [
    Field("p_foot_B", 3 * N_LEGS, "m", "foot-sphere centres relative to the trunk centre, "
          "stacked by leg, B"),
    Field("J_foot_B", 3 * N_JOINTS, "m/rad", "the four 3x3 leg Jacobians stacked by leg "
          "(12 x 3, column-major), B"),
    Field("Jw_calf_B", 3 * N_JOINTS, "1", "the calves' angular Jacobians relative to the trunk "
          "(12 x 3, column-major), B"),
])


def matrix(s: dict, name: str) -> ca.SX:
    """The (12, 3) stacked Jacobian ``name`` (J_foot_B, Jw_calf_B) from a stage's inputs, as
    ``leg_kinematics_function`` returns it."""
    return ca.reshape(s["leg_kinematics." + name], N_JOINTS, 3)


def stage(robot: RobotDescription) -> Stage:
    leg_kin = leg_kinematics_function(robot)

    def body(M, s, P):
        p, J, Jw = leg_kin(SENSORS.unpack(s["inputs.sensors"])["q"])
        return {}, dict(p_foot_B=p, J_foot_B=J, Jw_calf_B=Jw)

    return Stage("leg_kinematics", "foot positions and leg Jacobians of the joint angles", "",
                 body, outputs=OUTPUTS,
                 inputs=signals("leg_kinematics_inputs", [("inputs", inputs.OUTPUTS,
                                                           ["sensors"])]))
