"""Fault injection seen by the bus, on the in-memory chain and a fake clock: retried, then named by field.

Deterministic unit tests (no pty, no thread, no sleep): every fault plan of
:class:`~conductor_drivers.dynamixel.emulator.faults.FaultInjector`, the retries
it costs, the error it ends in (kind, servo ids, device) and how long the bus
waited on the fake clock. The pty route is covered by ``test_dynamixel_bus.py``
and the driver tests.
"""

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
def test_corrupt_checksum_is_retried_then_named(chain_bus, protocol):
    bus = chain_bus(protocol=protocol, ids=IDS, retries=2)
    faults = bus.link.chain.faults
    faults.corrupt_replies(3, count=2)
    block = bus.read_block(*present(TABLES[protocol]), IDS)  # two bad replies, third attempt good
    assert block.shape[0] == len(IDS)
    assert bus.stats.retries == 2 and bus.stats.corrupt == 2
    faults.corrupt_replies(3, count=3)
    with pytest.raises(CorruptReplyError, match="servo 3: corrupt reply") as info:
        bus.read_block(*present(TABLES[protocol]), IDS)
    fault = info.value
    assert (fault.kind, fault.device, fault.ids, fault.servo_ids) == ("corrupt_reply", "servo 3", (3,), (3,))
    assert "3 attempts" in fault.what and fault.hint


@pytest.mark.parametrize("protocol", [1, 2])
def test_dropped_replies_are_retried_then_named_in_bounded_time(chain_bus, protocol):
    bus = chain_bus(protocol=protocol, ids=IDS, retries=1)
    faults = bus.link.chain.faults
    faults.drop_replies(5, count=1)
    bus.read_block(*present(TABLES[protocol]), IDS)
    assert bus.stats.retries == 1 and bus.stats.timeouts == 1
    faults.drop_replies(5, count=2)
    start = bus.link.now()
    with pytest.raises(NoReplyError, match="servo 5: no reply") as info:
        bus.read_block(*present(TABLES[protocol]), IDS)
    assert (info.value.kind, info.value.ids) == ("no_reply", (5,))
    # Two attempts, each at most one timeout plus a drain of at most two, on the fake clock; a plan's
    # timeout is at most that of 64 bytes out and every servo's 15-byte status back.
    timeout = bus.timing.timeout(64, 15 * len(IDS), len(IDS))
    elapsed = bus.link.now() - start
    assert bus.timing.latency <= elapsed <= 2 * 3 * timeout, f"{elapsed * 1e3:.2f} ms"


def test_dropped_replies_by_probability_cost_retries_only(chain_bus):
    bus = chain_bus(protocol=2, ids=IDS, retries=4)
    for servo_id in IDS:
        bus.link.chain.faults.drop_replies(servo_id, probability=0.1)
    for _ in range(30):
        bus.read_block(*present(XM430_W350), IDS)
    assert bus.stats.retries > 0  # 180 replies at 10 %: some were lost and recovered (seeded: the same each run)


@pytest.mark.parametrize("protocol", [1, 2])
def test_servo_missing_at_start(chain_bus, protocol):
    bus = chain_bus(protocol=protocol, ids=IDS, retries=1)
    faults = bus.link.chain.faults
    faults.remove(4)
    assert sorted(bus.scan(IDS)) == [1, 2, 3, 5, 6]
    with pytest.raises(NoReplyError) as info:
        bus.read_block(*present(TABLES[protocol]), IDS)
    assert info.value.ids == (4,) and info.value.device == "servo 4"
    faults.restore(4)
    assert sorted(bus.scan(IDS)) == list(IDS)


@pytest.mark.parametrize("protocol, alarm, flag, check", [
    (1, "overload", "OVERLOAD", "load on the joint"), (1, "overheating", "OVERHEATING", "temperature"),
    (2, "overload", "ALERT: hardware error OVERLOAD", "load on the joint"),
    (2, "overheating", "ALERT: hardware error OVERHEATING", "temperature")])
def test_alarm_bits_raise_and_drop_torque(chain_bus, protocol, alarm, flag, check):
    table = TABLES[protocol]
    bus = chain_bus(protocol=protocol, ids=IDS, hardware_error_address=70 if protocol == 2 else None)
    chain = bus.link.chain
    bus.sync_write(table["torque_enable"].address, 1, IDS, bytes([1] * len(IDS)))
    chain.faults.set_alarms(2, alarm)
    with pytest.raises(ServoStatusError, match=f"servo 2: reports {flag}") as info:
        bus.read_block(*present(table), IDS)
    fault = info.value
    assert (fault.kind, fault.ids) == ("status", (2,)) and fault.status.alarm and check in fault.hint
    assert fault.hardware == (alarm.upper(),)
    assert len(fault.data) == table["present_position"].size  # the present value still came back
    assert not chain.by_id[2].state.torque_enabled and chain.by_id[1].state.torque_enabled
    if protocol == 2:
        with pytest.raises(ServoStatusError) as info:
            bus.read(2, table["hardware_error_status"].address, 1)
        assert hardware_flags(info.value.data[0]) == (alarm.upper(),)
    if alarm == "overheating":
        with pytest.raises(ServoStatusError) as info:
            bus.read(2, table["present_temperature"].address, 1)
        assert info.value.data[0] > table["temperature_limit"].default
    chain.faults.set_alarms(2)
    bus.read_block(*present(table), IDS)


@pytest.mark.parametrize("protocol", [1, 2])
def test_rejected_instruction_is_named_without_an_alarm(chain_bus, protocol):
    table = TABLES[protocol]
    bus = chain_bus(protocol=protocol, ids=(4,))
    with pytest.raises(ServoStatusError, match="servo 4: reports .*RANGE") as info:
        bus.write(4, table["status_return_level"].address, b"\x07")
    assert info.value.ids == (4,) and not info.value.status.alarm and "control table" in info.value.hint


@pytest.mark.parametrize("protocol", [1, 2])
def test_servo_goes_silent_after_n_packets(chain_bus, protocol):
    bus = chain_bus(protocol=protocol, ids=IDS, retries=2)
    bus.link.chain.faults.silence_after(6, packets=5)
    for _ in range(5):
        bus.read_block(*present(TABLES[protocol]), IDS)
    with pytest.raises(NoReplyError, match=r"servo 6: no reply .*\(3 attempts, each allowed 2.1 ms past its") as info:
        bus.read_block(*present(TABLES[protocol]), IDS)
    assert info.value.ids == (6,)
