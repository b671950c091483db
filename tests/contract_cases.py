"""Every driver's cases for the one contract suite (``tests/test_driver_contract.py``)."""

from __future__ import annotations

import contextlib

from driver_contract import DriverCase, Rig
from dynamixel_cases import CASES as DYNAMIXEL_CASES
from hubo_can_cases import CASES as HUBO_CAN_CASES

from conductor import registry
from conductor.driver import DriverContext
from conductor.runtime import load_platform
from conductor.world import World


def sim_case(driver_name: str, platform_name: str) -> DriverCase:
    """A simulator driver on flat ground; the device side is the world's PD targets."""

    @contextlib.contextmanager
    def make(safe_mode: str):
        cls = registry.load("driver", driver_name)
        ctx = DriverContext(period=0.005, lockstep=True, world=World(), safe_mode=safe_mode)
        driver = cls(load_platform(platform_name), cls.Options(), ctx)
        yield Rig(driver, lambda: driver.world.pd.targets.copy())

    return DriverCase(id=f"{driver_name}-{platform_name}", make=make)


SIM_CASES = [sim_case(d, p) for d in ("mujoco", "pybullet") for p in ("mini_hubo", "drc_hubo")]
CASES = SIM_CASES + DYNAMIXEL_CASES + HUBO_CAN_CASES
