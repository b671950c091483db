"""The platform declarations and their generated URDF files agree."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conductor_platforms import drc_hubo, hubo2, mini_hubo, urdf_builder
from conductor_platforms.description import Box, JointSpec, Link, Robot

MODULES = [mini_hubo, hubo2, drc_hubo]
IDS = [m.PLATFORM.name for m in MODULES]

ARM7 = ("SP", "SR", "SY", "EB", "WY", "WP", "WR")
LEG = ("HY", "HR", "HP", "KN", "AP", "AR")


def _joints(side_arm: tuple[str, ...], extra: tuple[str, ...]) -> set[str]:
    names = {s + j for s in "LR" for j in LEG + side_arm}
    return names | set(extra)


EXPECTED = {
    "mini_hubo": _joints(ARM7[:4], ("WST", "NKY")),
    "hubo2": _joints(ARM7[:6], ("WST", "NKY", "NK1", "NK2") + tuple(f"{s}F{i}" for s in "LR" for i in range(1, 6))),
    "drc_hubo": _joints(ARM7, ("WST",)),
}


def _pin(platform):
    model = pin.buildModelFromUrdf(str(platform.urdf), pin.JointModelFreeFlyer())
    return model, model.createData()


def _configuration(model, base_height, joints):
    q = pin.neutral(model)
    q[2] = base_height
    for name, value in joints.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    return q


def test_committed_urdfs_match_generated_text():
    assert urdf_builder.main(["--check"]) == 0
    for spec in urdf_builder.specs():
        assert (urdf_builder.urdf_path(spec)).read_text() == urdf_builder.urdf_text(spec)


@pytest.mark.parametrize("module", MODULES, ids=IDS)
def test_joint_sets_and_sensors(module):
    p = module.PLATFORM
    assert set(p.joint_names) == EXPECTED[p.name]
    assert len(p.joints) == {"mini_hubo": 22, "hubo2": 38, "drc_hubo": 27}[p.name]
    kinds = {(s.name, s.kind, s.link) for s in p.sensors}
    assert {("lfoot", "ft", "left_foot"), ("rfoot", "ft", "right_foot"), ("pelvis", "imu", "pelvis"),
            ("head", "camera", "camera")} <= kinds
    assert (("lwrist", "ft", "left_hand") in kinds) == (p.name != "mini_hubo")
    model, _ = _pin(p)
    for s in p.sensors:
        assert model.existFrame(s.link), s.link
    assert model.frames[model.getFrameId(p.base_link)].parentJoint == 1  # the root link


@pytest.mark.parametrize("module", MODULES, ids=IDS)
def test_urdf_limits_match_platform(module):
    p = module.PLATFORM
    model, _ = _pin(p)
    for j in p.joints:
        jid = model.getJointId(j.name)
        iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
        assert model.lowerPositionLimit[iq] == pytest.approx(j.lower)
        assert model.upperPositionLimit[iq] == pytest.approx(j.upper)
        assert model.velocityLimit[iv] == pytest.approx(j.velocity_limit)
        assert model.effortLimit[iv] == pytest.approx(j.torque_limit)
        assert j.torque_limit > 0 and j.velocity_limit > 0
    assert pin.computeTotalMass(model) == pytest.approx(p.mass)


@pytest.mark.parametrize("module", MODULES, ids=IDS)
def test_leg_geometry_matches_urdf(module):
    p = module.PLATFORM
    model, data = _pin(p)
    pin.framesForwardKinematics(model, data, pin.neutral(model))

    def pos(frame):
        return data.oMf[model.getFrameId(frame)].translation

    g = p.legs
    for prefix, side, sign in (("L", "left", 1), ("R", "right", -1)):
        hip = pos(prefix + "HY")
        for j in ("HR", "HP"):
            np.testing.assert_allclose(pos(prefix + j), hip, atol=1e-12)  # intersecting hip axes
        np.testing.assert_allclose(hip, [0, sign * g.hip_y, -g.hip_z], atol=1e-12)
        np.testing.assert_allclose(pos(prefix + "KN"), hip - [0, 0, g.thigh], atol=1e-12)
        np.testing.assert_allclose(pos(prefix + "AP"), hip - [0, 0, g.thigh + g.shin], atol=1e-12)
        np.testing.assert_allclose(pos(prefix + "AR"), pos(prefix + "AP"), atol=1e-12)
        np.testing.assert_allclose(pos(p.foot(side).link), pos(prefix + "AP") - [0, 0, g.ankle_z], atol=1e-12)
        for j, axis in zip(("HY", "HR", "HP", "KN", "AP", "AR"), "zxyyyx"):
            assert model.joints[model.getJointId(prefix + j)].shortname() == f"JointModelR{axis.upper()}"


@pytest.mark.parametrize("module", MODULES, ids=IDS)
def test_home_pose_puts_flat_soles_on_the_ground(module):
    p = module.PLATFORM
    model, data = _pin(p)
    q = _configuration(model, p.home_base_height, p.home)
    pin.framesForwardKinematics(model, data, q)
    for foot in p.feet:
        placement = data.oMf[model.getFrameId(foot.link)]
        assert placement.translation[2] == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-9)
    assert p.home["LKN"] > 0.2  # bent knees
    com = pin.centerOfMass(model, data, q)
    half_length = p.feet[0].length / 2
    assert abs(com[0]) < half_length and abs(com[1]) < p.legs.hip_y  # statically stable stance
    camera = data.oMf[model.getFrameId("camera")]
    np.testing.assert_allclose(camera.rotation[:, 0], [1, 0, 0], atol=1e-12)  # looks along +x
    assert camera.translation[2] > com[2]


def test_sole_collision_box_has_the_declared_size():
    for module in MODULES:
        p = module.PLATFORM
        robot = urdf_builder.build_robot(module.SPEC)
        foot = next(link for link in robot.links if link.name == p.feet[0].link)
        (box,) = foot.collision
        assert box.size[:2] == (p.feet[0].length, p.feet[0].width)
        assert box.center[2] - box.size[2] / 2 == pytest.approx(0.0)  # the bottom face is the sole


def test_description_rejects_a_broken_tree():
    link = Link("a", 1.0, Box((0.1, 0.1, 0.1)))
    with pytest.raises(ValueError, match="parent 'x' not yet defined"):
        Robot("r", (link, Link("b", 1.0, Box((0.1, 0.1, 0.1)))), (JointSpec("J", "x", "b", (0, 0, 0)),))
    with pytest.raises(ValueError, match="link z: mass 0.0 must be positive"):
        Link("z", 0.0, Box((0.1, 0.1, 0.1)))
