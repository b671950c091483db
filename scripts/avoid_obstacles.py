"""Avoid obstacles: walk to a goal around the coloured boxes the head camera sees (thesis section 4.6).

    conductor run configs/mini_hubo_mujoco.yaml scripts/avoid_obstacles.py --set world.terrain.kind=field \
        --set world.terrain.field.seed=3

Algorithms, in tick order: the state estimator, the arms held at home, the obstacle
avoider (``conductor_algorithms.vision.avoid``: camera → obstacle map → path → walking
segments) and the stabilizer. On ``world.terrain.kind: field`` the goal is the field's
unless ``script.avoid.goal`` is given. The gait is the walking script's, sized from the
platform (``conductor_algorithms.walk_setup``), with the CoM height fitted once for the whole run; every
segment's plan is checked against the joint limits. ``summarize`` judges the run on
simulator truth: the goal reached within ``goal_tolerance`` and no sole touching a box
(``conductor_algorithms.vision.clearance``); ``docs/vision.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from conductor.dashboard import recorded_names, robot_view, setup_top_view, style_series, top_view, zmp_com_views
from conductor.errors import ConfigError
from conductor.palette import ZMP_POINT
from conductor_algorithms import walk_setup
from conductor_algorithms.balance import Balance
from conductor_algorithms.vision.avoid import AvoidObstacles, AvoidParams
from conductor_algorithms.vision.clearance import clearance, true_soles
from conductor_algorithms.walk_metrics import FALL_NEAR, zmp_margins
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_setup import StabilizedGait

#: Steps of the walk the CoM height is fitted with (path following turns up to max_turn per step).
FIT_STEPS = 4


@dataclass
class Params(StabilizedGait):
    """Obstacle-avoidance parameters (the config's ``script:`` section): the gait and stabilizer of
    :class:`StabilizedGait` (its ``com_height`` fitted to the stride and ``avoid.max_turn``) and:

    Attributes:
        stride: largest stride of path following [m]; default the walking script's.
        avoid: goal, segments, colour rule, map and path parameters.
        goal_tolerance: success needs the true stance this close to the goal [m].
        max_duration: the run ends after this long if the avoider has not finished [s].
    """

    stride: float | None = field(default=None, metadata={"min": 0.001, "max": 2.0})
    avoid: AvoidParams = field(default_factory=AvoidParams)
    goal_tolerance: float = field(default=0.05, metadata={"min": 0.001, "max": 100.0})
    max_duration: float = field(default=240.0, metadata={"min": 1.0, "max": 86400.0})


def build(ctx):
    """Estimator, arms at home, the avoider, the stabilizer; the CoM height is fitted here."""
    params = ctx.params(Params)
    terrain = ctx.config.world.terrain
    rate = 1.0 / ctx.period
    if not params.avoid.goal:
        if terrain.kind != "field":
            raise ConfigError(f"{ctx.config_name}: script.avoid.goal: give the goal [x, y] [m] "
                              f"(only world.terrain.kind: field has one)")
        params.avoid.goal = list(terrain.field.goal)
    try:
        sized = walk_setup.WalkSettings(planner=params.planner, steps=FIT_STEPS, stride=params.stride,
                                        ssp=params.ssp, dsp=params.dsp, foot_lift=params.foot_lift,
                                        com_height=params.com_height, turn=params.avoid.max_turn)
        gait = walk_setup.walk_params(sized, ctx.platform)
        gait.stride = params.stride or walk_setup.platform_defaults(ctx.platform)["stride"]
        offset = tuple(walk_setup.com_offset(ctx.platform))
        if params.com_height is None:
            robot = WalkingRobot.from_platform(ctx.platform, offset, rate)
            gait = walk_setup.fit_com_height(gait, robot, ctx.platform, None)
        ctx.add("estimator")
        ctx.add("posture", pose="home")
        avoid = ctx.add(AvoidObstacles(ctx.platform, gait, params.avoid, offset, rate,
                                       ready_after=ctx.config.safety.ramp_time,
                                       check_plan=lambda plan: walk_setup.check_limits(plan, ctx.platform)))
        if params.stabilize:
            ctx.add(Balance(ctx.platform, avoid.walk.plan.com_height, offset, params=params.balance, rate=rate))
    except (ConfigError, ValueError) as exc:
        raise ConfigError(f"{ctx.config_name}: script.{exc}") from None
    ctx.duration = params.max_duration  # the run ends earlier, when the avoider is done
    style_series(ctx)
    setup_top_view(ctx)
    _draw_world(ctx, terrain.obstacles(), params.avoid.goal)


def _draw_world(ctx, boxes, goal) -> None:
    """The boxes (in 3D and in the top view) and the goal, static: what the viewer compares the walk with."""
    if not boxes:
        return
    centers = [(b.x, b.y, b.height / 2) for b in boxes]
    sizes = [(b.length / 2, b.width / 2, b.height / 2) for b in boxes]
    colors = [tuple(int(255 * c) for c in b.rgb) for b in boxes]
    ctx.static.append(("world/obstacles", rr.Boxes3D(centers=centers, half_sizes=sizes, colors=colors)))
    ctx.static.append(("top/obstacles", rr.Boxes2D(centers=[c[:2] for c in centers], half_sizes=[s[:2] for s in sizes],
                                                   colors=colors)))
    ctx.static.append(("top/goal", rr.Points2D([goal], colors=[ZMP_POINT], radii=[0.02])))


def blueprint(ctx):
    """Vision (the head camera beside the top view), then the 3D robot with ZMP and CoM."""
    names = recorded_names(ctx)
    camera = rrb.Spatial2DView(name="Head camera", origin="/camera/head")
    vision = rrb.Horizontal(camera, top_view(), name="Vision")
    views = [v for v in zmp_com_views(names) if v is not None]
    robot = rrb.Horizontal(robot_view(), rrb.Grid(*views, grid_columns=2), column_shares=[2, 1], name="Robot")
    return rrb.Blueprint(rrb.Tabs(vision, robot), rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"))


def summarize(log, ctx):
    """Success on simulator truth: goal reached, no sole on a box, no fall (docs/vision.md)."""
    avoid = next(a for a in ctx.algorithms if isinstance(a, AvoidObstacles))
    platform, safety = ctx.platform, ctx.config.safety
    boxes = ctx.config.world.terrain.obstacles()
    out = {"outcome": avoid.outcome, "walks": len(avoid.paths), "walked_s": float(log["time"].iloc[-1]),
           "boxes": [[round(v, 4) for v in (b.x, b.y, b.length, b.width, b.height)] for b in boxes]}
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (log["imu.pelvis.qx"] ** 2 + log["imu.pelvis.qy"] ** 2), -1, 1)))
    out["max_tilt_deg"] = float(tilt.max())
    out["zmp_inside_pct"] = float(100.0 * np.mean(zmp_margins(log, platform) >= 0.0))
    fell = bool(tilt.max() > safety.max_tilt_deg)
    if avoid.outcome is None:  # stopped early: the tick that tripped the fall detector is not recorded
        fell |= bool(tilt.iloc[-1] > FALL_NEAR * safety.max_tilt_deg)
    goal = np.asarray(avoid.goal)
    estimated = np.array([(log["est.lfoot.x"].iloc[-1] + log["est.rfoot.x"].iloc[-1]) / 2,
                          (log["est.lfoot.y"].iloc[-1] + log["est.rfoot.y"].iloc[-1]) / 2])
    out["goal_error_est_m"] = float(np.hypot(*(estimated - goal)))
    if "truth.base.x" not in log:
        return {**out, "fell": fell, "truth": False}
    fell |= bool(log["truth.base.z"].min() < safety.min_base_height_ratio * platform.home_base_height)
    _, soles = true_soles(log.iloc[[-1]], platform)
    stance = (soles["left"][0].mean(axis=0) + soles["right"][0].mean(axis=0)) / 2
    out["goal_error_m"] = float(np.hypot(*(stance - goal)))
    out["odometry_error_m"] = float(np.hypot(*(stance - estimated)))
    near = clearance(log, platform, boxes, every=4)
    out["min_clearance_m"] = near.distance if near else None
    out["closest_box"] = near.box if near else None
    out["touched"] = bool(near is not None and near.distance <= 0.0)
    out["reached"] = bool(out["goal_error_m"] <= ctx.params(Params).goal_tolerance)
    out["fell"] = fell
    out["success"] = bool(out["reached"] and not out["touched"] and not fell)
    return out

