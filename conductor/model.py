"""Rigid-body model of a platform: forward kinematics, CoM and Jacobians (pinocchio).

:class:`RobotModel` loads the platform URDF with a free-flyer base and takes
joint positions in platform order, so callers never see pinocchio's order.
Forward kinematics is computed once per distinct configuration and reused by
every query of the same tick (``com`` then ``foot_pose`` twice costs one pass).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import pinocchio as pin

from conductor.platform import Platform

ArrayLike = Sequence[float] | np.ndarray
Reference = Literal["world", "local", "local_world_aligned"]
_REFERENCE = {
    "world": pin.ReferenceFrame.WORLD,
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}


class RobotModel:
    """A platform's kinematic and inertial model on a floating base.

    The base pose is the pelvis (``platform.base_link``) position in the world
    and its orientation as a unit quaternion (w, x, y, z).

    Attributes:
        platform: the platform the model was built from.
        model: the pinocchio model (free-flyer first, then the joints).
        data: the pinocchio data reused by every query.
    """

    def __init__(self, platform: Platform):
        self.platform = platform
        self.model = pin.buildModelFromUrdf(str(platform.urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        pin_names = list(self.model.names)[2:]  # "universe", the free flyer, then joints
        if sorted(pin_names) != sorted(platform.joint_names):
            missing = sorted(set(platform.joint_names) - set(pin_names))
            extra = sorted(set(pin_names) - set(platform.joint_names))
            raise ValueError(
                f"platform {platform.name}: URDF {platform.urdf} lacks joints {missing}, has extra {extra}"
            )
        if self.model.frames[self.model.getFrameId(platform.base_link)].parentJoint != 1:
            raise ValueError(f"platform {platform.name}: base link {platform.base_link!r} is not the URDF root")
        ids = [self.model.getJointId(n) for n in platform.joint_names]
        self._q_index = np.array([self.model.joints[i].idx_q for i in ids])
        self._v_columns = np.concatenate([np.arange(6), [self.model.joints[i].idx_v for i in ids]])
        self._q = pin.neutral(self.model)
        self._cached = np.full(self.model.nq, np.nan)
        self._com = np.zeros(3)
        self._frames: dict[str, int] = {}
        self.total_mass: float = float(pin.computeTotalMass(self.model))
        """Sum of all link masses [kg]."""

    @property
    def joint_names(self) -> list[str]:
        """Joint names in platform order (the order of every ``q`` argument)."""
        return self.platform.joint_names

    def configuration(self, q: ArrayLike, base_position: ArrayLike = (0.0, 0.0, 0.0),
                      base_quat: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """Pinocchio configuration vector of joint positions ``q`` (platform order) and a base pose."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self._q_index),):
            raise ValueError(
                f"platform {self.platform.name}: expected {len(self._q_index)} joint positions, got shape {q.shape}"
            )
        w, x, y, z = base_quat
        norm = np.sqrt(w * w + x * x + y * y + z * z)
        out = self._q.copy()
        out[:3] = base_position
        out[3:7] = (x / norm, y / norm, z / norm, w / norm)  # pinocchio stores (x, y, z, w)
        out[self._q_index] = q
        return out

    def _update(self, q: ArrayLike, base_position: ArrayLike, base_quat: ArrayLike) -> None:
        full = self.configuration(q, base_position, base_quat)
        if np.array_equal(full, self._cached):
            return
        pin.forwardKinematics(self.model, self.data, full)
        pin.updateFramePlacements(self.model, self.data)
        self._com = pin.centerOfMass(self.model, self.data, pin.KinematicLevel.POSITION, False).copy()
        self._cached = full

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of link or joint ``name``; raises naming the platform."""
        fid = self._frames.get(name)
        if fid is None:
            if not self.model.existFrame(name):
                raise KeyError(f"platform {self.platform.name} has no frame {name!r}")
            fid = self._frames[name] = self.model.getFrameId(name)
        return fid

    def com(self, q: ArrayLike, base_position: ArrayLike = (0.0, 0.0, 0.0),
            base_quat: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """Whole-body center of mass in the world frame [m], shape (3,)."""
        self._update(q, base_position, base_quat)
        return self._com.copy()

    def frame_pose(self, name: str, q: ArrayLike, base_position: ArrayLike = (0.0, 0.0, 0.0),
                   base_quat: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """World pose of frame ``name``: (rotation (3, 3), position (3,) [m])."""
        fid = self.frame_id(name)
        self._update(q, base_position, base_quat)
        placement = self.data.oMf[fid]
        return placement.rotation.copy(), placement.translation.copy()

    def foot_pose(self, side: str, q: ArrayLike, base_position: ArrayLike = (0.0, 0.0, 0.0),
                  base_quat: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """World pose of the ``"left"`` or ``"right"`` sole center (the foot link frame)."""
        return self.frame_pose(self.platform.foot(side).link, q, base_position, base_quat)

    def frame_jacobian(self, name: str, q: ArrayLike, base_position: ArrayLike = (0.0, 0.0, 0.0),
                       base_quat: ArrayLike = (1.0, 0.0, 0.0, 0.0),
                       reference: Reference = "local_world_aligned") -> np.ndarray:
        """Jacobian of frame ``name``, shape (6, 6 + n): rows (linear, angular) velocity.

        Columns: the base twist (linear then angular, in the base frame, as
        pinocchio's free flyer), then the joints in platform order. ``reference``
        picks the frame the rows are expressed in (default: at the frame origin,
        with world axes).
        """
        fid = self.frame_id(name)
        self._update(q, base_position, base_quat)
        pin.computeJointJacobians(self.model, self.data, self._cached)
        jac = pin.getFrameJacobian(self.model, self.data, fid, _REFERENCE[reference])
        return jac[:, self._v_columns]
