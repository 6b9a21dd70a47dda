"""Signals that cross the controller's boundary, defined once: sensors in, command in.

The plant fills :data:`SENSORS` from MuJoCo's sensors by name; the controller reads only this
vector (never the simulator's state); the FMU's variable table is generated from these layouts.
"""

from __future__ import annotations

from scalf_casadi.conventions import N_JOINTS, N_LEGS
from scalf_casadi.layout import Field, Layout

SENSORS = Layout("sensors", [
    Field("quat", 4, "1", "IMU orientation of B in W, quaternion [w, x, y, z]"),
    Field("gyro", 3, "rad/s", "IMU angular velocity, B axes"),
    Field("acc", 3, "m/s^2", "IMU specific force (a - g), B axes"),
    Field("q", 12, "rad", "joint positions, legs FL FR RL RR x (hip, thigh, calf)"),
    Field("dq", 12, "rad/s", "joint velocities, same order"),
    Field("tau", 12, "N m", "measured joint torques, same order"),
])
"""One sensor frame, as a real Scalf-III delivers it."""

COMMAND = Layout("command", [
    Field("velocity", 3, "m/s, rad/s", "[vx, vy] in the heading frame H and the yaw rate"),
])
"""The operator's command."""

TRUTH = Layout("truth", [
    Field("p_W", 3, "m", "trunk-centre position, W"),
    Field("rpy", 3, "rad", "roll, pitch, yaw of B in W"),
    Field("v_H", 3, "m/s", "trunk-centre velocity in the heading frame H"),
    Field("yaw_rate", 1, "rad/s", "yaw rate"),
    Field("height", 1, "m", "trunk-centre height above the floor (inclined terrain: along "
          "the normal of the ground under it)"),
    Field("fz", N_LEGS, "N", "vertical contact force on each foot"),
    Field("trunk_contact", 1, "1", "1 while the trunk box touches the floor (a fall)"),
])
"""Ground truth of the plant (the Python plant and the plant FMU), for metrics and the fall
test only, never for the controller."""

TRUTH_EXTRA = Layout("truth_extra", [
    Field("com", 2, "m", "true CoM [c_x, c_y] of trunk + payload + moved load (the prototype: "
          "the whole robot), relative to the trunk centre, B"),
    Field("m_pyl", 1, "kg", "payload on the robot"),
    Field("tau_actuator", N_JOINTS, "N m", "true actuator torque in the tick's last plant step"),
    Field("tau_measured", N_JOINTS, "N m",
          "joint torques the controller read (the torque sensors)"),
    Field("gyro_bias", 3, "rad/s", "true gyro bias, B axes"),
    Field("accel_bias", 3, "m/s^2", "true accelerometer bias, B axes"),
])
"""Ground truth besides TRUTH, for the log only (the plant FMU outputs it too, block
``truth_extra``); the loop logs the last four blocks only on a realistic plant."""
