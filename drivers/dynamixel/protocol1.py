"""Dynamixel protocol 1.0 framing: ``FF FF ID LEN INST P1..PN CHK``.

LEN counts the instruction (or error) byte, the parameters and the checksum
(N + 2); CHK is the inverted low byte of ``ID + LEN + INST + ΣP``. Status frames
carry the error byte where instructions carry the instruction. Pure functions
plus one incremental parser; ``sum`` over bytes keeps the checksum in C.
"""

from __future__ import annotations

from .packets import BROADCAST_ID, Instruction, Packet, StreamParser

HEADER = b"\xff\xff"
#: Bytes of framing around the parameters of an instruction (header, id, len, inst, chk).
INSTRUCTION_OVERHEAD = 6
#: Bytes of framing around the data of a status packet (header, id, len, err, chk).
STATUS_OVERHEAD = 6
#: Largest parameter count a frame can carry (LEN is one byte).
MAX_PARAMS = 253
#: Highest id a device may have.
MAX_ID = 0xFD


def checksum(body: bytes | bytearray | memoryview) -> int:
    """Protocol 1.0 checksum of ``ID LEN INST/ERR P1..PN``."""
    return ~sum(body) & 0xFF


def encode(device_id: int, instruction: int, params: bytes = b"") -> bytes:
    """Instruction frame bytes; raises ``ValueError`` naming what does not fit."""
    if not 0 <= device_id <= BROADCAST_ID:
        raise ValueError(f"protocol 1.0 packet: servo id {device_id} out of range 0..{BROADCAST_ID}")
    if len(params) > MAX_PARAMS:
        raise ValueError(f"protocol 1.0 packet to servo {device_id}: {len(params)} parameter bytes > {MAX_PARAMS}")
    body = bytes((device_id, len(params) + 2, instruction)) + params
    return HEADER + body + bytes((checksum(body),))


def encode_status(device_id: int, error: int, data: bytes = b"") -> bytes:
    """Status frame bytes: the error byte takes the instruction's place."""
    return encode(device_id, error, data)


def encode_packet(packet: Packet) -> bytes:
    """Bytes of ``packet``; status packets put the error byte where the instruction goes."""
    if packet.is_status:
        return encode_status(packet.id, packet.error, packet.data)
    return encode(packet.id, packet.instruction, packet.params)


class Parser(StreamParser):
    """Incremental frame parser that resynchronizes on garbage.

    Feed it byte chunks as they arrive; it returns the complete frames found
    and keeps a partial one buffered. A frame failing its checksum is counted
    in :attr:`corrupt` and scanning resumes one byte after its header, so a
    valid frame hidden behind garbage is still found.

    Args:
        status: True to decode status frames (byte 4 is the error), False for
            instruction frames (byte 4 is the instruction).
    """

    def feed(self, data: bytes | bytearray) -> list[Packet]:
        """Add ``data`` and return every complete frame, in arrival order."""
        if (not self._buf and len(data) >= 6 and data[3] == len(data) - 4 and data[:2] == HEADER and data[2] != 0xFF
                and checksum(data[2:-1]) == data[-1]):
            # exactly one frame, as when the bus reads a reply of known length: no buffering
            if self.status:
                return [Packet(data[2], Instruction.STATUS, bytes(data[4:-1]))]
            return [Packet(data[2], data[4], bytes(data[5:-1]))]
        buf = self._buf
        buf += data
        out: list[Packet] = []
        start = 0
        while True:
            i = buf.find(HEADER, start)
            if i < 0:
                start = len(buf) - 1 if buf.endswith(b"\xff") else len(buf)
                break
            if len(buf) < i + 4:
                start = i
                break
            device_id, length = buf[i + 2], buf[i + 3]
            if device_id == 0xFF:  # a run of FF: the header starts one byte later
                start = i + 1
                continue
            if length < 2:
                start = i + 1
                continue
            end = i + 4 + length
            if len(buf) < end:
                start = i
                break
            if checksum(buf[i + 2 : end - 1]) != buf[end - 1]:
                self.corrupt += 1
                start = i + 1
                continue
            code = buf[i + 4]
            params = bytes(buf[i + 5 : end - 1])
            if self.status:
                out.append(Packet(device_id, Instruction.STATUS, bytes((code,)) + params))
            else:
                out.append(Packet(device_id, code, params))
            start = end
        del buf[:start]
        return out
