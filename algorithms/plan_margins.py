"""Where a plan asks the ZMP to be: the cart-table ZMP of its CoM against its planned support polygons.

A planner's CoM is only walkable if the ZMP it implies stays on the soles the plan
stands on. :func:`cart_table_zmp` is that ZMP for the plan's CoM (Eq. 3.16–3.17 with
the CoM's height above the support plane); :func:`planned_margins` measures it against
the polygon of the planned support (one sole in single support, the hull of both in
double support), the check ``tests/test_planner_zmp.py`` makes of every planner at its
defaults.
"""

from __future__ import annotations

import numpy as np

from conductor.platform import Platform
from conductor_algorithms.ik import rot_z
from conductor_algorithms.lipm import GRAVITY
from conductor_algorithms.walk_plan import DOUBLE, LEFT, RIGHT, WalkPlan
from conductor_algorithms.zmp import signed_distance, support_polygon


def support_height(plan: WalkPlan) -> np.ndarray:
    """Height of the support plane per sample [m]: the support sole's, midway between both in double support."""
    return np.where(plan.support == LEFT, plan.lfoot[:, 2],
                    np.where(plan.support == RIGHT, plan.rfoot[:, 2], 0.5 * (plan.lfoot[:, 2] + plan.rfoot[:, 2])))


def cart_table_zmp(plan: WalkPlan, gravity: float = GRAVITY) -> np.ndarray:
    """The cart-table ZMP of the plan's CoM, ``p = x − (z − z₀) ẍ / (z̈ + g)`` per sample, (N, 2) [m]."""
    com = plan.com
    acc = np.gradient(np.gradient(com, plan.t, axis=0), plan.t, axis=0)
    height = com[:, 2] - support_height(plan)
    return com[:, :2] - (height / (acc[:, 2] + gravity))[:, None] * acc[:, :2]


def planned_margins(plan: WalkPlan, platform: Platform, points: np.ndarray | None = None) -> np.ndarray:
    """Signed distance of ``points`` (default: :func:`cart_table_zmp`) to the planned support polygon
    per sample [m] (positive inside)."""
    points = cart_table_zmp(plan) if points is None else points
    feet = {side: (platform.foot(side), pose) for side, pose in (("left", plan.lfoot), ("right", plan.rfoot))}
    soles = {side: [(foot.length, foot.width, (rot, pose[k, :3])) for k, rot in enumerate(rot_z(pose[:, 3]))]
             for side, (foot, pose) in feet.items()}
    out = np.empty(len(plan))
    for k, support in enumerate(plan.support):
        sides = ("left", "right") if support == DOUBLE else ("left",) if support == LEFT else ("right",)
        out[k] = signed_distance(points[k], support_polygon([soles[s][k] for s in sides]))
    return out
