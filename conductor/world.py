"""The world the robot stands in: terrain shared by simulators, emulators and planners.

The same ``world:`` config section builds the ground in MuJoCo and PyBullet
(and in the physics behind the wire emulators) and tells the footstep planner
where the stairs and obstacles are. All lengths in metres, x forward, z up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from conductor.props import HeldPeg


@dataclass
class Box:
    """A rigid box resting on the ground.

    Attributes:
        x: center x of the box [m].
        y: center y of the box [m].
        length: size along x [m].
        width: size along y [m].
        height: size along z; the top is at this height [m].
    """

    x: float = field(default=0.3, metadata={"min": -100.0, "max": 100.0})
    y: float = field(default=0.0, metadata={"min": -100.0, "max": 100.0})
    length: float = field(default=0.05, metadata={"min": 0.001, "max": 10.0})
    width: float = field(default=0.3, metadata={"min": 0.001, "max": 10.0})
    height: float = field(default=0.02, metadata={"min": 0.001, "max": 2.0})


@dataclass
class Stairs:
    """A flight up, a landing, and a flight down, starting at ``start_x``.

    Attributes:
        steps: number of steps up (and as many down).
        rise: height of one step [m].
        run: depth of one step [m].
        landing: length of the top landing [m].
        start_x: x of the first riser [m].
        width: staircase width along y [m].
        down: whether the flight down exists.
    """

    steps: int = field(default=3, metadata={"min": 1, "max": 50})
    rise: float = field(default=0.02, metadata={"min": 0.001, "max": 0.5})
    run: float = field(default=0.15, metadata={"min": 0.01, "max": 2.0})
    landing: float = field(default=0.3, metadata={"min": 0.0, "max": 10.0})
    start_x: float = field(default=0.3, metadata={"min": -100.0, "max": 100.0})
    width: float = field(default=1.0, metadata={"min": 0.01, "max": 20.0})
    down: bool = True

    def boxes(self) -> list[Box]:
        """The staircase as nested boxes standing on the ground, one per level.

        Level k (1-based) is ``k * rise`` tall and spans from its riser on the way
        up to its riser on the way down, so the union of the boxes is the stairs.
        """
        top_end = self.start_x + self.steps * self.run + self.landing
        out: list[Box] = []
        for k in range(1, self.steps + 1):
            x0 = self.start_x + (k - 1) * self.run
            x1 = top_end + (self.steps - k + 1) * self.run if self.down else top_end + 100.0
            out.append(Box(x=(x0 + x1) / 2, y=0.0, length=x1 - x0, width=self.width, height=k * self.rise))
        return out


@dataclass
class Terrain:
    """Ground shape.

    Attributes:
        kind: ``flat``, ``stairs``, ``boxes`` or ``slope``.
        friction: Coulomb friction coefficient of every surface.
        stairs: staircase geometry when ``kind == "stairs"``.
        boxes: obstacles when ``kind == "boxes"``.
        slope_deg: inclination about y (uphill along +x) when ``kind == "slope"`` [deg].
        slope_start_x: where the incline begins [m].
    """

    kind: Literal["flat", "stairs", "boxes", "slope"] = "flat"
    friction: float = field(default=1.0, metadata={"min": 0.0, "max": 5.0})
    stairs: Stairs = field(default_factory=Stairs)
    boxes: list[Box] = field(default_factory=list)
    slope_deg: float = field(default=5.0, metadata={"min": -30.0, "max": 30.0})
    slope_start_x: float = field(default=0.3, metadata={"min": -100.0, "max": 100.0})

    def obstacles(self) -> list[Box]:
        """Every box in the world (stairs included), for simulators and planners."""
        if self.kind == "stairs":
            return self.stairs.boxes()
        if self.kind == "boxes":
            return list(self.boxes)
        return []

    def height_at(self, x: float, y: float) -> float:
        """Ground height under the point (x, y) [m]."""
        if self.kind == "slope":
            import math

            return max(0.0, (x - self.slope_start_x) * math.tan(math.radians(self.slope_deg)))
        top = 0.0
        for b in self.obstacles():
            if abs(x - b.x) <= b.length / 2 and abs(y - b.y) <= b.width / 2:
                top = max(top, b.height)
        return top


@dataclass
class World:
    """The ``world:`` section of a run config.

    Attributes:
        terrain: ground shape.
        gravity: gravitational acceleration, positive down [m/s²].
        peg: a peg held in a hand (:mod:`conductor.props`), or none.
    """

    terrain: Terrain = field(default_factory=Terrain)
    gravity: float = field(default=9.81, metadata={"min": 0.0, "max": 30.0})
    peg: HeldPeg | None = None
