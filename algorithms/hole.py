"""The peg-in-hole fixture: a square hole in a block of terrain boxes, and seeded variations of the task.

:class:`Hole` describes the block (four walls around a square opening and a
bottom, all ``world.terrain.boxes``, so both simulators build it and the
footstep planner sees it). :func:`seeded_trial` moves the hole and the peg's
grasp by seeded amounts; :func:`trial_overrides` gives one trial as ``--set``
overrides of a config that holds a peg (``configs/hubo2_peg.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conductor.world import Box
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.surfaces import boxes_override


@dataclass
class Hole:
    """A square hole in a block standing on the ground.

    Attributes:
        x: hole center x [m].
        y: hole center y [m].
        rim: height of the block's top [m].
        half_width: half the side of the square opening [m].
        depth: depth of the hole below the rim [m].
        wall: thickness of the block's walls [m].
    """

    x: float = field(default=0.23, metadata={"min": -10.0, "max": 10.0})
    y: float = field(default=-0.2, metadata={"min": -10.0, "max": 10.0})
    rim: float = field(default=0.62, metadata={"min": 0.05, "max": 2.0})
    half_width: float = field(default=0.02, metadata={"min": 0.002, "max": 0.5})
    depth: float = field(default=0.08, metadata={"min": 0.005, "max": 1.0})
    wall: float = field(default=0.04, metadata={"min": 0.005, "max": 1.0})

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.depth >= self.rim:
            raise ValueError(f"depth {self.depth} must be below the rim height {self.rim}")

    def boxes(self) -> list[Box]:
        """The block as terrain boxes: four walls around the opening and the bottom inside it."""
        w, t, h = self.half_width, self.wall, self.rim
        side = 2.0 * (w + t)
        return [
            Box(x=self.x + w + t / 2, y=self.y, length=t, width=side, height=h),
            Box(x=self.x - w - t / 2, y=self.y, length=t, width=side, height=h),
            Box(x=self.x, y=self.y + w + t / 2, length=2.0 * w, width=t, height=h),
            Box(x=self.x, y=self.y - w - t / 2, length=2.0 * w, width=t, height=h),
            Box(x=self.x, y=self.y, length=2.0 * w, width=2.0 * w, height=h - self.depth),
        ]

    def missing_from(self, boxes: list[Box], tolerance: float = 1e-6) -> list[Box]:
        """The block's boxes that ``boxes`` (a terrain's) does not hold, to ``tolerance`` [m]."""
        def same(a: Box, b: Box) -> bool:
            return all(abs(getattr(a, f) - getattr(b, f)) <= tolerance for f in ("x", "y", "length", "width", "height"))

        return [b for b in self.boxes() if not any(same(b, o) for o in boxes)]

    def opening(self) -> np.ndarray:
        """The center of the opening at the rim [m]."""
        return np.array([self.x, self.y, self.rim])

    def inserted(self, tip: np.ndarray, depth: float) -> bool:
        """Whether ``tip`` is at least ``depth`` below the rim and inside the opening."""
        inside = abs(tip[0] - self.x) < self.half_width and abs(tip[1] - self.y) < self.half_width
        return bool(inside and tip[2] <= self.rim - depth)


def seeded_trial(seed: int, hole: Hole | None = None, spread: float = 0.02,
                 grasp: float = 0.005) -> tuple[Hole, tuple[float, float]]:
    """A seeded variation of the task: the hole moved by up to ``spread`` in x and y, the peg's grasp off the
    hand's axis by up to ``grasp`` in x and y [m] (uniform). Returns (hole, (offset_x, offset_y))."""
    hole = hole or Hole()
    rng = np.random.default_rng(seed)
    dx, dy, gx, gy = rng.uniform(-1.0, 1.0, 4) * np.array([spread, spread, grasp, grasp])
    moved = Hole(x=hole.x + float(dx), y=hole.y + float(dy), rim=hole.rim, half_width=hole.half_width,
                 depth=hole.depth, wall=hole.wall)
    return moved, (float(gx), float(gy))


def trial_overrides(seed: int, hole: Hole | None = None, spread: float = 0.02, grasp: float = 0.005) -> list[str]:
    """``--set`` overrides of :func:`seeded_trial` for a run config that holds a peg (``configs/hubo2_peg.yaml``):
    the block's boxes, ``script.hole``, the grasp offset and the motion-capture seed."""
    moved, (gx, gy) = seeded_trial(seed, hole, spread, grasp)
    return [boxes_override(moved.boxes()), f"script.hole.x={moved.x!r}", f"script.hole.y={moved.y!r}",
            f"world.peg.offset_x={gx!r}", f"world.peg.offset_y={gy!r}", f"script.feed.seed={seed}"]
