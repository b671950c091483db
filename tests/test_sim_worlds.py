"""Both physics worlds, every platform: standing, F/T against contact truth, weight, IMU at rest.

Each (simulator, platform) pair stands 10 s (simulated) in the home pose, then
leans on its ankles (1 s ramp) and settles for 1.5 s; the measurements are taken once per pair and
checked by the tests below.
"""

from __future__ import annotations

import importlib
import pkgutil
import time
from dataclasses import dataclass

import numpy as np
import pytest

import conductor_platforms
from conductor.platform import Platform
from conductor_algorithms.zmp import combined_zmp
from conductor_drivers.sim.mujoco_world import MujocoWorld
from conductor_drivers.sim.pybullet_world import PybulletWorld

SIMULATORS = {"mujoco": MujocoWorld, "pybullet": PybulletWorld}
STAND_TIME = 10.0  # [s] simulated
LEAN = 0.04  # ankle pitch and roll offset of the lean [rad]
LEAN_SETTLE = 1.5  # [s] simulated, after a 1 s ramp


def discover_platforms() -> dict[str, Platform]:
    """Every ``PLATFORM`` exported by a module of ``conductor_platforms``."""
    found = {}
    for info in pkgutil.iter_modules(conductor_platforms.__path__):
        platform = getattr(importlib.import_module(f"conductor_platforms.{info.name}"), "PLATFORM", None)
        if isinstance(platform, Platform):
            found[platform.name] = platform
    return found


PLATFORMS = discover_platforms()


@dataclass
class Sample:
    """What a world reported at one instant."""

    zmp_ft: np.ndarray
    zmp_truth: np.ndarray
    ft_fz_sum: float
    base_z: float
    tilt: float


@dataclass
class StandRun:
    """Measurements of one (simulator, platform) stand-and-lean run."""

    platform: Platform
    mass: float
    stand: list[Sample]  # one per simulated second of standing
    lean: Sample
    imu_acc: np.ndarray
    imu_gyro: np.ndarray
    cpu_seconds: float  # CPU time of the 10 s stand


def sample(world, platform: Platform) -> Sample:
    """ZMP from the ankle F/T (``conductor_algorithms.zmp``) and the truth, weight, base pose."""
    truth = world.truth()
    feet = (platform.foot("left"), platform.foot("right"))
    wrenches = [world.wrench(f.ft_sensor) for f in feet]
    poses = list(zip(truth.foot_rotations, truth.foot_positions))
    zmp = combined_zmp(wrenches, poses, [f.ft_height for f in feet], threshold=1.0)
    roll, pitch, _ = truth.base_rpy
    return Sample(zmp, truth.zmp, float(sum(w[2] for w in wrenches)), float(truth.base_position[2]),
                  float(np.hypot(roll, pitch)))


PAIRS = [(s, p) for s in SIMULATORS for p in PLATFORMS]


@pytest.fixture(scope="module", params=PAIRS, ids=[f"{s}-{p}" for s, p in PAIRS])
def run(request) -> StandRun:
    simulator, name = request.param
    platform = PLATFORMS[name]
    world = SIMULATORS[simulator](platform)
    try:
        stand = []
        start = time.process_time()
        for _ in range(int(STAND_TIME)):
            world.advance(1.0)
            stand.append(sample(world, platform))
        cpu = time.process_time() - start
        _, gyro, acc = world.imu(platform.sensors_of("imu")[0].name)
        home, lean = np.array(platform.home_pose()), np.zeros(len(platform.joints))
        for side in "LR":  # a lean the closed chain feet-legs-pelvis can follow
            lean[platform.joint_names.index(f"{side}AP")] = LEAN
            lean[platform.joint_names.index(f"{side}AR")] = LEAN
            lean[platform.joint_names.index(f"{side}HR")] = -LEAN
        for k in range(1, 51):  # a 1 s ramp, as a controller would command it
            world.set_targets(home + lean * k / 50)
            world.advance(0.02)
        world.advance(LEAN_SETTLE)
        return StandRun(platform, world.mass, stand, sample(world, platform), acc, gyro, cpu)
    finally:
        world.close()


def test_simulated_mass_is_the_platform_mass(run):
    assert run.mass == pytest.approx(run.platform.mass, rel=1e-3)


def test_stands_ten_seconds_without_falling(run):
    home = run.platform.home_base_height
    for k, s in enumerate(run.stand):
        assert abs(s.base_z - home) < 0.02 * home, f"t={k + 1} s: pelvis at {s.base_z:.4f} m, home {home:.4f} m"
        assert s.tilt < 0.03, f"t={k + 1} s: trunk tilt {s.tilt:.4f} rad"


def test_ft_zmp_matches_contact_zmp(run):
    for s in run.stand[-3:] + [run.lean]:
        error = np.linalg.norm(s.zmp_ft - s.zmp_truth)
        assert error < 0.005, f"F/T ZMP {s.zmp_ft} vs contact ZMP {s.zmp_truth}: {1000 * error:.2f} mm"


def test_lean_moves_the_zmp(run):
    # The F/T comparison above is only meaningful if the ZMP actually moved. With
    # the feet held by the ground, positive ankle pitch and roll turn the shins
    # back and to the left (hip roll keeps the pelvis level): the CoM, hence the
    # ZMP, moves to -x and +y.
    shift = run.lean.zmp_truth - run.stand[-1].zmp_truth
    assert shift[0] < -0.002 and shift[1] > 0.002, f"lean moved the contact ZMP by {shift} m"


def test_ft_sums_to_the_weight(run):
    weight = run.mass * 9.81
    for s in run.stand[-3:]:
        # The sensors do not weigh the foot plates below them: a few % at most.
        assert s.ft_fz_sum == pytest.approx(weight, rel=0.05)
        assert s.ft_fz_sum < weight


def test_imu_at_rest_reads_gravity_up(run):
    assert np.linalg.norm(run.imu_gyro) < 0.01
    assert run.imu_acc[2] == pytest.approx(9.81, rel=0.01)
    assert np.linalg.norm(run.imu_acc[:2]) < 0.3
