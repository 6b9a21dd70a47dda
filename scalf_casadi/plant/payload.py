"""Payload in the cabin, loaded and unloaded at run time (Sec. V-E, eq. 23).

The payload is a jointless body welded to the trunk with its frame at ``[x, y, z_top]`` in B
(``payload.position``, on the trunk's top face) and its inertial at its frame origin, so MuJoCo's
``body_sameframe`` shortcut is right for it. It is compiled with the configured mass and inertia
(a uniform 0.3 m cube: I = m 0.3^2 / 6 about every axis) and scaled at run time by
``s(t) in [0, 1]``::

    m(t) = s(t) m_pyl,    I(t) = s(t) I_pyl

``s`` is 1 from t = 0 when ``load_time`` is 0 (loaded from the start); otherwise it rises from 0 to
1 over ``PAYLOAD_RAMP_S`` = 0.2 s after ``load_time`` along a cosine (a step of up to 500 kg would
jolt the contact solver), and falls back to 0 over 0.2 s after ``unload_time`` (if >= 0). Every
change of the mass is followed by ``mj_setConst`` (on a scratch ``MjData``), which refreshes the
constants derived from masses (``body_subtreemass``, the inverse weights that scale contact
softness) and recomputes ``body_sameframe`` from the current ``body_ipos`` (so a trunk CoM offset
set by the plant stays honoured). MuJoCo computes ``subtree_com`` and the gravity load from
``body_mass`` on every ``mj_forward``; ``tests/plant/test_payload.py`` checks both.
"""

from __future__ import annotations

import math

import mujoco

from scalf_casadi.config import PAYLOAD_RAMP_S, PayloadConfig

BODY = "payload"
"""Name of the payload body (child of ``trunk``)."""
CUBE_SIDE_M = 0.3
"""Edge of the uniform cube whose inertia the payload gets, m."""


def add_payload(spec: mujoco.MjSpec, cfg: PayloadConfig, z_top: float) -> None:
    """Add the payload body to ``spec`` (only called when ``cfg.mass > 0``).

    Args:
        spec: the scene being assembled.
        cfg: payload section.
        z_top: height of the trunk's top face above the trunk centre, B, m.
    """
    body = spec.body("trunk").add_body(name=BODY, pos=[*cfg.position, z_top])
    body.explicitinertial = True
    body.mass = cfg.mass
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.inertia = [cfg.mass * CUBE_SIDE_M ** 2 / 6.0] * 3
    h = CUBE_SIDE_M / 2  # visual only: a flat slab centred on the CoM
    body.add_geom(name=BODY, type=mujoco.mjtGeom.mjGEOM_BOX, size=[h, h, 0.02],
                  contype=0, conaffinity=0, density=0.0, group=2, rgba=[0.2, 0.6, 0.2, 0.6])


def _smooth(u: float) -> float:
    """Cosine ramp 0 -> 1 for u in [0, 1], clipped outside."""
    u = min(1.0, max(0.0, u))
    return 0.5 - 0.5 * math.cos(math.pi * u)


class Payload:
    """Run-time mass schedule of the payload body.

    Args:
        cfg: payload section (``cfg.mass > 0``).
        model: the compiled model holding the ``payload`` body.
    """

    def __init__(self, cfg: PayloadConfig, model: mujoco.MjModel) -> None:
        self.cfg = cfg
        self.model = model
        self.body = model.body(BODY).id
        self.p_B = model.body_pos[self.body].copy()
        self._inertia = model.body_inertia[self.body].copy()
        self._scratch = mujoco.MjData(model)
        self._scale = -1.0

    def scale(self, t: float) -> float:
        """Loaded fraction s(t) of the payload mass at time ``t`` (s)."""
        c = self.cfg
        s = 1.0 if c.load_time <= 0.0 else _smooth((t - c.load_time) / PAYLOAD_RAMP_S)
        if c.unload_time >= 0.0:
            s *= 1.0 - _smooth((t - c.unload_time) / PAYLOAD_RAMP_S)
        return s

    def mass(self) -> float:
        """Mass loaded now, kg."""
        return float(self.model.body_mass[self.body])

    def update(self, data: mujoco.MjData) -> None:
        """Set the body's mass and inertia for ``data.time`` (before each physics step)."""
        s = self.scale(float(data.time))
        if s == self._scale:
            return
        self._scale = s
        self.model.body_mass[self.body] = s * self.cfg.mass
        self.model.body_inertia[self.body] = s * self._inertia
        mujoco.mj_setConst(self.model, self._scratch)

    def reset(self, data: mujoco.MjData) -> None:
        """Schedule at ``data.time`` (the plant calls ``mj_forward`` afterwards)."""
        self._scale = -1.0
        self.update(data)
