"""The walking stabilizer and the step-to gait on bare states (no simulator): signs and geometry."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from conductor.model import RobotModel
from conductor.state import Schema, State, Variable
from conductor_algorithms.balance import Balance, BalanceParams, left_share
from conductor_algorithms.estimator import StateEstimator
from conductor_algorithms.footsteps import place_footsteps, step_increments
from conductor_algorithms.ik import LEG_JOINTS
from conductor_algorithms.walking import Walking
from conductor_platforms import mini_hubo

PLATFORM = mini_hubo.PLATFORM
WEIGHT = PLATFORM.mass * 9.81


def _state(balance: Balance, walking: Walking, extra: Sequence[Variable] = ()) -> State:
    """A schema with the planner's and the stabilizer's variables (and ``extra``), the plan's first sample written."""
    schema = Schema.for_platform(PLATFORM, walking.outputs() + balance.outputs() + StateEstimator(PLATFORM).outputs()
                                 + list(extra))
    walking.bind(schema)
    balance.bind(schema)
    state = State(schema)
    state["time"] = 0.0
    walking.start(state)
    walking.step(state)
    state.assign("imu.pelvis.q[wxyz]", [1.0, 0.0, 0.0, 0.0])
    state["com.x"], state["com.y"] = state["plan.com.x"], state["plan.com.y"]
    state.assign("est.base.[xyz]", walking.plan.pelvis[0])
    return state


def _setup(**gains):
    offset = tuple(RobotModel(PLATFORM).com(PLATFORM.home_pose()))
    walking = Walking(PLATFORM, {"steps": 2, "stride": 0.03, "planner": "preview"}, com_offset=offset)
    params = BalanceParams(**{"dcm_gain": 0.0, "ankle_gain": 0.0, "force_gain": 0.0, "com_gain": 0.0,
                              "placement": 0.0, **gains})
    balance = Balance(PLATFORM, walking.plan.com_height, walking.robot.com_offset, params=params)
    return walking, balance, _state(balance, walking)


def _wrench(state: State, key: str, fz: float, cop=(0.0, 0.0)) -> None:
    """A vertical ground force putting the center of pressure of ``key`` at ``cop`` in its sole frame (Eq. 3.7)."""
    state.assign(f"ft.{key}.*", [0.0, 0.0, fz, cop[1] * fz, -cop[0] * fz, 0.0])


def test_with_every_loop_off_the_legs_follow_the_plan():
    walking, balance, state = _setup()
    _wrench(state, "lfoot", WEIGHT / 2)
    _wrench(state, "rfoot", WEIGHT / 2)
    balance.step(state)
    np.testing.assert_allclose([state[f"joint.{j}.ref"] for j in LEG_JOINTS], walking.plan.joints[0], atol=1e-9)


def test_ankle_compliance_lifts_the_toe_when_the_pressure_is_ahead():
    """Eq. 5.11: the center of pressure ahead of (left of) its target tilts the sole toe up (left edge up)."""
    _, balance, state = _setup(ankle_gain=5.0)
    _wrench(state, "lfoot", WEIGHT, cop=(0.02, 0.01))
    state.assign("ft.rfoot.*", np.zeros(6))
    for _ in range(20):
        balance.step(state)
    pitch, roll = balance.tilts[0]
    assert pitch < 0.0 and roll > 0.0
    assert np.all(balance.tilts[1] == 0.0)  # the unloaded foot stays flat


def test_force_compliance_lowers_the_foot_that_carries_less_than_planned():
    """Eq. 5.12–5.13: standing, the plan shares the weight equally; the lighter foot is pushed down."""
    _, balance, state = _setup(force_gain=0.2)
    _wrench(state, "lfoot", 0.2 * WEIGHT)
    _wrench(state, "rfoot", 0.8 * WEIGHT)
    for _ in range(20):
        balance.step(state)
    assert balance.lift < 0.0  # left sole target below the right one


def test_weight_share_follows_the_zmp_between_the_feet():
    left, right = np.array([0.1, 0.05]), np.array([0.0, -0.05])
    assert left_share(left, right, left) == pytest.approx(1.0)
    assert left_share(left, right, right) == pytest.approx(0.0)
    assert left_share(left, right, (left + right) / 2) == pytest.approx(0.5)


def test_placement_moves_the_swing_target_against_the_pelvis_error():
    """A pelvis measured 1 cm ahead of its command: the swing sole target moves 1 cm back."""
    _, balance, state = _setup(placement=1.0, placement_time=0.005)
    _wrench(state, "lfoot", WEIGHT)
    state.assign("ft.rfoot.*", np.zeros(6))
    state["est.base.x"] += 0.01
    for _ in range(50):
        balance.step(state)
    np.testing.assert_allclose(balance.placement[1], [-0.01, 0.0], atol=1e-4)
    np.testing.assert_allclose(balance.placement[0], [0.0, 0.0], atol=1e-12)  # the stance foot stays


def test_step_to_gait_lands_the_follower_beside_the_leader():
    sides, inc = step_increments(4, 0.05, 0.0, 0.0, step_to=True)
    left, right, steps = place_footsteps(sides, inc, 0.0758)
    assert [s.side for s in steps] == ["left", "right", "left", "right"]
    assert [round(s.x, 9) for s in steps] == [0.1, 0.1, 0.2, 0.2]
