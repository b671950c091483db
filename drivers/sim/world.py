"""The physics-world protocol shared by the simulator drivers and the wire emulators.

A :class:`PhysicsWorld` is one simulated robot standing in one terrain. The
MuJoCo and PyBullet drivers map it to state variables; the Dynamixel and Hubo
CAN emulators put it behind a wire so that real driver code moves a simulated
robot. Joint arrays are in platform joint order, in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


@dataclass
class Truth:
    """Ground truth only a simulator knows (for tests and dashboards).

    Attributes:
        base_position: pelvis origin in the world [m], shape (3,).
        base_rpy: pelvis roll, pitch, yaw [rad], shape (3,).
        com: whole-body center of mass in the world [m], shape (3,).
        zmp: center of pressure of all ground contact forces [m], shape (2,);
            NaN when nothing touches the ground.
        foot_contact: (left, right) vertical contact force on each foot [N].
        foot_positions: sole centers (left, right) in the world [m], shape (2, 3).
        foot_rotations: sole frame orientations (left, right) in the world, shape (2, 3, 3).
        com_velocity: velocity of the whole-body CoM (robot and payloads) [m/s], shape (3,).
        angular_momentum: angular momentum about the whole-body CoM [kg·m²/s], shape (3,).
        push_force: sum of the push forces of the last physics step [N], world frame, shape (3,).
        push_impulse: push impulse applied since reset, the sum of |force| · time [N·s].
    """

    base_position: np.ndarray
    base_rpy: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    foot_contact: tuple[float, float]
    foot_positions: np.ndarray
    foot_rotations: np.ndarray
    com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_momentum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    push_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    push_impulse: float = 0.0


class PhysicsWorld(Protocol):
    """A robot in a terrain, stepped at its physics rate."""

    #: Physics time step [s].
    timestep: float
    #: Simulated time since reset [s].
    time: float
    #: Total mass of the simulated robot [kg].
    mass: float

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets of the PD controllers [rad]."""

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable; a disabled joint is limp (no PD torque)."""

    def advance(self, duration: float) -> None:
        """Step physics for ``duration`` seconds (rounded to whole steps, the
        remainder carried to the next call)."""

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured (positions [rad], velocities [rad/s], actuator torques [N·m])."""

    def wrench(self, sensor: str) -> np.ndarray:
        """Six-axis F/T ``sensor`` reading (fx, fy, fz, mx, my, mz): the wrench the
        ground/environment exerts on the foot side, at the sensor origin, in the
        sensor (foot) frame; fz > 0 when standing. Like a real sensor it carries
        the weight of what hangs below it. The origin of a foot's sensor is
        ``Foot.ft_height`` above the sole center, other sensors' at their link."""

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(orientation quaternion w,x,y,z, angular rate [rad/s] in the body frame,
        proper acceleration [m/s²] in the body frame: +g up when at rest)."""

    def truth(self) -> Truth:
        """Ground truth of the current step."""

    def ground_height(self, x: float, y: float) -> float:
        """Height [m] of the terrain surface under (x, y), found by a downward ray
        that ignores the robot; NaN if the ray hits nothing."""

    def camera_image(self, sensor: str) -> np.ndarray:
        """RGB uint8 image (height, width, 3) rendered headless from camera ``sensor`` with the
        intrinsics and tilt the platform declares (:class:`conductor.platform.CameraIntrinsics`)."""

    def close(self) -> None:
        """Free the simulator."""
