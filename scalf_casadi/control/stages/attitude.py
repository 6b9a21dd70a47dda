"""Stage ``attitude``: the attitude filter's prediction, the gyro integrated
(estimation/attitude.py); its correction follows the trunk state (stages/trunk.py)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.control.layouts import CTRL_PARAMS, MEMORY
from scalf_casadi.control.stages import inputs
from scalf_casadi.estimation.attitude import predict_attitude
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, pick, signals

OUTPUTS = Layout("attitude_output", [
    Field("quat", 4, "1", "predicted q_WB [w, x, y, z] of the filter"),
    Field("w_B", 3, "rad/s", "bias-corrected angular velocity of the filter, B"),
    Field("bias", 3, "rad/s", "gyro-bias estimate the prediction used, B"),
    Field("ready", 1, "1", "1 once roll and pitch were initialised"),
    Field("quat_used", 4, "1", "q_WB the tick uses: the filter's or the IMU's"),
    Field("w_B_used", 3, "rad/s", "angular velocity the tick uses, B"),
])


def _predict(M, s, P):
    S = SENSORS.unpack(s["inputs.sensors"])
    use_filter = P["attitude_filter"] > 0.5
    att = predict_attitude(M["att_quat"], M["gyro_bias"], M["att_ready"], S["gyro"], S["acc"],
                           P["dt"])
    return {}, dict(quat=att.quat, w_B=att.w_B, bias=att.bias, ready=att.ready,
                    quat_used=ca.if_else(use_filter, att.quat, S["quat"]),
                    w_B_used=ca.if_else(use_filter, att.w_B, S["gyro"]))


STAGE = Stage(
    "attitude", "attitude filter, prediction: the gyro integrated (or the IMU quaternion)", "",
    _predict, outputs=OUTPUTS,
    inputs=signals("attitude_inputs", [("inputs", inputs.OUTPUTS, ["sensors"])]),
    reads=pick(MEMORY, "attitude_reads", ["att_quat", "gyro_bias", "att_ready"]),
    params=pick(CTRL_PARAMS, "attitude_params", ["dt", "attitude_filter"]))

