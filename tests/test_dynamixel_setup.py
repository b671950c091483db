"""Configure against servos as they come: status return levels 0, 1 and 2, factory return delays.

A factory RX-28 answers 500 µs after an instruction (Return Delay Time 250)
and at status return level 2; a chain set up by another tool may answer READs
only (level 1: no reply to WRITEs) or PINGs only (level 0). The driver reads
each device's level at configure, times its replies for the delay the device
has until it set the one configured, reads every value it writes back, and
refuses by id what it cannot use. In-memory chain on a fake clock.
"""

from __future__ import annotations

import numpy as np
import pytest

from conductor.driver import DriverContext
from conductor.errors import DriverError
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
from conductor_drivers.dynamixel.emulator.chain import EmulatorConfig, ServoChain
from conductor_drivers.dynamixel.emulator.link import ChainLink
from conductor_platforms.dynamixel_tables import hardware_of

PLATFORM = load_platform("mini_hubo")
NODES = {100: "ft", 101: "ft", 102: "imu"}
FACTORY_DELAY_US = 500.0  # Return Delay Time 250 × 2 µs


def chain_driver(variant="rx28", return_delay_us=0.0, levels=None, lockstep=True, torque_on=(), **options):
    """A driver on an in-memory chain whose devices start with ``return_delay_us`` and ``levels`` (id → level)."""
    table = hardware_of(PLATFORM).table(variant)
    config = EmulatorConfig(protocol=table.protocol, ids=tuple(s.id for s in table.servos),
                            model=table.servos[0].model, sensor_nodes=NODES, return_delay_us=return_delay_us)
    chain = ServoChain.from_config(config)
    for device_id, level in (levels or {}).items():
        chain.by_id[device_id].set_raw("status_return_level", level)
    for device_id in torque_on:
        chain.by_id[device_id].set_raw("torque_enable", 1)
    link = ChainLink(chain)
    driver = DynamixelDriver(PLATFORM, DynamixelOptions(port="memory", variant=variant, **options),
                             DriverContext(0.01, lockstep))
    driver._open_link = lambda: link
    return driver, chain


def ticks(driver, n: int) -> None:
    state = State(Schema.for_platform(PLATFORM))
    driver.read(state)
    state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), driver.lower, driver.upper))
    for _ in range(n):
        driver.write(state)
        driver.read(state)


def delays(chain) -> set[float]:
    return {round(d.return_delay * 1e6, 3) for d in chain.devices}


@pytest.mark.parametrize("variant", ["rx28", "xm430"])
def test_factory_return_delay_is_set_even_with_a_tight_allowance(variant):
    driver, chain = chain_driver(variant, FACTORY_DELAY_US, latency_ms=0.2, lockstep=False)
    driver.configure()
    assert delays(chain) == {0.0}
    driver.activate()
    ticks(driver, 5)
    assert driver.metrics()["timeouts"] == 0
    driver.close()


def test_level_1_devices_are_configured_without_waiting_for_write_replies():
    level_1 = {3: 1, 7: 1, 100: 1, 102: 1}
    driver, chain = chain_driver(return_delay_us=FACTORY_DELAY_US, levels=level_1)
    driver.configure()
    assert delays(chain) == {0.0}  # written to every device, checked by reading it back
    assert {i: driver.bus.level_of(i) for i in level_1} == level_1 and driver.bus.level_of(4) == 2
    driver.activate()
    ticks(driver, 5)
    assert driver.metrics()["timeouts"] == 0 and driver.metrics()["retries"] == 0
    driver.close()


def test_level_0_is_refused_naming_the_servo_and_the_option():
    driver, _ = chain_driver(levels={7: 0, 101: 0})
    with pytest.raises(DriverError) as info:
        driver.configure()
    driver.close()
    fault = info.value
    assert (fault.kind, fault.device, fault.ids, fault.joints) == ("setup", "servos 7, 101", (7, 101), ("LHY",))
    assert "status return level 0: it answers PING only" in fault.what
    assert "driver.options.set_status_return_level=true" in fault.hint and "RX-28 16" in fault.hint


def test_level_0_is_raised_to_2_when_the_option_allows_it():
    driver, chain = chain_driver(levels={7: 0, 101: 0}, set_status_return_level=True)
    driver.configure()
    assert chain.by_id[7].status_return_level == 2 and chain.by_id[101].status_return_level == 2
    driver.activate()
    ticks(driver, 3)
    driver.close()


def test_a_return_delay_that_does_not_take_is_refused_by_id():
    # X-series EEPROM refuses writes while torque is on; at level 1 the refusal is not even answered
    driver, chain = chain_driver("xm430", FACTORY_DELAY_US, levels={9: 1}, torque_on=(9,))
    with pytest.raises(DriverError) as info:
        driver.configure()
    driver.close()
    fault = info.value
    assert (fault.kind, fault.ids, fault.joints) == ("setup", (9,), ("LHP",))
    assert fault.what == "cannot be set up: return delay stays at 9: 500 µs after writing 0 µs"
    assert "X-series: torque off" in fault.hint
