"""Bus time of classic CAN frames, and a meter that turns frames into bus load.

A standard-id data frame with ``n`` data bytes is 47 + 8n bits before
stuffing: SOF, 11-bit id, RTR, IDE, r0, 4-bit DLC, data, 15-bit CRC (34 + 8n
bits, the stuffed region), then CRC delimiter, ACK slot and delimiter, 7-bit
EOF and the 3-bit interframe space. The transmitter inserts a complementary
stuff bit after every 5 equal bits of the stuffed region, so the exact count
depends on id and data; the worst case is ``(34 + 8n - 1) // 4`` stuff bits
(111 → 135 bits for 8 bytes, as in the reference facts).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

from conductor_drivers.hubo_can.frame import Frame

Stuffing = Literal["exact", "worst"]
CRC15_POLY = 0x4599
_TAIL_BITS = 13  # CRC delimiter, ACK slot, ACK delimiter, EOF (7), interframe space (3)


def _crc15_bits(value: int, nbits: int, crc: int = 0) -> int:
    """Bitwise CRC-15 of the ``nbits`` low bits of ``value`` (reference implementation)."""
    for i in range(nbits - 1, -1, -1):
        feedback = ((value >> i) & 1) ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if feedback:
            crc ^= CRC15_POLY
    return crc


def _crc_table_entry(index: int) -> int:
    crc = index << 7
    for _ in range(8):
        crc = ((crc << 1) ^ CRC15_POLY) if crc & 0x4000 else crc << 1
    return crc & 0x7FFF


_CRC_TABLE = [_crc_table_entry(i) for i in range(256)]


def crc15(data: bytes) -> int:
    """CAN CRC-15 of ``data``, most significant bit first (leading zero bits do not change it)."""
    crc = 0
    for byte in data:
        crc = ((crc << 8) & 0x7FFF) ^ _CRC_TABLE[((crc >> 7) ^ byte) & 0xFF]
    return crc


def _stuff_step(level: int, count: int, bit: int) -> tuple[int, int, int]:
    """One bit through the stuffing rule: (level, run count, stuff bits added)."""
    count = count + 1 if bit == level else 1
    if count == 5:
        return 1 - bit, 1, 1
    return bit, count, 0


def _stuff_table_entry(level: int, count: int, byte: int) -> tuple[int, int, int]:
    stuffed = 0
    for i in range(7, -1, -1):
        level, count, s = _stuff_step(level, count, (byte >> i) & 1)
        stuffed += s
    return level, count, stuffed


#: (level, run count) state and a byte -> (level, count, stuff bits); count 0 only before the first bit.
_STUFF_TABLE = {(lv, c): [_stuff_table_entry(lv, c, b) for b in range(256)] for lv in (0, 1) for c in range(5)}


def stuff_bits(value: int, nbits: int) -> int:
    """Stuff bits a transmitter inserts into the ``nbits``-bit string ``value`` (MSB first)."""
    level, count, stuffed = 0, 0, 0
    whole, rest = divmod(nbits, 8)
    for k in range(whole):
        byte = (value >> (nbits - 8 * (k + 1))) & 0xFF
        level, count, s = _STUFF_TABLE[(level, count)][byte]
        stuffed += s
    for i in range(rest - 1, -1, -1):
        level, count, s = _stuff_step(level, count, (value >> i) & 1)
        stuffed += s
    return stuffed


@lru_cache(maxsize=4096)
def _exact_bits(can_id: int, data: bytes) -> int:
    # SOF (0), id, RTR = IDE = r0 = 0, DLC: 19 bits; stuffed region = header, data, CRC.
    header = (can_id << 7) | len(data)
    crc = crc15(header.to_bytes(3, "big") + data)
    nbits = 34 + 8 * len(data)
    region = (((header << (8 * len(data))) | int.from_bytes(data, "big")) << 15) | crc
    return nbits + stuff_bits(region, nbits) + _TAIL_BITS


#: Worst-case-stuffing bits of a data frame by its data length.
WORST_BITS = tuple(47 + 8 * n + (34 + 8 * n - 1) // 4 for n in range(9))


def frame_bits(frame: Frame, stuffing: Stuffing = "exact") -> int:
    """Bits ``frame`` occupies on the bus, including the interframe space."""
    if stuffing == "worst":
        return WORST_BITS[len(frame.data)]
    return _exact_bits(frame.can_id, bytes(frame.data))


@dataclass
class BusMeter:
    """Counts the frames of one bus and their bus time, per control cycle.

    Worst-case stuffing depends on the data length only and is counted for every
    frame. Exact stuffing depends on every bit (13.7 µs of Python per frame on
    the project's machine, as much as the rest of the driver's work on it), so
    it is counted in one cycle of every ``exact_every``, cycle 0 first; the exact
    figures (``bits``, ``load``, ``peak_cycle_load``) are those of the sampled cycles.

    Attributes:
        bitrate: bus bit rate [bit/s].
        exact_every: exact stuffing is counted in one cycle of this many.
        frames: frames counted so far.
        bits: bits with exact stuffing, in the sampled cycles (the open one too).
        worst_bits: bits with worst-case stuffing.
        cycles: cycles closed with :meth:`end_cycle`.
        exact_cycles: closed cycles whose exact bits were counted.
        peak_cycle_bits: most exact bits in one sampled cycle.
        peak_cycle_worst_bits: most worst-case-stuffing bits in one cycle.
        peak_cycle_frames: most frames in one cycle.
    """

    bitrate: int = 1_000_000
    exact_every: int = 1
    frames: int = 0
    bits: int = 0
    worst_bits: int = 0
    cycles: int = 0
    exact_cycles: int = 0
    peak_cycle_bits: int = 0
    peak_cycle_worst_bits: int = 0
    peak_cycle_frames: int = 0
    _cycle_bits: int = 0
    _cycle_worst_bits: int = 0
    _cycle_frames: int = 0
    _exact: bool = True  # the open cycle is sampled

    def add(self, frame: Frame) -> None:
        """Count one frame."""
        worst = WORST_BITS[len(frame.data)]
        self.frames += 1
        self.worst_bits += worst
        self._cycle_worst_bits += worst
        self._cycle_frames += 1
        if self._exact:
            bits = _exact_bits(frame.can_id, bytes(frame.data))
            self.bits += bits
            self._cycle_bits += bits

    def end_cycle(self) -> None:
        """Close the current control cycle."""
        self.cycles += 1
        self.peak_cycle_worst_bits = max(self.peak_cycle_worst_bits, self._cycle_worst_bits)
        self.peak_cycle_frames = max(self.peak_cycle_frames, self._cycle_frames)
        if self._exact:
            self.exact_cycles += 1
            self.peak_cycle_bits = max(self.peak_cycle_bits, self._cycle_bits)
        self._cycle_bits = self._cycle_worst_bits = self._cycle_frames = 0
        self._exact = self.cycles % self.exact_every == 0

    def summary(self, period: float) -> dict[str, float]:
        """Load figures for a control ``period`` [s]: fractions of the bus capacity."""
        per_cycle = self.bitrate * period
        cycles, sampled = max(self.cycles, 1), max(self.exact_cycles, 1)
        return {
            "frames": self.frames,
            "cycles": self.cycles,
            "frames_per_cycle": self.frames / cycles,
            "bits_per_cycle": self.bits / sampled,
            "load": self.bits / (per_cycle * sampled),
            "load_worst_case_stuffing": self.worst_bits / (per_cycle * cycles),
            "peak_cycle_load": self.peak_cycle_bits / per_cycle,
            "peak_cycle_load_worst_case_stuffing": self.peak_cycle_worst_bits / per_cycle,
            "peak_cycle_frames": self.peak_cycle_frames,
            "exact_stuffing_cycles": self.exact_cycles,
        }
