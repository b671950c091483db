"""Driver-contract cases of the hubo_can driver against the emulated boards (first-order or physics)."""

from __future__ import annotations

import contextlib

from driver_contract import DriverCase, Rig
from hubo_can_fixtures import running_emulator

from conductor.driver import DriverContext
from conductor.runtime import load_platform
from conductor.world import World
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.emulator.physics_setup import make_backend


def hubo_can_case(platform_name: str, physics: str = "none") -> DriverCase:
    """The hubo_can driver on the in-process emulator, lockstep, 5 ms; joints first-order or physics.

    The device side is the joint targets the emulated boards' references set.
    """

    @contextlib.contextmanager
    def make(safe_mode: str):
        platform = load_platform(platform_name)
        backend = make_backend(platform, physics, World(), 1000.0)
        try:
            with running_emulator(platform_name, backend=backend) as robot:
                context = DriverContext(period=0.005, lockstep=True, safe_mode=safe_mode)
                options = HuboCanOptions(interface="virtual", channels=robot.channels)
                driver = HuboCanDriver(robot.platform, options, context)
                yield Rig(driver, lambda: robot.emulator.boards.joints.targets.copy())
        finally:
            backend.close()

    return DriverCase(id=f"hubo_can-{platform_name}-{physics}", make=make)


CASES = [hubo_can_case("drc_hubo"), hubo_can_case("hubo2"), hubo_can_case("drc_hubo", "mujoco"),
         hubo_can_case("hubo2", "pybullet")]
