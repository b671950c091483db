"""The three surface conditions of Fig. 6.11 as terrains, sized to the platform's feet.

The thesis stood Hubo2 on (§6.6):

- *rough*: a half-inch (12.7 mm) aluminium plate under the toe of the right foot;
- *incline*: a one-inch wooden bar under the toes of both feet, which tilts the soles
  back; here the terrain ``slope`` kind at :data:`INCLINE_DEG`, the angle a 25.4 mm bar
  makes under a sole resting on its heel about 0.2 m behind it (atan(25.4 / 200) ≈ 7°);
- *uneven*: the same plate under the whole right foot.

Plates scale with the sole length (12.7 mm for the 0.222 m Hubo soles, 6.3 mm for
Mini-Hubo's 0.110 m), so the soles tilt alike on every robot. The robot spawns on
them in its home pose (``conductor_drivers.sim.spawn``) and settles as it lands:
the disturbed start CRPC corrects. :func:`surface_overrides` gives the same terrain
as ``--set`` overrides for the command line (:func:`terrain_overrides` for any terrain).
"""

from __future__ import annotations

from typing import Literal

from conductor.platform import Platform
from conductor.world import Box, Terrain

Surface = Literal["flat", "rough", "incline", "uneven"]
#: Every surface name, the flat ground first.
SURFACES: tuple[Surface, ...] = ("flat", "rough", "incline", "uneven")
#: Plate thickness under a 0.222 m sole (half an inch) [m].
PLATE = 0.0127
#: Share of the sole length the rough plate covers, from the toe.
TOE_SHARE = 0.3
#: Incline angle [deg].
INCLINE_DEG = 7.0
#: Sole length the plate thickness is given for [m].
REFERENCE_SOLE = 0.222


def plate_thickness(platform: Platform) -> float:
    """Thickness of the plates on ``platform``: half an inch per 0.222 m of sole [m]."""
    return PLATE * platform.foot("right").length / REFERENCE_SOLE


def surface_terrain(surface: Surface, platform: Platform) -> Terrain:
    """The terrain of ``surface`` for ``platform`` standing at the origin in its home pose."""
    if surface == "flat":
        return Terrain()
    if surface == "incline":
        return Terrain(kind="slope", slope_deg=INCLINE_DEG, slope_start_x=-1.0)
    foot = platform.foot("right")
    y = -platform.legs.hip_y
    width = foot.width + 0.02  # a margin beside the sole, clear of the other foot
    thickness = plate_thickness(platform)
    if surface == "uneven":
        plate = Box(x=0.0, y=y, length=foot.length + 0.04, width=width, height=thickness)
    elif surface == "rough":
        start = foot.length * (0.5 - TOE_SHARE)
        plate = Box(x=start + 0.5 * (foot.length * TOE_SHARE + 0.04), y=y, length=foot.length * TOE_SHARE + 0.04,
                    width=width, height=thickness)
    else:
        raise ValueError(f"unknown surface {surface!r} (known: {', '.join(SURFACES)})")
    return Terrain(kind="boxes", boxes=[plate])


def surface_overrides(surface: Surface, platform: Platform) -> list[str]:
    """``--set`` overrides that put ``surface`` in a run config's ``world.terrain``."""
    return terrain_overrides(surface_terrain(surface, platform))


def terrain_overrides(terrain: Terrain) -> list[str]:
    """``--set`` overrides that make a run config's ``world.terrain`` this one (kind, slope, boxes)."""
    out = [f"world.terrain.kind={terrain.kind}"]
    if terrain.kind == "slope":
        out += [f"world.terrain.slope_deg={terrain.slope_deg}", f"world.terrain.slope_start_x={terrain.slope_start_x}"]
    if terrain.boxes:
        out.append(boxes_override(terrain.boxes))
    return out


def boxes_override(boxes: list[Box]) -> str:
    """The ``--set world.terrain.boxes=[...]`` override of ``boxes`` (exact floats)."""
    fields = ("x", "y", "length", "width", "height")
    items = ", ".join("{" + ", ".join(f"{k}: {float(getattr(b, k))!r}" for k in fields) + "}" for b in boxes)
    return f"world.terrain.boxes=[{items}]"
