"""Driver-contract cases of the Dynamixel driver against the physics-backed emulator."""

from __future__ import annotations

import contextlib

from driver_contract import DriverCase

from conductor.driver import DriverContext
from conductor.runtime import load_platform
from conductor.world import World
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
from conductor_drivers.dynamixel.physics_setup import physics_emulator


def dynamixel_case(variant: str, model_wire_time: bool = False) -> DriverCase:
    """Mini-Hubo's ``variant`` servo table on an emulated bus driving MuJoCo in lockstep (5 ms ticks)."""

    @contextlib.contextmanager
    def make(safe_mode: str):
        emu = physics_emulator("mujoco", "mini_hubo", variant=variant, lockstep=True, rate=200.0,
                               model_wire_time=model_wire_time)
        emu.start()
        try:
            ctx = DriverContext(period=0.005, lockstep=True, world=World(), safe_mode=safe_mode)
            options = DynamixelOptions(port=emu.port, variant=variant, latency_ms=50.0)
            yield DynamixelDriver(load_platform("mini_hubo"), options, ctx)
        finally:
            emu.stop()
        assert not emu.failures, f"emulator failed: {emu.failures!r}"

    return DriverCase(id=f"dynamixel-{variant}-mini_hubo", make=make)


CASES = [dynamixel_case("rx28"), dynamixel_case("xm430")]
