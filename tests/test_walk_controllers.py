"""The ``controllers`` section of the walking script: how the stabilizer composes the controllers' outputs,
and the configurations it rejects."""

from __future__ import annotations

import numpy as np
import pytest
from test_walk_balance import _state

from conductor.cli import main
from conductor.model import RobotModel
from conductor.state import Variable
from conductor_algorithms.balance import Balance, BalanceParams
from conductor_algorithms.ik import LEG_JOINTS
from conductor_algorithms.walking import Walking
from conductor_platforms import mini_hubo

PLATFORM = mini_hubo.PLATFORM
OFF = {"dcm_gain": 0.0, "ankle_gain": 0.0, "force_gain": 0.0, "com_gain": 0.0, "placement": 0.0}


def _feet_in_pelvis(com_shift: tuple[float, float]) -> np.ndarray:
    """Both soles' positions in the pelvis frame [m] from the stabilizer's leg references (its loops off),
    with ``lqi.com.x/y`` set to ``com_shift``."""
    model = RobotModel(PLATFORM)
    walking = Walking(PLATFORM, {"steps": 2, "stride": 0.03, "planner": "preview"},
                      com_offset=tuple(model.com(PLATFORM.home_pose())))
    balance = Balance(PLATFORM, walking.plan.com_height, walking.robot.com_offset, params=BalanceParams(**OFF),
                      com_inputs=("lqi.com",))
    state = _state(balance, walking, [Variable(f"lqi.com.{a}", "m", "test CoM correction") for a in "xy"])
    state["lqi.com.x"], state["lqi.com.y"] = com_shift
    balance.step(state)
    q = np.array(PLATFORM.home_pose())
    for name in LEG_JOINTS:
        q[PLATFORM.joint_names.index(name)] = state[f"joint.{name}.ref"]
    return np.array([model.foot_pose(side, q)[1] for side in ("left", "right")])


def test_the_stabilizer_adds_the_lqi_correction_to_the_planned_com():
    """``lqi.com.x/y`` = (10, −5) mm moves the pelvis by it over both feet: the soles move back by it in the
    pelvis frame (home-pose pelvis orientation, so the two frames are parallel)."""
    moved = _feet_in_pelvis((0.01, -0.005)) - _feet_in_pelvis((0.0, 0.0))
    np.testing.assert_allclose(moved[:, :2], [[-0.01, 0.005], [-0.01, 0.005]], atol=1e-6)
    np.testing.assert_allclose(moved[:, 2], 0.0, atol=1e-6)


@pytest.mark.parametrize("overrides, message", [
    (["script.stabilize=false", "script.controllers.lqi.enabled=true"],
     "script.controllers.lqi: needs the stabilizer"),
    (["script.controllers.lqi.r=0"], "script.controllers.lqi.r: 0.0 is outside"),
    (["script.controllers.zmp_adjust.iterations=11"],
     "script.controllers.zmp_adjust.iterations: 11 is outside [0, 10]"),
], ids=["lqi-without-stabilizer", "lqi-r-zero", "too-many-filter-passes"])
def test_bad_controller_settings_are_rejected_before_the_driver_opens(tmp_path, capsys, overrides, message):
    sets = [arg for item in overrides for arg in ("--set", item)]
    status = main(["run", "configs/mini_hubo_mujoco.yaml", "walk", *sets, "--out", str(tmp_path / "out")])
    error = capsys.readouterr().err
    assert status == 2 and message in error, error
    assert not (tmp_path / "out").exists()
