"""Dynamixel codecs against the e-manual byte vectors (shared/reference/dynamixel-protocol.md)."""

from __future__ import annotations

import numpy as np
import pytest

from conductor_drivers.dynamixel import protocol1 as p1
from conductor_drivers.dynamixel import protocol2 as p2
from conductor_drivers.dynamixel import status_error
from conductor_drivers.dynamixel.models import RX28, XL430_W250, XM430_W350
from conductor_drivers.dynamixel.packets import Instruction, Packet


def h(text: str) -> bytes:
    return bytes.fromhex(text)


P1_INSTRUCTIONS = [
    (1, Instruction.PING, "", "FF FF 01 02 01 FB"),
    (1, Instruction.READ, "2B 01", "FF FF 01 04 02 2B 01 CC"),
    (1, Instruction.WRITE, "0C 64 AA", "FF FF 01 05 03 0C 64 AA DC"),
    (0xFE, Instruction.ACTION, "", "FF FF FE 02 05 FA"),
    (0xFE, Instruction.SYNC_WRITE, "1E 04 00 10 00 50 01 01 20 02 60 03",
     "FF FF FE 0E 83 1E 04 00 10 00 50 01 01 20 02 60 03 67"),
]
P1_STATUS = [
    (1, 0, "", "FF FF 01 02 00 FC"),
    (1, 0, "20", "FF FF 01 03 00 20 DB"),
]
P2_INSTRUCTIONS = [
    (1, Instruction.PING, "", "FF FF FD 00 01 03 00 01 19 4E"),
    (1, Instruction.READ, "84 00 04 00", "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
    (1, Instruction.WRITE, "74 00 00 02 00 00", "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
    (1, Instruction.WRITE, "74 00 FF FF FD 00", "FF FF FD 00 01 0A 00 03 74 00 FF FF FD FD 00 21 E7"),
    (0xFE, Instruction.SYNC_READ, "84 00 04 00 01 02", "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
    (0xFE, Instruction.SYNC_WRITE, "74 00 04 00 01 96 00 00 00 02 AA 00 00 00",
     "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"),
]
P2_STATUS = [
    (1, 0, "06 04 26", "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
    (1, 0, "", "FF FF FD 00 01 04 00 55 00 A1 0C"),
]


@pytest.mark.parametrize("device_id, inst, params, wire", P1_INSTRUCTIONS)
def test_protocol1_instruction_bytes(device_id, inst, params, wire):
    assert p1.encode(device_id, inst, h(params)) == h(wire)
    assert p1.Parser(status=False).feed(h(wire)) == [Packet(device_id, inst, h(params))]


@pytest.mark.parametrize("device_id, error, data, wire", P1_STATUS)
def test_protocol1_status_bytes(device_id, error, data, wire):
    assert p1.encode_status(device_id, error, h(data)) == h(wire)
    (packet,) = p1.Parser(status=True).feed(h(wire))
    assert (packet.id, packet.error, packet.data, packet.is_status) == (device_id, error, h(data), True)


@pytest.mark.parametrize("device_id, inst, params, wire", P2_INSTRUCTIONS)
def test_protocol2_instruction_bytes(device_id, inst, params, wire):
    assert p2.encode(device_id, inst, h(params)) == h(wire)
    assert p2.Parser(status=False).feed(h(wire)) == [Packet(device_id, inst, h(params))]


@pytest.mark.parametrize("device_id, error, data, wire", P2_STATUS)
def test_protocol2_status_bytes(device_id, error, data, wire):
    assert p2.encode_status(device_id, error, h(data)) == h(wire)
    (packet,) = p2.Parser(status=True).feed(h(wire))
    assert (packet.id, packet.error, packet.data) == (device_id, error, h(data))


def test_crc16_check_value():
    assert p2.crc16(b"123456789") == 0xFEE8
    assert p2.crc16(b"56789", p2.crc16(b"1234")) == 0xFEE8


def test_stuffing_round_trip_and_header_never_inside_a_frame():
    data = h("FF FF FD FF FF FD 00 FF FF FF FD")
    stuffed = p2.stuff(data)
    assert stuffed == h("FF FF FD FD FF FF FD FD 00 FF FF FF FD FD")
    assert p2.unstuff(stuffed) == data
    frame = p2.encode(3, Instruction.WRITE, b"\x00\x00" + data)
    assert frame.find(p2.HEADER, 1) == -1
    assert p2.Parser(status=False).feed(frame) == [Packet(3, Instruction.WRITE, b"\x00\x00" + data)]


def test_parsers_split_chunks_and_skip_garbage_and_bad_checksums():
    good1 = h("FF FF 01 03 00 20 DB")
    bad1 = good1[:-1] + b"\x00"
    parser = p1.Parser(status=True)
    stream = b"\x00\xff\x13" + bad1 + b"\xff" + good1 + good1
    packets = [pkt for k in range(len(stream)) for pkt in parser.feed(stream[k : k + 1])]
    assert [p.data for p in packets] == [b"\x20", b"\x20"]
    assert parser.corrupt == 1 and parser.pending == 0

    good2 = h("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    parser2 = p2.Parser(status=True)
    packets = parser2.feed(b"\xff\xff\xfd" + good2[:-1] + b"\x00" + good2[:5]) + parser2.feed(good2[5:])
    assert [p.data for p in packets] == [h("06 04 26")]
    assert parser2.corrupt == 1


def test_encoders_reject_what_does_not_fit():
    with pytest.raises(ValueError, match="servo id 300"):
        p1.encode(300, Instruction.PING)
    with pytest.raises(ValueError, match="parameter bytes"):
        p1.encode(1, Instruction.WRITE, bytes(254))
    with pytest.raises(ValueError, match="servo id 253"):
        p2.encode(0xFD, Instruction.PING)


def test_status_error_decoding():
    both = status_error.decode(1, 0x24)
    assert both.names == ("OVERHEATING", "OVERLOAD") and both.alarm and not both.transient
    assert status_error.decode(1, 0x10).transient
    assert status_error.decode(1, 0).ok
    alert = status_error.decode(2, 0x80 | 4)
    assert alert.names == ("ALERT", "DATA_RANGE") and alert.alarm and not alert.transient
    assert status_error.decode(2, 3).transient and str(status_error.decode(2, 3)) == "CRC"
    assert status_error.hardware_flags(0x24) == ("OVERHEATING", "OVERLOAD")


def test_control_tables_match_the_reference_addresses():
    rx = {n: (RX28[n].address, RX28[n].size) for n in ("model_number", "id", "baud_rate", "return_delay_time",
          "status_return_level", "torque_enable", "goal_position", "moving_speed", "present_position",
          "present_velocity", "present_load", "present_voltage", "present_temperature", "punch")}
    assert rx == {
        "model_number": (0, 2), "id": (3, 1), "baud_rate": (4, 1), "return_delay_time": (5, 1),
        "status_return_level": (16, 1), "torque_enable": (24, 1), "goal_position": (30, 2), "moving_speed": (32, 2),
        "present_position": (36, 2), "present_velocity": (38, 2), "present_load": (40, 2), "present_voltage": (42, 1),
        "present_temperature": (43, 1), "punch": (48, 2),
    }
    for table in (XM430_W350, XL430_W250):
        got = [(table[n].address, table[n].size) for n in ("id", "baud_rate", "return_delay_time", "operating_mode",
               "torque_enable", "status_return_level", "hardware_error_status", "goal_position", "present_velocity",
               "present_position", "present_voltage", "present_temperature")]
        assert got == [(7, 1), (8, 1), (9, 1), (11, 1), (64, 1), (68, 1), (70, 1), (116, 4), (128, 4), (132, 4),
                       (144, 2), (146, 1)]
    assert (XM430_W350.model_number, XL430_W250.model_number, RX28.model_number) == (1020, 1060, 28)
    assert RX28.baud_rates[1] == 1_000_000 and RX28.baud_code(1_000_000) == 1
    assert XM430_W350.baud_code(1_000_000) == 3


def test_register_conversions():
    pos = RX28["present_position"]
    assert pos.to_si(512) == pytest.approx(np.radians(150.0))
    assert pos.from_si(np.radians(150.0)) == 512
    speed = RX28["present_velocity"]
    assert speed.decode(speed.encode(-100)) == -100 and speed.encode(-100) == (1024 + 100).to_bytes(2, "little")
    raw = np.array([-1023, -5, 0, 7, 1023])
    assert np.array_equal(speed.decode_array(speed.encode_array(raw)), raw)
    xpos = XM430_W350["present_position"]
    raw = np.array([-70000, -1, 0, 2048, 4095])
    assert np.array_equal(xpos.decode_array(xpos.encode_array(raw)), raw)
    assert xpos.to_si(2048) == pytest.approx(np.pi)
    goal = RX28["goal_position"]
    assert goal.from_si(np.array([-1.0, 10.0])).tolist() == [0, 1023]  # clipped to the register range
