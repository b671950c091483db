"""The pinhole camera in the world: its pose from the robot's kinematics, projection and back-projection.

A :class:`CameraPose` is the optical frame (x right, y down, z along the optical axis;
:class:`conductor.platform.CameraIntrinsics`) in the world. :func:`camera_pose` places it
by forward kinematics of the measured joints on the base pose (the estimator's pelvis
position and the IMU orientation), so what the camera sees is located where the robot
believes it stands. :func:`project` maps world points to pixels, :func:`ground_points`
maps pixels back to the floor plane ``z = height``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conductor.model import RobotModel
from conductor.platform import CameraIntrinsics, Sensor


@dataclass(frozen=True)
class CameraPose:
    """Where a camera is and where it looks.

    Attributes:
        rotation: optical frame axes in the world, columns x (right), y (down), z (forward), (3, 3).
        position: optical center in the world [m], (3,).
    """

    rotation: np.ndarray
    position: np.ndarray


def optical_rotation(camera: CameraIntrinsics) -> np.ndarray:
    """The optical frame's axes in the camera link frame, as columns (3, 3)."""
    return np.array(camera.optical_axes()).T


def camera_pose(model: RobotModel, sensor: Sensor, q: np.ndarray, base_position: np.ndarray,
                base_quat: np.ndarray) -> CameraPose:
    """The pose of camera ``sensor`` for joint positions ``q`` [rad] on the pelvis pose (position [m],
    quaternion w, x, y, z), by forward kinematics of ``model``."""
    rotation, position = model.frame_pose(sensor.link, q, base_position, base_quat)
    return CameraPose(rotation @ optical_rotation(sensor.camera), position)


def project(camera: CameraIntrinsics, pose: CameraPose, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2) of world points (N, 3) and their depth along the optical axis (N,) [m].

    Points behind the camera (depth <= 0) get NaN pixels.
    """
    local = (np.asarray(points, dtype=float) - pose.position) @ pose.rotation
    depth = local[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.column_stack([camera.cx + camera.fx * local[:, 0] / depth, camera.cy + camera.fy * local[:, 1] / depth])
    uv[depth <= 0.0] = np.nan
    return uv, depth


def pixel_rays(camera: CameraIntrinsics, pose: CameraPose, uv: np.ndarray) -> np.ndarray:
    """Unit viewing directions in the world (N, 3) of pixel coordinates ``uv`` (N, 2)."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    local = np.column_stack([(uv[:, 0] - camera.cx) / camera.fx, (uv[:, 1] - camera.cy) / camera.fy,
                             np.ones(len(uv))])
    rays = local @ pose.rotation.T
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def nadir_point(camera: CameraIntrinsics, pose: CameraPose) -> np.ndarray | None:
    """Pixel coordinates (2,) where the images of all vertical lines meet (the vanishing point of
    straight down), or None when the optical axis is horizontal (they are then parallel)."""
    down = pose.rotation.T @ np.array([0.0, 0.0, -1.0])
    if abs(down[2]) < 1e-9:
        return None
    return np.array([camera.cx + camera.fx * down[0] / down[2], camera.cy + camera.fy * down[1] / down[2]])


def ground_points(camera: CameraIntrinsics, pose: CameraPose, uv: np.ndarray, height: float = 0.0) -> np.ndarray:
    """Where the rays of pixels ``uv`` (N, 2) meet the plane ``z = height`` (N, 3) [m]; NaN rows for rays
    that point at or above the horizon of that plane."""
    rays = pixel_rays(camera, pose, uv)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = (height - pose.position[2]) / rays[:, 2]
    points = pose.position + scale[:, None] * rays
    points[~(scale > 0.0)] = np.nan
    return points
