"""Dynamixel protocol 2.0 framing: ``FF FF FD 00 ID LEN_L LEN_H INST P1..PN CRC_L CRC_H``.

LEN counts the instruction byte, the (stuffed) parameters and the CRC. The CRC
is CRC-16/BUYPASS (polynomial 0x8005, initial 0, no reflection, no final XOR)
over every byte from the first FF to the last parameter, sent low byte first.
Byte stuffing: wherever ``FF FF FD`` occurs in the instruction and parameters,
an extra ``FD`` follows it on the wire, so the header never appears inside a
frame. Status frames use instruction 0x55 and put the error byte first.
"""

from __future__ import annotations

from .packets import BROADCAST_ID, Packet, StreamParser

HEADER = b"\xff\xff\xfd\x00"
_PATTERN = b"\xff\xff\xfd"
_STUFFED = b"\xff\xff\xfd\xfd"
#: Bytes of framing around the parameters of an instruction (header 4, id, len 2, inst, crc 2).
INSTRUCTION_OVERHEAD = 10
#: Bytes of framing around the data of a status packet (instruction overhead + error byte).
STATUS_OVERHEAD = 11
#: Largest LEN the parser accepts; longer claims are treated as garbage.
MAX_LENGTH = 1024
#: Highest id a device may have.
MAX_ID = 0xFC


def _crc_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes | bytearray, crc: int = 0) -> int:
    """CRC-16 of ``data`` continuing from ``crc``; ``crc16(b"123456789") == 0xFEE8``."""
    table = _TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFF00) ^ table[(crc >> 8) ^ byte]
    return crc


def stuff(data: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` (occurrences cannot overlap)."""
    return data.replace(_PATTERN, _STUFFED) if _PATTERN in data else data


def unstuff(data: bytes) -> bytes:
    """Undo :func:`stuff`."""
    return data.replace(_STUFFED, _PATTERN) if _STUFFED in data else data


def encode(device_id: int, instruction: int, params: bytes = b"") -> bytes:
    """Instruction (or, with 0x55, status) frame bytes; raises ``ValueError`` naming what does not fit."""
    if not 0 <= device_id <= BROADCAST_ID or device_id == 0xFD:
        raise ValueError(f"protocol 2.0 packet: servo id {device_id} is not 0..{MAX_ID} or broadcast")
    payload = stuff(bytes((instruction,)) + params)
    length = len(payload) + 2
    if length > MAX_LENGTH:
        raise ValueError(f"protocol 2.0 packet to servo {device_id}: length {length} > {MAX_LENGTH}")
    frame = HEADER + bytes((device_id, length & 0xFF, length >> 8)) + payload
    crc = crc16(frame)
    return frame + bytes((crc & 0xFF, crc >> 8))


def encode_status(device_id: int, error: int, data: bytes = b"") -> bytes:
    """Status frame bytes: instruction 0x55, then the error byte and ``data``."""
    return encode(device_id, 0x55, bytes((error,)) + data)


def encode_packet(packet: Packet) -> bytes:
    """Bytes of ``packet`` (status packets carry 0x55 then the error byte)."""
    return encode(packet.id, packet.instruction, packet.params)


class Parser(StreamParser):
    """Incremental frame parser that resynchronizes on garbage.

    Returns complete frames (instructions and status alike: a status frame has
    instruction 0x55 and its error byte first in ``params``), keeps a partial
    one buffered, counts CRC failures in :attr:`corrupt` and resumes scanning
    one byte after a bad frame's header. Claimed lengths above
    :data:`MAX_LENGTH` are garbage, which bounds how long a false header can
    hold back the stream.

    Args:
        status: True if only status frames are expected (others are dropped
            and counted as corrupt), False to return every frame.
    """

    def feed(self, data: bytes | bytearray) -> list[Packet]:
        """Add ``data`` and return every complete frame, in arrival order."""
        buf = self._buf
        buf += data
        out: list[Packet] = []
        start = 0
        while True:
            i = buf.find(HEADER, start)
            if i < 0:
                start = max(start, len(buf) - 3)  # a header may straddle chunks
                break
            if len(buf) < i + 7:
                start = i
                break
            device_id = buf[i + 4]
            length = buf[i + 5] | (buf[i + 6] << 8)
            if device_id in (0xFD, 0xFF) or not 3 <= length <= MAX_LENGTH:
                start = i + 1
                continue
            end = i + 7 + length
            if len(buf) < end:
                start = i
                break
            if crc16(buf[i : end - 2]) != buf[end - 2] | (buf[end - 1] << 8):
                self.corrupt += 1
                start = i + 1
                continue
            payload = unstuff(bytes(buf[i + 7 : end - 2]))
            start = end
            if self.status and (payload[0] != 0x55 or len(payload) < 2):
                self.corrupt += 1
                continue
            out.append(Packet(device_id, payload[0], payload[1:]))
        del buf[:start]
        return out
