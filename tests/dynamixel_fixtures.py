"""Pytest fixtures for the Dynamixel emulator and bus.

Two routes to an emulated chain: the pty server (``emulator``, ``bus_for``,
``physics_chain``: integration, real wire timing) and the in-memory link on a fake
clock (``chain_bus``: deterministic unit tests of retries, resync and fault paths,
no pty, thread or sleep). Registered for every test module by ``tests/conftest.py``
(``pytest_plugins``). Every pty emulator is stopped at teardown and must not have
failed on any packet.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from conductor.config import load_config
from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.emulator.backend import ServoJoints
from conductor_drivers.dynamixel.emulator.chain import EmulatorConfig, ServoChain
from conductor_drivers.dynamixel.emulator.link import ChainLink
from conductor_drivers.dynamixel.emulator.physics_setup import physics_emulator
from conductor_drivers.dynamixel.emulator.server import DynamixelEmulator
from conductor_drivers.dynamixel.link import ByteLink, SerialLink, open_serial
from conductor_drivers.dynamixel.timing import BusTiming
from conductor_drivers.emulation.clock import FakeClock

ROOT = Path(__file__).resolve().parents[1]
#: Allowance per transaction in tests: the machine is shared, threads get descheduled.
TEST_LATENCY = 0.05
#: Allowance per transaction on the fake clock, where time passes only as modeled: a real adapter's.
FAKE_LATENCY = 0.002


def tick_time(variant: str, adapter=None, ticks: int = 50) -> float:
    """Seconds per driver tick (read + write) of Mini-Hubo's ``variant`` on the in-memory chain behind ``adapter``.

    On the fake clock: the wire, the servos' return delays and the USB-serial
    adapter model (:class:`~conductor_drivers.dynamixel.emulator.adapter.UsbSerialAdapter`,
    None for none), no host CPU time. Used by ``tests/test_dynamixel_adapter.py``
    and ``bench/dynamixel.py``.
    """
    import numpy as np

    from conductor.driver import DriverContext
    from conductor.runtime import load_platform
    from conductor.state import Schema, State
    from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
    from conductor_platforms.dynamixel_tables import hardware_of

    platform = load_platform("mini_hubo")
    table = hardware_of(platform).table(variant)
    config = EmulatorConfig(protocol=table.protocol, ids=tuple(s.id for s in table.servos),
                            model=table.servos[0].model, sensor_nodes={100: "ft", 101: "ft", 102: "imu"})
    link = ChainLink(ServoChain.from_config(config), adapter=adapter)
    driver = DynamixelDriver(platform, DynamixelOptions(port="memory", variant=variant, latency_ms=20),
                             DriverContext(0.01, False))
    driver._open_link = lambda: link
    state = State(Schema.for_platform(platform))
    driver.configure()
    try:
        driver.activate()
        driver.read(state)
        state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), driver.lower, driver.upper))
        start = link.clock.now()
        for _ in range(ticks):
            driver.read(state)
            driver.write(state)
        elapsed = link.clock.now() - start
        if driver.metrics()["timeouts"]:
            raise AssertionError(f"{variant} behind {adapter}: {driver.metrics()['timeouts']} timeouts")
    finally:
        driver.close()
    return elapsed / ticks


def bus_on(link: ByteLink, config: EmulatorConfig, retries: int, latency: float, **bus) -> DynamixelBus:
    """A bus on ``link`` timed for the chain ``config`` describes."""
    timing = BusTiming(config.baud, return_delay=config.return_delay_us * 1e-6, latency=latency)
    return DynamixelBus(link, config.protocol, timing, retries=retries, **bus)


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

    def build(backend: ServoJoints | None = None, **config) -> DynamixelEmulator:
        return DynamixelEmulator(EmulatorConfig(**config), backend=backend)

    yield from _started_emulators(build)


@pytest.fixture
def bus_for() -> Callable[..., DynamixelBus]:
    """Factory: ``bus_for(emu, retries=2, latency=TEST_LATENCY)`` → a bus on the emulator's port."""
    opened = []

    def make(emu: DynamixelEmulator, retries: int = 2, latency: float = TEST_LATENCY, **bus) -> DynamixelBus:
        ser = open_serial(emu.port, emu.config.baud)
        opened.append(ser)
        return bus_on(SerialLink(ser), emu.config, retries, latency, **bus)

    yield make
    for ser in opened:
        ser.close()


@pytest.fixture
def physics_chain():
    """Factory of started lockstep MuJoCo-backed emulators of Mini-Hubo; stopped at teardown.

    ``physics_chain(variant="rx28", rate=None, **kw)``: a lockstep tick is ``rate`` [Hz], by default the
    ``loop.rate`` of ``configs/mini_hubo_<variant>.yaml``, as ``conductor emulate dynamixel --config`` takes it.
    """

    def build(variant: str = "rx28", rate: float | None = None, **kw) -> DynamixelEmulator:
        return physics_emulator("mujoco", "mini_hubo", variant=variant, lockstep=True,
                                rate=rate or config_rate(variant), model_wire_time=False, **kw)

    yield from _started_emulators(build)


def config_rate(variant: str) -> float:
    """``loop.rate`` of ``configs/mini_hubo_<variant>.yaml`` [Hz]."""
    return float(load_config(ROOT / "configs" / f"mini_hubo_{variant}.yaml").loop.rate)


@pytest.fixture
def chain_bus() -> Callable[..., DynamixelBus]:
    """Factory: ``chain_bus(retries=2, latency=FAKE_LATENCY, backend=None, clock=None, hardware_error_address=None,
    **config)`` → a bus
    on an in-memory chain (:class:`ChainLink` on a :class:`FakeClock`); the chain is ``bus.link.chain``."""

    def make(retries: int = 2, latency: float = FAKE_LATENCY, backend: ServoJoints | None = None,
             clock: FakeClock | None = None, hardware_error_address: int | None = None, **config) -> DynamixelBus:
        cfg = EmulatorConfig(**config)
        clock = clock or FakeClock()
        link = ChainLink(ServoChain.from_config(cfg, backend, now=clock.now()), clock)
        return bus_on(link, cfg, retries, latency, hardware_error_address=hardware_error_address)

    return make
