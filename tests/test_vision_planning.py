"""The obstacle field, the path around mapped obstacles and the sole clearance, without a simulator."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from conductor.config import load_config
from conductor.errors import ConfigError
from conductor.model import RobotModel
from conductor.obstacle_field import ObstacleField
from conductor.runtime import load_platform
from conductor.world import Box, Terrain
from conductor_algorithms.vision.avoid import truncate
from conductor_algorithms.vision.clearance import TRUTH_POSE, clearance, polygon_box_distance, quat_from_rpy
from conductor_algorithms.vision.obstacle_map import MapParams, ObstacleMap
from conductor_algorithms.vision.path import PathParams, PathPlanner, footprint_radius

PLATFORM = load_platform("mini_hubo")


def gap(a: Box, b: Box) -> float:
    dx = max(0.0, abs(a.x - b.x) - (a.length + b.length) / 2)
    dy = max(0.0, abs(a.y - b.y) - (a.width + b.width) / 2)
    return math.hypot(dx, dy)


@pytest.mark.parametrize("seed", range(10))
def test_every_field_blocks_the_straight_line_and_leaves_room(seed):
    spec = ObstacleField(seed=seed)
    boxes = Terrain(kind="field", field=spec).obstacles()
    assert boxes == Terrain(kind="field", field=ObstacleField(seed=seed)).obstacles()  # a pure function of the seed
    assert len(boxes) == spec.count
    first = boxes[0]
    assert abs(first.y) <= spec.on_line and first.width / 2 > spec.on_line  # walking straight hits it
    for k, a in enumerate(boxes):
        assert spec.x_min <= a.x <= spec.x_max and abs(a.y) <= spec.half_width
        assert spec.size_min <= min(a.length, a.width) and max(a.length, a.width) <= spec.size_max
        assert spec.height_min <= a.height <= spec.height_max and a.color == spec.color
        for point in ((0.0, 0.0), spec.goal):
            assert gap(a, Box(x=point[0], y=point[1], length=1e-9, width=1e-9)) >= spec.clear
        assert all(gap(a, b) >= spec.gap for b in boxes[k + 1:])


def test_fields_differ_by_seed_and_an_impossible_field_is_named():
    layouts = {tuple(round(b.x, 6) for b in Terrain(kind="field", field=ObstacleField(seed=s)).obstacles())
               for s in range(10)}
    assert len(layouts) == 10
    with pytest.raises(ValueError, match=r"count: 30 boxes do not fit \(seed 0"):
        ObstacleField(count=30).layout()
    with pytest.raises(ConfigError, match="world.terrain.field: x_min"):
        load_config("mini_hubo_mujoco", ["world.terrain.kind=field", "world.terrain.field.x_min=2.0"])


def mapped(boxes) -> ObstacleMap:
    """A map whose occupied cells are exactly the boxes' footprints."""
    obstacles = ObstacleMap(MapParams())
    ii, jj = (g.ravel() for g in np.indices(obstacles.shape))
    centers = obstacles.centers(ii, jj)
    for b in boxes:
        inside = (np.abs(centers[:, 0] - b.x) <= b.length / 2) & (np.abs(centers[:, 1] - b.y) <= b.width / 2)
        obstacles.log_odds[ii[inside], jj[inside]] = 3.0
    return obstacles


def path_clearance(path: np.ndarray, boxes) -> float:
    """Least distance from the path polyline (sampled every 5 mm) to a box footprint [m]."""
    points = np.vstack([a + np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 0.005)))[:, None] * (b - a)
                        for a, b in zip(path[:-1], path[1:])])
    return min(math.hypot(max(0.0, abs(px - b.x) - b.length / 2), max(0.0, abs(py - b.y) - b.width / 2))
               for px, py in points for b in boxes)


def test_path_goes_around_the_obstacles_with_the_footprint_clear():
    boxes = Terrain(kind="field", field=ObstacleField(seed=3)).obstacles()
    radius = footprint_radius(PLATFORM, 0.044)
    assert radius == pytest.approx(math.hypot(0.022 + 0.055, 0.0379 + 0.032) + 0.01)
    planner = PathPlanner(PathParams(), radius)
    path = planner.plan(mapped(boxes), (0.0, 0.0), (1.3, 0.0))
    assert path is not None
    np.testing.assert_allclose(path[0], (0.0, 0.0)) and np.testing.assert_allclose(path[-1], (1.3, 0.0))
    cell = PathParams().cell
    assert path_clearance(path, boxes) >= radius - cell  # the corners are cut no closer than the footprint
    assert np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 1.4 * 1.3  # around the field would be ~2 m
    assert len(path) <= 6  # straight lines between a few corners


def test_no_path_through_a_wall_but_out_of_a_start_inside_the_margin():
    planner = PathPlanner(PathParams(), footprint_radius(PLATFORM, 0.044))
    wall = [Box(x=0.6, y=0.0, length=0.05, width=1.99)]
    assert planner.plan(mapped(wall), (0.0, 0.0), (1.3, 0.0)) is None
    close = [Box(x=0.12, y=0.0, length=0.05, width=0.05)]  # seen late: the robot stands within its radius
    path = planner.plan(mapped(close), (0.0, 0.0), (1.3, 0.0))
    assert path is not None and path_clearance(path[1:], close) > 0.05


def test_truncate_cuts_the_path_at_a_length():
    path = np.array([[0.0, 0.0], [0.3, 0.0], [0.3, 0.4]])
    np.testing.assert_allclose(truncate(path, 0.2), [[0.0, 0.0], [0.2, 0.0]])
    np.testing.assert_allclose(truncate(path, 0.5), [[0.0, 0.0], [0.3, 0.0], [0.3, 0.2]])
    np.testing.assert_allclose(truncate(path, 0.65, keep_rest=0.06), path)  # 0.05 m would remain: walk it all


def test_sole_box_distance_and_overlap():
    box = Box(x=0.0, y=0.0, length=0.2, width=0.2)

    def sole(x, y, yaw, length=0.1, width=0.05):
        c, s = math.cos(yaw), math.sin(yaw)
        local = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
        return local @ np.array([[c, s], [-s, c]]) + (x, y)

    soles = np.array([sole(0.3, 0.0, 0.0), sole(0.16, 0.0, 0.0), sole(0.3, 0.3, 0.0), sole(0.2, 0.0, math.pi / 2),
                      sole(0.1, 0.0, 0.3), sole(0.15, 0.15, math.pi / 4, 0.2, 0.02)])
    expected = [0.15, 0.01, math.hypot(0.15, 0.175), 0.075, 0.0, 0.0]  # the last one pokes a box corner
    np.testing.assert_allclose(polygon_box_distance(soles, box), expected, atol=1e-12)


def test_clearance_on_a_recorded_stance():
    q = np.array(PLATFORM.home_pose())
    base = (0.0, 0.0, PLATFORM.home_base_height, 0.0, 0.0, 0.3)
    log = pd.DataFrame([{"time": 0.0, **dict(zip(TRUTH_POSE, base)),
                         **{f"joint.{j}.pos": v for j, v in zip(PLATFORM.joint_names, q)}}])
    rot, left = RobotModel(PLATFORM).foot_pose("left", q, base[:3], quat_from_rpy(np.array([base[3:]]))[0])
    ahead = left[:2] + rot[:2, 0] * (0.055 + 0.03)  # 3 cm beyond the toe of the left sole, turned 0.3 rad
    box = Box(x=ahead[0], y=ahead[1], length=0.001, width=0.001)
    near = clearance(log, PLATFORM, [box, Box(x=5.0, y=5.0)])
    assert near.box == 0 and near.side == "left" and near.distance == pytest.approx(0.03, abs=1e-3)
