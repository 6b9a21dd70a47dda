"""Attitude from gyro and accelerometer: a Mahony-type complementary filter.

Beyond the paper (which reads the attitude from the robot's AHRS): the controller keeps its own
orientation estimate ``q_WB`` (quaternion [w, x, y, z]) and gyro-bias estimate ``b`` (rad/s, B)
in its memory, so it needs no orientation output from the IMU. One tick, split into a
prediction (used by the rest of the tick) and a correction (stored for the next tick):

Prediction (gyro integration)::

    w_B    = w_gyro - b                                   (bias-corrected rate, B, rad/s)
    q_pred = q_prev (x) exp(w_B dt / 2)                   (renormalised)

Correction (toward the gravity direction the accelerometer sees, with the trunk's own
acceleration removed)::

    a_imu  = R_pred f_B - g e_z                           (acceleration the IMU says, W)
    c_v    = (v_W(k) - v_W(k-1)) / dt - a_imu             (what the velocity filter added to it
                                                            this tick: its leg-odometry
                                                            correction, W, m/s^2)
    a_W    = a_imu + LPF_fa(c_v)                          (trunk acceleration from the velocity
                                                            estimate; first-order low-pass,
                                                            cutoff f_a = ACCELERATION_CUTOFF_HZ)
    f_g    = (f_B - R_pred^T a_W) / g                     (measured "up" in B, about unit)
           = R_pred^T (e_z - LPF_fa(c_v) / g)
    u_est  = R_pred^T e_z                                 (predicted "up" in B)
    e      = f_g x u_est                                  (tilt error, B, rad for small errors)
    e     <- sat(e + carry),  carry' = (e + carry - sat(e + carry)) exp(-dt / CARRY_TIME)
                                                           (|e| bounded by MAX_TILT_ERROR, the
                                                            excess carried over, see below)
    q_new  = q_pred (x) exp(k_p e dt / 2)                 k_p = ``attitude_gain`` (1/s)
    b_new  = b - k_i e dt,  k_i = k_p^2 / 4               (Mahony integral term: critically
                                                            damped tilt-error dynamics
                                                            s^2 + k_p s + k_i)

Why this works: the velocity estimate (``estimation.state_estimator``) integrates ``a_imu`` and is
pulled toward leg odometry with the gain ``c k_v`` (trust c, ``velocity_gain`` k_v), so
``c_v = c k_v (v_leg - v_pred)``. A tilt error delta makes ``a_imu`` wrong by about g delta
horizontally, the integrated velocity drifts away from leg odometry, and ``c_v`` settles at
``-g delta`` (horizontal): exactly the gravity direction the accelerometer shows once the
kinematic acceleration of the stance legs is taken out. Written this way the accelerometer
cancels at every frequency (foot impacts never reach the attitude) and only the leg-odometry
correction is low-passed: a foot slipping at touchdown puts a ~1 m/s, ~30 ms error into the
velocity estimate, which without the low-pass maps into the attitude as ``k_p v_err / g`` (2-7
deg of roll in ``trot-in-place`` with the CoM at [-0.12, 0.09] m, whose trunk drifts at 0.6 m/s
before the CoM is found). What matters most for the CoM estimate is the part of the attitude
error locked to the steps: the MPC answers it with a front/hind force difference that eq. 19
reads as a CoM offset. In ``trot-in-place`` (attitude filter only, k_p 1/s) that pitch error was
0.24 deg peak to peak with ``a_W`` low-passed as a whole (c_x biased by -0.35 cm), 0.14 deg with
only the correction low-passed (-0.28 cm) and 0.075 deg with k_p 0.5/s (-0.01 cm). ``e`` is perpendicular to the estimated vertical, so only roll and pitch are corrected
(and only the horizontal components of the gyro bias are estimated); the yaw is the integrated
gyro and drifts with the bias about the vertical, as on a real robot (the heading frame H follows
it). An accelerometer bias b_a tilts the estimate by b_a / g (0.02 m/s^2: 0.12 deg): no filter of
this kind can tell it from a tilt.

The bound: with the noisy IMU emulated, a foot slipping at a touchdown of ``com-offset`` (the trunk
drifting at 0.4-0.7 m/s before the CoM is found) put 3.7 m/s into the velocity estimate, the
filter turned the roll estimate by 8 deg within 70 ms, and the robot fell (2 of 3 seeds). |e| is
therefore bounded by ``MAX_TILT_ERROR`` (0.2 rad, above the largest |e| of normal trotting, 0.155
in ``trot-sideways``), so a glitch turns the estimate at most k_p 0.2 rad/s. A plain clip biased
the estimate (the glitches are one-sided while the trunk drifts: 1 deg of roll error), so the
clipped excess is carried over to the next ticks and released as the error turns back (with a
leak of ``CARRY_TIME``, so that an error which stays large is not over-corrected later): a glitch
that comes and goes then integrates to what it was, only spread out in time.

``f_g`` is scaled by the constant g rather than normalised (Mahony's ``f / |f|``): |f| swings with
the vertical bounce of the trot, and dividing by it correlates the gain with the stance phase
(a -0.18 deg pitch bias in ``trot-in-place`` when tried). Below ``MIN_SPECIFIC_FORCE`` (free fall)
there is no correction.

Tuning (on ``trot-in-place``, its CoM [-0.12, 0.09] m variant and ``trot-sideways``, ideal and with
an emulated noisy IMU; never on ``com-offset`` or ``trot-forward``, which judge it): f_a = 3 Hz
(1 Hz and 10 Hz gave larger errors), the default ``attitude_gain`` 0.5 1/s (1/s doubled the
step-locked pitch error, see above; 0.3 1/s left 0.3 deg of gyro-bias error after 12 s with the
emulated IMU).

Power-on: the first frame whose specific force is within ``READY_TOLERANCE`` of g (the robot
stands still in the ``home`` keyframe) sets roll and pitch from the accelerometer
(:func:`quat_from_gravity`, yaw kept); until then the gyro is integrated from the identity. While
standing (before the trot) the gain is at least ``INIT_GAIN``, so a start transient of the
accelerometer is averaged out before the trot (time constant 0.1 s in a 0.5 s stand).

All of it CasADi expressions: part of the controller graph, hence of the generated C and the FMU.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from scalf_casadi.conventions import GRAVITY
from scalf_casadi.rotations import quat_to_rot

INIT_GAIN = 10.0
"""Smallest correction gain k_p while the robot stands before the trot, 1/s (chosen on the start
of ``trot-in-place``: 10 left 0.01 deg of pitch error at the end of the 0.5 s stand, 3 left 0.3,
1 left 1.1; the leg-odometry velocity of the first ticks, 5 cm/s off while the feet settle, sets
the 3.8 deg peak error of the first 10 ms)."""
READY_TOLERANCE = 0.1
"""Power-on: |f| within this fraction of g initialises roll and pitch from the accelerometer."""
ACCELERATION_CUTOFF_HZ = 3.0
"""Cutoff of the low-pass on the velocity filter's leg-odometry correction, Hz (module doc)."""
MAX_TILT_ERROR = 0.2
"""Bound of |e|, rad (module doc): above every value of normal trotting (0.155 at most in
``trot-sideways``), reached only while the velocity estimate is in a glitch."""
CARRY_TIME = 0.3
"""Time constant with which the part of e beyond MAX_TILT_ERROR is carried over, s. Chosen on
``trot-in-place`` with the CoM at [0.12, 0.10] and [-0.15, 0.08] m and the emulated noisy IMU
(3 seeds): 0.3 s gave the levellest trunk (true roll rms 0.22-0.43 deg against 0.24-0.51 at 1 s
and 0.25-0.51 at 3 s); 3 s once kept the CoM estimate from converging within 14 s, although the
longer leaks halve the mean roll-estimate error of the drift phase on ideal sensors."""
MIN_SPECIFIC_FORCE = 0.2 * GRAVITY
"""Below this |f_B - R^T a_W| (free fall) the accelerometer gives no direction: no correction."""


def quat_mul(a, b) -> ca.SX:
    """Hamilton product a (x) b of quaternions [w, x, y, z] (4,)."""
    aw, av = a[0], a[1:4]
    bw, bv = b[0], b[1:4]
    return ca.vertcat(aw * bw - ca.dot(av, bv), aw * bv + bw * av + ca.cross(av, bv))


def quat_exp(phi) -> ca.SX:
    """Unit quaternion (4,) of the rotation vector ``phi`` (3,) rad (exact; series near 0)."""
    n2 = ca.sumsqr(phi)
    n = ca.sqrt(n2)
    small = n < 1e-6
    half = 0.5 * n
    c = ca.if_else(small, 1 - n2 / 8, ca.cos(half))
    s_over_n = ca.if_else(small, 0.5 - n2 / 48, ca.sin(half) / ca.if_else(small, 1, n))
    return ca.vertcat(c, s_over_n * phi)


def quat_normalise(q) -> ca.SX:
    """``q`` / |q| (4,); the identity if |q| is 0."""
    n = ca.sqrt(ca.sumsqr(q))
    return ca.if_else(n > 1e-9, q / ca.if_else(n > 1e-9, n, 1), ca.vertcat(1, 0, 0, 0))


def quat_from_rpy(roll, pitch, yaw) -> ca.SX:
    """Quaternion (4,) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = ca.cos(roll / 2), ca.sin(roll / 2)
    cp, sp = ca.cos(pitch / 2), ca.sin(pitch / 2)
    cy, sy = ca.cos(yaw / 2), ca.sin(yaw / 2)
    return ca.vertcat(cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                      cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def quat_from_gravity(f_B, yaw=0) -> ca.SX:
    """Quaternion (4,) whose roll and pitch put the specific force ``f_B`` (3,) m/s^2, B, of a
    robot at rest along +z of W (f = -g at rest); yaw ``yaw`` rad."""
    roll = ca.atan2(f_B[1], f_B[2])
    pitch = ca.atan2(-f_B[0], ca.sqrt(f_B[1] ** 2 + f_B[2] ** 2))
    return quat_from_rpy(roll, pitch, yaw)


@dataclass(frozen=True)
class AttitudePrediction:
    """Gyro-integrated attitude of this tick (CasADi expressions).

    Attributes:
        quat: (4,) predicted q_WB [w, x, y, z] (the attitude the tick uses).
        w_B: (3,) bias-corrected angular velocity, B axes, rad/s.
        bias: (3,) gyro-bias estimate the prediction used, B, rad/s.
        ready: 1 once roll and pitch were initialised from the accelerometer.
    """

    quat: ca.SX
    w_B: ca.SX
    bias: ca.SX
    ready: ca.SX


@dataclass(frozen=True)
class AttitudeCorrection:
    """New filter memory (CasADi expressions).

    Attributes:
        quat: (4,) corrected q_WB for the next tick. bias: (3,) gyro bias, B, rad/s.
        ready: 1 once initialised. error: (3,) tilt error e of the module doc, B, rad.
    """

    quat: ca.SX
    bias: ca.SX
    ready: ca.SX
    error: ca.SX
    carry: ca.SX


def predict_attitude(quat_prev, bias_prev, ready_prev, gyro, acc, dt) -> AttitudePrediction:
    """Prediction step (module doc), with the power-on initialisation.

    Args:
        quat_prev: (4,) corrected q_WB of the last tick. bias_prev: (3,) gyro bias, B, rad/s.
        ready_prev: 1 once initialised (0 at power-on).
        gyro: (3,) measured angular velocity, B, rad/s. acc: (3,) specific force, B, m/s^2.
        dt: tick, s.
    """
    w_B = gyro - bias_prev
    q_gyro = quat_normalise(quat_mul(quat_prev, quat_exp(w_B * dt)))
    still = ca.fabs(ca.norm_2(acc) - GRAVITY) < READY_TOLERANCE * GRAVITY
    init = ca.logic_and(ready_prev < 0.5, still)
    yaw = _yaw_of_quat(q_gyro)
    quat = ca.if_else(init, quat_from_gravity(acc, yaw), q_gyro)
    return AttitudePrediction(quat=quat, w_B=w_B, bias=bias_prev,
                              ready=ca.logic_or(ready_prev > 0.5, init))


def trunk_acceleration(corr_prev, v_W, v_prev, R_WB, acc, dt) -> tuple[ca.SX, ca.SX]:
    """Trunk acceleration (3,), W axes, m/s^2: the IMU's ``R_WB acc - g e_z`` plus the low-passed
    correction the velocity filter applied this tick (module doc).

    Args:
        corr_prev: (3,) low-passed correction of the last tick, W, m/s^2.
        v_W, v_prev: (3,) velocity estimate of this tick and of the last, W, m/s.
        R_WB: (3, 3) attitude the velocity estimate used. acc: (3,) specific force, B, m/s^2.
        dt: tick, s.

    Returns:
        (a_W, corr): the acceleration and the new low-passed correction, both (3,), W, m/s^2.
    """
    a_imu = R_WB @ acc - ca.vertcat(0, 0, GRAVITY)
    beta = 1 - ca.exp(-2 * ca.pi * ACCELERATION_CUTOFF_HZ * dt)
    corr = corr_prev + beta * ((v_W - v_prev) / dt - a_imu - corr_prev)
    return a_imu + corr, corr


def correct_attitude(pred: AttitudePrediction, acc, a_W, dt, gain, standing,
                     carry=0) -> AttitudeCorrection:
    """Correction step (module doc).

    Args:
        pred: this tick's prediction.
        acc: (3,) specific force, B, m/s^2.
        a_W: (3,) trunk acceleration (:func:`trunk_acceleration`), W axes, m/s^2.
        dt: tick, s. gain: k_p, 1/s.
        standing: 1 before the trot (the gain is then at least :data:`INIT_GAIN`).
    """
    R = quat_to_rot(pred.quat)
    f = acc - R.T @ a_W
    valid = ca.norm_2(f) > MIN_SPECIFIC_FORCE
    u_est = R.T @ ca.DM([0, 0, 1])
    e_raw = ca.if_else(valid, ca.cross(f / GRAVITY, u_est), ca.DM.zeros(3))
    e_tot = e_raw + carry
    n_e = ca.norm_2(e_tot)
    e = e_tot * ca.fmin(1, MAX_TILT_ERROR / ca.if_else(n_e > MAX_TILT_ERROR, n_e, MAX_TILT_ERROR))
    carry_next = (e_tot - e) * ca.exp(-dt / CARRY_TIME)
    k_p = ca.if_else(standing, ca.fmax(gain, INIT_GAIN), gain)
    k_i = gain ** 2 / 4
    quat = quat_normalise(quat_mul(pred.quat, quat_exp(k_p * e * dt)))
    return AttitudeCorrection(quat=quat, bias=pred.bias - k_i * e * dt, ready=pred.ready,
                              error=e, carry=carry_next)


def _yaw_of_quat(q) -> ca.SX:
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
