"""The plan's multibody ZMP as first written: pinocchio's centroidal momentum one sample at a time.

Slow and plainly correct, kept here (not in the library) as the reference the vectorized
:func:`conductor_algorithms.multibody_zmp.planned_multibody_zmp` must reproduce
(``tests/test_zmp_adjust.py``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.multibody_zmp import zmp_from_momentum
from conductor_algorithms.walk_plan import LEFT, RIGHT, WalkPlan


def _quat(rpy: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of roll, pitch, yaw (Rz·Ry·Rx)."""
    x, y, z, w = pin.Quaternion(pin.rpy.rpyToMatrix(*rpy)).coeffs()
    return np.array([w, x, y, z])


def reference_multibody_zmp(plan: WalkPlan, platform: Platform) -> np.ndarray:
    """The multibody ZMP of ``plan``'s joints, per sample: joint velocities by central differences of
    the configurations, momentum by ``pinocchio.computeCentroidalMomentum``, its rate by ``np.gradient``."""
    model = RobotModel(platform)
    q = np.tile(np.array(platform.home_pose()), (len(plan), 1))
    for j, name in enumerate(plan.joint_names):
        q[:, platform.joint_names.index(name)] = plan.joints[:, j]
    configs = [model.configuration(q[k], plan.pelvis[k], _quat(plan.pelvis_rpy[k])) for k in range(len(plan))]
    com, momentum, angular = (np.zeros((len(plan), 3)) for _ in range(3))
    for k, config in enumerate(configs):
        before, after = configs[max(k - 1, 0)], configs[min(k + 1, len(plan) - 1)]
        span = (min(k + 1, len(plan) - 1) - max(k - 1, 0)) * plan.dt
        v = pin.difference(model.model, before, after) / span
        h = pin.computeCentroidalMomentum(model.model, model.data, config, v)
        com[k] = model.data.com[0]
        momentum[k], angular[k] = h.linear, h.angular
    plane = np.where(plan.support == LEFT, plan.lfoot[:, 2],
                     np.where(plan.support == RIGHT, plan.rfoot[:, 2], 0.5 * (plan.lfoot[:, 2] + plan.rfoot[:, 2])))
    return zmp_from_momentum(plan.t, com, momentum, angular, model.total_mass, plane)
