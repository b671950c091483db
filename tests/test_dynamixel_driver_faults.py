"""The Dynamixel driver's fault paths on the in-memory chain and a fake clock: each fault by its fields.

Deterministic unit tests (no pty, thread or sleep): the driver opens a
:class:`ChainLink` instead of its serial port, the chain is Mini-Hubo's servo
table on first-order servos. The same faults through the pty and the runtime
are in ``test_dynamixel_driver.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from conductor.driver import DriverContext, Phase
from conductor.errors import DriverError
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
from conductor_drivers.dynamixel.emulator.chain import EmulatorConfig, ServoChain
from conductor_drivers.dynamixel.emulator.link import ChainLink
from conductor_platforms.dynamixel_tables import hardware_of

PLATFORM = load_platform("mini_hubo")
NODES = {100: "ft", 101: "ft", 102: "imu"}
EMULATE = "conductor emulate dynamixel --physics mujoco --platform mini_hubo --variant"


def on_chain(variant: str = "rx28", model: str | None = None, safe_mode: str = "hold"):
    """A driver of ``variant`` whose port is an in-memory chain of the table's ids (``model``: another servo)."""
    table = hardware_of(PLATFORM).table(variant)
    config = EmulatorConfig(protocol=table.protocol, ids=tuple(s.id for s in table.servos),
                            model=model or table.servos[0].model, sensor_nodes=NODES)
    link = ChainLink(ServoChain.from_config(config))
    driver = DynamixelDriver(PLATFORM, DynamixelOptions(port="memory", variant=variant, retries=1),
                             DriverContext(0.01, True, safe_mode=safe_mode))
    driver._open_link = lambda: link
    return driver, link.chain


def test_servo_missing_at_configure_is_named_with_what_to_check():
    driver, chain = on_chain()
    chain.faults.remove(3)
    with pytest.raises(DriverError) as info:
        driver.configure()
    driver.close()
    fault = info.value
    assert (fault.kind, fault.device, fault.ids, fault.joints) == ("device_missing", "servo 3", (3,), ("RKN",))
    assert f"{EMULATE} rx28" in fault.hint and "baud rate (1000000)" in fault.hint
    assert fault.fault["joints"] == ["RKN"] and str(fault).startswith("servo 3 (joint RKN): no reply to PING")


def test_wrong_servo_model_is_named():
    driver, _ = on_chain("xm430", model="XL430-W250")
    with pytest.raises(DriverError) as info:
        driver.configure()
    driver.close()
    fault = info.value
    assert fault.kind == "wrong_model" and len(fault.ids) == 22 and "model 1060" in fault.what
    assert "driver.options.variant (xm430)" in fault.hint


def test_port_that_cannot_open_says_how_to_stand_in():
    driver = DynamixelDriver(PLATFORM, DynamixelOptions(port="/dev/nonexistent-conductor"), DriverContext(0.01, True))
    with pytest.raises(DriverError) as info:
        driver.configure()
    driver.close()
    assert info.value.kind == "cannot_open" and info.value.device == "port /dev/nonexistent-conductor"
    assert EMULATE in info.value.hint


@pytest.mark.parametrize("safe_mode", ["hold", "torque_off"])
def test_servo_silent_mid_run_is_named_then_made_safe(safe_mode):
    driver, chain = on_chain(safe_mode=safe_mode)
    state = State(Schema.for_platform(PLATFORM))
    driver.configure()
    driver.activate()
    driver.read(state)
    state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), driver.lower, driver.upper))
    chain.faults.silence_after(10, packets=5)
    with pytest.raises(DriverError) as info:
        for _ in range(10):
            driver.write(state)
            driver.read(state)
    fault = info.value
    assert (fault.kind, fault.ids, fault.joints) == ("no_reply", (10,), ("LKN",))
    assert "port memory" in fault.hint
    driver.safe_state()
    enabled = [chain.by_id[i].state.torque_enabled for i in range(1, 23) if i != 10]
    assert enabled == [safe_mode == "hold"] * 21
    assert driver.phase is Phase.LATCHED and driver.latched_mode == safe_mode
    # hold re-reads the pose first, which servo 10 no longer answers: recorded, and the others still hold
    assert (driver.metrics()["safe_state_error"] is not None) == (safe_mode == "hold")
    driver.close()


@pytest.mark.parametrize(("alarm", "register", "check"), [
    ("overload", 0x20, "load on the joint"), ("overheating", 0x04, "temperature"),
    ("input_voltage", 0x01, "supply voltage"), ("motor_encoder", 0x08, "motor encoder"),
    ("electrical_shock", 0x10, "a short or a damaged motor"), ("motor_hall", 0x02, "hall sensors"),
])
def test_alarm_is_a_status_fault_of_the_servo_naming_its_hardware_error(alarm, register, check):
    driver, chain = on_chain("xm430")
    state = State(Schema.for_platform(PLATFORM))
    driver.configure()
    driver.activate()
    chain.faults.set_alarms(9, alarm)
    with pytest.raises(DriverError) as info:
        driver.read(state)
    assert (info.value.kind, info.value.ids, info.value.joints) == ("status", (9,), ("LHP",))
    assert info.value.what.startswith(f"reports ALERT: hardware error {alarm.upper()} (Hardware Error Status "
                                      f"0x{register:02X}) in reply to SYNC_READ"), info.value.what
    assert check in info.value.hint and "REBOOT" in info.value.hint
    driver.safe_state()
    driver.close()


@pytest.mark.parametrize(("variant", "flag"), [("rx28", "CHECKSUM"), ("xm430", "CRC")])
def test_a_servo_that_keeps_seeing_garbled_instructions_is_reported_as_such(variant, flag):
    driver, chain = on_chain(variant)
    state = State(Schema.for_platform(PLATFORM))
    driver.configure()
    driver.activate()
    chain.faults.flag_errors(5, flag.lower())  # every reply of servo 5 says it received a garbled instruction
    with pytest.raises(DriverError) as info:
        driver.read(state)
    fault = info.value
    assert (fault.kind, fault.ids, fault.joints) == ("status", (5,), ("RHR",)), fault.fault
    assert fault.what.startswith(f"reports {flag} in reply to ") and "received the instruction garbled" in fault.what
    assert "corrupt" not in str(fault) and "noise on the line" in fault.hint
    driver.close()


def test_e_stop_on_a_dead_bus_never_raises_and_records_why():
    driver, chain = on_chain()
    driver.configure()
    driver.activate()
    for servo_id in range(1, 23):
        chain.faults.remove(servo_id)
    driver.safe_state()  # the hold re-read fails; the held goals still go out (nobody answers SYNC_WRITE)
    error = driver.metrics()["safe_state_error"]
    assert error is not None and "no reply" in error
    driver.safe_state()  # idempotent: nothing more is sent or recorded
    assert driver.metrics()["safe_state_error"] == error
    driver.close()
