"""The world the robot stands in: terrain, pushes, payloads and actuator realism, shared by
simulators, emulators and planners.

The same ``world:`` config section builds the ground in MuJoCo and PyBullet
(and in the physics behind the wire emulators) and tells the footstep planner
where the stairs and obstacles are (:meth:`Terrain.height_at`). All lengths in
metres, x forward, z up. The disturbances are in :mod:`conductor.disturbances`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from conductor.disturbances import Actuators, Payload, Push, RandomPushes
from conductor.obstacle_field import ObstacleField
from conductor.props import HeldPeg

#: Colour of terrain solids (stairs, slopes, boxes without a colour), red, green, blue [0, 1].
TERRAIN_COLOR = (0.55, 0.45, 0.35)


@dataclass
class Box:
    """A rigid box resting on the ground.

    Attributes:
        x: center x of the box [m].
        y: center y of the box [m].
        length: size along x [m].
        width: size along y [m].
        height: size along z; the top is at this height [m].
        color: red, green, blue in [0, 1] as the simulators draw it; empty: the terrain's colour
            (:data:`TERRAIN_COLOR`).
    """

    x: float = field(default=0.3, metadata={"min": -100.0, "max": 100.0})
    y: float = field(default=0.0, metadata={"min": -100.0, "max": 100.0})
    length: float = field(default=0.05, metadata={"min": 0.001, "max": 10.0})
    width: float = field(default=0.3, metadata={"min": 0.001, "max": 10.0})
    height: float = field(default=0.02, metadata={"min": 0.001, "max": 2.0})
    color: list[float] = field(default_factory=list, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        if self.color and len(self.color) != 3:
            raise ValueError(f"color: expected [red, green, blue], got {self.color}")

    @property
    def rgb(self) -> tuple[float, float, float]:
        """The colour the simulators draw [0, 1]: :attr:`color`, else :data:`TERRAIN_COLOR`."""
        return tuple(self.color) if self.color else TERRAIN_COLOR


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
class Rough:
    """Seeded random rough ground: square tiles of random height, a patch starting at ``start_x``.

    Tile heights are uniform in ``[0, height]``, drawn once per seed, so the simulators and
    the planners see the same ground.

    Attributes:
        height: largest tile height [m].
        tile: tile edge length [m].
        start_x: x where the patch begins [m] (the robot starts on flat ground before it).
        length: patch length along x [m].
        width: patch width along y, centred on y = 0 [m].
        seed: random seed of the heights.
    """

    height: float = field(default=0.01, metadata={"min": 0.0, "max": 0.5})
    tile: float = field(default=0.05, metadata={"min": 0.005, "max": 2.0})
    start_x: float = field(default=0.3, metadata={"min": -100.0, "max": 100.0})
    length: float = field(default=2.0, metadata={"min": 0.01, "max": 50.0})
    width: float = field(default=1.0, metadata={"min": 0.01, "max": 50.0})
    seed: int = field(default=0, metadata={"min": 0, "max": 2**31 - 1})

    def heights(self) -> np.ndarray:
        """Tile heights [m], shape (tiles along x, tiles along y)."""
        return _tile_heights(self.seed, math.ceil(self.length / self.tile - 1e-9),
                             math.ceil(self.width / self.tile - 1e-9), self.height)

    def height_at(self, x: float, y: float) -> float:
        """Height of the tile under (x, y) [m], 0 outside the patch."""
        i = math.floor((x - self.start_x) / self.tile)
        j = math.floor((y + self.width / 2) / self.tile)
        heights = self.heights()
        if 0 <= i < heights.shape[0] and 0 <= j < heights.shape[1]:
            return float(heights[i, j])
        return 0.0

    def boxes(self) -> list[Box]:
        """The tiles as boxes on the ground (tiles lower than 0.1 mm are left out)."""
        out = []
        for (i, j), h in np.ndenumerate(self.heights()):
            if h >= 1e-4:
                out.append(Box(x=self.start_x + (i + 0.5) * self.tile, y=-self.width / 2 + (j + 0.5) * self.tile,
                               length=self.tile, width=self.tile, height=float(h)))
        return out


@functools.lru_cache(maxsize=16)
def _tile_heights(seed: int, nx: int, ny: int, height: float) -> np.ndarray:
    heights = np.random.default_rng(seed).uniform(0.0, height, size=(nx, ny))
    heights.flags.writeable = False
    return heights


@dataclass
class Terrain:
    """Ground shape.

    Attributes:
        kind: ``flat``, ``stairs``, ``boxes``, ``field``, ``slope`` or ``rough``.
        friction: Coulomb friction coefficient of every surface.
        stairs: staircase geometry when ``kind == "stairs"``.
        boxes: obstacles when ``kind == "boxes"`` (a plate under one foot, a bar, a cinder block).
        slope_deg: inclination about y (uphill along +x) when ``kind == "slope"`` [deg].
        slope_start_x: where the incline begins [m].
        rough: the random ground when ``kind == "rough"``.
        field: the seeded obstacle field when ``kind == "field"`` (:mod:`conductor.obstacle_field`).
    """

    kind: Literal["flat", "stairs", "boxes", "field", "slope", "rough"] = "flat"
    friction: float = field(default=1.0, metadata={"min": 0.0, "max": 5.0})
    stairs: Stairs = field(default_factory=Stairs)
    boxes: list[Box] = field(default_factory=list)
    slope_deg: float = field(default=5.0, metadata={"min": -30.0, "max": 30.0})
    slope_start_x: float = field(default=0.3, metadata={"min": -100.0, "max": 100.0})
    rough: Rough = field(default_factory=Rough)
    field: ObstacleField = dataclasses.field(default_factory=ObstacleField)  # last: it shadows field() below it

    def obstacles(self) -> list[Box]:
        """Every box in the world (stairs and rough tiles included), for simulators and planners."""
        if self.kind == "stairs":
            return self.stairs.boxes()
        if self.kind == "boxes":
            return list(self.boxes)
        if self.kind == "field":
            color = list(self.field.color)
            return [Box(x, y, length, width, height, color) for x, y, length, width, height in self.field.layout()]
        if self.kind == "rough":
            return self.rough.boxes()
        return []

    def height_at(self, x: float, y: float) -> float:
        """Ground height under the point (x, y) [m]."""
        if self.kind == "slope":
            return max(0.0, (x - self.slope_start_x) * math.tan(math.radians(self.slope_deg)))
        if self.kind == "rough":
            return self.rough.height_at(x, y)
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
        pushes: pushes at given times (``{time, body, force or velocity_change, duration}``).
        random_pushes: seeded random pushes, added to ``pushes``.
        payloads: rigid boxes fixed to links (a tool box on the hands or trunk).
        self_collision: the robot's links collide with each other, a link never with its parent
            (the platforms' geoms do not overlap in the home pose; every walk of docs/walking.md
            passes with it). ``false`` reproduces figures measured before 2026-12-17.
        actuators: ideal or realistic joint servos.
        peg: a peg held in a hand (:mod:`conductor.props`), or none.
    """

    terrain: Terrain = field(default_factory=Terrain)
    gravity: float = field(default=9.81, metadata={"min": 0.0, "max": 30.0})
    pushes: list[Push] = field(default_factory=list)
    random_pushes: RandomPushes = field(default_factory=RandomPushes)
    payloads: list[Payload] = field(default_factory=list)
    self_collision: bool = True
    actuators: Actuators = field(default_factory=Actuators)
    peg: HeldPeg | None = None

    def push_schedule(self) -> list[Push]:
        """Every push of the run, the listed and the random ones, in time order."""
        return sorted([*self.pushes, *self.random_pushes.pushes()], key=lambda p: p.time)
