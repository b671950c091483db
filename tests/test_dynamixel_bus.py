"""DynamixelBus against the emulator: every instruction, both protocols, wire timing.

Most tests run on the pty (integration: pyserial, the emulator thread, real
wire time); the ones that wait for the servos to move run on the in-memory
chain, where waiting is advancing the fake clock.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from conductor_drivers.dynamixel.errors import NoReplyError, ServoStatusError
from conductor_drivers.dynamixel.models import RX28, XM430_W350
from conductor_drivers.dynamixel.sensor_node import FT_DATA, IMU_DATA

TABLES = {1: RX28, 2: XM430_W350}
IDS = tuple(range(1, 23))


@pytest.mark.parametrize("protocol", [1, 2])
def test_scan_finds_exactly_the_chain(emulator, bus_for, protocol):
    emu = emulator(protocol=protocol, ids=(1, 2, 5), sensor_nodes={100: "ft", 102: "imu"})
    bus = bus_for(emu)
    found = bus.scan([1, 2, 3, 4, 5, 100, 101, 102])
    assert found == {1: TABLES[protocol].model_number, 2: TABLES[protocol].model_number,
                     5: TABLES[protocol].model_number, 100: 0xF710, 102: 0xF720}


@pytest.mark.parametrize("protocol", [1, 2])
def test_write_goal_then_read_present_registers(chain_bus, protocol):
    table = TABLES[protocol]
    bus = chain_bus(protocol=protocol, ids=(3,))
    goal = table["goal_position"]
    bus.write(3, table["torque_enable"].address, b"\x01")
    bus.write(3, goal.address, goal.encode(goal.from_si(goal.to_si(goal.default) + 0.5)))
    bus.link.sleep(0.5)
    position = table["present_position"]
    measured = position.to_si(position.decode(bus.read(3, position.address, position.size)))
    assert measured == pytest.approx(goal.to_si(goal.default) + 0.5, abs=2 * position.scale)
    assert bus.link.chain.by_id[3].state.torque_enabled


@pytest.mark.parametrize("protocol", [1, 2])
def test_reg_write_waits_for_action(emulator, bus_for, protocol):
    table = TABLES[protocol]
    emu = emulator(protocol=protocol, ids=(1, 2))
    bus = bus_for(emu)
    led = table["led"].address
    bus.reg_write(1, led, b"\x01")
    bus.reg_write(2, led, b"\x01")
    assert bus.read(1, led, 1) == b"\x00" and bus.read(2, led, 1) == b"\x00"
    bus.action()
    assert bus.read(1, led, 1) == b"\x01" and bus.read(2, led, 1) == b"\x01"


@pytest.mark.parametrize("protocol", [1, 2])
def test_sync_write_and_block_read_22_servos(chain_bus, protocol):
    table = TABLES[protocol]
    bus = chain_bus(protocol=protocol, ids=IDS)
    goal, position = table["goal_position"], table["present_position"]
    bus.sync_write(table["torque_enable"].address, 1, IDS, bytes([1] * len(IDS)))
    targets = goal.default + 10 * (np.arange(len(IDS)) - 11)
    bus.sync_write(goal.address, goal.size, IDS, goal.encode_array(targets))
    bus.link.sleep(0.3)
    block = bus.read_block(position.address, position.size, IDS)
    assert np.array_equal(position.decode_array(block), targets)


def test_protocol2_sync_read_spanning_registers_and_bulk_read_sensor_nodes(emulator, bus_for):
    wrench = np.array([1.5, -2.25, 14.7, 0.12, -0.05, 0.001])

    class Backend:
        def command(self, servos, now, tick):
            pass

        def measure(self, servos, ids, now):
            for i in ids:
                servos[i].position, servos[i].velocity, servos[i].torque = 1.0 + i, -0.5, 0.89

        def sensor(self, node_id, kind, now):
            imu = np.array([0.7071, 0.0, 0.7071, 0, 0.1, 0, 0, 0, 0, 9.81])
            return wrench * (node_id - 99) if kind == "ft" else imu

        def close(self):
            pass

    emu = emulator(protocol=2, ids=(1, 2), sensor_nodes={100: "ft", 101: "ft", 102: "imu"}, backend=Backend())
    bus = bus_for(emu)
    block = bus.read_block(126, 10, [1, 2])  # present current, velocity, position
    t = XM430_W350
    assert t["present_position"].to_si(t["present_position"].decode_array(block[:, 6:10])) == pytest.approx(
        [2.0, 3.0], abs=t["present_position"].scale)
    assert t["present_velocity"].to_si(t["present_velocity"].decode_array(block[:, 2:6])) == pytest.approx(
        [-0.5, -0.5], abs=t["present_velocity"].scale)
    current = t["present_current"].to_si(t["present_current"].decode_array(block[:, 0:2]))
    assert current * t.torque_per_effort == pytest.approx([0.89, 0.89], abs=0.01)
    data = bus.bulk_read([(100, 36, 12), (101, 36, 12), (102, 36, 20)])
    assert FT_DATA.decode(data[100]) == pytest.approx(wrench, abs=1e-4)
    assert FT_DATA.decode(data[101]) == pytest.approx(2 * wrench, abs=1e-4)
    assert IMU_DATA.decode(data[102])[[0, 2, 4, 9]] == pytest.approx([0.7071, 0.7071, 0.1, 9.81], abs=1e-3)


def test_protocol1_has_no_sync_read_and_rx28_ignores_bulk_read(emulator, bus_for):
    emu = emulator(protocol=1, ids=(1,))
    bus = bus_for(emu, retries=0)
    with pytest.raises(ValueError, match="SYNC_READ"):
        bus.sync_read(36, 2, [1])
    with pytest.raises(NoReplyError, match="servo 1: no reply to BULK_READ") as info:
        bus.bulk_read([(1, 36, 2)])
    assert (info.value.kind, info.value.ids) == ("no_reply", (1,))


@pytest.mark.parametrize("protocol", [1, 2])
def test_out_of_range_write_is_rejected_by_name(emulator, bus_for, protocol):
    table = TABLES[protocol]
    emu = emulator(protocol=protocol, ids=(4,))
    bus = bus_for(emu)
    with pytest.raises(ServoStatusError, match="servo 4: .*RANGE") as info:
        bus.write(4, table["status_return_level"].address, b"\x07")
    assert info.value.ids == (4,) and info.value.kind == "status" and not info.value.status.alarm
    limit = table["cw_angle_limit"] if protocol == 1 else table["max_position_limit"]
    bus.write(4, limit.address, limit.encode(400 if protocol == 1 else 3000))
    expected = "ANGLE_LIMIT" if protocol == 1 else "DATA_LIMIT"
    with pytest.raises(ServoStatusError, match=expected):
        bus.write(4, table["goal_position"].address, table["goal_position"].encode(100 if protocol == 1 else 3500))


def test_x_series_refuses_eeprom_writes_with_torque_on(emulator, bus_for):
    emu = emulator(protocol=2, ids=(1,))
    bus = bus_for(emu)
    bus.write(1, 64, b"\x01")
    with pytest.raises(ServoStatusError, match="ACCESS"):
        bus.write(1, XM430_W350["operating_mode"].address, b"\x03")
    bus.write(1, 64, b"\x00")
    bus.write(1, XM430_W350["operating_mode"].address, b"\x03")


@pytest.mark.parametrize("protocol", [1, 2])
def test_status_return_level_silences_writes_then_reads(emulator, bus_for, protocol):
    table = TABLES[protocol]
    emu = emulator(protocol=protocol, ids=(1,))
    bus = bus_for(emu, retries=0)
    srl = table["status_return_level"].address
    bus.write(1, srl, b"\x01")
    bus.status_return_level = 1
    bus.write(1, table["led"].address, b"\x01")  # no reply expected, none waited for
    assert bus.read(1, table["led"].address, 1) == b"\x01"
    bus.status_return_level = 2
    with pytest.raises(NoReplyError, match="servo 1: no reply to WRITE"):
        bus.write(1, table["led"].address, b"\x00")


@pytest.mark.parametrize("protocol", [1, 2])
def test_id_change_and_baud_change(emulator, bus_for, protocol):
    table = TABLES[protocol]
    emu = emulator(protocol=protocol, ids=(1, 2))
    bus = bus_for(emu)
    bus.write(2, table["id"].address, b"\x09")
    assert sorted(bus.scan(range(1, 10))) == [1, 9]
    bus.write(9, table["baud_rate"].address, bytes((table.baud_code(57600),)))
    assert sorted(bus.scan([1, 2, 9])) == [1]  # now deaf at 1 Mbps, as a real servo


@pytest.mark.parametrize("protocol, baud", [(1, 57600), (2, 115200)])
def test_emulator_models_wire_time_and_return_delay(emulator, bus_for, protocol, baud):
    delay_us = 500.0
    emu = emulator(protocol=protocol, ids=IDS[:4], baud=baud, return_delay_us=delay_us)
    bus = bus_for(emu)
    position = TABLES[protocol]["present_position"]
    n = 20
    start = time.perf_counter()
    for _ in range(n):
        bus.read_block(position.address, position.size, IDS[:4])
    elapsed = (time.perf_counter() - start) / n
    if protocol == 1:  # four READs, each instruction + status + return delay
        per = 2 * 6 + 2 + position.size
        expected = 4 * (per * 10 / baud + delay_us * 1e-6)
    else:  # one SYNC_READ, four statuses back to back
        expected = (14 + 4 + 4 * (11 + position.size)) * 10 / baud + 4 * delay_us * 1e-6
    assert elapsed >= expected, f"{elapsed * 1e3:.2f} ms < modeled {expected * 1e3:.2f} ms"
    assert elapsed < 3 * expected + 0.01
