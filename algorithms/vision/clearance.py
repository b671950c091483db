"""How close the soles came to the obstacles: the success figure of an obstacle field, on simulator truth.

The soles are placed by forward kinematics of the recorded joints on the simulator's
true pelvis pose (``truth.base.*``), so the figure does not trust the estimator the robot
walked with. Each sole is its rectangle projected on the floor; each obstacle the
footprint of its box (axis-aligned, as :class:`conductor.world.Box` is). The clearance
is the smallest distance between a sole and a box over the run: 0 means they overlap
(touch), a positive value is the gap left. Obstacles are taller than the swing foot
lifts, so a sole over a box's footprint is a sole against the box.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.world import Box

#: Pelvis pose variables of the simulator's truth.
TRUTH_POSE = ("truth.base.x", "truth.base.y", "truth.base.z", "truth.base.roll", "truth.base.pitch", "truth.base.yaw")


@dataclass(frozen=True)
class Clearance:
    """The closest approach of the soles to the obstacles.

    Attributes:
        distance: smallest sole-to-box distance over the run, 0 when they overlapped [m].
        time: when it happened [s].
        box: index of that box.
        side: ``"left"`` or ``"right"``.
    """

    distance: float
    time: float
    box: int
    side: str


def quat_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternions (N, 4) of roll, pitch, yaw (N, 3) [rad], ``Rz Ry Rx``."""
    r, p, y = (0.5 * rpy[:, k] for k in range(3))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.column_stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def true_soles(log, platform: Platform, every: int = 1) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Sole corners on the floor (N, 4, 2) per side, from the joints on the true pelvis, every ``every``-th row.

    Returns:
        (times (N,) [s], ``{"left": corners, "right": corners}`` [m]).
    """
    model = RobotModel(platform)
    rows = log.iloc[::every]
    q = rows[[f"joint.{j}.pos" for j in platform.joint_names]].to_numpy()
    pose = rows[list(TRUTH_POSE)].to_numpy()
    quats = quat_from_rpy(pose[:, 3:])
    out = {}
    for side in ("left", "right"):
        foot = platform.foot(side)
        local = 0.5 * np.array([[foot.length, foot.width, 0.0], [-foot.length, foot.width, 0.0],
                                [-foot.length, -foot.width, 0.0], [foot.length, -foot.width, 0.0]])
        corners = np.empty((len(rows), 4, 2))
        for k in range(len(rows)):
            rot, center = model.foot_pose(side, q[k], pose[k, :3], quats[k])
            corners[k] = (center + local @ rot.T)[:, :2]
        out[side] = corners
    return rows["time"].to_numpy(), out


def polygon_box_distance(corners: np.ndarray, box: Box) -> np.ndarray:
    """Distance [m] from convex quadrilaterals (N, 4, 2) to a box's footprint; 0 where they overlap."""
    center, half = np.array([box.x, box.y]), np.array([box.length, box.width]) / 2.0
    outside = np.maximum(np.abs(corners - center) - half, 0.0)
    to_box = np.hypot(outside[..., 0], outside[..., 1]).min(axis=1)  # sole corners to the box
    box_corners = center + half * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
    a, b = corners, np.roll(corners, -1, axis=1)  # sole edges a -> b, (N, 4, 2)
    ab = b - a
    rel = box_corners[None, None, :, :] - a[:, :, None, :]  # (N, 4 edges, 4 box corners, 2)
    t = np.clip(np.einsum("neck,nek->nec", rel, ab) / np.maximum(np.einsum("nek,nek->ne", ab, ab), 1e-18)[..., None],
                0.0, 1.0)
    nearest = a[:, :, None, :] + t[..., None] * ab[:, :, None, :]
    to_sole = np.linalg.norm(box_corners[None, None] - nearest, axis=-1).min(axis=(1, 2))  # box corners to the sole
    return np.where(_overlap(corners, box_corners), 0.0, np.minimum(to_box, to_sole))


def _overlap(corners: np.ndarray, box_corners: np.ndarray) -> np.ndarray:
    """Separating-axis test of quadrilaterals (N, 4, 2) against one rectangle (4, 2): True where they overlap."""
    edges = np.roll(corners, -1, axis=1) - corners
    axes = np.concatenate([np.broadcast_to(np.eye(2), (len(corners), 2, 2)),
                           np.stack([-edges[:, :2, 1], edges[:, :2, 0]], axis=-1)], axis=1)  # (N, 4, 2)
    sole = np.einsum("nak,nck->nac", axes, corners)
    box = np.einsum("nak,ck->nac", axes, box_corners)
    separated = (sole.max(axis=2) < box.min(axis=2)) | (box.max(axis=2) < sole.min(axis=2))
    return ~separated.any(axis=1)


def clearance(log, platform: Platform, boxes: Sequence[Box], every: int = 1) -> Clearance | None:
    """The closest approach of either sole to any box over the run; None without boxes."""
    if not boxes:
        return None
    times, soles = true_soles(log, platform, every)
    best = Clearance(np.inf, float("nan"), -1, "")
    for side, corners in soles.items():
        for k, box in enumerate(boxes):
            distance = polygon_box_distance(corners, box)
            i = int(np.argmin(distance))
            if distance[i] < best.distance:
                best = Clearance(float(distance[i]), float(times[i]), k, side)
    return best
