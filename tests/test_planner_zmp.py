"""Every planner's plan at the script's defaults keeps its cart-table ZMP on the planned support polygon."""

from __future__ import annotations

import numpy as np
import pytest

from conductor.runtime import load_platform
from conductor_algorithms.plan_margins import planned_margins
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_setup import WalkSettings, plan_for

#: Least margin of the cart-table ZMP inside the planned soles [m].
MARGIN = 0.003


def margins(name: str, **settings) -> np.ndarray:
    platform = load_platform(name)
    walk, offset = plan_for(WalkSettings(**{"steps": 8, **settings}), platform, None, platform.control_rate, 0.5)
    return planned_margins(plan_walk(walk, WalkingRobot.from_platform(platform, offset, platform.control_rate)),
                           platform)


@pytest.mark.parametrize("name", ["mini_hubo", "hubo2", "drc_hubo"])
@pytest.mark.parametrize("planner", ["preview", "combined", "cycloid", "static"])
def test_the_default_plan_keeps_the_cart_table_zmp_on_the_soles(name, planner):
    """8 steps forward at the defaults (the static planner's slow double support, the cycloid's W = 2)."""
    m = margins(name, planner=planner)
    assert np.min(m) >= MARGIN, (name, planner, float(np.min(m)), float(np.mean(m >= 0.0)))


def test_the_old_defaults_left_the_soles():
    """The check can fail: the static planner at the dynamic double support and the cycloid at W = 1 on DRC-Hubo."""
    assert np.mean(margins("mini_hubo", planner="static", dsp=0.217) >= 0.0) < 0.9
    assert np.min(margins("drc_hubo", planner="cycloid", weight=1.0)) < 0.0
