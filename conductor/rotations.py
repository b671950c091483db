"""Rotation helpers shared by drivers and algorithms.

Quaternions are (w, x, y, z), Hamilton convention; roll-pitch-yaw is the
rotation ``Rz(yaw) · Ry(pitch) · Rx(roll)``.
"""

from __future__ import annotations

import math

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """3×3 rotation matrix of a quaternion (normalized first)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def rpy_from_quat(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of a unit quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def yaw_of(r: np.ndarray) -> float:
    """Heading of a rotation matrix: the angle of its x axis in the ground plane [rad]."""
    return float(np.arctan2(r[1, 0], r[0, 0]))


def wxyz_from_xyzw(q) -> np.ndarray:
    """Reorder an (x, y, z, w) quaternion (PyBullet's order) to (w, x, y, z)."""
    return np.array([q[3], q[0], q[1], q[2]])
