"""Fault injection through the emulator, seen by the bus: each fault is named by servo id."""

from __future__ import annotations

import pytest

from conductor_drivers.dynamixel.errors import CorruptReplyError, NoReplyError, ServoStatusError
from conductor_drivers.dynamixel.models import RX28, XM430_W350
from conductor_drivers.dynamixel.status_error import hardware_flags

TABLES = {1: RX28, 2: XM430_W350}
IDS = tuple(range(1, 7))


def present(table):
    return table["present_position"].address, table["present_position"].size


@pytest.mark.parametrize("protocol", [1, 2])
def test_corrupt_checksum_is_retried_then_named(emulator, bus_for, protocol):
    emu = emulator(protocol=protocol, ids=IDS)
    bus = bus_for(emu, retries=2)
    emu.faults.corrupt_replies(3, count=2)
    block = bus.read_block(*present(TABLES[protocol]), IDS)  # two bad replies, third attempt good
    assert block.shape[0] == len(IDS)
    assert bus.stats.retries == 2 and bus.stats.corrupt == 2
    emu.faults.corrupt_replies(3, count=3)
    with pytest.raises(CorruptReplyError, match="servo 3: corrupt status replies") as info:
        bus.read_block(*present(TABLES[protocol]), IDS)
    assert info.value.servo_ids == (3,)


@pytest.mark.parametrize("protocol", [1, 2])
def test_dropped_replies_are_retried_then_named(emulator, bus_for, protocol):
    emu = emulator(protocol=protocol, ids=IDS)
    bus = bus_for(emu, retries=1)
    emu.faults.drop_replies(5, count=1)
    bus.read_block(*present(TABLES[protocol]), IDS)
    assert bus.stats.retries == 1 and bus.stats.timeouts == 1
    emu.faults.drop_replies(5, count=2)
    with pytest.raises(NoReplyError, match="servo 5: no status reply") as info:
        bus.read_block(*present(TABLES[protocol]), IDS)
    assert info.value.servo_ids == (5,)


def test_dropped_replies_by_probability_cost_retries_only(emulator, bus_for):
    emu = emulator(protocol=2, ids=IDS)
    bus = bus_for(emu, retries=4)
    for servo_id in IDS:
        emu.faults.drop_replies(servo_id, probability=0.1)
    for _ in range(30):
        bus.read_block(*present(XM430_W350), IDS)
    assert bus.stats.retries > 0  # 180 replies at 10 %: some were lost and recovered


@pytest.mark.parametrize("protocol", [1, 2])
def test_servo_missing_at_start(emulator, bus_for, protocol):
    emu = emulator(protocol=protocol, ids=IDS)
    emu.faults.remove(4)
    bus = bus_for(emu, retries=1)
    assert sorted(bus.scan(IDS)) == [1, 2, 3, 5, 6]
    with pytest.raises(NoReplyError, match="servo 4: "):
        bus.read_block(*present(TABLES[protocol]), IDS)
    emu.faults.restore(4)
    assert sorted(bus.scan(IDS)) == list(IDS)


@pytest.mark.parametrize("protocol, alarm, flag", [(1, "overload", "OVERLOAD"), (1, "overheating", "OVERHEATING"),
                                                   (2, "overload", "ALERT"), (2, "overheating", "ALERT")])
def test_alarm_bits_raise_and_drop_torque(emulator, bus_for, protocol, alarm, flag):
    table = TABLES[protocol]
    emu = emulator(protocol=protocol, ids=IDS)
    bus = bus_for(emu)
    bus.sync_write(table["torque_enable"].address, 1, IDS, bytes([1] * len(IDS)))
    emu.faults.set_alarms(2, alarm)
    with pytest.raises(ServoStatusError, match=f"servo 2: .*{flag}") as info:
        bus.read_block(*present(table), IDS)
    assert info.value.status.alarm and info.value.servo_ids == (2,)
    assert len(info.value.data) == table["present_position"].size  # the present value still came back
    assert not emu.device(2).state.torque_enabled and emu.device(1).state.torque_enabled
    if protocol == 2:
        with pytest.raises(ServoStatusError) as info:
            bus.read(2, table["hardware_error_status"].address, 1)
        assert hardware_flags(info.value.data[0]) == (alarm.upper(),)
    if alarm == "overheating":
        with pytest.raises(ServoStatusError) as info:
            bus.read(2, table["present_temperature"].address, 1)
        assert info.value.data[0] > table["temperature_limit"].default
    emu.faults.set_alarms(2)
    bus.read_block(*present(table), IDS)


@pytest.mark.parametrize("protocol", [1, 2])
def test_servo_goes_silent_after_n_packets(emulator, bus_for, protocol):
    emu = emulator(protocol=protocol, ids=IDS)
    bus = bus_for(emu, retries=2)
    emu.faults.silence_after(6, packets=5)
    for _ in range(5):
        bus.read_block(*present(TABLES[protocol]), IDS)
    with pytest.raises(NoReplyError, match="servo 6: no status reply .*3 attempts"):
        bus.read_block(*present(TABLES[protocol]), IDS)
