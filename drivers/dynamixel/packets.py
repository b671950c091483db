"""Packet types shared by both Dynamixel protocols.

A :class:`Packet` is one decoded frame: who it is for (or from), the
instruction byte and the parameter bytes. Status packets are frames whose
instruction is :attr:`Instruction.STATUS` (0x55 in protocol 2.0; protocol 1.0
status frames have no instruction byte, so the codec fills it in); their first
parameter is the error byte. The codecs in :mod:`.protocol1` and
:mod:`.protocol2` turn packets into bytes and back.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

#: Packets to this id reach every servo; only PING is answered.
BROADCAST_ID = 0xFE


class Instruction(enum.IntEnum):
    """Instruction bytes (e-manual names); STATUS marks a reply."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    RESET = 0x06
    REBOOT = 0x08
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    BULK_READ = 0x92
    BULK_WRITE = 0x93


@dataclass(frozen=True)
class Packet:
    """One decoded frame.

    Attributes:
        id: device id or :data:`BROADCAST_ID`.
        instruction: instruction byte; :attr:`Instruction.STATUS` for replies.
        params: parameter bytes, unstuffed; for a status packet the error byte
            comes first (see :attr:`error` and :attr:`data`).
    """

    id: int
    instruction: int
    params: bytes = b""

    @property
    def is_status(self) -> bool:
        """True for a reply from a device."""
        return self.instruction == Instruction.STATUS

    @property
    def error(self) -> int:
        """Error byte of a status packet."""
        return self.params[0]

    @property
    def data(self) -> bytes:
        """Payload of a status packet (the bytes after the error byte)."""
        return self.params[1:]

    def describe(self) -> str:
        """Short human text for errors: ``"READ to servo 7 (4 param bytes)"``."""
        try:
            name = Instruction(self.instruction).name
        except ValueError:
            name = f"instruction 0x{self.instruction:02X}"
        who = "broadcast" if self.id == BROADCAST_ID else f"servo {self.id}"
        if self.is_status:
            return f"STATUS from {who} (error 0x{self.error:02X}, {len(self.data)} data bytes)"
        return f"{name} to {who} ({len(self.params)} param bytes)"


def check_id(device_id: int, max_id: int, allow_broadcast: bool = True) -> None:
    """Raise ``ValueError`` naming ``device_id`` if it is not a valid target."""
    if device_id == BROADCAST_ID and allow_broadcast:
        return
    if not 0 <= device_id <= max_id:
        raise ValueError(f"servo id {device_id} out of range 0..{max_id}")


class StreamParser:
    """State shared by the protocols' incremental parsers: the byte buffer and a corrupt count.

    Args:
        status: True when only status frames are expected (see each protocol's ``Parser``).
    """

    def __init__(self, status: bool):
        self.status = status
        #: Frames dropped as corrupt (bad checksum/CRC, unexpected kind) since the last :meth:`reset`.
        self.corrupt = 0
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes buffered but not yet part of a complete frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes and the corrupt count."""
        self._buf.clear()
        self.corrupt = 0
