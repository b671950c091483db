"""Driver-contract cases of the Dynamixel driver against the physics-backed emulator."""

from __future__ import annotations

import contextlib

import numpy as np
from driver_contract import DriverCase, Rig

from conductor.driver import DriverContext
from conductor.runtime import load_platform
from conductor.world import World
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
from conductor_drivers.dynamixel.emulator.physics_setup import physics_emulator
from conductor_drivers.dynamixel.emulator.server import DynamixelEmulator


def goal_targets(emu: DynamixelEmulator) -> np.ndarray:
    """The joint angles [rad] the emulated servos' goal-position registers hold (the emulator's own joint map)."""
    servo_map = emu.backend.map
    q = np.empty(len(servo_map.index))
    for servo_id, k in servo_map.index.items():
        device = emu.device(servo_id)
        angle = device.table["goal_position"].to_si(device.raw("goal_position"))
        q[k] = servo_map.direction[k] * (angle - servo_map.offset[k])
    return q


def dynamixel_case(variant: str, model_wire_time: bool = False) -> DriverCase:
    """Mini-Hubo's ``variant`` servo table on an emulated bus driving MuJoCo in lockstep (5 ms ticks).

    The device side is the emulated servos' goal-position registers.
    """

    @contextlib.contextmanager
    def make(safe_mode: str):
        emu = physics_emulator("mujoco", "mini_hubo", variant=variant, lockstep=True, rate=200.0,
                               model_wire_time=model_wire_time)
        emu.start()
        try:
            ctx = DriverContext(period=0.005, lockstep=True, world=World(), safe_mode=safe_mode)
            options = DynamixelOptions(port=emu.port, variant=variant, latency_ms=50.0)
            yield Rig(DynamixelDriver(load_platform("mini_hubo"), options, ctx), lambda: goal_targets(emu))
        finally:
            emu.stop()
        assert not emu.failures, f"emulator failed: {emu.failures!r}"

    return DriverCase(id=f"dynamixel-{variant}-mini_hubo", make=make)


CASES = [dynamixel_case("rx28"), dynamixel_case("xm430")]
