"""Zero-Moment Point from ankle force/torque sensors, and the support polygon.

Per foot, the ZMP (center of pressure) is the point of the sole plane where the
ground-reaction moment has no horizontal component (thesis Eq. 3.7,
``F_react × ZMP = −M_ankle``), here with the moment measured at the F/T sensor
origin a height ``d`` above the sole. Both feet combine into one ZMP by
weighting each foot's ZMP with its vertical force (Eq. 6.11). The support
polygon is the convex hull of the soles in contact.

Wrenches follow ``conductor.state``: (fx, fy, fz, mx, my, mz), exerted by the
ground on the foot, at the sensor origin, in the foot (sole) frame. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

Pose = tuple[np.ndarray, np.ndarray]  # (rotation (3, 3), position (3,)) of a sole frame in the world


def foot_zmp(wrench: np.ndarray, ft_height: float) -> np.ndarray:
    """ZMP of one foot in its sole frame [m], shape (2,) (Eq. 3.7 at the sensor origin).

    With the sensor at ``(0, 0, d)`` above the sole center, the moment about a
    sole point ``p`` is ``m + (s − p) × f``; zeroing its x and y parts gives
    ``p_x = −(m_y + d f_x) / f_z`` and ``p_y = (m_x − d f_y) / f_z``.
    NaN when ``f_z <= 0`` (no contact). ``wrench`` may be (6,) or (n, 6).
    """
    w = np.asarray(wrench, dtype=float)
    fx, fy, fz, mx, my = w[..., 0], w[..., 1], w[..., 2], w[..., 3], w[..., 4]
    with np.errstate(divide="ignore", invalid="ignore"):
        px = np.where(fz > 0.0, -(my + ft_height * fx) / fz, np.nan)
        py = np.where(fz > 0.0, (mx - ft_height * fy) / fz, np.nan)
    return np.stack([px, py], axis=-1)


def in_contact(wrench: np.ndarray, threshold: float) -> np.ndarray | bool:
    """True where the normal force ``f_z`` exceeds ``threshold`` [N]."""
    return np.asarray(wrench, dtype=float)[..., 2] > threshold


def combined_zmp(wrenches: Sequence[np.ndarray], poses: Sequence[Pose], ft_heights: Sequence[float],
                 threshold: float) -> np.ndarray:
    """ZMP of all feet in contact, in the world frame [m], shape (2,) (Eq. 6.11).

    Each contacting foot's ZMP is moved to the world with its sole pose and
    weighted by its vertical ground-reaction force in the world; feet whose
    ``f_z`` is at most ``threshold`` [N] are left out. NaN when no foot is in
    contact.

    Args:
        wrenches: one (6,) wrench per foot, in that foot's frame at its sensor origin.
        poses: one (rotation, position) sole pose per foot, in the world.
        ft_heights: sensor origin height above each sole [m].
        threshold: contact threshold on ``f_z`` [N], >= 0.
    """
    weighted = np.zeros(2)
    total = 0.0
    for wrench, (rot, pos), height in zip(wrenches, poses, ft_heights, strict=True):
        wrench = np.asarray(wrench, dtype=float)
        if not wrench[2] > threshold:
            continue
        fx, fy, fz_local, mx, my = wrench[:5]
        local = np.array([-(my + height * fx) / fz_local, (mx - height * fy) / fz_local, 0.0])  # as foot_zmp
        world = np.asarray(rot) @ local + np.asarray(pos)
        fz = float((np.asarray(rot) @ wrench[:3])[2])
        weighted += fz * world[:2]
        total += fz
    if total <= 0.0:
        return np.full(2, np.nan)
    return weighted / total


def sole_corners(length: float, width: float, pose: Pose) -> np.ndarray:
    """The four sole corners projected on the ground plane, world xy [m], shape (4, 2)."""
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[hl, hw, 0.0], [-hl, hw, 0.0], [-hl, -hw, 0.0], [hl, -hw, 0.0]])
    rot, pos = pose
    return (local @ np.asarray(rot).T + np.asarray(pos))[:, :2]


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points, counter-clockwise, no repeated vertex, shape (k, 2)."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)  # sorted by x then y
    if len(pts) <= 2:
        return pts

    def half(seq: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in seq:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0.0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def support_polygon(soles: Sequence[tuple[float, float, Pose]]) -> np.ndarray:
    """Convex hull of the soles ``(length, width, pose)`` in contact, world xy, CCW, shape (k, 2)."""
    if not soles:
        return np.zeros((0, 2))
    return convex_hull(np.vstack([sole_corners(length, width, pose) for length, width, pose in soles]))


def signed_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Distance from ``point`` to the boundary of a convex CCW ``polygon`` [m]: > 0 inside, < 0 outside.

    Inside, it is the stability margin (distance to the nearest edge); outside,
    minus the distance to the polygon. ``-inf`` for an empty polygon.
    """
    poly = np.asarray(polygon, dtype=float)
    p = np.asarray(point, dtype=float)[:2]
    if len(poly) == 0:
        return float("-inf")
    if len(poly) == 1:
        return -float(np.linalg.norm(p - poly[0]))
    a, b = poly, np.roll(poly, -1, axis=0)
    edge = b - a
    length_sq = np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", p - a, edge) / length_sq, 0.0, 1.0)
    nearest = a + t[:, None] * edge
    distance = float(np.min(np.linalg.norm(p - nearest, axis=1)))
    cross = edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])
    inside = len(poly) >= 3 and bool(np.all(cross >= 0.0))
    return distance if inside else -distance


def contains(polygon: np.ndarray, point: np.ndarray) -> bool:
    """Whether ``point`` lies in the convex CCW ``polygon`` (boundary included)."""
    return signed_distance(point, polygon) >= 0.0
