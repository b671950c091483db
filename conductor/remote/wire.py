"""The split-process link's messages: one request from the controller, one reply from the driver server.

Both go over Zenoh pub/sub (``K/request`` and ``K/reply``, ``K`` = ``conductor/<platform>/driver``)
as bytes::

    header   <4sBIQ   magic b"CDR1", kind, session, seq
    request  JSON (lifecycle kinds), or float64 [time, joint.*.cmd ...] (WRITE), or nothing
    reply    <I JSON length, JSON ({} or {"error": ...}, lifecycle answers), then float64 values

``session`` is the proxy's random id (a server serves one controller); ``seq``
counts the proxy's requests, and a reply carries the seq it answers, so a late
reply is never taken for the next one. A reply's values are the driver's
provided variables in the order the server named at ``HELLO``.
"""

from __future__ import annotations

import enum
import json
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from conductor.errors import ConfigError, DriverError, FallDetected, SafetyError

#: First bytes of every message.
MAGIC = b"CDR1"
#: Message header: magic, kind, session, seq.
HEADER = struct.Struct("<4sBIQ")
#: Length of a reply's JSON part.
JSON_LENGTH = struct.Struct("<I")


class Kind(enum.IntEnum):
    """What a request asks (a reply repeats its request's kind)."""

    HELLO = 1  # JSON: platform, period, lockstep, safe_mode -> names, driver
    CONFIGURE = 2
    ACTIVATE = 3  # -> the first read
    READ = 4  # -> values
    WRITE = 5  # float64 [time, cmd...] -> the next read
    HELD = 6  # float64 [time]: one tick latched (hold or limp frames) -> the next read
    SAFE_STATE = 7  # JSON: mode
    CLOSE = 8


@dataclass(frozen=True)
class Message:
    """One decoded message.

    Attributes:
        kind: the request kind.
        session: the controller's session id.
        seq: the request's sequence number.
        data: the JSON part (lifecycle requests, every reply).
        values: the float64 part.
    """

    kind: Kind
    session: int
    seq: int
    data: dict[str, Any] = field(default_factory=dict)
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))


def encode_request(kind: Kind, session: int, seq: int, data: dict[str, Any] | None = None,
                   values: np.ndarray | None = None) -> bytes:
    """A request: JSON ``data`` or float64 ``values`` after the header."""
    head = HEADER.pack(MAGIC, kind, session, seq)
    if values is not None:
        return head + np.asarray(values, dtype="<f8").tobytes()
    return head + (json.dumps(data).encode() if data else b"")


def encode_reply(kind: Kind, session: int, seq: int, data: dict[str, Any] | None = None,
                 values: np.ndarray | None = None) -> bytes:
    """A reply: the JSON part (``{}`` when None), then float64 ``values``."""
    text = json.dumps(data or {}).encode()
    tail = np.asarray(values, dtype="<f8").tobytes() if values is not None else b""
    return HEADER.pack(MAGIC, kind, session, seq) + JSON_LENGTH.pack(len(text)) + text + tail


def _header(payload: bytes) -> tuple[Kind, int, int]:
    if len(payload) < HEADER.size:
        raise ValueError(f"driver link: {len(payload)} bytes is shorter than the {HEADER.size}-byte header")
    magic, kind, session, seq = HEADER.unpack_from(payload)
    if magic != MAGIC:
        raise ValueError(f"driver link: magic {magic!r} is not {MAGIC!r}")
    try:
        return Kind(kind), session, seq
    except ValueError:
        raise ValueError(f"driver link: unknown message kind {kind}") from None


def _floats(payload: bytes, offset: int) -> np.ndarray:
    if (len(payload) - offset) % 8:
        raise ValueError(f"driver link: {len(payload) - offset} value bytes are not a whole number of float64")
    return np.frombuffer(payload, dtype="<f8", offset=offset).astype(float)


def decode_request(payload: bytes) -> Message:
    """Decode a request; raises ``ValueError`` naming what is malformed."""
    kind, session, seq = _header(payload)
    if kind in (Kind.WRITE, Kind.HELD):
        return Message(kind, session, seq, values=_floats(payload, HEADER.size))
    body = payload[HEADER.size:]
    try:
        data = json.loads(body) if body else {}
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"driver link: {kind.name} request is not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"driver link: {kind.name} request must be a JSON object")
    return Message(kind, session, seq, data)


def decode_reply(payload: bytes) -> Message:
    """Decode a reply; raises ``ValueError`` naming what is malformed."""
    kind, session, seq = _header(payload)
    if len(payload) < HEADER.size + JSON_LENGTH.size:
        raise ValueError("driver link: a reply without its JSON length")
    (length,) = JSON_LENGTH.unpack_from(payload, HEADER.size)
    start = HEADER.size + JSON_LENGTH.size
    try:
        data = json.loads(payload[start : start + length])
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"driver link: reply JSON is not valid ({exc})") from None
    return Message(kind, session, seq, data, _floats(payload, start + length))


def error_data(exc: BaseException) -> dict[str, Any]:
    """The ``error`` of a reply for an exception the server met (its type, message and driver fault)."""
    out: dict[str, Any] = {"type": type(exc).__name__, "message": str(exc)}
    if isinstance(exc, DriverError):
        out["fault"] = exc.fault
    return out


def raise_error(error: dict[str, Any], where: str) -> None:
    """Raise on the controller what the server's reply ``error`` says (a fall as a fall, a fault as a fault).

    Raises:
        FallDetected, SafetyError, ConfigError or DriverError: the server's, its message prefixed by ``where``.
    """
    kind, text = error.get("type"), f"{where}: {error.get('message')}"
    if kind == "FallDetected":
        raise FallDetected(text)
    if kind == "SafetyError":
        raise SafetyError(text)
    if kind == "ConfigError":
        raise ConfigError(text)
    fault = error.get("fault") or {}
    raise DriverError(text, kind=fault.get("kind", "status"), device=fault.get("device", where),
                      ids=tuple(fault.get("ids", ())), joints=tuple(fault.get("joints", ())), hint=fault.get("hint"))
