"""Terrain as simulator-neutral solids: the ground plane plus oriented boxes.

Both simulators build :class:`conductor.world.Terrain` from :func:`terrain_solids`,
so stairs, obstacles and slopes are the same solids in MuJoCo and PyBullet and
agree with :meth:`Terrain.height_at`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conductor.world import TERRAIN_COLOR, Terrain

#: Length of the slope's incline [m] (it is a box, not an infinite plane).
SLOPE_LENGTH = 20.0
#: Width of the slope across y [m].
SLOPE_WIDTH = 20.0
#: Thickness of the incline slab [m].
SLOPE_THICKNESS = 0.5


@dataclass(frozen=True)
class Solid:
    """A box fixed in the world.

    Attributes:
        center: box center [m], shape (3,).
        half_size: half extents along the box axes [m], shape (3,).
        pitch: rotation of the box about the world y axis [rad]
            (positive pitch tilts +x downward, right-hand rule).
        rgba: colour the simulators draw, red, green, blue, alpha [0, 1].
    """

    center: np.ndarray
    half_size: np.ndarray
    pitch: float = 0.0
    rgba: tuple[float, float, float, float] = (*TERRAIN_COLOR, 1.0)

    def quaternion_wxyz(self) -> np.ndarray:
        """Orientation as a (w, x, y, z) quaternion."""
        return np.array([math.cos(self.pitch / 2), 0.0, math.sin(self.pitch / 2), 0.0])


def terrain_solids(terrain: Terrain) -> list[Solid]:
    """The boxes standing on the ground plane z = 0 for ``terrain``.

    Obstacles and stairs come from :meth:`Terrain.obstacles`. A slope is a slab
    whose top face is hinged at ``x = slope_start_x, z = 0`` and rises along +x
    (or, for a negative angle, along -x), matching :meth:`Terrain.height_at`.
    """
    out = [
        Solid(
            center=np.array([b.x, b.y, b.height / 2]),
            half_size=np.array([b.length / 2, b.width / 2, b.height / 2]),
            rgba=(*b.rgb, 1.0),
        )
        for b in terrain.obstacles()
    ]
    if terrain.kind == "slope" and terrain.slope_deg != 0.0:
        theta = math.radians(terrain.slope_deg)
        along = math.copysign(1.0, theta) * np.array([math.cos(theta), 0.0, math.sin(theta)])
        normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
        hinge = np.array([terrain.slope_start_x, 0.0, 0.0])
        center = hinge + along * SLOPE_LENGTH / 2 - normal * SLOPE_THICKNESS / 2
        half = np.array([SLOPE_LENGTH / 2, SLOPE_WIDTH / 2, SLOPE_THICKNESS / 2])
        out.append(Solid(center=center, half_size=half, pitch=-theta))
    return out
