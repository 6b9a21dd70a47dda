"""Synthetic wrench sequences from a known rigid body (a test helper, not a test module).

:func:`simulate` integrates a rigid trunk (mass m, CoM c relative to the trunk centre O, full
inertia about its CoM) at 1 kHz under the ground forces of a trot-like alternating diagonal
stance (1.5 Hz gait: each diagonal pair stands 1/3 s) and optional external wrenches (pushes)
and payload steps. A simple controller that knows the truth (PD on the CoM height and the
attitude, forces spread over the stance feet by damped least squares) keeps it upright; the
footholds are placed around the true CoM (as eq. 10 does once the estimate is right) with
random errors, so the trunk rocks about each diagonal. Forces are held over a tick (zero-order
hold, like MuJoCo's step); the sensors of tick k are read at its start (gyro w_k, accelerometer
from the forces of tick k, forces of tick k), as a real robot delivers them.

Noise (realistic levels, white, per sample): foot forces 25 N per component (about 1 % of the
torque range), accelerometer 0.032 m/s^2 (1e-3 m/s^2/sqrt(Hz) at 1 kHz), gyro 1.4e-3 rad/s
(4.4e-5 rad/s/sqrt(Hz)), foot positions 1 mm, attitude 1 mrad (only splits the innovation into
vertical and horizontal: forces and arms reach the estimator rotated by the same R_WB).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import functools

import numpy as np

from scalf_casadi.estimation.wrench import (WRENCH_INPUT, WRENCH_OUTPUT, WrenchEstimator,
                                            build_wrench_function)

G_W = np.array([0.0, 0.0, -9.81])
NOMINAL_FEET_B = np.array([[0.55, 0.28], [0.55, -0.28], [-0.55, 0.28], [-0.55, -0.28]])
"""Foot xy relative to the trunk centre, B (legs FL, FR, RL, RR), roughly Scalf-III's."""
PAIRS = ((0, 3), (1, 2))
HEIGHT = 0.7
HALF_PERIOD = 1.0 / 3.0
INERTIA = np.array([9.684375, 47.795833, 54.360833])
"""The model's trunk inertia (models/scalf3), kg m^2."""


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def cross(a, b):
    """a x b of 3-vectors (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def cross_rows(a, b):
    """Row-wise a_i x b_i of (n, 3) arrays."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def expm_so3(phi):
    th = np.linalg.norm(phi)
    K = skew(phi)
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th ** 2 * K @ K


def log_so3(R):
    c = np.clip((np.trace(R) - 1) / 2, -1, 1)
    th = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return 0.5 * v if th < 1e-9 else th / (2 * np.sin(th)) * v


@dataclass
class Push:
    """External force on the trunk: ``force`` (N, W) at ``point`` (B, relative to O) over
    [t0, t0 + duration)."""

    t0: float
    duration: float
    force: tuple
    point: tuple = (0.0, 0.0, 0.0)


@dataclass
class Load:
    """Payload of ``mass`` kg (negative: unload) rigidly added at ``position`` (B, rel. O) at t0."""

    t0: float
    mass: float
    position: tuple


@dataclass
class Noise:
    force: float = 25.0
    acc: float = 0.032
    gyro: float = 1.4e-3
    foot: float = 1e-3
    attitude: float = 1e-3
    acc_bias: tuple = (0.0, 0.0, 0.0)
    force_bias: float = 0.0


@dataclass
class Sequence:
    """Inputs (one WRENCH_INPUT row per tick) and the truth."""

    t: np.ndarray
    inputs: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    tilt_deg: np.ndarray
    foot_fz: np.ndarray
    meta: dict = field(default_factory=dict)


def simulate(duration, mass=320.0, com=(0.15, -0.08, 0.0), *, seed=0, pushes=(), loads=(),
             noise: Noise | None = None, dt=1e-3, foothold_error=0.01,
             velocity=(0.0, 0.0)) -> Sequence:
    """Integrate the synthetic trot (see the module doc) and return the estimator inputs.

    ``velocity``: commanded horizontal CoM velocity, W, m/s (ramped in over the first second).
    """
    rng = np.random.default_rng(seed)
    noise = noise or Noise()
    m = float(mass)
    c_B = np.array(com, dtype=float)
    I_c = np.diag(INERTIA).astype(float)
    R = np.eye(3)
    p_O = np.array([0.0, 0.0, HEIGHT])
    p_c = p_O + R @ c_B
    v_c = np.zeros(3)
    w = np.zeros(3)
    n = int(round(duration / dt))
    feet = np.zeros((4, 3))
    pair = -1
    force_bias = rng.uniform(-1, 1, (4, 3)) * noise.force_bias
    out = dict(t=np.zeros(n), inputs=np.zeros((n, WRENCH_INPUT.size)), mass=np.zeros(n),
               com=np.zeros((n, 2)), tilt=np.zeros(n), fz=np.zeros((n, 4)))
    loads = sorted(loads, key=lambda ld: ld.t0)
    li = 0
    for k in range(n):
        t = k * dt
        while li < len(loads) and t >= loads[li].t0 - 1e-12:
            ld = loads[li]
            li += 1
            v_O = v_c - R @ cross(w, c_B)
            pos = np.array(ld.position, float)
            m_new = m + ld.mass
            c_new = (m * c_B + ld.mass * pos) / m_new
            d_old, d_pay = c_B - c_new, pos - c_new
            I_c = (I_c + m * (d_old @ d_old * np.eye(3) - np.outer(d_old, d_old))
                   + ld.mass * (d_pay @ d_pay * np.eye(3) - np.outer(d_pay, d_pay)))
            m, c_B = m_new, c_new
            p_c = p_O + R @ c_B
            v_c = v_O + R @ cross(w, c_B)
        # Gait: the pair standing now and its footholds (placed around the true CoM).
        new_pair = int(t // HALF_PERIOD) % 2
        if new_pair != pair:
            pair = new_pair
            yaw0 = np.arctan2(R[1, 0], R[0, 0])
            Rz = np.array([[np.cos(yaw0), -np.sin(yaw0)], [np.sin(yaw0), np.cos(yaw0)]])
            centre = p_c[0:2] + v_c[0:2] * (0.5 * HALF_PERIOD) + 0.05 * v_c[0:2]  # Raibert
            for leg in PAIRS[pair]:
                feet[leg, 0:2] = centre + Rz @ NOMINAL_FEET_B[leg] + rng.normal(0, foothold_error,
                                                                                  2)
                feet[leg, 2] = 0.0
        stance_legs = PAIRS[pair]
        t_in = t - (t // HALF_PERIOD) * HALF_PERIOD
        ramp = 0.15 * HALF_PERIOD
        trust = float(np.clip(min(t_in / ramp, (HALF_PERIOD - t_in) / ramp), 0, 1))
        # Controller (knows the truth): PD on the CoM height and velocity, attitude.
        z_d = HEIGHT + c_B[2] + 0.01 * np.sin(2 * np.pi * 3.0 * t)
        v_d = np.array(velocity, float) * min(t, 1.0)
        a_d = np.array([-8.0 * (v_c[0] - v_d[0]), -8.0 * (v_c[1] - v_d[1]),
                        150.0 * (z_d - p_c[2]) - 25.0 * v_c[2]])
        yaw = np.arctan2(R[1, 0], R[0, 0])
        cy, sy = np.cos(yaw), np.sin(yaw)
        R_yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        dw_d = -120.0 * log_so3(R_yaw.T @ R) - 25.0 * w
        F_d = m * (a_d - G_W)
        M_d = R @ (I_c @ dw_d + cross(w, I_c @ w))
        A = np.zeros((6, 3 * len(stance_legs)))
        for j, leg in enumerate(stance_legs):
            A[0:3, 3 * j:3 * j + 3] = np.eye(3)
            A[3:6, 3 * j:3 * j + 3] = skew(feet[leg] - p_c)
        wrench = np.concatenate([F_d, M_d])
        S = np.diag([1.0, 1.0, 1.0, 4.0, 4.0, 4.0])  # moments weighed more (arms ~0.6 m)
        As = S @ A
        f = As.T @ np.linalg.solve(As @ As.T + 1e-3 * np.eye(6), S @ wrench)
        forces = np.zeros((4, 3))
        for j, leg in enumerate(stance_legs):
            forces[leg] = f[3 * j:3 * j + 3]
        # External wrench.
        F_ext, M_ext = np.zeros(3), np.zeros(3)
        for ps in pushes:
            if ps.t0 <= t < ps.t0 + ps.duration:
                fe = np.array(ps.force, float)
                F_ext += fe
                M_ext += cross(R @ np.array(ps.point, float) - R @ c_B, fe)
        # Dynamics about the CoM.
        F_tot = forces.sum(axis=0)
        M_c = cross_rows(feet - p_c, forces).sum(axis=0) + M_ext
        a_c = (F_tot + F_ext) / m + G_W
        dw = np.linalg.solve(I_c, R.T @ M_c - cross(w, I_c @ w))
        a_O = a_c - R @ (cross(dw, c_B) + cross(w, cross(w, c_B)))
        p_O_now = p_c - R @ c_B
        # Sensors of this tick.
        R_est = R @ expm_so3(rng.normal(0, noise.attitude, 3))
        f_B = forces @ R
        f_B_meas = f_B + rng.normal(0, noise.force, (4, 3)) + force_bias
        f_B_meas[[leg for leg in range(4) if leg not in stance_legs]] = 0.0
        r_B = (feet - p_O_now) @ R
        r_B_meas = r_B + rng.normal(0, noise.foot, (4, 3))
        acc = R.T @ (a_O - G_W) + rng.normal(0, noise.acc, 3) + np.array(noise.acc_bias)
        gyro = w + rng.normal(0, noise.gyro, 3)
        stance = np.zeros(4)
        stance[list(stance_legs)] = trust
        out["inputs"][k] = WRENCH_INPUT.pack(dict(
            t=t, stance=stance, f_W=(R_est @ f_B_meas.T).T.ravel(),
            r_W=(R_est @ r_B_meas.T).T.ravel(), acc=acc, gyro=gyro,
            R_WB=R_est.ravel()), default=0.0)
        out["t"][k] = t
        out["mass"][k] = m
        out["com"][k] = c_B[0:2]
        out["tilt"][k] = np.degrees(np.arccos(np.clip(R[2, 2], -1, 1)))
        out["fz"][k] = forces[:, 2]
        # Integrate over the tick (forces held).
        v_c = v_c + dt * a_c
        p_c = p_c + dt * v_c
        w = w + dt * dw
        R = R @ expm_so3(dt * w)
        p_O = p_c - R @ c_B
    return Sequence(t=out["t"], inputs=out["inputs"], mass=out["mass"], com=out["com"],
                    tilt_deg=out["tilt"], foot_fz=out["fz"])


class Runner:
    """Runs the estimator over a sequence (CasADi VM, or any callable with the same signature)."""

    def __init__(self, est: WrenchEstimator | None = None, fn=None) -> None:
        self.est = est or WrenchEstimator()
        self.fn = fn or wrench_function()

    def run(self, seq: Sequence, mass0=300.0, com0=(0.0, 0.0), record_memory=False):
        mem = self.est.initial_memory(mass0, com0)
        par = self.est.params_vector()
        outs = np.zeros((len(seq.t), WRENCH_OUTPUT.size))
        mems = []
        for k in range(len(seq.t)):
            r = self.fn(mem, seq.inputs[k], par)
            mem_next, out = (np.asarray(x, dtype=float).ravel() for x in r)
            if record_memory:
                mems.append(mem.copy())
            mem = mem_next
            outs[k] = out
        return Result(seq, outs, mem, mems)


@dataclass
class Result:
    seq: Sequence
    out: np.ndarray
    mem: np.ndarray
    mems: list

    def get(self, name):
        return self.out[:, WRENCH_OUTPUT.slice(name)].squeeze()

    def events(self):
        """[(code, detected_at_s, onset_s), ...]."""
        ev = self.get("event")
        et = self.get("event_time")
        return [(int(ev[k]), float(self.seq.t[k]), float(et[k])) for k in np.flatnonzero(ev)]


@functools.lru_cache(maxsize=1)
def wrench_function():
    """The estimator's CasADi function, built once per test session."""
    return build_wrench_function()
