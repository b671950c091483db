"""Whole-body inverse kinematics on the pinocchio model: floating base and every joint, inside the limits.

One configuration satisfies, in order of weight: the soles where they stand,
the CoM over a point of the support, the pelvis orientation, and tool points
of the hands at their targets (optionally with the hand's long axis along a
direction), the rest kept near a reference pose. Each iteration is
:func:`conductor_algorithms.diff_ik.bounded_step` on the stacked, weighted task
rows; the rows are the model's frame Jacobians and pinocchio's CoM Jacobian
(``jacobianCenterOfMass``), the six base columns are free and the joint columns
bounded by the model's limits, so the solution never leaves them. The base
step is applied with ``pinocchio.integrate`` on the free-flyer.

The peg-in-hole task plans its reach with it (a hand target farther than the
arm alone reaches from the standing pelvis moves the pelvis, and the CoM stays
over the feet).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.arm_ik import HAND_AXIS
from conductor_algorithms.diff_ik import axis_task, bounded_step, joint_limits, orientation_error, tool_point
from conductor_algorithms.ranges import check_ranges

Pose = tuple[np.ndarray, np.ndarray]  # (rotation (3, 3), position (3,))


@dataclass
class WholeBodyParams:
    """Weights and iteration settings.

    Attributes:
        foot_weight: weight of the sole poses [1/m].
        com_weight: weight of the horizontal CoM [1/m].
        pelvis_weight: weight of the pelvis orientation [1/rad].
        hand_weight: weight of the hand tool points [1/m] (and axes, per radian).
        posture_weight: weight pulling every joint toward the reference pose [1/rad].
        damping: ``λ`` of the damped least squares.
        iterations: most iterations.
        tolerance: largest weighted task error that ends the solve.
        max_step: largest joint change per iteration [rad].
    """

    foot_weight: float = field(default=100.0, metadata={"min": 0.0, "max": 1e6})
    com_weight: float = field(default=10.0, metadata={"min": 0.0, "max": 1e6})
    pelvis_weight: float = field(default=1.0, metadata={"min": 0.0, "max": 1e4})
    hand_weight: float = field(default=1.0, metadata={"min": 0.0, "max": 1e4})
    posture_weight: float = field(default=1e-4, metadata={"min": 0.0, "max": 1e4})
    damping: float = field(default=1e-4, metadata={"min": 0.0, "max": 1.0})
    iterations: int = field(default=100, metadata={"min": 1, "max": 10000})
    tolerance: float = field(default=1e-5, metadata={"min": 1e-12, "max": 1.0})
    max_step: float = field(default=0.05, metadata={"min": 1e-4, "max": 3.2})

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass(frozen=True)
class HandTask:
    """A hand's tool point at a world target, optionally with the hand's long axis along a direction.

    Attributes:
        tool: the point in the ``<side>_hand`` frame [m].
        target: where it goes, world frame [m].
        axis: world direction of the hand's long axis (:data:`~conductor_algorithms.arm_ik.HAND_AXIS`), or None.
    """

    tool: np.ndarray
    target: np.ndarray
    axis: np.ndarray | None = None


@dataclass
class WholeBodySolution:
    """What :meth:`WholeBodyIk.solve` returns.

    Attributes:
        q: joints in platform order [rad].
        base_position: pelvis position [m].
        base_quat: pelvis orientation (w, x, y, z).
        errors: final error norm of each task (``"left_foot"``, ``"com"``, ``"pelvis"``, ``"right_hand"``, ...).
        iterations: iterations taken.
    """

    q: np.ndarray
    base_position: np.ndarray
    base_quat: np.ndarray
    errors: dict[str, float]
    iterations: int


class WholeBodyIk:
    """Floating-base whole-body IK (see the module docstring).

    Args:
        platform: the robot.
        params: weights and iterations.
        model: a :class:`RobotModel` to share; one is built otherwise.
    """

    def __init__(self, platform: Platform, params: WholeBodyParams | None = None, model: RobotModel | None = None):
        self.platform = platform
        self.params = params or WholeBodyParams()
        self.model = model or RobotModel(platform)
        pm = self.model.model
        ids = [pm.getJointId(n) for n in platform.joint_names]
        self._q_index = np.array([pm.joints[i].idx_q for i in ids])
        self._v_index = np.array([pm.joints[i].idx_v for i in ids])
        self.lower, self.upper = joint_limits(self.model)
        self._data = pm.createData()

    def _unpack(self, full: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, y, z, w = full[3:7]
        return full[self._q_index].copy(), full[:3].copy(), np.array([w, x, y, z])

    def _com_rows(self, full: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Horizontal CoM (2,) and its Jacobian (2, 6 + n) in :meth:`RobotModel.frame_jacobian`'s columns."""
        jac = pin.jacobianCenterOfMass(self.model.model, self._data, full, False)
        cols = np.concatenate([jac[:2, :6], jac[:2, self._v_index]], axis=1)
        return self._data.com[0][:2].copy(), cols

    def _tasks(self, q, base, quat, feet, com_xy, pelvis_rot, hands, reference):
        p, model = self.params, self.model
        rows, errors, norms = [], [], {}
        for side, (rot_t, pos_t) in feet.items():
            rot, pos = model.foot_pose(side, q, base, quat)
            jac = model.frame_jacobian(self.platform.foot(side).link, q, base, quat)
            err = np.concatenate([pos_t - pos, orientation_error(rot, rot_t)])
            rows.append(p.foot_weight * jac)
            errors.append(p.foot_weight * err)
            norms[f"{side}_foot"] = float(np.linalg.norm(err))
        if com_xy is not None:
            com, jac = self._com_rows(model.configuration(q, base, quat))
            err = np.asarray(com_xy, dtype=float) - com
            rows.append(p.com_weight * jac)
            errors.append(p.com_weight * err)
            norms["com"] = float(np.linalg.norm(err))
        if pelvis_rot is not None:
            rot, _ = model.frame_pose(self.platform.base_link, q, base, quat)
            jac = model.frame_jacobian(self.platform.base_link, q, base, quat)
            err = orientation_error(rot, pelvis_rot)
            rows.append(p.pelvis_weight * jac[3:])
            errors.append(p.pelvis_weight * err)
            norms["pelvis"] = float(np.linalg.norm(err))
        for side, task in hands.items():
            rot, point, jac = tool_point(model, f"{side}_hand", task.tool, q, base, quat)
            err = task.target - point
            rows.append(p.hand_weight * jac[:3])
            errors.append(p.hand_weight * err)
            norms[f"{side}_hand"] = float(np.linalg.norm(err))
            if task.axis is not None:
                axis_rows, axis_err = axis_task(rot, jac[3:], HAND_AXIS, task.axis)
                rows.append(p.hand_weight * axis_rows)
                errors.append(p.hand_weight * axis_err)
                norms[f"{side}_hand_axis"] = float(np.linalg.norm(axis_err))
        n = len(q)
        rows.append(p.posture_weight * np.hstack([np.zeros((n, 6)), np.eye(n)]))
        errors.append(p.posture_weight * (reference - q))
        return np.vstack(rows), np.concatenate(errors), norms

    def solve(self, q: np.ndarray, base_position: np.ndarray, base_quat: np.ndarray, feet: Mapping[str, Pose],
              com_xy: np.ndarray | None = None, pelvis_rot: np.ndarray | None = None,
              hands: Mapping[str, HandTask] | None = None, reference: np.ndarray | None = None) -> WholeBodySolution:
        """Solve from ``q`` (platform order) and the base pose; every target is in the world frame.

        Args:
            q: start joints [rad].
            base_position: start pelvis position [m].
            base_quat: start pelvis orientation (w, x, y, z).
            feet: ``{"left"|"right": (rotation, position)}`` of the soles that must stay.
            com_xy: horizontal CoM target [m], or None.
            pelvis_rot: pelvis orientation target, or None.
            hands: tool-point tasks by side.
            reference: pose the joints are pulled toward (``q`` by default).
        """
        p = self.params
        hands = dict(hands or {})
        q = np.clip(np.array(q, dtype=float), self.lower, self.upper)
        reference = q.copy() if reference is None else np.asarray(reference, dtype=float)
        full = self.model.configuration(q, base_position, base_quat)
        for it in range(p.iterations + 1):
            q, base, quat = self._unpack(full)
            rows, error, norms = self._tasks(q, base, quat, feet, com_xy, pelvis_rot, hands, reference)
            task_error = error[: len(error) - len(q)]
            if float(np.max(np.abs(task_error), initial=0.0)) <= p.tolerance or it == p.iterations:
                break
            lower = np.concatenate([np.full(6, -np.inf), np.maximum(self.lower - q, -p.max_step)])
            upper = np.concatenate([np.full(6, np.inf), np.minimum(self.upper - q, p.max_step)])
            step = bounded_step(rows, error, lower, upper, p.damping)
            velocity = np.zeros(self.model.model.nv)
            velocity[:6] = step[:6]
            velocity[self._v_index] = step[6:]
            full = pin.integrate(self.model.model, full, velocity)
            full[self._q_index] = np.clip(full[self._q_index], self.lower, self.upper)
        return WholeBodySolution(q, base, quat, norms, it)
