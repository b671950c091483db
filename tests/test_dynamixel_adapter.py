"""The USB-serial adapter model: what rate a real Mini-Hubo gets through an FTDI chip, and the same on the pty.

A pty passes bytes at once; a USB2Dynamixel or U2D2 does not. The model
(``drivers/dynamixel/emulator/adapter.py``) holds received bytes until a USB
packet is full or the latency timer (16 ms by default, 1 ms tuned) has run,
and moves them at USB frames. Deterministic on the in-memory chain with the
real driver's transactions; once through the pty.
"""

from __future__ import annotations

import time

import pytest
from dynamixel_fixtures import tick_time

from conductor_drivers.dynamixel.emulator.adapter import UsbSerialAdapter, ftdi

BYTE = 10e-6  # 1 Mbps


def test_a_short_reply_waits_for_the_latency_timer_and_a_long_one_goes_in_full_packets():
    adapter = UsbSerialAdapter(latency_timer=0.016, frame=0.001, packet=62)
    # a 8-byte status at 3.2 ms: the timer, which last ran out at 0, runs out at 16 ms
    assert adapter.to_host([(0.0032, bytes(8))], BYTE) == [(0.016, bytes(8))]
    # next one at 16.5 ms: 16 ms after the last packet, at 32 ms
    assert adapter.to_host([(0.0165, bytes(8))], BYTE) == [(0.032, bytes(8))]
    # 22 back-to-back 15-byte replies (330 bytes from 40 ms): full packets at the frame after each fills; the
    # rest waits for the timer, which restarted with the last full packet
    chain = [(0.040 + (k + 1) * 15 * BYTE, bytes([k]) * 15) for k in range(22)]
    packets = adapter.to_host(chain, BYTE)
    assert [len(data) for _, data in packets] == [62, 62, 62, 62, 62, 20]
    assert [round(t * 1e3, 3) for t, _ in packets] == [41.0, 42.0, 42.0, 43.0, 44.0, 60.0]
    assert b"".join(data for _, data in packets) == b"".join(frame for _, frame in chain)
    # writes go out at the next frame
    assert adapter.to_line(0.0484) == pytest.approx(0.049) and adapter.to_line(0.049) == pytest.approx(0.050)


@pytest.mark.parametrize(("variant", "adapter", "hz"), [
    ("rx28", None, 169.0),  # the wire alone: 22 READs, a BULK_READ and a SYNC_WRITE per tick
    ("rx28", ftdi(16), 2.8),  # each of the 23 replies waits for the 16 ms timer
    ("rx28", ftdi(1), 21.7),  # a frame out, the 1 ms timer back: 2 ms per READ
    ("rx28", ftdi(1, same_frame=True), 43.5),  # best case: 1 ms per READ
    ("xm430", ftdi(16), 24.4),
    ("xm430", ftdi(1), 91.0),  # one SYNC_READ: full packets flow, only the last waits
])
def test_the_rates_a_real_adapter_allows(variant, adapter, hz):
    assert 1.0 / tick_time(variant, adapter) == pytest.approx(hz, rel=0.01)


def test_the_pty_emulator_holds_replies_as_the_adapter_would(emulator, bus_for):
    emu = emulator(protocol=1, ids=(1, 2), adapter=ftdi(4))
    bus = bus_for(emu, retries=0)
    start = time.perf_counter()
    for _ in range(5):
        bus.read(1, 36, 2)
    per_read = (time.perf_counter() - start) / 5
    assert per_read >= 0.004 - 1e-4, f"{per_read * 1e3:.2f} ms per READ through a 4 ms latency timer"
