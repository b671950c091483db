"""Choosing a protocol: one :class:`Codec` value per Dynamixel protocol version.

The bus and the emulator are written once against this interface; the
framing details live in :mod:`.protocol1` and :mod:`.protocol2`.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

from . import protocol1, protocol2
from .packets import Packet


@dataclass(frozen=True)
class Codec:
    """Framing functions and sizes of one protocol version.

    Attributes:
        number: 1 or 2.
        instruction_overhead: framing bytes around an instruction's parameters.
        status_overhead: framing bytes around a status packet's data.
        max_id: highest device id.
    """

    number: int
    instruction_overhead: int
    status_overhead: int
    max_id: int
    _module: ModuleType

    def encode(self, device_id: int, instruction: int, params: bytes = b"") -> bytes:
        """Instruction frame bytes."""
        return self._module.encode(device_id, instruction, params)

    def encode_status(self, device_id: int, error: int, data: bytes = b"") -> bytes:
        """Status frame bytes."""
        return self._module.encode_status(device_id, error, data)

    def encode_packet(self, packet: Packet) -> bytes:
        """Bytes of a decoded packet (instruction or status)."""
        return self._module.encode_packet(packet)

    def parser(self, status: bool) -> protocol1.Parser | protocol2.Parser:
        """A fresh incremental parser (``status`` True on the host side)."""
        return self._module.Parser(status)


PROTOCOL1 = Codec(1, protocol1.INSTRUCTION_OVERHEAD, protocol1.STATUS_OVERHEAD, protocol1.MAX_ID, protocol1)
PROTOCOL2 = Codec(2, protocol2.INSTRUCTION_OVERHEAD, protocol2.STATUS_OVERHEAD, protocol2.MAX_ID, protocol2)


def codec_for(protocol: int) -> Codec:
    """The codec of protocol ``1`` or ``2``; ``ValueError`` otherwise."""
    if protocol == 1:
        return PROTOCOL1
    if protocol == 2:
        return PROTOCOL2
    raise ValueError(f"Dynamixel protocol must be 1 or 2, got {protocol!r}")
