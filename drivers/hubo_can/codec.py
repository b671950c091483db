"""Motor-board payloads: position references, encoder replies and motor currents.

Pure functions over :class:`~conductor_drivers.hubo_can.frame.Frame`; the
layout depends on the board kind (see ``conductor_platforms.hubo_can_boards``):

- ``2ch`` (1/2-channel JMC): reference at 0x10+BNO, DLC 6, two 24-bit
  little-endian sign-magnitude counts (a single-motor board repeats motor 0);
  encoder reply at 0x60+BNO, DLC 8, two int32 LE; currents at 0x1C0+BNO,
  10-bit values ``(B[i] << 2) | ((B3 >> 2i) & 3)`` in 10 mA, temperature in B2.
- ``3ch`` EJMC: encoder reply DLC 6, three int16 LE; currents B0, B1, B3 in
  1/250 A, temperature in B2.
- ``5ch`` EJMC: encoder request part 0 answers channels 0–2 (DLC 6), part 1
  channels 3–4 (DLC 4), int16 LE; currents B0, B1, B2, B4, B5 in mA.

References of 3- and 5-channel boards are a Conductor convention that mirrors
their encoder replies (int16 counts per channel; a 5-channel board takes
channels 0–2 in a DLC-6 frame and 3–4 in a DLC-4 frame). The reference facts
define only the 1/2-channel reference; hubo-ach never sent 3-channel
references and drove the Hubo2+ fingers open-loop.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

from conductor_drivers.hubo_can.frame import (
    CURRENT_BASE,
    ENC_BASE,
    REF_BASE,
    Frame,
    FrameError,
    expect_dlc,
    expect_min_dlc,
    info_id,
)
from conductor_platforms.hubo_can_boards import MotorBoard

SM24_MAX = 0x7FFFFF
INT16_MAX = 0x7FFF
#: Current scale [A per unit] and the byte index of each channel, by board kind.
CURRENT_SCALE = {"2ch": 0.01, "3ch": 1 / 250, "5ch": 0.001}
CURRENT_BYTES = {"3ch": (0, 1, 3), "5ch": (0, 1, 2, 4, 5)}
#: (first channel, channel count) of each 5-channel frame part.
PARTS_5CH = ((0, 3), (3, 2))


def encode_sm24(value: int) -> bytes:
    """24-bit little-endian sign-magnitude: bit 23 = sign, bits 0–22 = magnitude.

    Raises:
        ValueError: ``|value|`` exceeds 2²³ - 1.
    """
    magnitude = abs(value)
    if magnitude > SM24_MAX:
        raise ValueError(f"{value} counts do not fit 24-bit sign-magnitude (|counts| <= {SM24_MAX})")
    word = magnitude | (0x800000 if value < 0 else 0)
    return word.to_bytes(3, "little")


def decode_sm24(data: bytes) -> int:
    """Inverse of :func:`encode_sm24` (a negative zero decodes to 0)."""
    word = int.from_bytes(data[:3], "little")
    magnitude = word & SM24_MAX
    return -magnitude if word & 0x800000 else magnitude


def _int16s(values: Sequence[int], board: MotorBoard) -> bytes:
    for v in values:
        if not -INT16_MAX - 1 <= v <= INT16_MAX:
            raise ValueError(f"{board.name}: {v} counts do not fit int16")
    return struct.pack(f"<{len(values)}h", *values)


def _check_channels(board: MotorBoard, counts: Sequence[int]) -> None:
    allowed = (1, 2) if board.kind == "2ch" else (board.channels,)
    if len(counts) not in allowed:
        raise ValueError(f"{board.name} ({board.kind}) takes {' or '.join(map(str, allowed))} values, "
                         f"got {len(counts)}")


def reference_frames(board: MotorBoard, counts: Sequence[int]) -> list[Frame]:
    """Position reference frame(s) for ``board``: one frame, two for a 5-channel board.

    Args:
        counts: encoder counts per channel; a 2-channel board also takes one value.
    """
    _check_channels(board, counts)
    can_id = REF_BASE + board.bno
    if board.kind == "2ch":
        second = counts[1] if len(counts) == 2 else counts[0]
        return [Frame(can_id, encode_sm24(counts[0]) + encode_sm24(second))]
    if board.kind == "3ch":
        return [Frame(can_id, _int16s(counts, board))]
    return [Frame(can_id, _int16s(counts[first:first + n], board)) for first, n in PARTS_5CH]


def decode_reference(board: MotorBoard, frame: Frame) -> tuple[int, list[int]]:
    """(first channel, counts) of a reference frame sent to ``board``."""
    if board.kind == "2ch":
        expect_dlc(frame, 6, f"reference to {board.name}")
        return 0, [decode_sm24(frame.data[0:3]), decode_sm24(frame.data[3:6])]
    if board.kind == "3ch":
        expect_dlc(frame, 6, f"reference to {board.name}")
        return 0, list(struct.unpack("<3h", frame.data))
    return _decode_5ch_part(frame, f"reference to {board.name}")


def _decode_5ch_part(frame: Frame, what: str) -> tuple[int, list[int]]:
    """(first channel, counts) of one part of a 5-channel frame, told apart by its DLC."""
    for first, n in PARTS_5CH:
        if frame.dlc == 2 * n:
            return first, list(struct.unpack(f"<{n}h", frame.data))
    raise FrameError(f"{what} (CAN id 0x{frame.can_id:03X}): DLC {frame.dlc}, expected 6 or 4")


def encoder_parts(board: MotorBoard) -> int:
    """Encoder requests needed to read every channel of ``board`` (2 for a 5-channel board)."""
    return len(PARTS_5CH) if board.kind == "5ch" else 1


def encoder_frame(board: MotorBoard, counts: Sequence[int], part: int = 0) -> Frame:
    """Encoder reply of ``board`` for request ``part``; ``counts`` holds every channel."""
    if len(counts) != board.channels:
        raise ValueError(f"{board.name} has {board.channels} channels, got {len(counts)} counts")
    can_id = ENC_BASE + board.bno
    if board.kind == "2ch":
        return Frame(can_id, struct.pack("<2i", *counts))
    if board.kind == "3ch":
        return Frame(can_id, _int16s(counts, board))
    first, n = PARTS_5CH[part]
    return Frame(can_id, _int16s(counts[first:first + n], board))


def decode_encoder(board: MotorBoard, frame: Frame) -> tuple[int, list[int]]:
    """(first channel, counts) of an encoder reply from ``board``."""
    if board.kind == "2ch":
        expect_dlc(frame, 8, f"encoder reply from {board.name}")
        return 0, list(struct.unpack("<2i", frame.data))
    if board.kind == "3ch":
        expect_dlc(frame, 6, f"encoder reply from {board.name}")
        return 0, list(struct.unpack("<3h", frame.data))
    return _decode_5ch_part(frame, f"encoder reply from {board.name}")


@dataclass(frozen=True)
class CurrentReading:
    """Motor currents of one board.

    Attributes:
        amps: current magnitude per channel [A] (the boards report no sign).
        temperature: board temperature byte, or None (5-channel boards).
    """

    amps: tuple[float, ...]
    temperature: int | None


def current_frame(board: MotorBoard, amps: Sequence[float], temperature: int = 0) -> Frame:
    """Current reply of ``board``; magnitudes saturate at the largest encodable value."""
    if len(amps) != board.channels:
        raise ValueError(f"{board.name} has {board.channels} channels, got {len(amps)} currents")
    scale = CURRENT_SCALE[board.kind]
    temp = min(max(int(temperature), 0), 255)
    if board.kind == "2ch":
        units = [min(int(round(abs(a) / scale)), 0x3FF) for a in amps]
        low = (units[0] & 3) | ((units[1] & 3) << 2)
        return Frame(CURRENT_BASE + board.bno, bytes([units[0] >> 2, units[1] >> 2, temp, low]))
    data = bytearray(4 if board.kind == "3ch" else 6)
    if board.kind == "3ch":
        data[2] = temp
    for index, a in zip(CURRENT_BYTES[board.kind], amps):
        data[index] = min(int(round(abs(a) / scale)), 0xFF)
    return Frame(CURRENT_BASE + board.bno, bytes(data))


def decode_current(board: MotorBoard, frame: Frame) -> CurrentReading:
    """Currents [A] and temperature of a current reply from ``board``."""
    scale = CURRENT_SCALE[board.kind]
    if board.kind == "2ch":
        expect_min_dlc(frame, 4, f"current reply from {board.name}")
        b = frame.data
        units = [(b[i] << 2) | ((b[3] >> (2 * i)) & 3) for i in range(2)]
        return CurrentReading(tuple(u * scale for u in units), b[2])
    indices = CURRENT_BYTES[board.kind]
    expect_min_dlc(frame, indices[-1] + 1, f"current reply from {board.name}")
    amps = tuple(frame.data[i] * scale for i in indices)
    return CurrentReading(amps, frame.data[2] if board.kind == "3ch" else None)


@dataclass(frozen=True)
class BoardInfo:
    """Board-info reply (0x190 + BNO, + 0x80 for sensor boards).

    The layout is a Conductor convention (the facts give only the id): byte 0
    motor channels (0 for sensor and power boards), byte 1 CAN rate [ms].

    Attributes:
        channels: motor channels of the board.
        can_rate_ms: the CAN rate byte of the last board-info request.
    """

    channels: int
    can_rate_ms: int


def info_frame(bno: int, info: BoardInfo) -> Frame:
    """Board-info reply of board ``bno``."""
    return Frame(info_id(bno), bytes([info.channels & 0xFF, info.can_rate_ms & 0xFF]))


def decode_info(frame: Frame, board: str) -> BoardInfo:
    """The board info in a board-info reply from ``board``."""
    expect_min_dlc(frame, 2, f"board info from {board}")
    return BoardInfo(frame.data[0], frame.data[1])
