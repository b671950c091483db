"""Footstep placement (section 3.3) and path following (section 4.5, Eq. 4.2–4.3) on terrain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conductor.world import Box, Stairs, Terrain
from conductor_algorithms.footsteps import (
    Footstep,
    follow_path,
    place_footsteps,
    step_increments,
    step_table,
    wrap_angle,
)

SPACING, LENGTH, WIDTH = 0.0758, 0.11, 0.064  # Mini-Hubo


def _corners(step, grow=0.0):
    c, s = math.cos(step.yaw), math.sin(step.yaw)
    out = []
    for dx in (-LENGTH / 2 - grow, LENGTH / 2 + grow):
        for dy in (-WIDTH / 2 - grow, WIDTH / 2 + grow):
            out.append((step.x + c * dx - s * dy, step.y + s * dx + c * dy))
    return np.array(out)


def _overlap(a, b) -> bool:
    """Separating-axis test of two sole rectangles."""
    pa, pb = _corners(a), _corners(b)
    for yaw in (a.yaw, b.yaw):
        for axis in (np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])):
            ia, ib = pa @ axis, pb @ axis
            if ia.max() < ib.min() or ib.max() < ia.min():
                return False
    return True


def _walk(steps, stride=0.0, lateral=0.0, turn=0.0, terrain=None, first=None):
    sides, inc = step_increments(steps, stride, lateral, turn, first)
    return place_footsteps(sides, inc, SPACING, terrain=terrain, foot_length=LENGTH, foot_width=WIDTH)


def _stances(left, right, steps):
    table = step_table(left, right, steps)
    return [(Footstep("left", *table.left[k]), Footstep("right", *table.right[k])) for k in range(table.n + 1)]


@pytest.mark.parametrize("stride", [0.04, -0.03])
def test_forward_and_backward_walks_alternate_and_close(stride):
    left, right, steps = _walk(10, stride=stride)
    assert len(steps) == 11  # ten steps and the closing step
    assert [s.side for s in steps[:4]] == ["left", "right", "left", "right"]
    for prev, nxt in zip(steps, steps[1:-1]):
        assert nxt.x - prev.x == pytest.approx(stride)  # each foot lands one stride ahead of the other
    final = _stances(left, right, steps)[-1]
    assert final[0].x == pytest.approx(10 * stride) and final[1].x == pytest.approx(10 * stride)
    assert final[0].y - final[1].y == pytest.approx(SPACING)


def test_side_steps_lead_with_the_outer_foot_and_never_cross():
    left, right, steps = _walk(6, lateral=-0.02)
    assert steps[0].side == "right"
    stances = _stances(left, right, steps)
    spacing = [lf.y - rf.y for lf, rf in stances]
    assert min(spacing) == pytest.approx(SPACING)
    assert max(spacing) == pytest.approx(SPACING + 0.04)
    assert (stances[-1][0].y + stances[-1][1].y) / 2 == pytest.approx(-0.12)


def test_turn_in_place_reaches_ninety_degrees_without_overlap():
    left, right, steps = _walk(6, turn=math.radians(15.0))
    assert steps[0].side == "left"
    stances = _stances(left, right, steps)
    final = stances[-1]
    assert final[0].yaw == pytest.approx(math.pi / 2) and final[1].yaw == pytest.approx(math.pi / 2)
    for lf, rf in stances:
        assert not _overlap(lf, rf)


def test_stairs_heights_and_obstacle_clearance():
    # One foot per tread: stride = run, treads centred on the footholds.
    stairs = Terrain(kind="stairs", stairs=Stairs(steps=3, rise=0.02, run=0.12, landing=0.24, start_x=0.06))
    left, right, steps = _walk(9, stride=0.12, terrain=stairs)
    heights = [round(s.z, 6) for s in steps]
    assert heights == [0.02, 0.04, 0.06, 0.06, 0.06, 0.06, 0.04, 0.02, 0.0, 0.0]
    for s in steps:
        assert s.z >= stairs.height_at(s.x, s.y)  # the sole rests on the highest ground under it
    box = Terrain(kind="boxes", boxes=[Box(x=0.24, y=0.0, length=0.03, width=0.3, height=0.015)])
    _, _, over = _walk(4, stride=0.16, terrain=box)
    assert all(s.z == 0.0 for s in over)  # footholds on both sides of the box
    assert [s.clearance for s in over[:3]] == [0.0, pytest.approx(0.015), pytest.approx(0.015)]


def test_path_following_turns_in_place_then_walks_to_the_target():
    path = [(0.0, 0.0), (0.3, 0.0), (0.3, 0.3)]
    sides, inc = follow_path(path, (0.0, 0.0, 0.0), max_stride=0.04, max_turn=math.radians(15))
    pose = np.zeros(3)
    poses = [pose.copy()]
    for dx, dy, dyaw in inc:
        mid = pose[2] + dyaw / 2
        pose = pose + [math.cos(mid) * dx - math.sin(mid) * dy, math.sin(mid) * dx + math.cos(mid) * dy, dyaw]
        poses.append(pose.copy())
    poses = np.array(poses)
    assert np.hypot(*(poses[-1, :2] - path[-1])) < 0.004 + 1e-9  # stops within min_stride of the end
    assert wrap_angle(poses[-1, 2] - math.pi / 2) == pytest.approx(0.0, abs=math.radians(15))
    in_place = [k for k, (dx, dy, dyaw) in enumerate(inc) if dx == 0.0 and dy == 0.0]
    assert in_place, "the 90° corner needs turning in place"
    assert all(abs(d) <= math.radians(15) + 1e-12 for d in inc[:, 2])
    strides = np.hypot(inc[:, 0], inc[:, 1])
    assert strides.max() == pytest.approx(0.04)
    assert 0.0 < strides[-1] < 0.04, "the last step shrinks to reach the end of the path"
    assert sides == [("left", "right")[k % 2] for k in range(len(sides))]


def test_path_following_rejects_a_degenerate_path():
    with pytest.raises(ValueError, match="path"):
        follow_path([(0.0, 0.0)], (0.0, 0.0, 0.0), 0.04, 0.2)
