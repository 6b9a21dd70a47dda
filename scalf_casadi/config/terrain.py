"""Terrain (``terrain.*``): the ground the plant builds (plant/terrain.py); the controller
never reads this section (it estimates the terrain from its stance feet, estimation/terrain.py)."""

from __future__ import annotations

from dataclasses import dataclass

from scalf_casadi.config.base import spec


@dataclass(frozen=True)
class TerrainConfig:
    """Inclined ground of the scene (plant only; friction stays ``plant.friction``).

    Frames: the fall line's uphill direction is u = [cos h, sin h, 0] in W with h =
    ``heading_deg`` (0: uphill along +x, 90: uphill along +y). ``slope``: one inclined plane
    through the world origin, z = tan(slope) (u . [x, y]). ``ramp``: flat (z = 0) for
    s = u . [x, y] < ramp_start_m, then z = (s - ramp_start_m) tan(slope) over the horizontal
    length ramp_length_m, then flat again at z = ramp_length_m tan(slope). The robot starts at
    the world origin, standing on the ground there (trunk parallel to it).
    """

    kind: str = spec("flat", "ground shape: 'flat' (the scene's level floor, unchanged), "
                     "'slope' (one inclined plane) or 'ramp' (flat, slope, flat)",
                     choices=("flat", "slope", "ramp"))
    slope_deg: float = spec(0.0, "inclination of the slope against the horizontal, deg "
                            "(positive: the ground rises along heading_deg)", ge=-30.0, le=30.0)
    heading_deg: float = spec(0.0, "direction of the fall line's uphill side in W, measured from "
                              "+x toward +y (yaw), deg", ge=-180.0, le=360.0)
    ramp_start_m: float = spec(1.5, "ramp: horizontal distance from the world origin along the "
                               "uphill direction to the lower kink, m (the robot's footprint "
                               "reaches 0.9 m: keep it beyond)", gt=0.9, le=50.0)
    ramp_length_m: float = spec(1.5, "ramp: horizontal length of the inclined part between the "
                                "two kinks, m", gt=0.1, le=50.0)
