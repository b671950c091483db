"""Each platform URDF means the same robot to pinocchio, PyBullet and MuJoCo.

The three engines load the committed file with a floating pelvis; they must
agree on the actuated joint order (the platform order), the total mass, the
center of mass and the placement of the frames the stack uses (soles, camera,
hands), in the zero pose and in random poses.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from conductor_platforms import drc_hubo, hubo2, mini_hubo

PLATFORMS = [m.PLATFORM for m in (mini_hubo, hubo2, drc_hubo)]
FRAMES = ("left_foot", "right_foot", "camera", "left_hand", "right_hand", "head")


class Pinocchio:
    """Pinocchio with a free flyer; joint values in platform order."""

    def __init__(self, platform):
        self.model = pin.buildModelFromUrdf(str(platform.urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.joint_names = list(self.model.names)[2:]
        self.mass = pin.computeTotalMass(self.model)
        self.idx = [self.model.joints[self.model.getJointId(n)].idx_q for n in platform.joint_names]

    def place(self, q):
        full = pin.neutral(self.model)
        full[self.idx] = q
        pin.framesForwardKinematics(self.model, self.data, full)
        com = pin.centerOfMass(self.model, self.data, full)
        return com, {f: self.data.oMf[self.model.getFrameId(f)].translation.copy() for f in FRAMES}


class Bullet:
    """PyBullet DIRECT with the URDF inertias; the pelvis frame at the origin."""

    def __init__(self, platform):
        self.client = pb.connect(pb.DIRECT)
        self.body = pb.loadURDF(str(platform.urdf), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self.client)
        n = pb.getNumJoints(self.body, physicsClientId=self.client)
        info = [pb.getJointInfo(self.body, i, physicsClientId=self.client) for i in range(n)]
        self.joint_names = [i[1].decode() for i in info if i[2] == pb.JOINT_REVOLUTE]
        self.index = {i[1].decode(): i[0] for i in info}
        self.links = {i[12].decode(): i[0] for i in info}
        self.masses = [pb.getDynamicsInfo(self.body, k, physicsClientId=self.client)[0] for k in range(-1, n)]
        self.mass = sum(self.masses)
        self.order = platform.joint_names
        self.base_inertial = np.array(pb.getDynamicsInfo(self.body, -1, physicsClientId=self.client)[3])

    def place(self, q):
        c = self.client
        # Base pose is that of the base inertial frame: put the pelvis link frame at the origin.
        pb.resetBasePositionAndOrientation(self.body, self.base_inertial.tolist(), [0, 0, 0, 1], physicsClientId=c)
        for name, value in zip(self.order, q):
            pb.resetJointState(self.body, self.index[name], float(value), physicsClientId=c)
        coms = [np.array(pb.getBasePositionAndOrientation(self.body, physicsClientId=c)[0])]
        states = [pb.getLinkState(self.body, k, computeForwardKinematics=True, physicsClientId=c)
                  for k in range(len(self.masses) - 1)]
        coms += [np.array(s[0]) for s in states]
        com = np.average(coms, axis=0, weights=self.masses)
        frames = {f: np.array(states[self.links[f]][4]) for f in FRAMES if f in self.links}
        return com, frames

    def close(self):
        pb.disconnect(self.client)


class MuJoCo:
    """MuJoCo from the URDF with a free joint added to the pelvis."""

    def __init__(self, platform):
        spec = mujoco.MjSpec.from_file(str(platform.urdf))
        spec.body(platform.base_link).add_freejoint()
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        hinges = [i for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
        self.joint_names = [m.joint(i).name for i in hinges]
        self.qadr = [m.jnt_qposadr[m.joint(n).id] for n in platform.joint_names]
        self.mass = float(m.body_subtreemass[m.body(platform.base_link).id])
        self.base = m.body(platform.base_link).id

    def place(self, q):
        self.data.qpos[:] = self.model.qpos0
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        frames = {f: self.data.xpos[self.model.body(f).id].copy() for f in FRAMES if mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_BODY, f) >= 0}
        return self.data.subtree_com[self.base].copy(), frames


@pytest.fixture(params=PLATFORMS, ids=[p.name for p in PLATFORMS], scope="module")
def engines(request):
    platform = request.param
    bullet = Bullet(platform)
    yield platform, Pinocchio(platform), bullet, MuJoCo(platform)
    bullet.close()


def test_same_joint_order_and_mass(engines):
    platform, pino, bullet, mj = engines
    assert pino.joint_names == platform.joint_names
    assert bullet.joint_names == platform.joint_names
    assert mj.joint_names == platform.joint_names
    for mass in (pino.mass, bullet.mass, mj.mass):
        assert abs(mass - platform.mass) < 0.01 * platform.mass


def test_mujoco_keeps_fixed_frames_and_limits(engines):
    platform, _, _, mj = engines
    m = mj.model
    for name in ("left_foot", "right_foot", "camera"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name) >= 0, f"{name} was fused away"
    for joint in platform.joints:
        jid = m.joint(joint.name).id
        assert m.jnt_limited[jid]
        np.testing.assert_allclose(m.jnt_range[jid], [joint.lower, joint.upper])
    foot = m.body("left_foot").id
    (geom,) = [g for g in range(m.ngeom) if m.geom_bodyid[g] == foot]
    np.testing.assert_allclose(2 * m.geom_size[geom], [platform.feet[0].length, platform.feet[0].width,
                                                       2 * m.geom_pos[geom][2]])


def test_zero_pose_com_agrees(engines):
    platform, pino, bullet, mj = engines
    q = np.zeros(len(platform.joints))
    com_pin, _ = pino.place(q)
    for com, _ in (bullet.place(q), mj.place(q)):
        assert np.linalg.norm(com - com_pin) < 1e-3


def test_random_poses_agree(engines):
    platform, pino, bullet, mj = engines
    rng = np.random.default_rng(7)
    lower = np.array([j.lower for j in platform.joints])
    upper = np.array([j.upper for j in platform.joints])
    for _ in range(5):
        q = rng.uniform(np.maximum(lower, -1.0), np.minimum(upper, 1.0))
        com_pin, frames_pin = pino.place(q)
        for com, frames in (bullet.place(q), mj.place(q)):
            np.testing.assert_allclose(com, com_pin, atol=1e-6)
            assert set(frames) == {f for f in FRAMES if f in frames_pin}
            for name, position in frames.items():
                np.testing.assert_allclose(position, frames_pin[name], atol=1e-6, err_msg=name)
