"""The multibody ZMP: where the whole body's motion puts the zero-moment point (Newton–Euler).

For a robot of mass ``m`` with CoM ``c``, linear momentum ``P`` and angular momentum ``L``
about the CoM, the ground must supply ``f = Ṗ + m g ẑ`` and, about the CoM, ``L̇``. On a
horizontal plane at height ``z0`` the point where that wrench has no horizontal moment is

    p_x = c_x − ((c_z − z0) f_x + L̇_y) / f_z,    p_y = c_y − ((c_z − z0) f_y − L̇_x) / f_z.

:func:`zmp_from_momentum` applies it to sampled momenta (rates by central differences);
:func:`planned_multibody_zmp` to a walk plan's joint trajectory through the platform's
pinocchio model (the legs as planned, the other joints at home, the pelvis as planned): the
ZMP the plan really asks for, where the cart-table model (Eq. 3.16–3.17) ignores the legs'
own mass and the angular momentum (thesis §5.2).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.walk_plan import LEFT, RIGHT, WalkPlan

#: Gravity [m/s²].
GRAVITY = 9.81


def zmp_from_momentum(t: np.ndarray, com: np.ndarray, momentum: np.ndarray, angular: np.ndarray, mass: float,
                      plane: np.ndarray) -> np.ndarray:
    """ZMP (x, y) per sample [m] from times ``t`` (N,) [s], CoM (N, 3) [m], linear momentum (N, 3)
    [kg·m/s], angular momentum about the CoM (N, 3) [kg·m²/s], ``mass`` [kg] and the ground plane's
    height per sample (N,) [m]; NaN where the plane is NaN or the ground would have to pull."""
    force = np.gradient(momentum, t, axis=0) + np.array([0.0, 0.0, mass * GRAVITY])
    torque = np.gradient(angular, t, axis=0)
    height = com[:, 2] - plane
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.column_stack([com[:, 0] - (height * force[:, 0] + torque[:, 1]) / force[:, 2],
                               com[:, 1] - (height * force[:, 1] - torque[:, 0]) / force[:, 2]])
    out[~(force[:, 2] > 0.0)] = np.nan
    return out


def _quat(rpy: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of roll, pitch, yaw (Rz·Ry·Rx)."""
    x, y, z, w = pin.Quaternion(pin.rpy.rpyToMatrix(*rpy)).coeffs()
    return np.array([w, x, y, z])


def planned_multibody_zmp(plan: WalkPlan, platform: Platform) -> np.ndarray:
    """The multibody ZMP of ``plan``'s joint trajectory, per sample (x, y) [m], on the plane of the
    support sole (in double support, midway between the two soles' heights)."""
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
