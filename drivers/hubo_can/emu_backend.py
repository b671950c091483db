"""What moves the joints behind the emulated boards.

The emulator needs six methods of a
:class:`~conductor_drivers.sim.world.PhysicsWorld`, collected in
:class:`JointBackend`; a MuJoCo or PyBullet world is one as it is. Without a
simulator, :class:`FirstOrderBackend` is the default: each joint follows its
position target with a first-order lag.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from conductor.platform import Platform

GRAVITY = 9.81


class JointBackend(Protocol):
    """The part of :class:`~conductor_drivers.sim.world.PhysicsWorld` the emulator drives."""

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets [rad], platform joint order."""

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable; a disabled joint is limp."""

    def advance(self, duration: float) -> None:
        """Move time forward by ``duration`` seconds."""

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions [rad], velocities [rad/s], torques [N·m])."""

    def wrench(self, sensor: str) -> np.ndarray:
        """(fx, fy, fz, mx, my, mz) of F/T ``sensor`` in its frame; fz > 0 when standing."""

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(quaternion w, x, y, z; angular rate [rad/s]; proper acceleration [m/s²])."""


class FirstOrderBackend:
    """Joints that follow their targets with time constant ``time_constant``, robot standing still.

    An enabled joint moves as ``q += (target - q)(1 - exp(-dt / time_constant))``
    and reports the torque ``stiffness · (target - q)``; a disabled joint stays
    where it is with zero torque (there is no gravity model). The robot's weight
    rests evenly on the foot F/T sensors; the IMU is upright and still.

    Args:
        platform: joint order, home pose, mass and feet.
        time_constant: joint lag [s].
        stiffness: torque per radian of tracking error [N·m/rad].
    """

    def __init__(self, platform: Platform, time_constant: float = 0.02, stiffness: float = 200.0):
        if time_constant <= 0.0:
            raise ValueError(f"time_constant must be positive, got {time_constant}")
        self.platform = platform
        self.time_constant = time_constant
        self.stiffness = stiffness
        self.time = 0.0
        self.q = np.array(platform.home_pose(), dtype=float)
        self.v = np.zeros_like(self.q)
        self.target = self.q.copy()
        self.enabled = np.zeros(len(self.q), dtype=bool)
        self._feet = {f.ft_sensor for f in platform.feet}

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets [rad]."""
        self.target = np.array(positions, dtype=float)

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint enable; a disabled joint holds still and reports zero torque."""
        self.enabled = np.array(enabled, dtype=bool)

    def advance(self, duration: float) -> None:
        """Move every enabled joint toward its target for ``duration`` seconds."""
        if duration <= 0.0:
            return
        alpha = 1.0 - math.exp(-duration / self.time_constant)
        step = np.where(self.enabled, (self.target - self.q) * alpha, 0.0)
        self.q = self.q + step
        self.v = step / duration
        self.time += duration

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and the tracking torques."""
        tau = np.where(self.enabled, self.stiffness * (self.target - self.q), 0.0)
        return self.q.copy(), self.v.copy(), tau

    def wrench(self, sensor: str) -> np.ndarray:
        """Half the weight on each foot sensor; zero on the others."""
        fz = self.platform.mass * GRAVITY / len(self._feet) if sensor in self._feet else 0.0
        return np.array([0.0, 0.0, fz, 0.0, 0.0, 0.0])

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Upright and still: identity orientation, no rotation, +g along z."""
        return np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, GRAVITY])
