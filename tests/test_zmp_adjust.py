"""§5.2: the plan adjusted for the legs' mass keeps its multibody ZMP within 5 mm of the reference."""

from __future__ import annotations

import numpy as np
import pytest
from multibody_reference import reference_multibody_zmp

from conductor.runtime import load_platform
from conductor_algorithms import footsteps, phases
from conductor_algorithms.multibody_zmp import planned_multibody_zmp
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_setup import WalkSettings, plan_for
from conductor_algorithms.zmp_adjust import ZmpAdjustParams, adjusted_plan, first_order_offset, leg_mass_share

#: The acceptance: largest multibody ZMP error of the adjusted default walk [m].
GOAL = 0.005


def default_plan(name: str, steps: int = 20):
    platform = load_platform(name)
    walk, offset = plan_for(WalkSettings(steps=steps), platform, None, platform.control_rate, 0.5)
    robot = WalkingRobot.from_platform(platform, offset, platform.control_rate)
    return platform, robot, plan_walk(walk, robot)


def largest_error(plan, platform) -> float:
    return float(np.nanmax(np.linalg.norm(planned_multibody_zmp(plan, platform) - plan.zmp_ref, axis=1)))


def test_the_vectorized_multibody_zmp_is_pinocchios():
    """The batched forward kinematics (upper body merged into the pelvis, rates down the tree) against
    pinocchio's centroidal momentum one sample at a time: within 0.01 mm on a walk of each Hubo."""
    for name in ("mini_hubo", "drc_hubo"):
        platform, _, plan = default_plan(name, steps=4)
        fast, slow = planned_multibody_zmp(plan, platform), reference_multibody_zmp(plan, platform)
        assert np.nanmax(np.abs(fast - slow)) < 1e-5, name


@pytest.mark.parametrize("name", ["mini_hubo", "hubo2", "drc_hubo"])
def test_the_adjusted_default_walk_keeps_the_multibody_zmp_within_5_mm(name):
    """Unadjusted the legs' mass moves the multibody ZMP 7–36 mm off the reference; the first-order model
    (Eq. 5.4–5.6) alone removes about half, and one dynamics-filter pass brings it under 5 mm."""
    platform, robot, plan = default_plan(name)
    before = largest_error(plan, platform)
    first = largest_error(adjusted_plan(plan, robot, platform, params=ZmpAdjustParams(iterations=0)), platform)
    history: list[float] = []
    adjusted = adjusted_plan(plan, robot, platform, history=history)
    after = largest_error(adjusted, platform)
    assert before > GOAL
    assert first < 0.7 * before
    assert history == pytest.approx([first])
    assert after <= GOAL, (name, before, first, after)
    assert np.max(np.abs(adjusted.com_correction)) > 0.5 * (before - after)  # the CoM moved, not the reference
    assert np.array_equal(adjusted.zmp_ref, plan.zmp_ref)
    assert np.allclose(adjusted.body_com[:, :2], plan.com[:, :2], atol=0.01)  # the body's CoM stays near the planner's


def test_the_first_order_model_points_at_the_lifted_foot():
    """Eq. 5.4: a rear foot lifted half a stride behind moves the ZMP back by 0.5 x_r m_r/m_t; the offset
    of the reference cancels it (forward), zero standing, largest in single support."""
    platform, robot, plan = default_plan("drc_hubo", steps=4)
    walk = plan.params
    timeline = phases.make_timeline(plan.n_steps, walk.ssp, walk.dsp, plan.dt, walk.stand_before, walk.stand_after)
    table = footsteps.step_table(*plan.footholds[:2], plan.footholds[2:])
    share = leg_mass_share(platform)
    offset = first_order_offset(timeline, table, plan.lfoot, plan.rfoot, share)
    assert 0.2 < share < 0.3
    assert np.all(offset[timeline.phase == phases.Phase.STAND] == 0.0)
    lift_off = np.flatnonzero((timeline.step == 1) & (timeline.phase == phases.Phase.USSP))[0]
    rear = table.lift[1, 0] - table.support[1, 0]
    assert rear < 0.0
    assert offset[lift_off, 0] == pytest.approx(-0.5 * share * rear, rel=1e-6)
