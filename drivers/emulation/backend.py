"""What moves the joints behind an emulator: the :class:`JointBackend` protocol and a first-order default.

Both wire emulators (Dynamixel servos, Hubo motor boards) keep device state
(registers, board status) and hand the physics to a :class:`JointBackend`, the
part of :class:`~conductor_drivers.sim.world.PhysicsWorld` they need: a MuJoCo
or PyBullet world is one as it is. Without a simulator, :class:`FirstOrderJoints`
stands in: each enabled joint follows its target with a first-order lag,
optionally rate limited, and reports a tracking torque. Arrays are in the
emulator's joint order (the platform's, or the servo ids' for a bare chain), SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from conductor.platform import Platform

GRAVITY = 9.81


class JointBackend(Protocol):
    """The part of :class:`~conductor_drivers.sim.world.PhysicsWorld` an emulator drives."""

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets [rad]."""

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable; a disabled joint is limp."""

    def advance(self, duration: float) -> None:
        """Move time forward by ``duration`` seconds."""

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions [rad], velocities [rad/s], torques [N·m])."""

    def wrench(self, sensor: str) -> np.ndarray:
        """(fx, fy, fz, mx, my, mz) [N, N·m] of F/T ``sensor`` in its frame; fz > 0 when standing."""

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(quaternion w, x, y, z; angular rate [rad/s]; proper acceleration [m/s²])."""

    def close(self) -> None:
        """Free what the backend holds (a simulator)."""


@runtime_checkable
class SpeedLimited(Protocol):
    """A backend that models per-joint speed limits (a servo's moving-speed register)."""

    def set_speed_limits(self, limits: np.ndarray) -> None:
        """Per-joint speed limit [rad/s]; 0 means the backend's maximum."""


class FirstOrderJoints:
    """Joints that follow their targets with a first-order lag; no physics (a :class:`JointBackend`).

    An enabled joint moves ``step = (target - q)(1 - exp(-dt / time_constant))``,
    clipped to ``speed · dt``, and reports the torque
    ``stiffness · (target - q)`` saturated at ``stall_torque``; a disabled joint
    stays where it is with zero velocity and torque (there is no gravity). F/T
    sensors named in ``weight_on`` carry that vertical force, every other wrench
    is zero; the IMU is upright and still.

    Args:
        initial: starting joint positions [rad].
        time_constant: lag [s].
        stiffness: torque per radian of tracking error [N·m/rad].
        max_speed: largest joint speed [rad/s] (inf: no rate limit).
        stall_torque: largest reported torque [N·m] (inf: no saturation).
        weight_on: F/T sensor name → vertical force it carries [N].
    """

    def __init__(self, initial: np.ndarray, *, time_constant: float = 0.02, stiffness: float = 200.0,
                 max_speed: float = math.inf, stall_torque: float = math.inf,
                 weight_on: Mapping[str, float] | None = None):
        if time_constant <= 0.0:
            raise ValueError(f"time_constant must be positive, got {time_constant}")
        self.time_constant = time_constant
        self.stiffness = stiffness
        self.max_speed = max_speed
        self.stall_torque = stall_torque
        self.weight_on = dict(weight_on or {})
        self.time = 0.0
        self.q = np.array(initial, dtype=float)
        self.v = np.zeros_like(self.q)
        self.target = self.q.copy()
        self.enabled = np.zeros(len(self.q), dtype=bool)
        self.speed = np.full(len(self.q), max_speed)

    @classmethod
    def standing(cls, platform: Platform, **kwargs) -> FirstOrderJoints:
        """``platform`` in its home pose with its weight shared evenly by the foot F/T sensors."""
        feet = {f.ft_sensor for f in platform.feet}
        share = platform.mass * GRAVITY / len(feet) if feet else 0.0
        return cls(np.array(platform.home_pose()), weight_on=dict.fromkeys(feet, share), **kwargs)

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets [rad]."""
        self.target = np.array(positions, dtype=float)

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint enable; a disabled joint holds still and reports zero torque."""
        self.enabled = np.array(enabled, dtype=bool)

    def set_speed_limits(self, limits: np.ndarray) -> None:
        """Per-joint speed limit [rad/s], at most ``max_speed``; 0 means ``max_speed``."""
        limits = np.asarray(limits, dtype=float)
        self.speed = np.where(limits > 0.0, np.minimum(limits, self.max_speed), self.max_speed)

    def advance(self, duration: float) -> None:
        """Move every enabled joint toward its target for ``duration`` seconds."""
        if duration <= 0.0:
            return
        alpha = 1.0 - math.exp(-duration / self.time_constant)
        step = np.where(self.enabled, (self.target - self.q) * alpha, 0.0)
        step = np.clip(step, -self.speed * duration, self.speed * duration)
        self.q = self.q + step
        self.v = step / duration
        self.time += duration

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and the (saturated) tracking torques."""
        tau = np.clip(self.stiffness * (self.target - self.q), -self.stall_torque, self.stall_torque)
        return self.q.copy(), self.v.copy(), np.where(self.enabled, tau, 0.0)

    def wrench(self, sensor: str) -> np.ndarray:
        """The weight share of ``sensor`` along z; zero elsewhere."""
        return np.array([0.0, 0.0, self.weight_on.get(sensor, 0.0), 0.0, 0.0, 0.0])

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Upright and still: identity orientation, no rotation, +g along z."""
        return np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, GRAVITY])

    def close(self) -> None:
        """Nothing to free."""
