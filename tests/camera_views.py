"""What Mini-Hubo's head camera sees standing at the start of a terrain, for the vision tests."""

from __future__ import annotations

import numpy as np
import pytest
from test_sim_worlds import PLATFORMS, SIMULATORS

from conductor.model import RobotModel
from conductor.platform import CameraIntrinsics
from conductor.world import Terrain, World
from conductor_algorithms.vision.camera_model import CameraPose, camera_pose


def head_view(simulator: str, terrain: Terrain) -> tuple[np.ndarray, CameraIntrinsics, CameraPose]:
    """The head camera's image in the home pose at the spawn pose (nothing has moved), its intrinsics and its
    pose by forward kinematics; skips the test when the machine cannot render headless."""
    platform = PLATFORMS["mini_hubo"]
    world = SIMULATORS[simulator](platform, World(terrain=terrain))
    try:
        try:
            image = world.camera_image("head")
        except RuntimeError as exc:
            pytest.skip(f"headless rendering unavailable: {exc}")
        position, quat = world.spawn_pose()
        sensor = platform.sensors_of("camera")[0]
        return image, sensor.camera, camera_pose(RobotModel(platform), sensor, world.joint_state()[0], position, quat)
    finally:
        world.close()
