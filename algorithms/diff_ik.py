"""Differential inverse kinematics on the pinocchio model: one bounded damped least-squares step.

Both the arm IK (:mod:`conductor_algorithms.arm_ik`) and the whole-body IK
(:mod:`conductor_algorithms.whole_body_ik`) iterate the same step: stack the
task Jacobians ``J`` (rows from :meth:`conductor.model.RobotModel.frame_jacobian`
or pinocchio's CoM Jacobian, never written by hand) and their errors ``e``, and
solve

    min ||J dq - e||² + λ² ||dq||²   subject to   lower - q <= dq <= upper - q,  |dq| <= max_step

with scipy's bounded-variable least squares, so a step never leaves the joint
limits of the model (``model.lowerPositionLimit`` / ``upperPositionLimit``, read
from the URDF). The damping ``λ`` keeps steps finite near singularities (a
stretched arm).

A *tool point* is a point fixed in a frame (a peg tip in the hand): its
Jacobian is the frame's, moved by the rigid-body transport ``v_p = v_o + ω × r``.
An *axis task* aligns a direction fixed in a frame with a world direction and
leaves the rotation about it free (2 constraints of 3).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.optimize import lsq_linear

from conductor.model import RobotModel


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[v]×``, (3, 3)."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def bounded_step(jacobian: np.ndarray, error: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 damping: float) -> np.ndarray:
    """The damped least-squares step ``dq`` inside ``[lower, upper]`` (see the module docstring).

    Args:
        jacobian: stacked task Jacobian, (m, n).
        error: stacked task error, (m,).
        lower: least allowed step per variable, (n,); ``-inf`` for none.
        upper: largest allowed step per variable, (n,); ``lower <= 0 <= upper``.
        damping: ``λ`` (same unit as the error per radian).
    """
    n = jacobian.shape[1]
    a = np.vstack([jacobian, damping * np.eye(n)])
    b = np.concatenate([error, np.zeros(n)])
    lo = np.minimum(lower, 0.0)
    hi = np.maximum(upper, 0.0)
    hi = np.where(hi - lo < 1e-12, lo + 1e-12, hi)  # bvls needs lo < hi
    return lsq_linear(a, b, bounds=(lo, hi), method="bvls").x


def joint_limits(model: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits of the joints in platform order, from the pinocchio model [rad]."""
    pm = model.model
    idx = [pm.joints[pm.getJointId(n)].idx_q for n in model.joint_names]
    return pm.lowerPositionLimit[idx].copy(), pm.upperPositionLimit[idx].copy()


def tool_point(model: RobotModel, frame: str, offset: np.ndarray, q: np.ndarray, base_position: np.ndarray,
               base_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A point fixed in ``frame``: (frame rotation (3, 3), point position (3,) [m], Jacobian (6, 6 + n)).

    The Jacobian rows are the point's linear velocity and the frame's angular
    velocity, in world axes; columns as :meth:`RobotModel.frame_jacobian`.
    """
    rot, origin = model.frame_pose(frame, q, base_position, base_quat)
    arm = rot @ offset
    jac = model.frame_jacobian(frame, q, base_position, base_quat).copy()
    jac[:3] -= skew(arm) @ jac[3:]
    return rot, origin + arm, jac


def axis_task(rot: np.ndarray, jac_angular: np.ndarray, axis_local: np.ndarray,
              target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and error turning the frame axis ``axis_local`` toward world direction ``target``.

    The error is the rotation vector from the current axis to the target one;
    the rows are the angular Jacobian with its component about the target
    direction removed, so the spin about the axis stays free.
    """
    current = rot @ axis_local
    target = target / np.linalg.norm(target)
    cross = np.cross(current, target)
    angle = np.arctan2(np.linalg.norm(cross), float(current @ target))
    error = cross / max(np.linalg.norm(cross), 1e-12) * angle
    project = np.eye(3) - np.outer(target, target)
    return project @ jac_angular, project @ error


def orientation_error(rot: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotation vector (world axes) taking ``rot`` to ``target`` [rad], (3,)."""
    return pin.log3(target @ rot.T)
