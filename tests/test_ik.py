"""Analytic vector IK (Eq. 3.42–3.50) against pinocchio forward kinematics on the platform URDFs."""

from __future__ import annotations

import numpy as np
import pytest

from conductor.model import RobotModel
from conductor_algorithms.ik import LEG_JOINTS, PlannedLegs, UnreachableError, rot_z, rpy, solve_leg, solve_legs
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_algorithms.walk_plan import plan_walk
from conductor_platforms import drc_hubo, hubo2, mini_hubo

PLATFORMS = [mini_hubo.PLATFORM, hubo2.PLATFORM, drc_hubo.PLATFORM]


def _quat(rot: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    w = np.sqrt(max(1e-12, 1.0 + np.trace(rot))) / 2.0
    return (w, (rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w), (rot[1, 0] - rot[0, 1]) / (4 * w))


def _feet_fk(model: RobotModel, legs_q: np.ndarray, base: np.ndarray, base_rot: np.ndarray):
    """Sole poses of both feet for leg joint angles (N, 12) in LEG_JOINTS order, by pinocchio."""
    order = [model.joint_names.index(n) for n in LEG_JOINTS]
    out = {"left": ([], []), "right": ([], [])}
    for k in range(len(legs_q)):
        q = np.zeros(len(model.joint_names))
        q[order] = legs_q[k]
        for side in out:
            rot, pos = model.foot_pose(side, q, base[k], _quat(base_rot[k]))
            out[side][0].append(pos)
            out[side][1].append(rot)
    return {side: (np.array(p), np.array(r)) for side, (p, r) in out.items()}


@pytest.mark.parametrize("platform", PLATFORMS, ids=lambda p: p.name)
def test_fk_ik_round_trip_random_poses(platform):
    """Random joints inside the limits → pinocchio FK → analytic IK gives the joints back; IK∘FK < 1e-6 m."""
    model = RobotModel(platform)
    rng = np.random.default_rng(7)
    n = 150
    q = np.empty((n, 12))
    for i, name in enumerate(LEG_JOINTS):
        joint = platform.joint(name)
        lo, hi = max(joint.lower, -0.6), min(joint.upper, 0.6)
        if name.endswith("KN"):
            lo, hi = 0.2, min(joint.upper, 2.0)
        q[:, i] = rng.uniform(lo, hi, n)
    base = rng.normal(scale=0.2, size=(n, 3))
    base_rot = rpy(*rng.normal(scale=0.25, size=(3, n)))
    feet = _feet_fk(model, q, base, base_rot)
    solved = solve_legs(platform.legs, base, base_rot, *feet["left"], *feet["right"])
    assert np.max(np.abs(solved - q)) < 1e-9
    again = _feet_fk(model, solved, base, base_rot)
    for side in ("left", "right"):
        assert np.max(np.abs(again[side][0] - feet[side][0])) < 1e-6
        assert np.max(np.abs(again[side][1] - feet[side][1])) < 1e-9


@pytest.mark.parametrize("platform", [mini_hubo.PLATFORM, drc_hubo.PLATFORM], ids=lambda p: p.name)
def test_planned_joints_reproduce_planned_feet(platform):
    """A turning walk with a pitched torso: FK of the planned joints puts the soles on the planned feet."""
    robot = WalkingRobot.from_platform(platform)
    stride = 0.25 * (platform.legs.thigh + platform.legs.shin)
    plan = plan_walk(WalkParams(steps=6, stride=stride, turn=10.0, torso_pitch=5.0, ssp=0.6, dsp=0.2), robot)
    idx = np.linspace(0, len(plan) - 1, 120).astype(int)
    rot = rpy(*plan.pelvis_rpy[idx].T)
    feet = _feet_fk(RobotModel(platform), plan.joints[idx], plan.pelvis[idx], rot)
    for side, target in (("left", plan.lfoot[idx]), ("right", plan.rfoot[idx])):
        pos, frot = feet[side]
        assert np.max(np.abs(pos - target[:, :3])) < 1e-6
        assert np.max(np.abs(frot - rot_z(target[:, 3]))) < 1e-9
    hip_yaw = plan.joint("LHY")
    assert np.ptp(hip_yaw) > np.radians(5.0), "a turning walk uses the hip yaw"


def test_upright_flat_case_matches_planar_equations():
    """Zero yaw, upright torso, flat feet: hip roll = -ankle roll (Eq. 3.43), hip yaw = foot yaw."""
    legs = mini_hubo.PLATFORM.legs
    n = 50
    pelvis = np.column_stack([np.linspace(-0.02, 0.02, n), np.linspace(-0.01, 0.01, n), np.full(n, 0.2)])
    foot = np.column_stack([np.zeros(n), np.full(n, legs.hip_y + 0.005), np.zeros(n)])
    eye = np.repeat(np.eye(3)[None], n, axis=0)
    q = solve_leg(legs, "left", pelvis, eye, foot, eye)
    np.testing.assert_allclose(q[:, 1], -q[:, 5], atol=1e-12)
    np.testing.assert_allclose(q[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(q[:, 2] + q[:, 3] + q[:, 4], 0.0, atol=1e-12)
    yawed = solve_leg(legs, "left", pelvis, eye, foot, rot_z(np.full(n, 0.3)))
    np.testing.assert_allclose(yawed[:, 0], 0.3, atol=1e-12)


def test_unreachable_target_names_sample_step_and_foot():
    legs = mini_hubo.PLATFORM.legs
    n = 10
    pelvis = np.tile([0.0, 0.0, 0.2], (n, 1))
    foot = np.tile([0.0, -legs.hip_y, 0.0], (n, 1))
    foot[6, 0] = 0.3  # far beyond the 0.18 m leg
    eye = np.repeat(np.eye(3)[None], n, axis=0)
    with pytest.raises(UnreachableError, match=r"right foot unreachable at sample 6 \(t = 0\.030 s\), step 2"):
        solve_leg(legs, "right", pelvis, eye, foot, eye, label=np.arange(n) // 3, dt=0.005)
    foot[6, 0] = np.nan
    with pytest.raises(UnreachableError, match="sample 6.*not finite"):
        solve_leg(legs, "right", pelvis, eye, foot, eye)


@pytest.mark.parametrize("platform", [mini_hubo.PLATFORM, drc_hubo.PLATFORM], ids=lambda p: p.name)
def test_per_tick_legs_equal_the_vectorized_solution(platform):
    """``PlannedLegs.solve`` (Python floats, one sample) gives ``solve_legs`` for a moved CoM, and names a failure."""
    robot = WalkingRobot.from_platform(platform, (0.01, 0.0, 0.05))
    stride = 0.25 * (platform.legs.thigh + platform.legs.shin)
    plan = plan_walk(WalkParams(steps=6, stride=stride, turn=10.0, torso_pitch=5.0, ssp=0.6, dsp=0.2), robot)
    rot = rpy(*plan.pelvis_rpy.T)
    feet = ((plan.lfoot[:, :3], rot_z(plan.lfoot[:, 3])), (plan.rfoot[:, :3], rot_z(plan.rfoot[:, 3])))
    legs = PlannedLegs(platform.legs, robot.com_offset, rot, feet, label=plan.step, dt=plan.dt)
    idx = np.linspace(0, len(plan) - 1, 60).astype(int)
    com = plan.com[idx] + np.array([0.004, -0.003, 0.0])
    pelvis = com - rot[idx] @ np.asarray(robot.com_offset)
    expected = solve_legs(platform.legs, pelvis, rot[idx], feet[0][0][idx], feet[0][1][idx], feet[1][0][idx],
                          feet[1][1][idx])
    np.testing.assert_allclose([legs.solve(int(k), c) for k, c in zip(idx, com)], expected, rtol=0, atol=1e-12)
    k = int(idx[30])
    with pytest.raises(UnreachableError, match=rf"foot unreachable at sample {k} \(t = .* s\), step {plan.step[k]}: "
                                               "hip-ankle distance .* exceeds the stretched leg"):
        legs.solve(k, plan.com[k] + np.array([0.0, 0.0, 2.0]))
    with pytest.raises(UnreachableError, match="not finite"):
        legs.solve(k, np.array([np.nan, 0.0, 0.0]))
