"""Frame bit times against a bit-by-bit reference transmitter, and the bus meter."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from conductor_drivers.hubo_can.busload import BusMeter, frame_bits
from conductor_drivers.hubo_can.frame import Frame


def reference_bits(can_id: int, data: bytes) -> int:
    """Build the frame bit by bit, CRC-15 bitwise, stuff it bit by bit, add the unstuffed tail."""
    bits = [0] + [(can_id >> (10 - i)) & 1 for i in range(11)] + [0, 0, 0]
    bits += [(len(data) >> (3 - i)) & 1 for i in range(4)]
    bits += [(byte >> (7 - i)) & 1 for byte in data for i in range(8)]
    crc = 0
    for bit in bits:
        top = (crc >> 14) & 1
        crc = (crc << 1) & 0x7FFF
        if bit ^ top:
            crc ^= 0x4599
    bits += [(crc >> (14 - i)) & 1 for i in range(15)]
    stuffed, run, last = 0, 0, None
    for bit in bits:
        run = run + 1 if bit == last else 1
        last = bit
        if run == 5:
            stuffed += 1
            last, run = 1 - bit, 1
    return len(bits) + stuffed + 1 + 2 + 7 + 3


@given(can_id=st.integers(0, 0x7FF), data=st.binary(max_size=8))
def test_exact_bits_match_reference(can_id, data):
    assert frame_bits(Frame(can_id, data)) == reference_bits(can_id, data)


def test_worst_case_and_unstuffed_figures():
    # 8 bytes: 111 bits unstuffed, 135 worst case (reference facts)
    assert frame_bits(Frame(0x60, bytes(8)), "worst") == 135
    assert 111 <= frame_bits(Frame(0x60, bytes([0x55] * 8))) <= 135
    assert frame_bits(Frame(0x01, bytes([3, 2])), "worst") == 47 + 16 + (34 + 16 - 1) // 4
    # 1 Mbit/s, 5 ms: 37 worst-case 8-byte frames
    assert 5000 // frame_bits(Frame(0x60, bytes(8)), "worst") == 37


def test_meter_load_per_cycle():
    meter = BusMeter(bitrate=1_000_000)
    frames = [Frame(0x10 + i, bytes(6)) for i in range(10)]
    for _ in range(4):
        for frame in frames:
            meter.add(frame)
        meter.end_cycle()
    summary = meter.summary(period=0.005)
    per_cycle = sum(reference_bits(f.can_id, f.data) for f in frames)
    assert summary["cycles"] == 4 and summary["frames_per_cycle"] == 10
    assert summary["load"] == per_cycle / 5000
    assert summary["peak_cycle_load"] == per_cycle / 5000
    assert summary["load_worst_case_stuffing"] >= summary["load"]


def test_exact_stuffing_sampled_one_cycle_in_n_worst_case_in_every_cycle():
    frames = [Frame(0x10 + i, bytes([i, 0xFF, 0x00, i * 7 % 256, 0x55, 0xAA])) for i in range(9)]
    every, sampled = BusMeter(exact_every=1), BusMeter(exact_every=3)
    for cycle in range(6):
        for frame in frames[: 3 + cycle]:  # cycles carry 3, 4, ... 8 frames
            every.add(frame)
            sampled.add(frame)
        every.end_cycle()
        sampled.end_cycle()
    exact = [sum(frame_bits(f) for f in frames[: 3 + c]) for c in range(6)]
    assert every.bits == sum(exact) and sampled.bits == exact[0] + exact[3] and sampled.exact_cycles == 2
    worst = sum(frame_bits(f, "worst") for c in range(6) for f in frames[: 3 + c])
    assert sampled.worst_bits == every.worst_bits == worst
    summary = sampled.summary(0.005)
    assert summary["load"] == pytest.approx((exact[0] + exact[3]) / 2 / 5000)
    assert summary["peak_cycle_load"] == exact[3] / 5000
    assert summary["peak_cycle_load_worst_case_stuffing"] == every.summary(0.005)["peak_cycle_load_worst_case_stuffing"]
