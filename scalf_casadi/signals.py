"""Signals that cross the controller's boundary, defined once: sensors in, command in.

The plant fills :data:`SENSORS` from MuJoCo's sensors by name; the controller reads only this
vector (never the simulator's state); the FMU's variable table is generated from these layouts.
"""

from __future__ import annotations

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
