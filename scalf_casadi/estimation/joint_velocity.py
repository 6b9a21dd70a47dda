"""Joint velocities from the joint angles: a low-passed backward difference.

Beyond the paper (which reads joint velocities from sensors): without velocity sensors the
controller differentiates its (encoder-quantised) joint angles and low-passes the result::

    dq_raw(k) = (q(k) - q(k-1)) / dt                                (rad/s)
    dq(k)     = dq(k-1) + alpha (dq_raw(k) - dq(k-1)),  alpha = 1 - exp(-2 pi f_c dt)

(a first-order low-pass of cutoff ``f_c`` = ``joint_velocity_cutoff_hz``, discretised exactly for
a constant input over the tick). Its transfer function from q to dq is::

    H(z) = alpha (1 - z^-1) / (dt (1 - (1 - alpha) z^-1))

so a sinusoid of frequency f << 1/dt comes out with about the gain of the low-pass and a lag of
about ``atan(2 pi f tau) / (2 pi f) + dt / 2`` with ``tau = dt (1 - alpha) / alpha`` (the
low-pass, which takes the current difference, plus half a tick of the difference): 1.64 ms in
all at f_c = 100 Hz and 1 kHz (tau tends to 1 / (2 pi f_c) - dt / 2 for f_c << 1 / dt).
An encoder step ``delta`` (rad) shows up as ``alpha delta / dt`` at the tick it happens and decays
with the time constant ``1 / (2 pi f_c)``.

At power-on (no previous angle) the difference is taken as zero. The previous angles and the
filtered velocities live in the controller memory; all of it CasADi expressions.
"""

from __future__ import annotations

import math

import casadi as ca


def lowpass_alpha(cutoff_hz, dt):
    """Coefficient alpha (1) of the first-order low-pass of cutoff ``cutoff_hz`` (Hz) at tick
    ``dt`` (s); works on numbers and CasADi symbols."""
    if isinstance(cutoff_hz, (int, float)) and isinstance(dt, (int, float)):
        return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
    return 1 - ca.exp(-2 * ca.pi * cutoff_hz * dt)


def difference_velocity(q, q_prev, dq_prev, dt, cutoff_hz, first) -> ca.SX:
    """One tick of the filtered difference (module doc).

    Args:
        q: (12,) joint angles now, rad. q_prev: (12,) joint angles of the last tick, rad.
        dq_prev: (12,) filtered velocities of the last tick, rad/s.
        dt: tick, s. cutoff_hz: low-pass cutoff, Hz.
        first: 1 at the first tick after power-on (q_prev unknown: the difference is 0).

    Returns:
        (12,) joint-velocity estimate, rad/s.
    """
    raw = (q - ca.if_else(first, q, q_prev)) / dt
    return dq_prev + lowpass_alpha(cutoff_hz, dt) * (raw - dq_prev)
