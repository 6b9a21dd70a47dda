"""Stage ``inputs``: the sensor frame and the command, a non-finite scalar held at its last
finite value (fault ``sensor_not_finite``)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import MEMORY
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import COMMAND, SENSORS
from scalf_casadi.stage import Stage, pick

OUTPUTS = Layout("inputs_output", [
    Field("sensors", SENSORS.size, "", "the sensor frame (layout SENSORS), each non-finite "
          "scalar replaced by its last finite value"),
    Field("command", COMMAND.size, "m/s, rad/s", "the command, a non-finite scalar set to 0"),
    Field("bad_frame", 1, "1", "1 if a sensor or command scalar was not finite this tick"),
])


def _body(M, s, P):
    sens, cmd_in = s["tick.sensors"], s["tick.command"]
    # Fault: a NaN or Inf scalar is replaced by its last finite value (NaN fails the test).
    finite = ca.fabs(sens) < 1e300
    sens_ok = ca.if_else(finite, sens, M["last_sensors"])
    bad_frame = ca.sum1(finite) < SENSORS.size
    cmd_finite = ca.fabs(cmd_in) < 1e300
    bad_frame = ca.logic_or(bad_frame, ca.sum1(cmd_finite) < COMMAND.size)
    cmd = ca.if_else(cmd_finite, cmd_in, 0)
    return dict(last_sensors=sens_ok), dict(sensors=sens_ok, command=cmd, bad_frame=bad_frame)


STAGE = Stage(
    "inputs", "sensor frame and command; a non-finite scalar holds its last finite value", "",
    _body, outputs=OUTPUTS,
    inputs=Layout("tick_inputs", [Field("tick.sensors", SENSORS.size, "", "the sensor frame"),
                                  Field("tick.command", COMMAND.size, "m/s, rad/s",
                                        "the command [vx, vy, yaw_rate]")]),
    reads=pick(MEMORY, "inputs_reads", ["last_sensors"]),
    memory=pick(MEMORY, "inputs_memory", ["last_sensors"]))
