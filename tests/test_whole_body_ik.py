"""Whole-body IK on the pinocchio model: the soles stay, the CoM sits over its target, the joint limits hold,
and a hand reaches a point the arm alone cannot."""

from __future__ import annotations

import numpy as np
import pytest

from conductor.runtime import load_platform
from conductor_algorithms.arm_ik import ArmIk
from conductor_algorithms.diff_ik import joint_limits
from conductor_algorithms.whole_body_ik import HandTask, WholeBodyIk

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.mark.parametrize("name", ["hubo2", "drc_hubo"])
def test_reaches_beyond_the_arm_with_feet_fixed_and_com_over_the_support(name):
    p = load_platform(name)
    ik = WholeBodyIk(p)
    q = np.array(p.home_pose())
    base, quat = np.array([0.0, 0.0, p.home_base_height]), np.array([1.0, 0.0, 0.0, 0.0])
    feet = {s: ik.model.foot_pose(s, q, base, quat) for s in ("left", "right")}
    tool = np.array([0.0, 0.0, -0.25])
    shoulder = ik.model.frame_pose("RSP", q, base)[1]
    arm_reach = np.linalg.norm(shoulder - ik.model.frame_pose("right_hand", q, base)[1])
    target = shoulder + np.array([0.2, 0.0, -(arm_reach + 0.25 + 0.06)])  # below the stretched arm
    seed = q.copy()
    seed[p.joint_names.index("RWY")] = np.pi  # the hand pointing down past a forward forearm
    arm = ArmIk(p, "right", tuple(tool), model=ik.model).solve(seed, target, axis=DOWN, base_position=base)
    assert arm.position_error > 0.02  # out of the arm's reach from the standing pelvis
    sol = ik.solve(seed, base, quat, feet, com_xy=np.zeros(2), pelvis_rot=np.eye(3),
                   hands={"right": HandTask(tool, target, DOWN)})
    assert sol.errors["right_hand"] < 1e-3 and sol.errors["right_hand_axis"] < 1e-3, sol.errors
    assert sol.errors["left_foot"] < 1e-4 and sol.errors["right_foot"] < 1e-4
    assert sol.errors["com"] < 1e-4 and sol.errors["pelvis"] < 1e-3
    assert sol.base_position[2] < base[2] - 0.03  # the body went down to reach
    com = ik.model.com(sol.q, sol.base_position, sol.base_quat)
    assert com[:2] == pytest.approx([0.0, 0.0], abs=1e-4)
    lower, upper = joint_limits(ik.model)
    assert np.all(sol.q >= lower - 1e-12) and np.all(sol.q <= upper + 1e-12)


def test_joint_limits_hold_when_the_target_is_out_of_reach():
    p = load_platform("hubo2")
    ik = WholeBodyIk(p)
    q = np.array(p.home_pose())
    base, quat = np.array([0.0, 0.0, p.home_base_height]), np.array([1.0, 0.0, 0.0, 0.0])
    feet = {s: ik.model.foot_pose(s, q, base, quat) for s in ("left", "right")}
    sol = ik.solve(q, base, quat, feet, com_xy=np.zeros(2),
                   hands={"left": HandTask(np.zeros(3), np.array([0.7, 0.3, 1.0]))})
    assert sol.errors["left_hand"] > 0.1  # unreachable, and said so
    lower, upper = joint_limits(ik.model)
    assert np.all(sol.q >= lower - 1e-12) and np.all(sol.q <= upper + 1e-12)
    assert np.any(np.isclose(sol.q, lower) | np.isclose(sol.q, upper))  # pressed against a limit
    assert sol.errors["left_foot"] < 0.005  # the heavily weighted soles barely move
