"""The walking plan: planners (sections 3.4, 3.5, 4.1, 4.2), phases and vertical CoM (4.3, 4.4), swing feet
(3.6), and rejection of bad parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import Delaunay

from conductor.errors import ConfigError
from conductor.typed import from_data
from conductor.world import Box, Stairs, Terrain
from conductor_algorithms.cycloid import cycloid_zmp, weighted_cycloid
from conductor_algorithms.lipm import zmp_from_com
from conductor_algorithms.phases import Phase, pelvis_height
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_algorithms.walk_plan import DOUBLE, LEFT, RIGHT, plan_walk
from conductor_platforms import drc_hubo, mini_hubo

ROBOTS = {p.name: WalkingRobot.from_platform(p) for p in (mini_hubo.PLATFORM, drc_hubo.PLATFORM)}
#: Cycloid weight W (Eq. 3.37) per robot: the tall DRC-Hubo needs a flatter forward cycloid.
WEIGHT = {"mini_hubo": 1.0, "drc_hubo": 3.0}


def _corners(pose, robot, shrink=0.0):
    x, y, _, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = robot.foot_length / 2 - shrink, robot.foot_width / 2 - shrink
    return [(x + c * dx - s * dy, y + s * dx + c * dy) for dx in (-hl, hl) for dy in (-hw, hw)]


def _inside_support(plan, robot, zmp) -> np.ndarray:
    """Whether each ZMP sample lies in the support polygon of the planned feet."""
    out = np.empty(len(plan), bool)
    for k in range(len(plan)):
        feet = {LEFT: [plan.lfoot[k]], RIGHT: [plan.rfoot[k]], DOUBLE: [plan.lfoot[k], plan.rfoot[k]]}
        pts = [c for f in feet[int(plan.support[k])] for c in _corners(f, robot)]
        out[k] = Delaunay(np.array(pts)).find_simplex(zmp[k]) >= 0
    return out


def _params(robot, planner, **kw):
    leg = robot.legs.thigh + robot.legs.shin
    base = dict(planner=planner, steps=8, stride=0.25 * leg, ssp=0.8, dsp=0.2, weight=WEIGHT[robot.name])
    if planner == "static":
        base.update(ssp=1.2, dsp=2.0, stride=0.15 * leg)
    return WalkParams(**(base | kw))


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("planner", ["preview", "cycloid", "combined", "static"])
def test_planned_zmp_stays_in_the_support_polygon(name, planner):
    robot = ROBOTS[name]
    plan = plan_walk(_params(robot, planner), robot)
    zmp = plan.planned_zmp()
    inside = _inside_support(plan, robot, zmp)
    assert inside.mean() >= 0.99, f"{planner} on {name}: {100 * inside.mean():.1f} % inside"
    assert np.isfinite(plan.joints).all()
    distance = plan.com[-1, 0] - plan.com[0, 0]
    assert distance == pytest.approx(8 * plan.params.stride, abs=1e-3)


def test_preview_planner_tracks_the_reference_zmp():
    robot = ROBOTS["mini_hubo"]
    plan = plan_walk(_params(robot, "preview", steps=12), robot)
    err = plan.planned_zmp() - plan.zmp_ref
    assert np.sqrt(np.mean(err**2)) < 1e-3
    assert np.max(np.abs(err)) < 5e-3


def test_static_combined_and_cycloid_definitions():
    robot = ROBOTS["drc_hubo"]
    static = plan_walk(_params(robot, "static"), robot)
    np.testing.assert_array_equal(static.com[:, :2], static.zmp_ref)  # section 4.2
    kw = dict(steps=6, stride=0.15)
    combined = plan_walk(_params(robot, "combined", **kw), robot)
    cyc = plan_walk(_params(robot, "cycloid", **kw), robot)
    prev = plan_walk(_params(robot, "preview", **kw), robot)
    np.testing.assert_allclose(combined.com[:, 0], cyc.com[:, 0], atol=1e-12)  # forward: cycloid
    np.testing.assert_allclose(combined.com[:, 1], prev.com[:, 1], atol=1e-12)  # lateral: preview
    # Sway amplitude (Eq. 3.33): at mid-SSP the cart-table ZMP of the cycloid CoM is on the support foot.
    mid_ssp = np.flatnonzero((cyc.phase == Phase.USSP) & np.isclose(np.diff(cyc.phase, append=0), 1))
    zmp = cyc.planned_zmp()
    support_y = np.where(cyc.support[mid_ssp] == LEFT, cyc.lfoot[mid_ssp, 1], cyc.rfoot[mid_ssp, 1])
    np.testing.assert_allclose(zmp[mid_ssp, 1], support_y, atol=2e-4)


def test_cycloid_zmp_matches_eq_3_37():
    dt, period, zc, advance, w = 0.001, 1.0, 0.8, 0.2, 1.5
    t = np.arange(0.0, period, dt)
    x = advance * weighted_cycloid(t / period, w)
    np.testing.assert_allclose(zmp_from_com(x, dt, zc)[1:-1], cycloid_zmp(t, advance, period, zc, w)[1:-1], atol=1e-6)


def test_phase_durations_and_swing_feet():
    robot = ROBOTS["mini_hubo"]
    plan = plan_walk(WalkParams(steps=4, stride=0.03, ssp=0.6, dsp=0.4, foot_lift=0.02), robot)
    counts = {p: np.sum(plan.phase == p) for p in Phase}
    n = plan.n_steps
    for phase, duration in ((Phase.LIDSP, 0.2), (Phase.USSP, 0.3), (Phase.DSSP, 0.3), (Phase.LADSP, 0.2)):
        assert abs(counts[phase] - n * duration / plan.dt) <= n
    assert plan.swing.max() == pytest.approx(0.02, abs=1e-4)
    assert np.all(plan.swing[plan.support == DOUBLE] == 0.0)
    lifted = plan.lfoot[:, 2] > 1e-9
    assert np.all(plan.support[lifted] == RIGHT)
    dz = np.diff(plan.lfoot[:, 2])
    assert np.max(np.abs(dz)) < 0.02 * 4 / (0.6 * robot.rate)  # cycloid: smooth, no jumps
    landing = np.flatnonzero(np.diff(lifted.astype(int)) == -1)
    assert np.all(np.abs(dz[landing - 1]) < 2e-5)  # decelerated touchdown (section 3.6)


def test_stairs_vertical_com_and_obstacle_clearance():
    robot = ROBOTS["mini_hubo"]
    stairs = Terrain(kind="stairs", stairs=Stairs(steps=3, rise=0.02, run=0.12, landing=0.24, start_x=0.06))
    plan = plan_walk(WalkParams(steps=9, stride=0.12, ssp=1.0, dsp=0.4, com_height=0.2), robot, stairs)
    rise = np.diff(plan.com[:, 2])
    moving = np.abs(rise) > 1e-12
    phase = plan.phase[:-1]  # the phase each sample-to-sample change starts in
    assert set(np.unique(phase[moving])) <= {Phase.USSP, Phase.DSSP}  # section 4.3
    assert np.all(phase[rise > 1e-12] == Phase.USSP)
    assert np.all(phase[rise < -1e-12] == Phase.DSSP)
    assert plan.com[:, 2].max() == pytest.approx(0.06 + plan.com_height)
    box = Terrain(kind="boxes", boxes=[Box(x=0.24, y=0.0, length=0.03, width=0.3, height=0.015)])
    over = plan_walk(WalkParams(steps=4, stride=0.16, ssp=1.0, dsp=0.4, foot_lift=0.01, com_height=0.19), robot, box)
    near = np.abs(over.rfoot[:, 0] - 0.24) < 0.015 + robot.foot_length / 2
    assert over.rfoot[near, 2].min() > 0.015  # the sole passes above the box


def test_pelvis_height_adjustment_eq_4_1():
    leg = 0.175
    assert pelvis_height(0.0, leg, -0.01) == pytest.approx(leg - 0.01)
    assert pelvis_height(0.1, leg, 0.0) == pytest.approx(math.sqrt(leg**2 - 0.01))
    robot = ROBOTS["mini_hubo"]
    base = dict(steps=4, stride=0.08, planner="static", ssp=1.0, dsp=1.0)
    with pytest.raises(ConfigError, match=r"^stride: .*left foot unreachable at sample \d+ \(t = [\d.]+ s\), step 0"):
        plan_walk(WalkParams(**base), robot)  # static walking at the home height cannot reach this stride
    low = plan_walk(WalkParams(**base, pelvis_adjust=True, crouch=-0.02), robot)
    assert low.com[:, 2].min() < low.com[0, 2] - 0.005
    ussp = low.phase[:-1] == Phase.USSP
    assert np.all(np.abs(np.diff(low.com[:, 2]))[~ussp] < 1e-12)  # adjusted in USSP only


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(stride=0.5), "stride"),
        (dict(lateral=0.3), "lateral"),
        (dict(ssp=0.001), "ssp"),
        (dict(dsp=0.001), "dsp"),
        (dict(com_height=0.5), "com_height"),
        (dict(planner="cycloid", stand_before=0.2), "stand_before"),
    ],
)
def test_bad_walks_are_rejected_naming_the_parameter(kw, field):
    with pytest.raises(ConfigError, match=rf"^{field}: "):
        plan_walk(WalkParams(**kw), ROBOTS["mini_hubo"])


@pytest.mark.parametrize(("kw", "field"), [(dict(foot_lift=-0.01), "foot_lift"), (dict(planner="fast"), "planner")])
def test_bad_values_are_rejected_when_built(kw, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        WalkParams(**kw)
    with pytest.raises(ConfigError, match=rf"walking\.{field}: "):
        from_data(WalkParams, kw, "walking")
