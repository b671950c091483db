"""Where a robot can stand at spawn: the highest terrain under its two soles in the home stance.

The simulators spawn the robot in the home pose with its soles on the ground
under the origin. When a box (a plate under one foot, say) lies under part of
a sole, spawning at the ground height under the origin would put that sole
inside the box; spawning at the highest terrain under either sole instead
leaves the robot resting on the highest point and the rest of its soles just
above the lower ground, which is where it would settle when set down there.
"""

from __future__ import annotations

from conductor.platform import Platform
from conductor.world import Terrain


def sole_rectangles(platform: Platform) -> list[tuple[float, float, float, float]]:
    """(x_min, x_max, y_min, y_max) of both soles in the home stance (sole centers at ``(0, ±hip_y)``) [m]."""
    out = []
    for sign in (1.0, -1.0):
        foot = platform.foot("left" if sign > 0 else "right")
        y = sign * platform.legs.hip_y
        out.append((-foot.length / 2, foot.length / 2, y - foot.width / 2, y + foot.width / 2))
    return out


def highest_ground_under_soles(terrain: Terrain, platform: Platform) -> float:
    """Highest terrain surface under either sole of the home stance [m].

    Boxes count where they overlap a sole rectangle; other terrain (a slope)
    is sampled at the sole corners and centers.
    """
    top = 0.0
    for x0, x1, y0, y1 in sole_rectangles(platform):
        for b in terrain.obstacles():
            overlap_x = b.x - b.length / 2 < x1 and b.x + b.length / 2 > x0
            if overlap_x and b.y - b.width / 2 < y1 and b.y + b.width / 2 > y0:
                top = max(top, b.height)
        for x in (x0, 0.5 * (x0 + x1), x1):
            for y in (y0, 0.5 * (y0 + y1), y1):
                top = max(top, terrain.height_at(float(x), float(y)))
    return float(top)
