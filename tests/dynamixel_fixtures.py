"""Pytest fixtures for the Dynamixel emulator and bus.

Registered for every test module by ``tests/conftest.py`` (``pytest_plugins``). Every
emulator is stopped at teardown and must not have failed on any packet.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from conductor_drivers.dynamixel.backends import ServoBackend
from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.emulator import DynamixelEmulator, EmulatorConfig
from conductor_drivers.dynamixel.physics_setup import physics_emulator
from conductor_drivers.dynamixel.port import Port, open_serial
from conductor_drivers.dynamixel.timing import BusTiming

#: Allowance per transaction in tests: the machine is shared, threads get descheduled.
TEST_LATENCY = 0.05


def _started_emulators(build: Callable[..., DynamixelEmulator]):
    """Fixture body: yield a factory of started emulators; stop them and check they never failed."""
    started: list[DynamixelEmulator] = []

    def make(*args, **kwargs) -> DynamixelEmulator:
        emu = build(*args, **kwargs)
        emu.start()
        started.append(emu)
        return emu

    yield make
    for emu in started:
        emu.stop()
    for emu in started:
        assert not emu.failures, f"emulator {emu.port} failed: {emu.failures!r}"


@pytest.fixture
def emulator() -> Callable[..., DynamixelEmulator]:
    """Factory: ``emulator(protocol=2, ids=(1, 2), backend=..., **config)`` → a started emulator."""

    def build(backend: ServoBackend | None = None, **config) -> DynamixelEmulator:
        return DynamixelEmulator(EmulatorConfig(**config), backend=backend)

    yield from _started_emulators(build)


@pytest.fixture
def bus_for() -> Callable[..., DynamixelBus]:
    """Factory: ``bus_for(emu, retries=2, latency=TEST_LATENCY)`` → a bus on the emulator's port."""
    opened = []

    def make(emu: DynamixelEmulator, retries: int = 2, latency: float = TEST_LATENCY, **bus) -> DynamixelBus:
        cfg = emu.config
        ser = open_serial(emu.port, cfg.baud)
        opened.append(ser)
        timing = BusTiming(cfg.baud, return_delay=cfg.return_delay_us * 1e-6, latency=latency)
        return DynamixelBus(Port(ser), cfg.protocol, timing, retries=retries, **bus)

    yield make
    for ser in opened:
        ser.close()


@pytest.fixture
def physics_chain():
    """Factory of started lockstep MuJoCo-backed emulators of Mini-Hubo (100 Hz ticks); stopped at teardown."""

    def build(variant: str = "rx28", **kw) -> DynamixelEmulator:
        return physics_emulator("mujoco", "mini_hubo", variant=variant, lockstep=True, rate=100.0,
                                model_wire_time=False, **kw)

    yield from _started_emulators(build)
