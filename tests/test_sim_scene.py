"""Terrain and friction in both physics worlds (on Mini-Hubo, the lightest robot; the camera: test_camera_render.py)."""

from __future__ import annotations

import numpy as np
import pytest
from test_sim_worlds import PLATFORMS, SIMULATORS

from conductor.rotations import rpy_from_quat
from conductor.world import Box, Stairs, Terrain, World

pytestmark = pytest.mark.skipif("mini_hubo" not in PLATFORMS, reason="platform mini_hubo is not present")

TERRAINS = {
    "stairs": Terrain(kind="stairs", stairs=Stairs(steps=3, rise=0.03, run=0.2, landing=0.4, start_x=0.4)),
    "boxes": Terrain(kind="boxes", boxes=[Box(x=0.5, y=0.3, length=0.2, width=0.2, height=0.07),
                                          Box(x=-0.4, y=0.0, length=0.1, width=0.5, height=0.015)]),
    "slope_up": Terrain(kind="slope", slope_deg=8.0, slope_start_x=0.4),
    "slope_down": Terrain(kind="slope", slope_deg=-6.0, slope_start_x=-0.5),
}
#: Probe points, none on an edge of the terrains above.
PROBES = [(x, y) for x in (-1.0, -0.7, -0.4, 0.0, 0.3, 0.5, 0.7, 1.1, 1.7, 2.5) for y in (0.0, 0.3)]


@pytest.fixture(params=list(SIMULATORS))
def make_world(request):
    worlds = []

    def make(world: World | None = None):
        worlds.append(SIMULATORS[request.param](PLATFORMS["mini_hubo"], world))
        return worlds[-1]

    yield make
    for w in worlds:
        w.close()


@pytest.mark.parametrize("terrain", list(TERRAINS))
def test_ray_measures_the_configured_terrain(make_world, terrain):
    spec = TERRAINS[terrain]
    world = make_world(World(terrain=spec))
    measured = np.array([world.ground_height(x, y) for x, y in PROBES])
    expected = np.array([spec.height_at(x, y) for x, y in PROBES])
    assert np.ptp(expected) > 0.01  # the probes do see the relief
    np.testing.assert_allclose(measured, expected, atol=1e-4)


def test_robot_stands_on_a_box(make_world):
    height = 0.05
    terrain = Terrain(kind="boxes", boxes=[Box(x=0.0, y=0.0, length=0.4, width=0.4, height=height)])
    world = make_world(World(terrain=terrain))
    world.advance(2.0)
    truth = world.truth()
    # The soles rest on the box top, at the configured height (contact penetration aside).
    np.testing.assert_allclose(truth.foot_positions[:, 2], height, atol=0.002)
    assert sum(truth.foot_contact) == pytest.approx(world.mass * 9.81, rel=0.05)


def slide_on_slope(make_world, friction: float, degrees: float = 5.0, duration: float = 2.0) -> float:
    """How far the pelvis moves [m] in ``duration`` standing on an incline of ``friction``."""
    terrain = Terrain(kind="slope", slope_deg=degrees, slope_start_x=-2.0, friction=friction)
    world = make_world(World(terrain=terrain))
    start = world.truth().base_position
    world.advance(duration)
    return float(np.linalg.norm(world.truth().base_position - start))


def test_friction_holds_on_a_slope_and_low_friction_slides(make_world):
    theta, mu, t = np.radians(5.0), 0.03, 2.0  # tan 5° ≈ 0.087 > μ: the robot must slide
    assert slide_on_slope(make_world, friction=1.0, duration=t) < 0.01
    # Sliding block: s = g (sin θ − μ cos θ) t² / 2 ≈ 1.12 m.
    expected = 0.5 * 9.81 * (np.sin(theta) - mu * np.cos(theta)) * t * t
    assert slide_on_slope(make_world, friction=mu, duration=t) == pytest.approx(expected, rel=0.3)


def test_torque_off_collapses_and_torque_on_holds(make_world):
    limp, stiff = make_world(), make_world()
    limp.set_torque_enabled(np.zeros(len(limp.platform.joints), dtype=bool))
    limp.advance(1.5)
    stiff.advance(1.5)
    home = limp.platform.home_base_height
    assert limp.truth().base_position[2] < 0.8 * home
    assert stiff.truth().base_position[2] > 0.98 * home
    _, _, tau = limp.joint_state()
    assert np.all(tau == 0.0)


def test_imu_orientation_matches_the_truth(make_world):
    world = make_world()
    targets = np.array(world.platform.home_pose())
    for side in "LR":
        targets[world.platform.joint_names.index(f"{side}AP")] += 0.05
    world.set_targets(targets)
    world.advance(1.0)
    quat, _, _ = world.imu(world.platform.sensors_of("imu")[0].name)
    np.testing.assert_allclose(rpy_from_quat(quat), world.truth().base_rpy, atol=1e-6)
    assert world.truth().base_rpy[1] < -0.02  # the lean did tilt the pelvis
