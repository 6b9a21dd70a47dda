"""The plant-side disturbances of Sec. V, bundled: model assembly and their run-time parts.

:class:`Disturbances` groups the four config sections (``payload``, ``pendulum``,
``moving_load``, ``noise``). :func:`build_model` compiles the scene unchanged when none of them
needs extra bodies (``MjModel.from_xml_path``, as before), otherwise edits it with ``MjSpec``:

* payload (``mass > 0``): body ``payload`` welded to the trunk (:mod:`.payload`);
* moving load (``enabled``): body ``moving_load`` on two slide joints + two servos
  (:mod:`.moving_load`), DOFs after the legs';
* pendulum (impacts configured): one mocap pivot + hinge + bob per impact (:mod:`.pendulum`),
  DOFs after the robot's.

The ``home`` keyframe is extended with zeros for the added DOFs (qpos0 of a slide or hinge), so the
robot's own qpos/qvel addresses do not move. Sensor noise needs no model change (:mod:`.noise`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from scalf_casadi.config import (
    MovingLoadConfig,
    NoiseConfig,
    PayloadConfig,
    PendulumConfig,
    ScenarioConfig,
    TerrainConfig,
)
from scalf_casadi.plant.moving_load import add_moving_load
from scalf_casadi.plant.payload import add_payload
from scalf_casadi.plant.pendulum import add_pendulums
from scalf_casadi.plant.terrain import TerrainGeometry, add_terrain


@dataclass(frozen=True)
class Disturbances:
    """The disturbance sections of a scenario (defaults: none)."""

    payload: PayloadConfig = field(default_factory=PayloadConfig)
    pendulum: PendulumConfig = field(default_factory=PendulumConfig)
    moving_load: MovingLoadConfig = field(default_factory=MovingLoadConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)

    @classmethod
    def from_scenario(cls, cfg: ScenarioConfig) -> Disturbances:
        return cls(**{f.name: getattr(cfg, f.name) for f in dataclasses.fields(cls)})

    @property
    def has_payload(self) -> bool:
        return self.payload.mass > 0.0

    @property
    def has_pendulum(self) -> bool:
        return len(self.pendulum.impacts) > 0

    @property
    def has_moving_load(self) -> bool:
        return self.moving_load.enabled

    @property
    def edits_model(self) -> bool:
        return self.has_payload or self.has_pendulum or self.has_moving_load


def build_model(scene: Path, dist: Disturbances,
                terrain: TerrainConfig | None = None) -> mujoco.MjModel:
    """Compile ``scene`` with the bodies ``dist`` needs and the ground of ``terrain``
    (``plant/terrain.py``; None or flat: the scene's floor). The scene as is when it needs
    neither."""
    tilted = terrain is not None and not TerrainGeometry(terrain).flat
    if not dist.edits_model and not tilted:
        return mujoco.MjModel.from_xml_path(str(scene))
    spec = mujoco.MjSpec.from_file(str(scene))
    if tilted:
        add_terrain(spec, terrain)
    trunk_box = spec.geom("trunk")
    z_top = float(trunk_box.pos[2] + trunk_box.size[2])
    if dist.has_payload:
        add_payload(spec, dist.payload, z_top)
    if dist.has_moving_load:
        add_moving_load(spec, dist.moving_load, z_top)
    if dist.has_pendulum:
        add_pendulums(spec, dist.pendulum)
    n_added = 2 * dist.has_moving_load + len(dist.pendulum.impacts)  # 1-DoF joints added
    for key in spec.keys:
        if len(key.qpos):
            key.qpos = [*key.qpos, *([0.0] * n_added)]
        if len(key.qvel):
            key.qvel = [*key.qvel, *([0.0] * n_added)]
    return spec.compile()


def model_bytes(scene: Path, dist: Disturbances, terrain: TerrainConfig | None = None) -> bytes:
    """:func:`build_model`'s model as MJB bytes (``mj_saveModel``): what the plant FMU loads,
    the model ``scalf run`` compiles (with its terrain), before any plant parameter is applied."""
    import numpy as np

    model = build_model(scene, dist, terrain)
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()
