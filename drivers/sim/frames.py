"""Quaternion helpers shared by the simulators (w, x, y, z order, Hamilton convention)."""

from __future__ import annotations

import math

import numpy as np


def rpy_from_quat(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of the rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` given as (w, x, y, z)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """3×3 rotation matrix of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def wxyz_from_xyzw(q) -> np.ndarray:
    """Reorder a PyBullet (x, y, z, w) quaternion to (w, x, y, z)."""
    return np.array([q[3], q[0], q[1], q[2]])
