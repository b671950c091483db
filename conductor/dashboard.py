"""Rerun dashboards: blueprints and styling for a run's recording.

A script opts in with two calls (see ``docs/dashboards.md``):

- at the end of ``build(ctx)``, :func:`style_series` (legend names and colors,
  logged once as static ``SeriesLines``) and, for walking, :func:`setup_top_view`
  (moving ZMP/CoM points and static footprints under ``top/``);
- ``blueprint(ctx)`` returns :func:`walking_blueprint` or :func:`standing_blueprint`
  built from :func:`recorded_names`, with ``robot=ctx.config.record.robot``: the
  viewer then opens on the 3D robot (:func:`robot_view`, entities of
  ``conductor/robot_view.py``, which the runtime logs for every run).

A blueprint only shows series whose variables the run records, so the same
script gives a clean dashboard with or without a simulator (``truth.*``) or a
walking planner (``plan.*``).

Colors: orange for plans and references, blue for what the estimator measures,
green for simulator ground truth.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Sequence
from typing import Protocol

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from scipy.spatial import ConvexHull

from conductor.loop import stage_names
from conductor.palette import (
    LATENESS,
    LEFT_FOOT,
    MEASURED,
    MEASURED_RIGHT,
    PLANNED,
    PLANNED_RIGHT,
    RIGHT_FOOT,
    SUPPORT,
    TRUTH,
    ZMP_POINT,
    Color,
)
from conductor.platform import Platform
from conductor.recording import entity_path
from conductor.runtime import build_driver
from conductor.script import ScriptContext
from conductor.state import Schema
from conductor.timing import timing_variables

#: Joint suffixes of one hubo-ach leg, hip to ankle.
LEG_SUFFIXES = ("HY", "HR", "HP", "KN", "AP", "AR")

#: Legend name and color of the named series; joints and loop stages follow patterns.
SERIES_STYLES: dict[str, tuple[str, Color]] = {
    **{f"plan.zmp.{a}": ("ZMP ref", PLANNED) for a in "xy"},
    **{f"zmp.{a}": ("ZMP measured", MEASURED) for a in "xy"},
    **{f"truth.zmp.{a}": ("ZMP truth (sim)", TRUTH) for a in "xy"},
    **{f"plan.com.{a}": ("CoM planned", PLANNED) for a in "xy"},
    **{f"com.{a}": ("CoM measured", MEASURED) for a in "xy"},
    **{f"truth.com.{a}": ("CoM truth (sim)", TRUTH) for a in "xy"},
    "plan.lfoot.z": ("left foot planned", PLANNED),
    "est.lfoot.z": ("left foot measured", MEASURED),
    "plan.rfoot.z": ("right foot planned", PLANNED_RIGHT),
    "est.rfoot.z": ("right foot measured", MEASURED_RIGHT),
    "loop.period": ("period", MEASURED),
    "loop.lateness": ("lateness", LATENESS),
}

#: Top-view points: entity, (x, y) variables, color. Only those whose variables exist are logged.
TOP_POINTS: tuple[tuple[str, tuple[str, str], Color], ...] = (
    ("top/zmp_ref", ("plan.zmp.x", "plan.zmp.y"), PLANNED),
    ("top/com_plan", ("plan.com.x", "plan.com.y"), PLANNED_RIGHT),
    ("top/zmp", ("zmp.x", "zmp.y"), ZMP_POINT),
    ("top/com", ("com.x", "com.y"), MEASURED),
)

#: Blueprint and selection panels start collapsed; the time panel stays open for scrubbing.
SIDE_PANELS = (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))

#: How much past motion the top view shows behind the time cursor [s].
TRAIL_SECONDS = 1.0


class Foothold(Protocol):
    """Where a sole lands (``conductor_algorithms.footsteps.Footstep`` is one)."""

    side: str
    x: float
    y: float
    yaw: float


# -- which variables a run records ---------------------------------------------------------------


def run_schema(ctx: ScriptContext) -> Schema:
    """The schema the runtime builds for this script once ``build(ctx)`` has added its algorithms.

    Same parts as :func:`conductor.runtime.run`: platform, driver extras, algorithm
    outputs, loop timing. The driver is constructed (options validated) but never opened.
    """
    driver = build_driver(ctx.config, ctx.platform, ctx.period, ctx.config_name)
    algorithms = ctx.algorithms
    extra = driver.extra_variables() + [v for a in algorithms for v in a.outputs()]
    return Schema.for_platform(ctx.platform, extra + timing_variables(stage_names(algorithms)))


def recorded_names(ctx: ScriptContext) -> list[str]:
    """Variables this run logs to rerun: the schema filtered by ``record.include``."""
    include = ctx.config.record.include
    return [n for n in run_schema(ctx).names if any(fnmatch.fnmatchcase(n, p) for p in include)]


# -- series styles ---------------------------------------------------------------------------------


def series_style(name: str) -> tuple[str, Color | None] | None:
    """Legend name and color of variable ``name``, or None when it has no dashboard style."""
    if name in SERIES_STYLES:
        return SERIES_STYLES[name]
    parts = name.split(".")
    if len(parts) == 3 and parts[0] == "joint" and parts[2] in ("ref", "pos"):
        kind = "ref" if parts[2] == "ref" else "measured"
        return f"{parts[1]} {kind}", PLANNED if parts[2] == "ref" else MEASURED
    if name.startswith("loop.stage."):
        return name.removeprefix("loop.stage."), None
    return None


def series_styles(names: Iterable[str]) -> list[tuple[str, rr.SeriesLines]]:
    """(entity, static ``SeriesLines``) for every styled variable in ``names``."""
    out = []
    for name in names:
        style = series_style(name)
        if style is not None:
            label, color = style
            lines = rr.SeriesLines(names=label, colors=color) if color else rr.SeriesLines(names=label)
            out.append((entity_path(name), lines))
    return out


def style_series(ctx: ScriptContext) -> None:
    """Queue the legend styles of the run's recorded variables; call at the end of ``build``."""
    ctx.static.extend(series_styles(recorded_names(ctx)))


# -- top-view geometry -------------------------------------------------------------------------------


def sole_outline(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """The four corners of a sole rectangle centered at (x, y) with heading ``yaw``, CCW, (4, 2) [m]."""
    local = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


def footprint_outlines(positions: np.ndarray, yaws: np.ndarray, length: float, width: float) -> list[np.ndarray]:
    """Closed sole rectangles (5, 2) at ``positions`` (N, 2) [m] with headings ``yaws`` (N,) [rad]."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    yaws = np.broadcast_to(np.asarray(yaws, dtype=float), (len(positions),))
    strips = []
    for (x, y), yaw in zip(positions, yaws):
        corners = sole_outline(x, y, yaw, length, width)
        strips.append(np.vstack([corners, corners[:1]]))
    return strips


def footprint_strips(positions: np.ndarray, yaws: np.ndarray, length: float, width: float,
                     colors: Sequence[Color] | None = None) -> rr.LineStrips2D:
    """:func:`footprint_outlines` as 2D line strips."""
    return rr.LineStrips2D(footprint_outlines(positions, yaws, length, width), colors=colors,
                           radii=rr.Radius.ui_points(1.5))


def double_support_outlines(footholds: Sequence[Foothold], length: float, width: float) -> list[np.ndarray]:
    """Planned double-support polygons, closed: the convex hull of both feet after the start and after each step.

    In single support the polygon is the stance sole, which the footprints already draw.
    """
    latest: dict[str, Foothold] = {}
    strips = []
    for hold in footholds:
        latest[hold.side] = hold
        if len(latest) == 2:
            corners = np.vstack([sole_outline(f.x, f.y, f.yaw, length, width) for f in latest.values()])
            hull = corners[ConvexHull(corners).vertices]
            strips.append(np.vstack([hull, hull[:1]]))
    return strips


def double_support_strips(footholds: Sequence[Foothold], length: float, width: float) -> rr.LineStrips2D:
    """:func:`double_support_outlines` as 2D line strips."""
    return rr.LineStrips2D(double_support_outlines(footholds, length, width), colors=SUPPORT,
                           radii=rr.Radius.ui_points(1.0))


def on_ground(strips: Sequence[np.ndarray]) -> list[np.ndarray]:
    """2D strips (k, 2) lifted to the ground plane z = 0 (k, 3)."""
    return [np.column_stack([s, np.zeros(len(s))]) for s in strips]


def setup_top_view(ctx: ScriptContext, footprints: Sequence[Foothold] = ()) -> None:
    """Feed the top view: moving ZMP/CoM points and static footprints and support polygons.

    Call at the end of ``build`` (it reads the run's variables). Adds to ``ctx.points2d``
    every :data:`TOP_POINTS` entry whose variables exist, with a static color and
    radius, and, when ``footprints`` are given, ``top/footprints`` (left blue, right
    purple) and ``top/support`` (:func:`double_support_strips`); with ``record.robot``,
    the same outlines on the ground of the 3D view (``world/footprints``, ``world/support_plan``).
    """
    names = set(run_schema(ctx).names)
    foot = ctx.platform.foot("left")
    radius = foot.width / 8
    for entity, (x, y), color in TOP_POINTS:
        if x in names and y in names:
            ctx.points2d[entity] = (x, y)
            ctx.static.append((entity, rr.Points2D.from_fields(colors=[color], radii=[radius])))
    if footprints:
        positions = [(f.x, f.y) for f in footprints]
        yaws = [f.yaw for f in footprints]
        colors = [LEFT_FOOT if f.side == "left" else RIGHT_FOOT for f in footprints]
        ctx.static.append(("top/footprints", footprint_strips(positions, yaws, foot.length, foot.width, colors)))
        ctx.static.append(("top/support", double_support_strips(footprints, foot.length, foot.width)))
        if ctx.config.record.robot:
            outlines = on_ground(footprint_outlines(positions, yaws, foot.length, foot.width))
            hulls = on_ground(double_support_outlines(footprints, foot.length, foot.width))
            ctx.static.append(("world/footprints", rr.LineStrips3D(outlines, colors=colors,
                                                                   radii=rr.Radius.ui_points(1.5))))
            ctx.static.append(("world/support_plan", rr.LineStrips3D(hulls, colors=SUPPORT,
                                                                     radii=rr.Radius.ui_points(1.0))))


# -- blueprints ------------------------------------------------------------------------------------


def series_view(title: str, variables: Iterable[str], names: Iterable[str]) -> rrb.TimeSeriesView | None:
    """A time-series view of those ``variables`` that are in ``names``; None if none is."""
    present = set(names)
    paths = [entity_path(v) for v in variables if v in present]
    if not paths:
        return None
    return rrb.TimeSeriesView(name=title, origin="/", contents=[f"+ /{p}" for p in paths])


def _container(kind: type, *parts: rrb.Container | rrb.View | None, **kwargs) -> rrb.Container | None:
    """``kind`` holding the non-None ``parts``; None when nothing is left."""
    kept = [p for p in parts if p is not None]
    return kind(*kept, **kwargs) if kept else None


def zmp_com_views(names: Sequence[str]) -> list[rrb.TimeSeriesView | None]:
    """ZMP x, ZMP y, CoM x, CoM y: reference/planned, measured and simulator truth."""
    return [
        *(series_view(f"ZMP {a} [m]", [f"plan.zmp.{a}", f"zmp.{a}", f"truth.zmp.{a}"], names) for a in "xy"),
        *(series_view(f"CoM {a} [m]", [f"plan.com.{a}", f"com.{a}", f"truth.com.{a}"], names) for a in "xy"),
    ]


def timing_views(names: Sequence[str]) -> rrb.Container | None:
    """Loop period and lateness, and the duration of every stage."""
    stages = [n for n in names if n.startswith("loop.stage.")]
    return _container(rrb.Horizontal,
                      series_view("Loop period, lateness [s]", ["loop.period", "loop.lateness"], names),
                      series_view("Loop stages [s]", stages, names), name="Timing")


def leg_joints(platform: Platform, side: str) -> list[str]:
    """The platform's hubo-ach leg joints of ``side`` (``"L"`` or ``"R"``), hip to ankle."""
    return [f"{side}{s}" for s in LEG_SUFFIXES if f"{side}{s}" in platform.joint_names]


def leg_views(platform: Platform, side: str, names: Sequence[str]) -> rrb.Container | None:
    """One small view per leg joint of ``side``: reference vs. measured."""
    title = "Left leg" if side == "L" else "Right leg"
    views = [series_view(f"{j} [rad]", [f"joint.{j}.ref", f"joint.{j}.pos"], names)
             for j in leg_joints(platform, side)]
    return _container(rrb.Grid, *views, grid_columns=2, name=title)


def top_view() -> rrb.Spatial2DView:
    """The ``top/`` entities, with the last :data:`TRAIL_SECONDS` of the moving points as a trail."""
    trail = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_SECONDS),
                                 end=rrb.TimeRangeBoundary.cursor_relative())
    return rrb.Spatial2DView(name="Top view (x right, y down)", origin="/top", time_ranges=trail)


def robot_view() -> rrb.Spatial3DView:
    """The 3D view of ``world/``: the robot, CoM, ZMP, force arrows, support polygons (``conductor/robot_view.py``)."""
    return rrb.Spatial3DView(name="Robot (3D)", origin="/world")


def walking_blueprint(platform: Platform, names: Sequence[str], robot: bool = True) -> rrb.Blueprint:
    """Tabs: Robot (3D view beside ZMP and CoM; first, so the viewer opens on it, when ``robot``),
    Balance (top view, ZMP and CoM), Swing feet, Left leg, Right leg, Timing."""
    grid = _container(rrb.Grid, *zmp_com_views(names), grid_columns=2)
    robot_tab = _container(rrb.Horizontal, robot_view(), grid, column_shares=[2, 1] if grid else None,
                           name="Robot") if robot else None
    balance = _container(rrb.Horizontal, top_view(), _container(rrb.Grid, *zmp_com_views(names), grid_columns=2),
                         name="Balance")
    feet = series_view("Swing-foot height [m]", ["plan.lfoot.z", "est.lfoot.z", "plan.rfoot.z", "est.rfoot.z"],
                       names)
    tabs = _container(rrb.Tabs, robot_tab, balance, _container(rrb.Vertical, feet, name="Swing feet"),
                      leg_views(platform, "L", names), leg_views(platform, "R", names), timing_views(names),
                      name=f"{platform.name} walking")
    return rrb.Blueprint(tabs, *SIDE_PANELS)


def standing_blueprint(platform: Platform, names: Sequence[str], robot: bool = True) -> rrb.Blueprint:
    """ZMP and CoM (x and y) over the loop timing; with ``robot``, the 3D view on their left."""
    zmp_x, zmp_y, com_x, com_y = zmp_com_views(names)
    rows = _container(rrb.Vertical, _container(rrb.Horizontal, zmp_x, zmp_y), _container(rrb.Horizontal, com_x, com_y),
                      timing_views(names), name=f"{platform.name} standing")
    if robot:
        rows = _container(rrb.Horizontal, robot_view(), rows, column_shares=[1, 1] if rows else None,
                          name=f"{platform.name} standing")
    return rrb.Blueprint(*([rows] if rows else []), *SIDE_PANELS)
