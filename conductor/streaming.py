"""Live state streaming over Zenoh: selected state variables, a few times a second, to any client.

The robot side is :class:`StateStreamer`, called once per tick after the
recorder (``publish(tick, state)`` is the loop's ``on_tick`` signature); the
client side is :class:`StateSubscriber`. Both open their session with
:func:`conductor.zenoh_config.open_session` (loopback peer, no multicast).

Wire format (``docs/teleop-and-streaming.md``), under the key prefix ``K``
(``conductor/<platform>/state`` by default):

- ``K/schema``, a queryable answering with a UTF-8 JSON header: ``format``
  (:data:`FORMAT`), ``platform``, ``names`` and ``units`` of the streamed
  variables (``time`` first), ``rate_hz`` and ``schema_id`` (CRC-32 of the names);
- ``K/data``, one message per publish: a 16-byte little-endian header
  ``uint64 tick, uint32 schema_id, uint32 count`` followed by ``count``
  little-endian float64 values in ``names`` order (NaN where unset).

Publishing is throttled on run time (one message per ``1 / rate`` seconds of
the run; a lockstep run faster than real time streams faster in wall time) and
never blocks the control loop: the publisher drops a message rather than wait
for a slow network, and a Zenoh error is counted, not raised.
"""

from __future__ import annotations

import fnmatch
import json
import struct
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from conductor.errors import ConfigError
from conductor.state import Schema, State
from conductor.zenoh_config import open_session

#: Value of the header's ``format`` field.
FORMAT = "conductor-state/1"
#: Layout of a data message's header: tick, schema id, value count.
DATA_HEADER = struct.Struct("<QII")


@dataclass
class StreamConfig:
    """Live streaming of state variables (the run config's ``stream:`` section).

    Attributes:
        enabled: stream this run.
        key: key prefix; ``{platform}`` is replaced by the platform name.
        listen: endpoints this session listens on (``tcp/127.0.0.1:PORT`` only).
        connect: endpoints of other sessions to connect to (``tcp/127.0.0.1:PORT`` only).
        rate: messages per second of run time [Hz].
        include: glob patterns of the streamed variables (``time`` is always streamed).
    """

    enabled: bool = False
    key: str = "conductor/{platform}/state"
    listen: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    connect: list[str] = field(default_factory=list)
    rate: float = field(default=50.0, metadata={"min": 0.1, "max": 10000.0})
    include: list[str] = field(default_factory=lambda: ["time", "zmp.*", "com.*", "imu.*", "joint.*.pos"])


def check_key(key: str, path: str) -> str:
    """``key`` if it is a concrete Zenoh key (no wildcard, no empty chunk); raise naming ``path``."""
    if any(c in key for c in "*$?#") or not key:
        raise ConfigError(f"{path}: {key!r} must be a concrete key without wildcards")
    try:
        zenoh.KeyExpr(key)
    except zenoh.ZError as exc:
        raise ConfigError(f"{path}: {key!r} is not a valid Zenoh key: {exc}") from None
    return key


def select(schema: Schema, include: Sequence[str], path: str = "stream.include") -> np.ndarray:
    """Indices of the streamed variables: ``time``, then every other match of ``include`` in schema order.

    Raises:
        ConfigError: a pattern matches no variable (the message names it).
    """
    names = schema.names
    for i, pattern in enumerate(include):
        if not any(fnmatch.fnmatchcase(n, pattern) for n in names):
            raise ConfigError(f"{path}[{i}]: no state variable of {schema.platform_name} matches {pattern!r}")
    picked = [i for i, n in enumerate(names) if n != "time" and any(fnmatch.fnmatchcase(n, p) for p in include)]
    return np.array([schema.index("time"), *picked], dtype=np.intp)


@dataclass(frozen=True)
class StreamHeader:
    """The decoded ``K/schema`` header.

    Attributes:
        platform: platform name.
        names: streamed variables, ``time`` first.
        units: their units.
        rate_hz: messages per second of run time.
        schema_id: CRC-32 of the names, repeated in every data message.
    """

    platform: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    rate_hz: float
    schema_id: int

    def to_json(self) -> bytes:
        """The header as sent on ``K/schema``."""
        return json.dumps({"format": FORMAT, "platform": self.platform, "names": list(self.names),
                           "units": list(self.units), "rate_hz": self.rate_hz,
                           "schema_id": self.schema_id}).encode()

    @classmethod
    def from_json(cls, data: bytes) -> StreamHeader:
        """Parse a header; raises ``ValueError`` naming a missing field or a foreign format."""
        obj = json.loads(data)
        if obj.get("format") != FORMAT:
            raise ValueError(f"schema: format {obj.get('format')!r} is not {FORMAT!r}")
        try:
            return cls(obj["platform"], tuple(obj["names"]), tuple(obj["units"]), float(obj["rate_hz"]),
                       int(obj["schema_id"]))
        except KeyError as exc:
            raise ValueError(f"schema: missing field {exc}") from None


def schema_id(names: Sequence[str]) -> int:
    """CRC-32 of the names joined by newlines."""
    return zlib.crc32("\n".join(names).encode())


@dataclass(frozen=True)
class StateMessage:
    """One decoded data message.

    Attributes:
        tick: loop tick it was published at.
        values: values in ``names`` order.
        names: the header's names.
    """

    tick: int
    values: np.ndarray
    names: tuple[str, ...]

    def __getitem__(self, name: str) -> float:
        try:
            return float(self.values[self.names.index(name)])
        except ValueError:
            raise KeyError(f"variable {name!r} is not streamed") from None

    @property
    def time(self) -> float:
        """Run time of the tick [s]."""
        return float(self.values[0])


def encode_state(header: StreamHeader, tick: int, values: np.ndarray) -> bytes:
    """A data message: header struct then little-endian float64 values."""
    return DATA_HEADER.pack(tick, header.schema_id, len(values)) + np.asarray(values, dtype="<f8").tobytes()


def decode_state(header: StreamHeader, payload: bytes) -> StateMessage:
    """Decode a data message; raises ``ValueError`` on a foreign schema or a wrong length."""
    if len(payload) < DATA_HEADER.size:
        raise ValueError(f"data message: {len(payload)} bytes is shorter than its {DATA_HEADER.size}-byte header")
    tick, sid, count = DATA_HEADER.unpack_from(payload)
    if sid != header.schema_id:
        raise ValueError(f"data message: schema id {sid:#010x} is not the header's {header.schema_id:#010x}")
    if count != len(header.names) or len(payload) != DATA_HEADER.size + 8 * count:
        raise ValueError(f"data message: {len(payload)} bytes for {count} values; the header has "
                         f"{len(header.names)} names")
    values = np.frombuffer(payload, dtype="<f8", offset=DATA_HEADER.size).astype(float)
    return StateMessage(tick, values, header.names)


class StateStreamer:
    """Publishes selected state variables of a run (robot side).

    The session opens here; :meth:`close` closes it (call it on every exit path).

    Args:
        schema: the run's variables.
        config: what to stream, where and how often.
        path: config field of ``config``, for error messages.

    Raises:
        ConfigError: a bad key, endpoint or include pattern, or the port is taken.
    """

    def __init__(self, schema: Schema, config: StreamConfig, path: str = "stream"):
        self.config = config
        self.key = check_key(config.key.replace("{platform}", schema.platform_name), f"{path}.key")
        self.index = select(schema, config.include, f"{path}.include")
        names = [schema.names[i] for i in self.index]
        self.header = StreamHeader(schema.platform_name, tuple(names), tuple(schema.unit(n) for n in names),
                                   config.rate, schema_id(names))
        self.interval = 1.0 / config.rate
        self.published = 0
        self.errors = 0
        self.publish_seconds = 0.0
        self._next = -np.inf
        self.session = open_session(config.listen, config.connect, path)
        header = self.header.to_json()
        self._queryable = self.session.declare_queryable(
            f"{self.key}/schema", zenoh.handlers.Callback(lambda query: query.reply(query.key_expr, header)))
        self._publisher = self.session.declare_publisher(
            f"{self.key}/data", congestion_control=zenoh.CongestionControl.DROP)

    def publish(self, tick: int, state: State) -> None:
        """Send this tick's selected values if ``1 / rate`` of run time has passed since the last message."""
        t = state.values[self.index[0]]
        if t + 1e-9 < self._next:
            return
        self._next += self.interval
        if self._next <= t:  # the first message, or a rate above the loop's
            self._next = t + self.interval
        started = time.perf_counter()
        try:
            self._publisher.put(encode_state(self.header, tick, state.values[self.index]))
            self.published += 1
        except zenoh.ZError:
            self.errors += 1
        self.publish_seconds += time.perf_counter() - started

    def metrics(self) -> dict[str, Any]:
        """Messages sent, Zenoh errors, bytes per message and mean publish time, for ``summary.json``."""
        return {"key": self.key, "variables": len(self.index), "published": self.published, "errors": self.errors,
                "message_bytes": DATA_HEADER.size + 8 * len(self.index),
                "publish_us_mean": 1e6 * self.publish_seconds / max(self.published, 1)}

    def close(self) -> None:
        """Undeclare and close the session (safe to call twice)."""
        if not self.session.is_closed():
            self.session.close()


class StateSubscriber:
    """Receives a :class:`StateStreamer`'s messages (client side, tools and tests).

    Args:
        key: the streamer's key prefix with the platform filled in (``conductor/mini_hubo/state``).
        listen: endpoints to listen on (``tcp/127.0.0.1:PORT``).
        connect: endpoints to connect to, e.g. the streamer's listen endpoint.
        capacity: messages kept until :meth:`receive` takes them; older ones are dropped.
    """

    def __init__(self, key: str, listen: Sequence[str] = (), connect: Sequence[str] = (), capacity: int = 4096):
        self.key = check_key(key, "subscriber.key")
        self.header: StreamHeader | None = None
        self.session = open_session(listen, connect, "subscriber")
        self._subscriber = self.session.declare_subscriber(f"{self.key}/data", zenoh.handlers.RingChannel(capacity))

    def fetch_header(self, timeout: float = 5.0) -> StreamHeader:
        """Query ``K/schema`` until a streamer answers.

        Raises:
            TimeoutError: no streamer answered within ``timeout`` seconds.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for reply in self.session.get(f"{self.key}/schema", timeout=min(0.5, timeout)):
                if reply.ok is not None:
                    self.header = StreamHeader.from_json(reply.ok.payload.to_bytes())
                    return self.header
            time.sleep(0.05)
        raise TimeoutError(f"no streamer answered on {self.key}/schema within {timeout} s")

    def receive(self, timeout: float = 1.0) -> StateMessage | None:
        """The next message, decoded (the header is fetched first if needed); None after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while True:
            sample = self._subscriber.try_recv()
            if sample is not None:
                header = self.header or self.fetch_header(max(deadline - time.monotonic(), 0.5))
                return decode_state(header, sample.payload.to_bytes())
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.001)

    def close(self) -> None:
        """Close the session (safe to call twice)."""
        if not self.session.is_closed():
            self.session.close()

    def __enter__(self) -> StateSubscriber:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
