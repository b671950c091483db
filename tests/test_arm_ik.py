"""Arm IK on the pinocchio model: reaches what is reachable, never leaves the model's joint limits, and its
tool-point Jacobian matches finite differences of the forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from conductor.runtime import load_platform
from conductor_algorithms.arm_ik import HAND_AXIS, ArmIk, hand_length
from conductor_algorithms.diff_ik import joint_limits, tool_point

PLATFORMS = ["hubo2", "drc_hubo", "mini_hubo"]


def setup(name: str, side: str = "right"):
    p = load_platform(name)
    ik = ArmIk(p, side, tuple(hand_length(p, side) * HAND_AXIS))
    return p, ik, np.array(p.home_pose()), (0.0, 0.0, p.home_base_height)


@pytest.mark.parametrize("name", PLATFORMS)
def test_reaches_a_point_ahead_with_the_hand_pointing_forward(name):
    p, ik, q, base = setup(name)
    shoulder = ik.model.frame_pose("RSP", q, base)[1]
    reach = np.linalg.norm(shoulder - ik.tool_pose(q, base)[1])
    target = shoulder + reach * np.array([0.6, 0.05, -0.3])
    axis = np.array([1.0, 0.0, 0.0]) if len(ik.joints) >= 6 else None
    sol = ik.solve(q, target, axis=axis, base_position=base)
    assert sol.position_error < 1e-4
    rot, tip = ik.tool_pose(sol.q, base)
    assert tip == pytest.approx(target, abs=1e-4)
    if axis is not None:
        assert rot @ HAND_AXIS == pytest.approx(axis, abs=1e-3)
    others = np.setdiff1d(np.arange(len(q)), ik.index)
    assert sol.q[others] == pytest.approx(q[others])  # only the arm moved


@pytest.mark.parametrize("name", PLATFORMS)
def test_never_leaves_the_joint_limits(name):
    p, ik, q, base = setup(name)
    lower, upper = joint_limits(ik.model)
    rng = np.random.default_rng(7)
    shoulder = ik.model.frame_pose("RSP", q, base)[1]
    limited = 0
    for _ in range(25):  # targets all around the shoulder, many out of reach
        target = shoulder + rng.uniform(-0.8, 0.8, 3) * (p.legs.thigh + p.legs.shin)
        sol = ik.solve(q, target, base_position=base)
        arm = sol.q[ik.index]
        assert np.all(arm >= lower[ik.index] - 1e-12) and np.all(arm <= upper[ik.index] + 1e-12)
        limited += bool(sol.at_limit)
        if sol.position_error > 1e-3:
            assert sol.at_limit or sol.iterations == ik.params.iterations  # unreachable: at a limit or stretched
    assert limited > 0  # the draw did test the limits


def test_tool_point_jacobian_matches_finite_differences():
    p, ik, q, base = setup("drc_hubo")
    q = q + np.random.default_rng(3).uniform(-0.3, 0.3, len(q))
    rot, point, jac = tool_point(ik.model, ik.frame, ik.tool, q, np.array(base), np.array([1.0, 0, 0, 0]))
    for k in ik.index:
        dq = np.zeros(len(q))
        dq[k] = 1e-6
        moved = tool_point(ik.model, ik.frame, ik.tool, q + dq, np.array(base), np.array([1.0, 0, 0, 0]))[1]
        assert (moved - point) / 1e-6 == pytest.approx(jac[:3, 6 + k], abs=1e-5)


def test_hand_length_is_read_from_the_urdf():
    assert hand_length(load_platform("hubo2"), "left") == pytest.approx(0.12)
    assert hand_length(load_platform("drc_hubo"), "right") == pytest.approx(0.15)
