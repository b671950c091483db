"""The walk figures' building blocks: the multibody ZMP (planned and on simulator truth) and the margin shares."""

from __future__ import annotations

import numpy as np
import pytest
from test_sim_world_features import MINI, SIMULATORS

from conductor.disturbances import Push
from conductor.model import RobotModel
from conductor.world import World
from conductor_algorithms.multibody_zmp import planned_multibody_zmp, zmp_from_momentum
from conductor_algorithms.walk_metrics import margin_figures
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_setup import WalkSettings, plan_for


def test_planned_multibody_zmp_is_the_com_when_standing_and_not_the_cart_table_zmp_when_walking():
    """Standing, the multibody ZMP is under the whole-body CoM; walking, the legs' mass moves it off the
    cart-table ZMP of the planned CoM by millimetres (the §5.2 effect), never by centimetres on Mini-Hubo."""
    for steps in (0, 4):
        walk, offset = plan_for(WalkSettings(steps=steps), MINI, None, 200.0, 0.5)
        plan = plan_walk(walk, WalkingRobot.from_platform(MINI, offset, 200.0))
        zmp = planned_multibody_zmp(plan, MINI)
        error = np.linalg.norm(zmp - plan.planned_zmp(), axis=1)
        if steps == 0:
            model = RobotModel(MINI)
            q = np.array(MINI.home_pose())
            for j, name in enumerate(plan.joint_names):
                q[MINI.joint_names.index(name)] = plan.joints[0, j]
            com = model.com(q, plan.pelvis[0])
            assert np.allclose(zmp[5:-5], com[:2], atol=1e-6)
        else:
            assert 0.002 < np.nanmax(error) < 0.02


@pytest.mark.parametrize("simulator", list(SIMULATORS))
def test_true_multibody_zmp_agrees_with_the_contact_cop(simulator):
    """Newton–Euler on the simulator's true momentum gives the contact centre of pressure, to millimetres,
    standing and after a small sideways push (both feet flat on the ground; not while the push acts,
    when the momentum's rate includes it)."""
    world = SIMULATORS[simulator](MINI, World(pushes=[Push(time=0.5, velocity_change=[0.0, 0.05, 0.0])]))
    rows = []
    try:
        for _ in range(300):
            world.advance(0.005)
            t = world.truth()
            rows.append((world.time, *t.com, *t.com_velocity, *t.angular_momentum, *t.zmp,
                         float(np.mean(t.foot_positions[:, 2]))))
    finally:
        world.close()
    a = np.array(rows)
    zmp = zmp_from_momentum(a[:, 0], a[:, 1:4], world.mass * a[:, 4:7], a[:, 7:10], world.mass, a[:, 12])
    error = np.linalg.norm(zmp - a[:, 10:12], axis=1)
    quiet = (np.abs(a[:, 0] - 0.55) > 0.06) & (a[:, 0] > 0.02) & (a[:, 0] < a[-1, 0] - 0.01)
    assert np.median(error[quiet]) < 0.001 and np.max(error[quiet]) < 0.005
    assert np.max(error[~quiet & (a[:, 0] > 0.02)]) > 0.005  # the push shows, so the check can fail


def test_margin_shares():
    margin = np.array([0.02, 0.004, -0.001, 0.01, -np.inf])
    figures = margin_figures(margin, "zmp")
    assert figures["zmp_inside_pct"] == pytest.approx(60.0)
    assert figures["zmp_near_edge_pct"] == pytest.approx(60.0)  # 0.004, -0.001 and -inf
