"""A seeded obstacle field (thesis section 4.6, Fig. 4.17): coloured boxes on the floor between start and goal.

The robot starts at the origin facing +x; the goal is beyond the boxes. The layout is a
pure function of the fields of :class:`ObstacleField` (``seed`` included), so a campaign
sweeping ``world.terrain.field.seed`` gets the same ten fields on every simulator and
every machine (``numpy.random.default_rng(seed)``). Every layout is one an obstacle
avoider must work for, and can:

- the first box stands on the straight line from the start to the goal (walking straight
  would hit it);
- any two boxes are at least ``gap`` apart and none is within ``clear`` of the start or of
  the goal, so a robot narrower than ``gap`` always has a way through, and one around
  the whole field (nothing lies beyond ``half_width``);
- boxes are taller than a foot can step over (the thesis removed the stepping-over
  obstacles for this experiment).

This module knows nothing of :class:`conductor.world.Box`; :class:`conductor.world.Terrain`
(``kind: field``) turns :meth:`ObstacleField.layout` into boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Placement attempts per box before the layout starts over, and layouts tried before giving up.
ATTEMPTS = 200
LAYOUTS = 100


@dataclass
class ObstacleField:
    """The ``world.terrain.field`` section: where the boxes may go, their sizes and colour.

    Defaults are sized for Mini-Hubo (a footprint 0.14 m wide, 0.044 m strides).

    Attributes:
        seed: layout seed.
        count: number of boxes.
        goal_x: goal position along x [m].
        goal_y: goal position along y [m].
        x_min: smallest box center x [m].
        x_max: largest box center x [m].
        half_width: largest ``|y|`` of a box center [m].
        size_min: smallest box length and width [m].
        size_max: largest box length and width [m].
        height_min: lowest box [m].
        height_max: tallest box [m].
        gap: least free distance between two boxes [m].
        clear: least free distance from a box to the start (the origin) and to the goal [m].
        on_line: largest distance of the first box's center from the start-goal line [m].
        color: red, green, blue in [0, 1] of every box.
    """

    seed: int = field(default=0, metadata={"min": 0, "max": 2**31 - 1})
    count: int = field(default=4, metadata={"min": 1, "max": 30})
    goal_x: float = field(default=1.3, metadata={"min": -100.0, "max": 100.0})
    goal_y: float = field(default=0.0, metadata={"min": -100.0, "max": 100.0})
    x_min: float = field(default=0.35, metadata={"min": -100.0, "max": 100.0})
    x_max: float = field(default=1.0, metadata={"min": -100.0, "max": 100.0})
    half_width: float = field(default=0.35, metadata={"min": 0.0, "max": 100.0})
    size_min: float = field(default=0.06, metadata={"min": 0.005, "max": 10.0})
    size_max: float = field(default=0.12, metadata={"min": 0.005, "max": 10.0})
    height_min: float = field(default=0.08, metadata={"min": 0.005, "max": 2.0})
    height_max: float = field(default=0.15, metadata={"min": 0.005, "max": 2.0})
    gap: float = field(default=0.25, metadata={"min": 0.0, "max": 10.0})
    clear: float = field(default=0.3, metadata={"min": 0.0, "max": 10.0})
    on_line: float = field(default=0.02, metadata={"min": 0.0, "max": 10.0})
    color: list[float] = field(default_factory=lambda: [0.85, 0.12, 0.10], metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        for low, high in (("x_min", "x_max"), ("size_min", "size_max"), ("height_min", "height_max")):
            if getattr(self, low) > getattr(self, high):
                raise ValueError(f"{low}: {getattr(self, low)} is above {high} {getattr(self, high)}")
        if len(self.color) != 3:
            raise ValueError(f"color: expected [red, green, blue], got {self.color}")

    @property
    def goal(self) -> tuple[float, float]:
        """The goal (x, y) [m]."""
        return self.goal_x, self.goal_y

    def layout(self) -> list[tuple[float, float, float, float, float]]:
        """The boxes as (x, y, length, width, height) [m], the one on the start-goal line first.

        Boxes are placed one by one at uniform random positions and sizes, each kept when it
        fits (:data:`ATTEMPTS` tries); a layout that gets stuck starts over (:data:`LAYOUTS` times).

        Raises:
            ValueError: no layout fits the constraints (naming ``count`` and the seed).
        """
        rng = np.random.default_rng(self.seed)
        for _ in range(LAYOUTS):
            boxes = self._try_layout(rng)
            if boxes is not None:
                return boxes
        raise ValueError(f"count: {self.count} boxes do not fit (seed {self.seed}, gap {self.gap} m, clear "
                         f"{self.clear} m) in x [{self.x_min}, {self.x_max}], |y| <= {self.half_width}")

    def _try_layout(self, rng: np.random.Generator) -> list[tuple[float, float, float, float, float]] | None:
        """One attempt: boxes placed one by one, None when one finds no room among the earlier ones."""
        gx, gy = self.goal
        heading = math.atan2(gy, gx)
        boxes: list[tuple[float, float, float, float, float]] = []
        for k in range(self.count):
            for _ in range(ATTEMPTS):
                length, width = rng.uniform(self.size_min, self.size_max, 2)
                height = rng.uniform(self.height_min, self.height_max)
                if k == 0:  # on the line: along it between x_min and x_max, off it by at most on_line
                    along = rng.uniform(self.x_min, self.x_max) / max(math.cos(heading), 1e-9)
                    off = rng.uniform(-self.on_line, self.on_line)
                    x = along * math.cos(heading) - off * math.sin(heading)
                    y = along * math.sin(heading) + off * math.cos(heading)
                else:
                    x, y = rng.uniform(self.x_min, self.x_max), rng.uniform(-self.half_width, self.half_width)
                box = (float(x), float(y), float(length), float(width), float(height))
                if self._fits(box, boxes):
                    boxes.append(box)
                    break
            else:
                return None
        return boxes

    def _fits(self, box: tuple[float, ...], placed: list[tuple[float, ...]]) -> bool:
        x, y, length, width, _ = box
        for px, py in ((0.0, 0.0), self.goal):
            if _rect_distance(x, y, length, width, px, py, 0.0, 0.0) < self.clear:
                return False
        return all(_rect_distance(x, y, length, width, *other[:4]) >= self.gap for other in placed)


def _rect_distance(x1: float, y1: float, l1: float, w1: float, x2: float, y2: float, l2: float, w2: float) -> float:
    """Distance between two axis-aligned rectangles given by center and size (0 when they overlap) [m]."""
    dx = max(0.0, abs(x1 - x2) - (l1 + l2) / 2.0)
    dy = max(0.0, abs(y1 - y2) - (w1 + w2) / 2.0)
    return math.hypot(dx, dy)
