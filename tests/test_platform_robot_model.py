"""RobotModel: platform joint order, base pose, CoM, frames and Jacobians."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conductor.model import RobotModel
from conductor_platforms.drc_hubo import PLATFORM as DRC
from conductor_platforms.hubo2 import PLATFORM as HUBO2
from conductor_platforms.mini_hubo import PLATFORM as MINI


def quat_rot(q):
    """Rotation matrix of a (w, x, y, z) quaternion, from scipy: an oracle independent of ours."""
    return Rotation.from_quat(q, scalar_first=True).as_matrix()


@pytest.fixture(scope="module")
def hubo2():
    return RobotModel(HUBO2)


def test_joint_values_follow_platform_order(hubo2):
    q = np.zeros(len(HUBO2.joints))
    q[HUBO2.joint_names.index("LKN")] = 1.0
    _, bent = hubo2.foot_pose("left", q)
    _, straight = hubo2.foot_pose("right", q)
    legs = HUBO2.legs
    assert straight[2] == pytest.approx(-(legs.hip_z + legs.thigh + legs.shin + legs.ankle_z))
    # Only the left shin swung back by 1 rad about the knee.
    assert bent[0] == pytest.approx(-(legs.shin + legs.ankle_z) * np.sin(1.0))
    assert hubo2.total_mass == pytest.approx(HUBO2.mass)


def test_base_pose_moves_every_frame_rigidly(hubo2):
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.3, 0.3, len(HUBO2.joints))
    com0 = hubo2.com(q)
    rot0, foot0 = hubo2.frame_pose("camera", q)
    quat = rng.normal(size=4)
    shift = np.array([0.3, -1.0, 0.8])
    rot = quat_rot(quat)
    np.testing.assert_allclose(hubo2.com(q, shift, quat), rot @ com0 + shift, atol=1e-12)
    rot1, foot1 = hubo2.frame_pose("camera", q, shift, quat)
    np.testing.assert_allclose(foot1, rot @ foot0 + shift, atol=1e-12)
    np.testing.assert_allclose(rot1, rot @ rot0, atol=1e-12)


@pytest.mark.parametrize("platform", [MINI, DRC], ids=["mini_hubo", "drc_hubo"])
def test_jacobian_matches_finite_differences(platform):
    model = RobotModel(platform)
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.3, 0.3, len(platform.joints))
    base, quat = np.array([0.1, 0.2, 0.5]), np.array([0.9, 0.1, -0.2, 0.3])
    jac = model.frame_jacobian("left_foot", q, base, quat)
    eps = 1e-7
    _, p0 = model.frame_pose("left_foot", q, base, quat)
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = eps
        _, p1 = model.frame_pose("left_foot", q + dq, base, quat)
        np.testing.assert_allclose((p1 - p0) / eps, jac[:3, 6 + i], atol=1e-5, err_msg=platform.joint_names[i])
    # Base linear columns are in the base frame: moving the base along its x axis.
    rot = quat_rot(quat)
    _, p1 = model.frame_pose("left_foot", q, base + eps * rot[:, 0], quat)
    np.testing.assert_allclose((p1 - p0) / eps, jac[:3, 0], atol=1e-5)


def test_errors_name_what_is_wrong(hubo2):
    with pytest.raises(ValueError, match="expected 38 joint positions"):
        hubo2.com(np.zeros(3))
    with pytest.raises(KeyError, match="no frame 'nose'"):
        hubo2.frame_pose("nose", np.zeros(38))
    short = dataclasses.replace(HUBO2, joints=HUBO2.joints[:-1], home={})
    with pytest.raises(ValueError, match=r"has extra \['RF5'\]"):
        RobotModel(short)
    with pytest.raises(ValueError, match="base link 'torso' is not the URDF root"):
        RobotModel(dataclasses.replace(HUBO2, base_link="torso"))
