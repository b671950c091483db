"""Stop plans on their own (no simulator): continuity at the switch, the step in progress kept, the ZMP margin.

A stop is tried at every 15th sample of a 6-step Mini-Hubo walk with each planner.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_stop import MARGIN_SHARE, planned_margins, steps_kept, stop_plan
from conductor_platforms import mini_hubo

#: The teleop script's Mini-Hubo gait (``scripts/walk.py`` defaults, CoM fitted).
GAIT = WalkParams(planner="preview", steps=6, stride=0.04, ssp=0.526, dsp=0.217, foot_lift=0.014,
                  com_height=0.2348, stand_before=1.6, stand_after=1.6)
#: Samples between two stops tried.
EVERY = 15


def robot(platform: Platform = mini_hubo.PLATFORM) -> WalkingRobot:
    """The walking facts of the platform with its CoM offset in the home pose, at 200 Hz."""
    return WalkingRobot.from_platform(platform, tuple(RobotModel(platform).com(platform.home_pose())), 200.0)


@pytest.mark.parametrize("planner", ["preview", "combined", "cycloid", "static"])
def test_a_stop_keeps_the_step_in_progress_and_plays_on_continuously(planner):
    bot = robot()
    plan = plan_walk(replace(GAIT, planner=planner), bot)
    period = GAIT.ssp + GAIT.dsp
    walking_stops = 0
    for k in range(EVERY, len(plan), EVERY):
        stop = stop_plan(plan, k, bot, None, (0.0, 0.0, 0.0))
        if stop is None:  # only once the last commanded step has begun: the plan stops as soon anyway
            assert plan.step[k] >= GAIT.steps - 1, (planner, k)
            continue
        assert stop.params.steps >= steps_kept(plan, k)
        # the switch is continuous: the sample at k is the running plan's, joints to rounding
        np.testing.assert_allclose(stop.joints[k], plan.joints[k], atol=1e-9)
        np.testing.assert_allclose(stop.com[k], plan.com[k], atol=1e-9)
        np.testing.assert_array_equal(stop.joints[:k], plan.joints[:k])
        # no step is cut: every foothold taken is one the running plan had, the last is the closing step
        assert stop.footholds[:-1] == plan.footholds[: len(stop.footholds) - 1]
        assert stop.n_steps == stop.params.steps + 1 or stop.params.steps == 0
        # the cart-table ZMP keeps at least half the running walk's margin inside the feet
        running = planned_margins(plan, bot, k).min()
        assert planned_margins(stop, bot, k).min() >= running - MARGIN_SHARE * abs(running)
        if plan.step[k] >= 0:  # walking: feet together within two step periods, no step beyond the current one
            walking_stops += 1
            assert stop.params.steps == steps_kept(plan, k)
            down = np.argmax(stop.step >= stop.n_steps)
            assert stop.t[down] - stop.t[k] <= 2 * period + 1e-9
            assert np.all(stop.support[down:] == 0)
    assert walking_stops >= 15


def test_margins_see_a_zmp_off_the_feet():
    bot = robot()
    plan = plan_walk(GAIT, bot)
    inside = planned_margins(plan, bot)
    assert inside.min() > 0.02  # preview control keeps the cart-table ZMP on the sole, 32 mm from its side edges
    shifted = replace(plan, com=plan.com + np.array([0.2, 0.0, 0.0]))  # a CoM 0.2 m ahead of the feet
    assert planned_margins(shifted, bot).max() < 0.0
