"""The walking algorithm plugin on a bare state (no driver): what it writes each tick."""

from __future__ import annotations

import numpy as np
import pytest

from conductor.errors import ConfigError
from conductor.state import Schema, State
from conductor_algorithms.ik import LEG_JOINTS
from conductor_algorithms.walking import Walking
from conductor_algorithms.zmp_adjust import ZmpAdjustParams
from conductor_platforms import mini_hubo

PLATFORM = mini_hubo.PLATFORM


def _run(walking: Walking) -> tuple[np.ndarray, np.ndarray]:
    schema = Schema.for_platform(PLATFORM, walking.outputs())
    walking.bind(schema)
    state = State(schema)
    joints, com = [], []
    k = 0
    while not walking.done():
        state["time"] = 3.0 + k * walking.plan.dt
        if k == 0:
            walking.start(state)
        walking.step(state)
        joints.append([state[f"joint.{j}.ref"] for j in LEG_JOINTS])
        com.append([state["plan.com.x"], state["plan.com.y"], state["plan.com.z"]])
        k += 1
    return np.array(joints), np.array(com)


def test_plays_the_plan_and_writes_plan_variables():
    walking = Walking(PLATFORM, {"steps": 4, "stride": 0.03, "planner": "preview"})
    joints, com = _run(walking)
    plan = walking.plan
    assert len(joints) == len(plan)
    np.testing.assert_array_equal(joints, plan.joints)
    np.testing.assert_array_equal(com, plan.com)
    assert walking.metrics()["planned_distance_m"] == pytest.approx(0.12, abs=1e-3)


@pytest.mark.parametrize("planner", ["preview", "combined"])
def test_online_mode_matches_the_offline_plan(planner):
    params = {"steps": 4, "stride": 0.03, "planner": planner, "stand_before": 2.0}
    offline = Walking(PLATFORM, params)
    online = Walking(PLATFORM, params, online=True)
    joints, com = _run(online)
    np.testing.assert_allclose(com, offline.plan.com, atol=1e-9)
    np.testing.assert_allclose(joints, offline.plan.joints, atol=1e-8)


def test_bad_parameters_fail_at_build_naming_them():
    with pytest.raises(ConfigError, match=r"^walking\.planner: "):
        Walking(PLATFORM, {"planner": "fast"})
    with pytest.raises(ConfigError, match=r"^stride: "):
        Walking(PLATFORM, {"stride": 0.5})
    with pytest.raises(ConfigError, match=r"^online: "):
        Walking(PLATFORM, {"planner": "static"}, online=True)


@pytest.mark.parametrize("planner", ["preview", "combined"])
def test_online_mode_matches_the_offline_plan_adjusted_for_the_legs_mass(planner):
    """With the §5.2 adjustment the online CoM gets the plan's correction too: the same joints, and
    ``plan.com`` is the whole body's CoM of the planned joints."""
    params = {"steps": 4, "stride": 0.03, "planner": planner, "stand_before": 2.0}
    offline = Walking(PLATFORM, params, zmp_adjust=ZmpAdjustParams())
    joints, com = _run(Walking(PLATFORM, params, online=True, zmp_adjust=ZmpAdjustParams()))
    assert np.max(np.abs(offline.plan.com_correction)) > 1e-4
    np.testing.assert_allclose(com, offline.plan.body_com, atol=1e-9)
    np.testing.assert_allclose(joints, offline.plan.joints, atol=1e-8)
