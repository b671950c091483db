"""A path for the walking frame through the free floor of an obstacle map, start to goal.

The walking frame (the point between the feet) follows the path; the soles reach
``radius`` from it (:func:`footprint_radius`). On the map's occupied cells, pooled to
``cell`` metres, the clearance of every cell (distance to the nearest occupied cell,
``scipy.ndimage.distance_transform_edt``) decides what the frame may cross:

- clearance below ``radius``: blocked (a sole would touch the obstacle). Around the
  start, where a new sighting may put the robot inside that band, cells are crossable
  at a high cost so that the robot can leave it;
- clearance between ``radius`` and ``radius + margin``: crossable at a cost growing
  toward the obstacle, so paths keep their distance where there is room;
- farther: free, cost 1 per metre.

A* (8-connected, Euclidean heuristic) finds the cheapest path; its corners are then
dropped wherever the straight line between the kept ones stays at least ``radius +
margin / 2`` clear (line of sight), so the robot walks straight lines and turns at few corners.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from conductor.platform import Platform
from conductor_algorithms.vision.obstacle_map import ObstacleMap

#: Cost per metre inside the start's escape zone, in units of free floor.
ESCAPE_COST = 50.0
#: Neighbour steps of the 8-connected grid: (di, dj, length in cells).
STEPS = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


@dataclass
class PathParams:
    """How close the walking frame may pass obstacles.

    Attributes:
        cell: planning grid cell [m] (a multiple of the map cell is pooled exactly).
        margin: extra clearance kept where there is room [m].
        near_cost: cost per metre at ``radius``, falling to 0 at ``radius + margin`` (free floor: 1).
        escape: radius around the start in which blocked cells are crossable at a high cost [m].
    """

    cell: float = field(default=0.02, metadata={"min": 0.001, "max": 1.0})
    margin: float = field(default=0.06, metadata={"min": 0.0, "max": 10.0})
    near_cost: float = field(default=4.0, metadata={"min": 0.0, "max": 1000.0})
    escape: float = field(default=0.12, metadata={"min": 0.0, "max": 10.0})


def footprint_radius(platform: Platform, stride: float, extra: float = 0.01) -> float:
    """How far from the walking frame a sole reaches while walking [m].

    The farthest sole corner: half a stride plus half a sole ahead of the frame, half the
    foot spacing plus half a sole width to its side, plus ``extra``.
    """
    foot = platform.foot("left")
    spacing = 2.0 * platform.legs.hip_y
    return math.hypot(abs(stride) / 2.0 + foot.length / 2.0, spacing / 2.0 + foot.width / 2.0) + extra


class PathPlanner:
    """Plans on the clearance of an :class:`ObstacleMap` (see the module docstring).

    Args:
        params: grid cell, margin and costs.
        radius: the footprint radius of the walking frame [m] (:func:`footprint_radius`).
    """

    def __init__(self, params: PathParams, radius: float):
        self.params = params
        self.radius = radius
        self.clearance: np.ndarray | None = None
        """Clearance [m] of each planning cell in the last plan."""

    def _grid(self, obstacles: ObstacleMap) -> tuple[np.ndarray, float]:
        """Occupied planning cells (the map max-pooled) and the planning cell [m]."""
        factor = max(1, int(round(self.params.cell / obstacles.params.cell)))
        occupied = obstacles.occupied()
        ni, nj = (s // factor for s in occupied.shape)
        pooled = occupied[: ni * factor, : nj * factor].reshape(ni, factor, nj, factor).any(axis=(1, 3))
        return pooled, obstacles.params.cell * factor

    def plan(self, obstacles: ObstacleMap, start: tuple[float, float], goal: tuple[float, float]) -> np.ndarray | None:
        """Waypoints (M, 2) [m] from ``start`` to ``goal`` around the obstacles, or None when no path exists."""
        occupied, cell = self._grid(obstacles)
        mp = obstacles.params
        clearance = (ndimage.distance_transform_edt(~occupied) * cell if occupied.any()
                     else np.full(occupied.shape, np.inf))
        self.clearance = clearance
        origin = np.array([mp.x_min, mp.y_min])

        def index(point):
            ij = np.floor((np.asarray(point) - origin) / cell).astype(int)
            return tuple(int(v) for v in np.clip(ij, 0, np.array(occupied.shape) - 1))

        s, g = index(start), index(goal)
        cost = self._cost(clearance, cell, s)
        if not np.isfinite(cost[g]):
            return None
        cells = _astar(cost, s, g)
        if cells is None:
            return None
        points = origin + (np.array(cells, dtype=float) + 0.5) * cell
        points[0], points[-1] = start, goal
        return self._shortcut(points, clearance, origin, cell)

    def _cost(self, clearance: np.ndarray, cell: float, start: tuple[int, int]) -> np.ndarray:
        """Cost per metre of entering each cell (inf where blocked)."""
        p = self.params
        near = np.clip((self.radius + p.margin - clearance) / max(p.margin, 1e-9), 0.0, 1.0)
        cost = 1.0 + p.near_cost * near
        blocked = clearance < self.radius
        ii, jj = np.indices(clearance.shape)
        escape = np.hypot(ii - start[0], jj - start[1]) * cell <= p.escape
        cost[blocked] = np.inf
        cost[blocked & escape] = ESCAPE_COST
        return cost

    def _shortcut(self, points: np.ndarray, clearance: np.ndarray, origin: np.ndarray, cell: float) -> np.ndarray:
        """Drop corners while the straight line stays ``radius + margin / 2`` clear."""
        need = self.radius + 0.5 * self.params.margin
        kept = [points[0]]
        k = 0
        while k < len(points) - 1:
            j = len(points) - 1
            while j > k + 1 and not self._clear_line(points[k], points[j], clearance, origin, cell, need):
                j -= 1
            kept.append(points[j])
            k = j
        return np.array(kept)

    @staticmethod
    def _clear_line(a: np.ndarray, b: np.ndarray, clearance: np.ndarray, origin: np.ndarray, cell: float,
                    need: float) -> bool:
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.5 * cell))) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        ij = np.clip(np.floor((pts - origin) / cell).astype(int), 0, np.array(clearance.shape) - 1)
        values = clearance[ij[:, 0], ij[:, 1]]
        start_ok = np.linalg.norm(pts - a, axis=1) <= need  # leaving a start inside the band is allowed
        return bool(np.all((values >= need) | start_ok))


def _astar(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """Cheapest 8-connected cell path (cost of entering a cell × step length), or None."""
    best = {start: 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    frontier = [(math.dist(start, goal), 0.0, start)]
    ni, nj = cost.shape
    closed = set()
    while frontier:
        _, g, node = heapq.heappop(frontier)
        if node == goal:
            path = [node]
            while node in parent:
                node = parent[node]
                path.append(node)
            return path[::-1]
        if node in closed:
            continue
        closed.add(node)
        i, j = node
        for di, dj, length in STEPS:
            a, b = i + di, j + dj
            if not (0 <= a < ni and 0 <= b < nj):
                continue
            step = cost[a, b]
            if step == math.inf:
                continue
            total = g + step * length
            if total < best.get((a, b), math.inf):
                best[(a, b)] = total
                parent[(a, b)] = node
                heapq.heappush(frontier, (total + math.dist((a, b), goal), total, (a, b)))
    return None
