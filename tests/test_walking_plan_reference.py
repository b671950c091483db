"""The vectorized preview planner reproduces the per-sample loop it replaced (``preview_reference.py``).

The walks are the walking script's own 20-step defaults for each robot (``scripts/walk.py``'s
``build()`` resolves them with ``conductor_algorithms.walk_setup.plan_for``): the CoM of the
whole plan stays within 1e-9 m of the plan made with the reference gains and loop.
"""

from __future__ import annotations

import numpy as np
import pytest
from preview_reference import reference_gains, reference_plan
from scipy.linalg import solve_discrete_are

from conductor.runtime import load_platform
from conductor.world import Terrain
from conductor_algorithms import preview
from conductor_algorithms.lti import run_recursion, solve_dare
from conductor_algorithms.preview import PreviewParams, preview_gains, preview_plan
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_setup import WalkSettings, plan_for

#: Largest CoM difference to the reference plan [m].
COM_TOLERANCE = 1e-9


def _script_walk(platform_name: str, planner: str):
    """The walking script's default 20-step walk for the platform, its robot and the flat ground."""
    platform = load_platform(platform_name)
    walk, offset = plan_for(WalkSettings(steps=20, planner=planner), platform, Terrain(), platform.control_rate,
                            ramp_time=0.5)
    return walk, WalkingRobot.from_platform(platform, offset, platform.control_rate)


@pytest.mark.parametrize("platform_name", ["mini_hubo", "drc_hubo"])
@pytest.mark.parametrize("planner", ["preview", "combined"])
def test_plan_com_equals_the_per_sample_reference(monkeypatch, platform_name, planner):
    walk, robot = _script_walk(platform_name, planner)
    plan = plan_walk(walk, robot, Terrain())
    assert len(plan) > 3000 and plan.n_steps == 21
    monkeypatch.setattr(preview, "preview_gains", reference_gains)
    monkeypatch.setattr(preview, "preview_plan", reference_plan)
    reference = plan_walk(walk, robot, Terrain())
    assert np.max(np.abs(plan.com - reference.com)) <= COM_TOLERANCE
    assert np.max(np.abs(plan.joints - reference.joints)) <= 1e-8
    assert np.ptp(plan.com[:, 0]) > 10 * walk.stride  # the walk went somewhere


@pytest.mark.parametrize("dt,com_height,params", [
    (0.005, 0.23, PreviewParams()),
    (0.005, 0.67, PreviewParams()),
    (0.01, 0.5, PreviewParams(qx=1e-4, r=1e-5, horizon=1.0)),
    (0.001, 0.8, PreviewParams(horizon=0.4)),
])
def test_gains_and_offline_plan_equal_the_reference(dt, com_height, params):
    gains, ref_gains = preview_gains(dt, com_height, params), reference_gains(dt, com_height, params)
    assert gains.gi == pytest.approx(ref_gains.gi, rel=1e-9)
    np.testing.assert_allclose(gains.gx, ref_gains.gx, rtol=1e-9)
    np.testing.assert_allclose(gains.gp, ref_gains.gp, rtol=1e-9, atol=1e-9 * abs(ref_gains.gp[0]))
    rng = np.random.default_rng(3)
    zmp = 0.1 + np.cumsum(rng.normal(scale=0.002, size=(int(3.0 / dt), 2)), axis=0)  # starts off the origin
    start = np.array([[0.12, 0.08], [0.05, -0.02], [0.0, 0.3]])
    np.testing.assert_allclose(preview_plan(zmp, gains, start), reference_plan(zmp, gains, start), rtol=0, atol=1e-9)
    np.testing.assert_allclose(preview_plan(zmp[:, 1], gains), reference_plan(zmp[:, 1], gains), rtol=0, atol=1e-9)


def test_recursion_matches_the_loop_even_for_a_defective_matrix():
    """Schur-basis filters equal ``s(k+1) = M s(k) + G u(k)`` step by step; a Jordan block is no special case."""
    rng = np.random.default_rng(5)
    for m in (rng.normal(size=(4, 4)) / 3.0, np.array([[0.9, 1.0, 0.0], [0.0, 0.9, 1.0], [0.0, 0.0, 0.9]])):
        p = len(m)
        gain, inputs, initial = rng.normal(size=(p, 2)), rng.normal(size=(2, 3, 60)), rng.normal(size=(p, 3))
        states = [initial]
        for k in range(60):
            states.append(m @ states[-1] + gain @ inputs[:, :, k])
        np.testing.assert_allclose(run_recursion(m, gain, inputs, initial), np.stack(states, axis=-1), atol=1e-10)


def test_doubling_riccati_solution_satisfies_the_dare():
    rng = np.random.default_rng(11)
    a = np.eye(4) + 0.05 * rng.normal(size=(4, 4))
    b, q, r = rng.normal(size=(4, 1)), np.diag([1.0, 0.0, 0.1, 0.0]), np.array([[1e-3]])
    p = solve_dare(a, b, q, r)
    residual = a.T @ p @ a - p - a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a) + q
    assert np.max(np.abs(residual)) <= 1e-9 * np.max(np.abs(p))
    np.testing.assert_allclose(p, solve_discrete_are(a, b, q, r), rtol=1e-7, atol=1e-9 * np.max(np.abs(p)))
    with pytest.raises(ValueError, match="no convergence"):
        solve_dare(np.diag([2.0, 1.0]), np.array([[1.0], [0.0]]), np.eye(2), np.eye(1))  # second mode unreachable
