"""State estimator on synthetic sensor data: a scripted weight shift and two steps.

The truth (pelvis pose, sole positions, pressure points) is chosen first; joint
angles come from a numerical leg IK on the robot model, wrenches from the
pressure points, the IMU from the pelvis orientation plus a heading offset the
estimator must remove. The estimator sees only those sensor values.
"""

from __future__ import annotations

import numpy as np
import pytest

from conductor.errors import StateError
from conductor.model import RobotModel
from conductor.state import Schema, State
from conductor_algorithms.estimator import StateEstimator, quat_multiply, quat_to_matrix
from conductor_platforms.mini_hubo import PLATFORM

G = 9.81


def quat_axis(axis, angle):
    return np.array([np.cos(angle / 2), *(np.sin(angle / 2) * np.asarray(axis, dtype=float))])


def leg_ik(model, q, base_pos, base_quat, side, target):
    """Joint positions placing the ``side`` sole at ``target`` (world position), flat on the ground."""
    prefix = side[0].upper()
    cols = [model.joint_names.index(prefix + j) for j in ("HY", "HR", "HP", "KN", "AP", "AR")]
    q = q.copy()
    for _ in range(50):
        rot, pos = model.foot_pose(side, q, base_pos, base_quat)
        err_rot = 0.5 * np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
        err = np.concatenate([target - pos, -err_rot])
        if np.linalg.norm(err) < 1e-11:
            return q
        jac = model.frame_jacobian(model.platform.foot(side).link, q, base_pos, base_quat)[:, [6 + c for c in cols]]
        q[cols] += np.linalg.solve(jac, err)
    raise AssertionError(f"IK for the {side} foot did not converge")


class Rig:
    """A schema, a state and an estimator for Mini-Hubo, fed with truth-derived sensors."""

    def __init__(self, heading=0.5, contact_fraction=0.1):
        self.model = RobotModel(PLATFORM)
        self.est = StateEstimator(PLATFORM, contact_fraction=contact_fraction)
        self.schema = Schema.for_platform(PLATFORM, self.est.outputs())
        self.est.bind(self.schema)
        self.state = State(self.schema)
        self.heading = quat_axis((0, 0, 1), heading)  # IMU reference frame yawed against the world
        self.q = np.array(PLATFORM.home_pose())
        self.weight = self.model.total_mass * G

    def sense(self, base_pos, base_quat, feet, load, cop=((0.0, 0.0), (0.0, 0.0))):
        """Write sensors for a pelvis pose, sole targets (left, right), left share of the weight."""
        for side, target in zip(("left", "right"), feet):
            self.q = leg_ik(self.model, self.q, base_pos, base_quat, side, np.asarray(target, dtype=float))
        self.state.assign("joint.*.pos", self.q)
        self.state.assign("imu.pelvis.q[wxyz]", quat_multiply(self.heading, base_quat))
        for name, share, point in zip(("lfoot", "rfoot"), (load, 1 - load), cop):
            fz = share * self.weight
            # Pressure point (px, py) on the sole: moment at the sensor origin, ft_height above it.
            self.state.assign(f"ft.{name}.*", [0.0, 0.0, fz, point[1] * fz, -point[0] * fz, 0.0])

    def estimate(self, name):
        return np.array([self.state[f"est.{name}.{a}"] for a in "xyz"])


def test_stand_defines_the_world_at_the_sole_midpoint():
    rig = Rig()
    h = PLATFORM.home_base_height
    identity = np.array([1.0, 0, 0, 0])
    rig.sense(np.array([0, 0, h]), identity, [(0, 0.0379, 0), (0, -0.0379, 0)], 0.5)
    rig.est.start(rig.state)
    np.testing.assert_allclose(rig.estimate("base"), [0, 0, h], atol=1e-9)
    np.testing.assert_allclose(rig.estimate("lfoot"), [0, 0.0379, 0], atol=1e-9)
    np.testing.assert_allclose([rig.state[f"com.{a}"] for a in "xyz"], rig.model.com(rig.q, (0, 0, h)), atol=1e-12)
    assert rig.state["est.support"] == 0.0
    assert rig.state["est.lfoot.fz"] == pytest.approx(rig.weight / 2)
    np.testing.assert_allclose([rig.state["zmp.x"], rig.state["zmp.y"]], 0.0, atol=1e-12)


def test_zmp_is_where_the_feet_press():
    rig = Rig(heading=0.0)
    h = PLATFORM.home_base_height
    rig.sense(np.array([0, 0, h]), np.array([1.0, 0, 0, 0]), [(0, 0.0379, 0), (0, -0.0379, 0)], 0.75,
              cop=((0.02, 0.01), (-0.03, 0.0)))
    rig.est.start(rig.state)
    expected = 0.75 * np.array([0.02, 0.0379 + 0.01]) + 0.25 * np.array([-0.03, -0.0379])
    np.testing.assert_allclose([rig.state["zmp.x"], rig.state["zmp.y"]], expected, atol=1e-9)


def test_leg_odometry_through_two_steps():
    rig = Rig(heading=0.5)
    h, y, step = PLATFORM.home_base_height, 0.0379, 0.025
    tilt = quat_axis((0, 1, 0), 0.05)  # the pelvis leans forward a little throughout
    left, right = np.array([0, y, 0.0]), np.array([0, -y, 0.0])
    rig.sense(np.array([0, 0, h]), tilt, [left, right], 0.5)
    rig.est.start(rig.state)
    phases = []
    # Shift onto the left foot, swing the right one forward, land it, shift, swing the left one.
    for k in range(1, 11):
        phases.append((np.array([0.0, 0.6 * y * k / 10, h - 0.002 * k / 10]), left, right, 0.5 + 0.05 * k, None))
    for k in range(1, 11):
        swing = np.array([step * k / 10, -y, 0.01 * np.sin(np.pi * k / 10)])
        phases.append((np.array([0.0, 0.6 * y, h - 0.002]), left, swing, 1.0, 1.0))
    right = np.array([step, -y, 0.0])
    for k in range(1, 11):
        phases.append((np.array([step / 2 * k / 10, 0.6 * y * (1 - 2 * k / 10), h - 0.002]), left, right,
                       1.0 - 0.05 * k, None))
    for k in range(1, 11):
        swing = np.array([2 * step * k / 10, y, 0.01 * np.sin(np.pi * k / 10)])
        phases.append((np.array([step / 2, -0.6 * y, h - 0.002]), swing, right, 0.0, -1.0))
    for base, lf, rf, load, support in phases:
        rig.sense(base, tilt, [lf, rf], load)
        rig.est.step(rig.state)
        np.testing.assert_allclose(rig.estimate("base"), base, atol=1e-9)
        np.testing.assert_allclose(rig.estimate("lfoot"), lf, atol=1e-9)
        np.testing.assert_allclose(rig.estimate("rfoot"), rf, atol=1e-9)
        if support is not None:  # the swing phases
            assert rig.state["est.support"] == support
        com = rig.model.com(rig.q, base, tilt)
        np.testing.assert_allclose([rig.state[f"com.{a}"] for a in "xyz"], com, atol=1e-9)
    assert rig.estimate("lfoot")[0] == pytest.approx(2 * step)


def test_heading_offset_is_removed_but_tilt_is_kept():
    rig = Rig(heading=1.2)
    h = PLATFORM.home_base_height
    roll = quat_axis((1, 0, 0), 0.04)
    rig.sense(np.array([0, 0, h]), roll, [(0, 0.0379, 0), (0, -0.0379, 0)], 0.5)
    rig.est.start(rig.state)
    rot, quat = rig.est._base_rotation(rig.state)
    np.testing.assert_allclose(rot, quat_to_matrix(roll), atol=1e-12)


def test_bad_imu_and_missing_variables_are_named():
    rig = Rig()
    rig.state.assign("imu.pelvis.q[wxyz]", [np.nan, 0, 0, 0])
    with pytest.raises(StateError, match="imu.pelvis"):
        rig.est.step(rig.state)
    bare = Schema.for_platform(PLATFORM)  # no est.* variables
    with pytest.raises(StateError, match="est"):
        StateEstimator(PLATFORM).bind(bare)
    with pytest.raises(ValueError, match="contact_fraction"):
        StateEstimator(PLATFORM, contact_fraction=1.5)
