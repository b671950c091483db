"""The obstacle map: an occupancy grid of the floor in the world frame, fused from every frame.

Each cell of :class:`ObstacleMap` holds log-odds that an obstacle stands on it. A frame
(its :class:`~conductor_algorithms.vision.detect.Blob` list and the camera pose it was
taken from) adds two kinds of evidence:

- **occupied**: every foot-line point of a blob back-projected to the floor, and the
  ``depth`` metres behind it along the horizontal viewing direction (an obstacle is at
  least that deep: the field's smallest box). ``hit`` is added once per cell and frame;
- **free**: every cell within ``max_range`` of the camera whose center projects into the
  image onto a pixel that is *not* obstacle-coloured: the floor is seen there, so nothing
  stands on it. ``miss`` (negative) is added. Cells that project onto an obstacle's pixels
  are hidden behind it and get no evidence either way.

A cell is an obstacle when its log-odds exceed ``threshold``; log-odds are clamped to
``[low, high]`` so that a wrong belief can be unlearned by a few frames. Cells never seen
stay at 0 (unknown) and the path planner treats them as free: the robot replans as it
sees more (section 4.6: the gait is replanned from the visual data at every step).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conductor.platform import CameraIntrinsics
from conductor_algorithms.vision.camera_model import CameraPose, ground_points, nadir_point, pixel_rays, project
from conductor_algorithms.vision.detect import Blob

#: Spacing of the image border samples that bound the floor in view [px].
BORDER_STEP = 16.0


@dataclass
class MapParams:
    """Grid extent, resolution and evidence weights.

    Attributes:
        x_min: lowest x of the grid [m].
        x_max: highest x [m].
        y_min: lowest y [m].
        y_max: highest y [m].
        cell: cell size [m].
        depth: occupied length behind a foot point, along the view [m].
        vertical_deg: foot-line points whose line is this close to vertical edges are dropped
            (:func:`floor_contacts`) [deg].
        max_range: floor cells farther from the camera get no free evidence [m].
        hit: log-odds added to a cell seen occupied in a frame.
        miss: log-odds added to a cell seen free in a frame (negative).
        threshold: log-odds above which a cell is an obstacle.
        low: lower clamp of the log-odds.
        high: upper clamp of the log-odds.
    """

    x_min: float = field(default=-0.5, metadata={"min": -1000.0, "max": 1000.0})
    x_max: float = field(default=2.0, metadata={"min": -1000.0, "max": 1000.0})
    y_min: float = field(default=-1.0, metadata={"min": -1000.0, "max": 1000.0})
    y_max: float = field(default=1.0, metadata={"min": -1000.0, "max": 1000.0})
    cell: float = field(default=0.01, metadata={"min": 0.001, "max": 1.0})
    depth: float = field(default=0.06, metadata={"min": 0.0, "max": 10.0})
    vertical_deg: float = field(default=15.0, metadata={"min": 0.0, "max": 90.0})
    max_range: float = field(default=1.5, metadata={"min": 0.01, "max": 100.0})
    hit: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})
    miss: float = field(default=-0.4, metadata={"min": -10.0, "max": 0.0})
    threshold: float = field(default=0.5, metadata={"min": -10.0, "max": 10.0})
    low: float = field(default=-2.0, metadata={"min": -100.0, "max": 0.0})
    high: float = field(default=4.0, metadata={"min": 0.0, "max": 100.0})

    def __post_init__(self) -> None:
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError(f"x_min..x_max and y_min..y_max must be increasing, got [{self.x_min}, {self.x_max}] "
                             f"x [{self.y_min}, {self.y_max}]")


def floor_contacts(camera: CameraIntrinsics, pose: CameraPose, foot: np.ndarray, tolerance_deg: float) -> np.ndarray:
    """The foot-line points (K, 2) that lie on the floor: those where the line does not run along a vertical edge.

    At a box's outer end its silhouette's lower boundary climbs a vertical edge (the camera
    looks down, so the edge's top sits farther out than its foot); those points are above
    the floor and back-project beyond the box. An image line runs along a vertical edge
    when it points at the nadir (:func:`~conductor_algorithms.vision.camera_model.nadir_point`),
    so points whose line (a slope over ±2 columns) is within ``tolerance_deg`` of that
    direction are dropped.
    """
    nadir = nadir_point(camera, pose)
    if nadir is None or len(foot) < 3:
        return foot
    u, v = foot[:, 0], foot[:, 1]
    k = np.arange(len(foot))
    lo, hi = np.maximum(k - 2, 0), np.minimum(k + 2, len(foot) - 1)
    along = np.column_stack([u[hi] - u[lo], v[hi] - v[lo]])
    to_nadir = nadir - foot
    cos = np.abs(np.einsum("ij,ij->i", along, to_nadir)) / np.maximum(
        np.linalg.norm(along, axis=1) * np.linalg.norm(to_nadir, axis=1), 1e-12)
    return foot[cos < np.cos(np.radians(tolerance_deg))]


class ObstacleMap:
    """Occupancy log-odds over the floor, world frame; ``log_odds[i, j]`` is the cell at x index ``i``, y ``j``."""

    def __init__(self, params: MapParams):
        self.params = params
        self.shape = (int(np.ceil((params.x_max - params.x_min) / params.cell)),
                      int(np.ceil((params.y_max - params.y_min) / params.cell)))
        self.log_odds = np.zeros(self.shape)
        self.frames = 0
        xs = params.x_min + (np.arange(self.shape[0]) + 0.5) * params.cell
        ys = params.y_min + (np.arange(self.shape[1]) + 0.5) * params.cell
        self._centers = (xs, ys)

    def cell_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell indices (i, j) of points (N, ≥2) and which of them fall inside the grid."""
        p = self.params
        i = np.floor((points[:, 0] - p.x_min) / p.cell).astype(int)
        j = np.floor((points[:, 1] - p.y_min) / p.cell).astype(int)
        inside = (i >= 0) & (i < self.shape[0]) & (j >= 0) & (j < self.shape[1])
        return i, j, inside

    def centers(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """World (x, y) of cell centers (N, 2)."""
        return np.column_stack([self._centers[0][i], self._centers[1][j]])

    def add_frame(self, camera: CameraIntrinsics, pose: CameraPose, blobs: list[Blob], mask: np.ndarray) -> None:
        """Fuse one frame: its blobs, its obstacle mask (H, W) and the camera pose it was taken from."""
        p = self.params
        update = np.zeros(self.shape)
        self._add_free(camera, pose, mask, update)
        occupied = np.zeros(self.shape, dtype=bool)
        for blob in blobs:
            if len(blob.foot) == 0:
                continue
            ground = ground_points(camera, pose, floor_contacts(camera, pose, blob.foot, p.vertical_deg))
            ground = ground[np.all(np.isfinite(ground), axis=1)]
            if len(ground) == 0:
                continue
            away = ground[:, :2] - pose.position[:2]
            away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
            behind = np.arange(0.0, p.depth + 1e-9, 0.5 * p.cell)
            i, j, inside = self.cell_of((ground[:, None, :2] + behind[None, :, None] * away[:, None, :]).reshape(-1, 2))
            occupied[i[inside], j[inside]] = True
        update[occupied] = p.hit
        self.log_odds = np.clip(self.log_odds + update, p.low, p.high)
        self.frames += 1

    def _add_free(self, camera: CameraIntrinsics, pose: CameraPose, mask: np.ndarray, update: np.ndarray) -> None:
        """``miss`` on the cells within range whose center projects onto a floor-coloured pixel."""
        p = self.params
        reach = p.max_range
        cx, cy = pose.position[:2]
        lo, hi = self._view_bounds(camera, pose)
        i0, j0, _ = self.cell_of(lo[None])
        i1, j1, _ = self.cell_of(hi[None])
        ii = np.arange(max(i0[0], 0), min(i1[0] + 1, self.shape[0]))
        jj = np.arange(max(j0[0], 0), min(j1[0] + 1, self.shape[1]))
        if len(ii) == 0 or len(jj) == 0:
            return
        gi, gj = np.meshgrid(ii, jj, indexing="ij")
        gi, gj = gi.ravel(), gj.ravel()
        xy = self.centers(gi, gj)
        near = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) <= reach
        gi, gj, xy = gi[near], gj[near], xy[near]
        uv, _ = project(camera, pose, np.column_stack([xy, np.zeros(len(xy))]))
        u, v = uv[:, 0], uv[:, 1]
        seen = np.isfinite(u) & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
        gi, gj = gi[seen], gj[seen]
        floor = ~mask[v[seen].astype(int), u[seen].astype(int)]
        update[gi[floor], gj[floor]] += p.miss

    def _view_bounds(self, camera: CameraIntrinsics, pose: CameraPose) -> tuple[np.ndarray, np.ndarray]:
        """Corners (x, y) of a box around the floor the image sees within ``max_range`` of the camera [m].

        The image border is sampled every :data:`BORDER_STEP` pixels and back-projected; a ray
        that misses the floor or lands beyond range is cut at ``max_range`` along its heading.
        """
        w, h = camera.width, camera.height
        us, vs = np.arange(0.0, w + 1e-9, BORDER_STEP), np.arange(0.0, h + 1e-9, BORDER_STEP)
        border = np.vstack([np.column_stack([us, np.zeros_like(us)]), np.column_stack([us, np.full_like(us, h)]),
                            np.column_stack([np.zeros_like(vs), vs]), np.column_stack([np.full_like(vs, w), vs])])
        floor = ground_points(camera, pose, border)[:, :2]
        rays = pixel_rays(camera, pose, border)[:, :2]
        heading = rays / np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-9)
        offset = floor - pose.position[:2]
        far = ~np.all(np.isfinite(floor), axis=1) | (np.hypot(offset[:, 0], offset[:, 1]) > self.params.max_range)
        floor[far] = pose.position[:2] + self.params.max_range * heading[far]
        return floor.min(axis=0), floor.max(axis=0)

    def occupied(self) -> np.ndarray:
        """Boolean grid of the cells believed occupied."""
        return self.log_odds > self.params.threshold

    def occupied_points(self) -> np.ndarray:
        """World (x, y) of the occupied cells' centers (N, 2) [m]."""
        i, j = np.nonzero(self.occupied())
        return self.centers(i, j)
