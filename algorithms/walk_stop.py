"""Stopping a walk that is under way: finish the current step into double support, close the feet, stand.

A stop requested at sample ``k`` of a :class:`~conductor_algorithms.walk_plan.WalkPlan`
never cuts a step: a foot in the air lands where it was going, because a swing
foot put down early lands where the ZMP cannot follow. The *safe phase* is the
double support at the end of the step in progress at ``k`` (step ``j``; before the
first step, the stance itself): both feet are on the ground there and the
reference ZMP is between them. From there the trailing foot is brought beside the
other in the closing step every walk ends with, and the robot stands.

The stop plan is :func:`~conductor_algorithms.walk_plan.plan_walk` of the same
walk with ``steps = j + 1`` from the same start: footholds, phase timing, swing
feet and the reference ZMP are those of the running plan up to the end of step
``j`` (they depend only on the steps so far), then the closing step and the final
standing period. The CoM cannot simply be switched, because the preview
controller looks ahead: the running plan's CoM at ``k`` already anticipates the
steps that will now not be taken. So from ``k`` on the horizontal CoM is preview
control (Eq. 3.28) *started from the running plan's CoM state at k* (position,
velocity, acceleration) on the new reference, as an online preview controller
does when the footsteps ahead change; the sway of the cycloid is kept as the stop
plan's. What remains of a mismatch at ``k`` (the cycloid's boundary velocity when
``W > 1``) fades out over the rest of step ``j`` by third-order interpolation. The
pelvis follows the CoM and the legs are solved again from ``k`` on; samples before
``k`` are the running plan's, so the result plays on with the same clock.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from conductor.world import Terrain
from conductor_algorithms import preview
from conductor_algorithms.cycloid import combine
from conductor_algorithms.ik import UnreachableError, rot_z, rpy, solve_legs
from conductor_algorithms.phases import smoothstep
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import DOUBLE, LEFT, RIGHT, WalkPlan, plan_walk
from conductor_algorithms.zmp import support_polygon

#: A CoM mismatch below this at the switch needs no fade [m].
CONTINUOUS = 1e-9
#: Share of the running walk's smallest ZMP margin a stop may give up (its braking transient).
MARGIN_SHARE = 0.5


def steps_kept(plan: WalkPlan, k: int) -> int:
    """Commanded steps a stop at sample ``k`` keeps at least: those begun by ``k`` (0 before the first)."""
    return int(np.clip(plan.step[min(k, len(plan) - 1)] + 1, 0, plan.params.steps))


def stop_plan(plan: WalkPlan, k: int, robot: WalkingRobot, terrain: Terrain | None,
              start: tuple[float, float, float]) -> WalkPlan | None:
    """The running ``plan`` from sample ``k`` on, stopping at the next safe phase (module docstring).

    The first step boundary tried is the end of the step in progress; a later one is
    taken when stopping there would give up more than :data:`MARGIN_SHARE` of the
    smallest margin of the cart-table ZMP inside the feet that the rest of the running
    walk keeps (:func:`planned_margins`): e.g. late in the standing time before the
    first step, when the CoM already swings onto the first support foot and is better
    carried through that step than pulled back.

    Args:
        plan: the walk being played.
        k: the sample the stop takes effect at.
        robot: the robot the plan was made for.
        terrain: the plan's terrain.
        start: the walking-frame pose the plan started from (x, y, yaw).

    Returns:
        A plan with the running plan's samples before ``k``; None when no earlier stop
        than the running plan's own end is as safe (its closing step or final stand has
        begun, or every earlier boundary brakes too hard).

    Raises:
        ConfigError: a stop plan is out of the robot's reach (from :func:`plan_walk`).
        UnreachableError: a leg target of the blended CoM is out of reach.
    """
    running = planned_margins(plan, robot, k).min()
    floor = running - MARGIN_SHARE * abs(running)
    for kept in range(steps_kept(plan, k), plan.params.steps):
        candidate = _stopping_after(plan, k, kept, robot, terrain, start)
        if planned_margins(candidate, robot, k).min() >= floor:
            return candidate
    return None


def _stopping_after(plan: WalkPlan, k: int, kept: int, robot: WalkingRobot, terrain: Terrain | None,
                    start: tuple[float, float, float]) -> WalkPlan:
    """The running plan until ``k``, then ``kept`` steps in all, the closing step and the stand."""
    params = plan.params
    short = plan_walk(replace(params, steps=kept), robot, terrain, start)
    com = short.com.copy()
    if params.planner in ("preview", "combined"):
        gains = preview.preview_gains(plan.dt, plan.com_height, params.preview)
        running = preview.preview_plan(plan.zmp_ref, gains)  # the running plan's CoM states, (N, 3, 2)
        lateral = preview.preview_plan(short.zmp_ref[k:], gains, initial=running[k])[:, 0]
        heading = short.pelvis_rpy[k:, 2]
        com[k:, :2] = lateral if params.planner == "preview" else combine(short.com[k:, :2], lateral, heading)
    mismatch = plan.com[k] - com[k]
    if np.max(np.abs(mismatch)) > CONTINUOUS:
        end_of_step = params.stand_before + max(kept, 1) * (params.ssp + params.dsp)
        span = max(end_of_step - plan.t[k], params.dsp, plan.dt)
        fade = 1.0 - smoothstep((short.t[k:] - plan.t[k]) / span)
        com[k:] += fade[:, None] * mismatch
    pelvis = short.pelvis + (com - short.com)
    try:
        legs = solve_legs(robot.legs, pelvis[k:], rpy(*short.pelvis_rpy[k:].T), short.lfoot[k:, :3],
                          rot_z(short.lfoot[k:, 3]), short.rfoot[k:, :3], rot_z(short.rfoot[k:, 3]),
                          label=short.step[k:], dt=plan.dt)
    except UnreachableError as exc:
        raise UnreachableError(f"stop at t = {plan.t[k]:.3f} s: {exc}") from None
    joints = short.joints.copy()
    joints[k:] = legs
    com[:k], pelvis[:k], joints[:k] = plan.com[:k], plan.pelvis[:k], plan.joints[:k]
    return replace(short, com=com, pelvis=pelvis, joints=joints)


def planned_margins(plan: WalkPlan, robot: WalkingRobot, begin: int = 0, gravity: float = 9.81) -> np.ndarray:
    """Signed distance of the plan's cart-table ZMP (Eq. 3.16–3.17) to its support polygon, per sample [m].

    The polygon is the support sole in single support and the hull of both in double
    support, at the planned foot poses; > 0 inside. A figure that can fail: a stop
    that brakes too hard pushes the cart-table ZMP off the feet. Samples that share
    feet (every sample but the swing) share one polygon, computed once. From sample
    ``begin`` on, (N - begin,).
    """
    zmp = plan.planned_zmp(gravity)[begin:]
    support = plan.support[begin:]
    left = np.where(np.isin(support, (DOUBLE, LEFT))[:, None], plan.lfoot[begin:], np.inf)
    right = np.where(np.isin(support, (DOUBLE, RIGHT))[:, None], plan.rfoot[begin:], np.inf)
    feet = np.concatenate([left, right], axis=1)  # the soles in support, inf where a foot is not
    changes = np.flatnonzero(np.any(feet[1:] != feet[:-1], axis=1)) + 1
    out = np.empty(len(zmp))
    for first, end in zip(np.concatenate([[0], changes]), np.concatenate([changes, [len(zmp)]])):
        soles = [(robot.foot_length, robot.foot_width, (rot_z(f[3]), f[:3]))
                 for f in (feet[first, :4], feet[first, 4:]) if np.isfinite(f[0])]
        out[first:end] = _signed_distances(zmp[first:end], support_polygon(soles))
    return out


def _signed_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """:func:`~conductor_algorithms.zmp.signed_distance` of many points to one convex CCW polygon, (n,) [m]."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a  # (m, 2)
    rel = points[:, None, :] - a[None]  # (n, m, 2)
    t = np.clip(np.einsum("nmk,mk->nm", rel, edge) / np.einsum("mk,mk->m", edge, edge), 0.0, 1.0)
    distance = np.linalg.norm(rel - t[..., None] * edge[None], axis=2).min(axis=1)
    inside = np.all(edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0] >= 0.0, axis=1)
    return np.where(inside, distance, -distance)
