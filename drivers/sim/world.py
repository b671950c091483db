"""The physics-world protocol shared by the simulator drivers and the wire emulators.

A :class:`PhysicsWorld` is one simulated robot standing in one terrain. The
MuJoCo and PyBullet drivers map it to state variables; the Dynamixel and Hubo
CAN emulators put it behind a wire so that real driver code moves a simulated
robot. Joint arrays are in platform joint order, in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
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
    """

    base_position: np.ndarray
    base_rpy: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    foot_contact: tuple[float, float]
    foot_positions: np.ndarray


class PhysicsWorld(Protocol):
    """A robot in a terrain, stepped at its physics rate."""

    #: Physics time step [s].
    timestep: float
    #: Simulated time since reset [s].
    time: float

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets of the PD controllers [rad]."""

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable; a disabled joint is limp (no PD torque)."""

    def advance(self, duration: float) -> None:
        """Step physics for ``duration`` seconds (rounded to whole steps)."""

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured (positions [rad], velocities [rad/s], actuator torques [N·m])."""

    def wrench(self, sensor: str) -> np.ndarray:
        """Six-axis F/T ``sensor`` reading (fx, fy, fz, mx, my, mz): the wrench the
        ground/environment exerts on the foot side, at the sensor origin, in the
        sensor (foot) frame; fz > 0 when standing."""

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(orientation quaternion w,x,y,z, angular rate [rad/s] in the body frame,
        proper acceleration [m/s²] in the body frame: +g up when at rest)."""

    def truth(self) -> Truth:
        """Ground truth of the current step."""

    def camera_image(self, sensor: str, width: int, height: int) -> np.ndarray:
        """RGB uint8 image (height, width, 3) rendered headless from camera ``sensor``."""

    def close(self) -> None:
        """Free the simulator."""
