"""A Dynamixel bus over pyserial: instructions out, status packets back.

One :class:`DynamixelBus` owns one port and speaks one protocol. Every
transaction computes the bytes its replies will take, reads them against a
deadline derived from :class:`~.timing.BusTiming` (counted from when the line
is free of our earlier frames), retries what went missing (only the missing
servos, for SYNC_READ and BULK_READ) a bounded number of times, then raises an
error naming the servo ids. One reply is awaited in ``select``, which wakes
when it comes; a chain of replies is slept through but its last
:data:`WAKE_EARLY`. Transactions without variable content (READ, SYNC_READ,
BULK_READ, PING) are encoded once and cached with their reply sizes and
timeouts: a protocol 1.0 tick is 22 READs, and the Python between a reply and
the next instruction is dead bus time. For the same reason a block of READs
sends each READ as soon as the previous reply is in and parses that reply
while the next one is on the line (:meth:`DynamixelBus.read_block`).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import status_error
from .errors import CorruptReplyError, NoReplyError, ServoStatusError
from .packets import BROADCAST_ID, Instruction, Packet, check_id
from .port import Port
from .protocol import codec_for
from .timing import BusTiming

#: How long before a chain of replies should be complete the bus stops sleeping and waits
#: in ``select`` [s]. ``time.sleep`` ends 20–60 µs late on the project's VM even with 1 ns
#: timer slack; waking early costs a wake-up or two for replies still coming instead.
WAKE_EARLY = 150e-6


@dataclass(frozen=True)
class _Plan:
    """An encoded instruction and the replies it asks for, with their wire time and timeout."""

    what: str
    frame: bytes
    sizes: dict[int, int]  # servo id → data bytes of its reply
    lengths: dict[int, int]  # servo id → bytes of its status frame
    total: int
    expected: float
    timeout: float


@dataclass
class BusStats:
    """Counters since the bus opened (for ``Driver.metrics``)."""

    transactions: int = 0
    retries: int = 0
    timeouts: int = 0
    corrupt: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0


class DynamixelBus:
    """Instructions and replies on one serial bus.

    Args:
        port: the byte transport (see :mod:`.port`).
        protocol: 1 or 2.
        timing: wire-time model used for timeouts.
        retries: extra attempts after a missing or corrupt reply.
        status_return_level: what the servos answer (0 PING only, 1 also READ,
            2 everything, the factory default).
    """

    def __init__(self, port: Port, protocol: int, timing: BusTiming, retries: int = 2, status_return_level: int = 2):
        if retries < 0:
            raise ValueError(f"bus retries must be >= 0, got {retries}")
        self.port = port
        self.codec = codec_for(protocol)
        self.protocol = protocol
        self.timing = timing
        self.retries = retries
        self.status_return_level = status_return_level
        self.stats = BusStats()
        self._parser = self.codec.parser(status=True)
        self._lock = threading.Lock()
        self._plans: dict[tuple, _Plan] = {}
        self._dirty = False
        self._line_free = 0.0  # perf_counter time our last frame leaves the line

    # -- transactions ---------------------------------------------------------------------

    def _plan(self, what: str, frame: bytes, sizes: dict[int, int]) -> _Plan:
        """The plan of an encoded instruction answered by ``sizes`` (servo id → data bytes)."""
        lengths = {i: self.codec.status_overhead + s for i, s in sizes.items()}
        total = sum(lengths.values())
        expected = self.timing.expected(len(frame), total, len(lengths))
        timeout = self.timing.timeout(len(frame), total, len(lengths))
        return _Plan(what, frame, sizes, lengths, total, expected, timeout)

    def _cached(self, key: tuple, make) -> _Plan:
        """The plan stored under ``key``, made by ``make()`` the first time."""
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = make()
        return plan

    def _transmit(self, frame: bytes) -> float:
        """Write ``frame``; returns when it starts on the line, after our earlier frames (``perf_counter``)."""
        if self._dirty:
            self.port.discard_input()
            self._parser.reset()
            self._dirty = False
        now = time.perf_counter()  # before the write: the frame cannot reach the line sooner
        self.port.write(frame)
        self.stats.transactions += 1
        self.stats.bytes_sent += len(frame)
        return self._line_free if self._line_free > now else now

    def _send(self, frame: bytes) -> None:
        """Send a frame nobody answers."""
        with self._lock:
            self._line_free = self._transmit(frame) + self.timing.wire_time(len(frame))

    def _exchange(self, plan: _Plan) -> tuple[dict[int, Packet], int]:
        """Send the plan's frame; collect its status packets until all came or time ran out.

        Returns the packets by id and the number of corrupt frames seen.
        """
        start = self._transmit(plan.frame)
        port, parser, stats, lengths = self.port, self._parser, self.stats, plan.lengths
        if not lengths:
            self._line_free = start + self.timing.wire_time(len(plan.frame))
            return {}, 0
        deadline = start + plan.timeout
        if len(lengths) > 1:
            # Sleep through a chain of replies but its last part, so select wakes for few of them.
            pause = start + plan.expected - WAKE_EARLY - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
        got: dict[int, Packet] = {}
        corrupt_before = parser.corrupt
        want = plan.total
        while True:
            chunk = port.read(max(want - parser.pending, 1), deadline)
            if chunk:
                stats.bytes_received += len(chunk)
                for packet in parser.feed(chunk):
                    if packet.id in lengths and packet.id not in got:
                        got[packet.id] = packet
                        want -= lengths[packet.id]
                if len(got) == len(lengths):
                    break
            elif time.perf_counter() >= deadline:
                break
        self._line_free = 0.0  # the replies are in, or the deadline passed: the line is free now
        corrupt = parser.corrupt - corrupt_before
        if len(got) < len(lengths) or parser.pending:
            self._dirty = True
            stats.timeouts += len(got) < len(lengths)
        stats.corrupt += corrupt
        return got, corrupt

    def _request(self, what: str, build, ids: Sequence[int], sizes: Sequence[int]) -> dict[int, Packet]:
        """Run a transaction with retries; ``build(ids)`` encodes the frame for the ids still missing."""
        size_of = dict(zip(ids, sizes))

        def plan(missing: Sequence[int]) -> _Plan:
            return self._plan(what, build(missing), {i: size_of[i] for i in missing})

        return self._transact(plan(list(ids)), plan)

    def _transact(self, plan: _Plan, replan=None, tried: int = 0, corrupt: int = 0) -> dict[int, Packet]:
        """Run a planned transaction with retries; ``replan(ids)`` plans the ids still missing (else: resend).

        ``tried`` attempts were made elsewhere (:meth:`_read_each`) and count against the retries, as do
        the ``corrupt`` frames they saw.
        """
        ids = plan.sizes
        with self._lock:
            results: dict[int, Packet] = {}
            flagged = False  # a reply carries error flags
            for attempt in range(tried, self.retries + 1):
                if attempt:
                    self.stats.retries += 1
                    self._drain(plan.timeout)  # late replies to the failed attempt must not answer this one
                    if replan is not None:
                        plan = replan([i for i in ids if i not in results])
                got, bad = self._exchange(plan)
                corrupt += bad
                for servo_id, packet in got.items():
                    verdict = self._verdict(packet, ids[servo_id])
                    if verdict is None:
                        corrupt += 1
                        continue
                    flagged |= verdict
                    results[servo_id] = packet
                if len(results) == len(ids):
                    break
            else:
                self._drain(plan.timeout)  # nor answer the next request
        if len(results) < len(ids):
            missing = tuple(i for i in ids if i not in results)
            attempts = self.retries + 1
            who = ", ".join(str(i) for i in missing)
            if corrupt:
                raise CorruptReplyError(
                    f"servo {who}: corrupt status replies to {plan.what} ({corrupt} bad frames, {attempts} attempts)",
                    missing,
                )
            raise NoReplyError(f"servo {who}: no status reply to {plan.what} ({attempts} attempts)", missing)
        if flagged:
            self._check_errors(plan.what, results)
        return results

    def _verdict(self, packet: Packet, size: int) -> bool | None:
        """Whether a reply carries error flags (True), is clean (False) or must be retried (None).

        Retried: a transient error (the servo saw a garbled instruction) or a clean reply of the wrong size.
        """
        error = packet.params[0]
        if error:
            return None if status_error.decode(self.protocol, error).transient else True
        return False if len(packet.params) == 1 + size else None

    def _drain(self, quiet: float) -> None:
        """Discard input until the line has been quiet for ``quiet`` seconds (at most twice that).

        Before a retry and after a transaction that failed, the replies to the attempt that timed out
        may still come; read as answers to the next request they would put the bus one request behind.
        """
        now = time.perf_counter()
        until, limit = now + quiet, now + 2 * quiet
        while now < limit:
            chunk = self.port.read(4096, min(until, limit))
            now = time.perf_counter()
            if chunk:
                self.stats.bytes_received += len(chunk)
                until = now + quiet
            elif now >= until:
                break
        self._parser.reset()
        self._dirty = False

    def _check_errors(self, what: str, results: dict[int, Packet]) -> None:
        """Raise :class:`ServoStatusError` for the flagged replies, alarms first."""
        bad = [(i, p) for i, p in results.items() if p.error]
        bad.sort(key=lambda item: not status_error.decode(self.protocol, item[1].error).alarm)
        servo_id, packet = bad[0]
        status = status_error.decode(self.protocol, packet.error)
        also = f" (also servo {', '.join(str(i) for i, _ in bad[1:])})" if len(bad) > 1 else ""
        error = ServoStatusError(f"servo {servo_id}: {status} in reply to {what}{also}", servo_id, status, packet.data)
        error.servo_ids = tuple(i for i, _ in bad)
        raise error

    def _replies_to(self, device_id: int, level: int) -> bool:
        return device_id != BROADCAST_ID and self.status_return_level >= level

    def _addr(self, address: int, size: int) -> bytes:
        if self.protocol == 1:
            if not (0 <= address <= 0xFF and 0 <= size <= 0xFF):
                raise ValueError(f"protocol 1.0: address {address} / length {size} must fit one byte")
            return bytes((address, size))
        return address.to_bytes(2, "little") + size.to_bytes(2, "little")

    # -- instructions ---------------------------------------------------------------------

    def ping(self, device_id: int) -> int | None:
        """PING ``device_id``; its model number (protocol 2.0 reply; protocol 1.0 reads address 0).

        Returns None under protocol 1.0 when the status return level forbids the READ.
        """
        check_id(device_id, self.codec.max_id, allow_broadcast=False)
        size = 3 if self.protocol == 2 else 0

        def make() -> _Plan:
            return self._plan("PING", self.codec.encode(device_id, Instruction.PING), {device_id: size})

        reply = self._transact(self._cached(("ping", device_id), make))[device_id]
        if self.protocol == 2:
            return int.from_bytes(reply.data[:2], "little")
        if self.status_return_level < 1:
            return None
        return int.from_bytes(self.read(device_id, 0, 2), "little")

    def scan(self, ids: Sequence[int], retries: int = 0) -> dict[int, int | None]:
        """Ping each id with ``retries`` extra attempts; the ids that answered and their model numbers.

        A device answering with error flags set counts as found (model None).
        """
        found: dict[int, int | None] = {}
        saved, self.retries = self.retries, retries
        try:
            for device_id in ids:
                try:
                    found[device_id] = self.ping(device_id)
                except ServoStatusError:
                    found[device_id] = None
                except (NoReplyError, CorruptReplyError):
                    continue
        finally:
            self.retries = saved
        return found

    def read(self, device_id: int, address: int, size: int) -> bytes:
        """READ ``size`` bytes from ``address`` of ``device_id``."""
        if self.status_return_level < 1:
            raise ValueError(f"servo {device_id}: status return level 0 means READ is never answered")
        return self._transact(self._read_plan(device_id, address, size))[device_id].data

    def _read_plan(self, device_id: int, address: int, size: int) -> _Plan:
        """The cached plan of a READ."""
        key = ("read", device_id, address, size)
        plan = self._plans.get(key)
        if plan is None:
            check_id(device_id, self.codec.max_id, allow_broadcast=False)
            frame = self.codec.encode(device_id, Instruction.READ, self._addr(address, size))
            plan = self._plans[key] = self._plan(f"READ({address}, {size})", frame, {device_id: size})
        return plan

    def _read_each(self, address: int, size: int, ids: Sequence[int]) -> list[bytes]:
        """One READ per servo, each sent the moment the previous reply is complete.

        The reply to READ k is parsed while READ k+1 is on the line, so the
        Python of a turn is off the bus's critical path. A reply that is late,
        corrupt or of the wrong size goes through :meth:`read`'s retries (this
        attempt counted); flagged replies raise as one transaction's would.
        """
        plans = [self._read_plan(i, address, size) for i in ids]
        got: list[Packet | None] = [None] * len(plans)
        corrupt = [0] * len(plans)
        port, parser, stats = self.port, self._parser, self.stats
        with self._lock:
            start = self._transmit(plans[0].frame)
            for k, plan in enumerate(plans):
                deadline, want = start + plan.timeout, plan.total - parser.pending
                chunk = port.read(want, deadline)
                while len(chunk) < want:
                    more = port.read(want - len(chunk), deadline)
                    if not more and time.perf_counter() >= deadline:
                        break
                    chunk += more
                self._line_free = 0.0
                if len(chunk) < want:  # timed out: the next transmit discards what comes late
                    self._dirty = True
                    stats.timeouts += 1
                if k + 1 < len(plans):
                    start = self._transmit(plans[k + 1].frame)
                stats.bytes_received += len(chunk)
                before = parser.corrupt
                for packet in parser.feed(chunk):
                    if packet.id == ids[k] and got[k] is None:
                        got[k] = packet
                corrupt[k] = parser.corrupt - before
                stats.corrupt += corrupt[k]
        results: dict[int, Packet] = {}
        flagged = False
        for k, packet in enumerate(got):
            verdict = None if packet is None else self._verdict(packet, size)
            if verdict is None:
                packet = self._transact(plans[k], tried=1, corrupt=corrupt[k] + (packet is not None))[ids[k]]
            flagged |= bool(verdict)
            results[ids[k]] = packet
        if flagged:
            self._check_errors(plans[0].what, results)
        return [results[i].data for i in ids]

    def write(self, device_id: int, address: int, data: bytes) -> None:
        """WRITE ``data`` at ``address`` of ``device_id`` (or broadcast); waits for the reply if one comes."""
        self._write(Instruction.WRITE, device_id, address, data)

    def reg_write(self, device_id: int, address: int, data: bytes) -> None:
        """REG_WRITE: stage ``data`` at ``address``, applied by the next :meth:`action`."""
        self._write(Instruction.REG_WRITE, device_id, address, data)

    def _write(self, instruction: Instruction, device_id: int, address: int, data: bytes) -> None:
        check_id(device_id, self.codec.max_id)
        head = bytes((address,)) if self.protocol == 1 else address.to_bytes(2, "little")
        frame = self.codec.encode(device_id, instruction, head + bytes(data))
        if self._replies_to(device_id, 2):
            self._request(f"{instruction.name}({address}, {len(data)})", lambda _: frame, [device_id], [0])
        else:
            self._send(frame)

    def action(self, device_id: int = BROADCAST_ID) -> None:
        """ACTION: apply staged REG_WRITEs (broadcast by default)."""
        check_id(device_id, self.codec.max_id)
        frame = self.codec.encode(device_id, Instruction.ACTION)
        if self._replies_to(device_id, 2):
            self._request("ACTION", lambda _: frame, [device_id], [0])
        else:
            self._send(frame)

    def sync_write(self, address: int, size: int, ids: Sequence[int], data: np.ndarray | bytes) -> None:
        """SYNC_WRITE ``size`` bytes at ``address`` to each of ``ids`` (no replies).

        Args:
            data: (len(ids), size) uint8 array, or the concatenated bytes.
        """
        block = np.frombuffer(bytes(data), np.uint8) if isinstance(data, (bytes, bytearray)) else data
        block = np.asarray(block, dtype=np.uint8).reshape(len(ids), size)
        params = np.empty((len(ids), size + 1), np.uint8)
        params[:, 0] = ids
        params[:, 1:] = block
        head = self._addr(address, size)
        self._send(self.codec.encode(BROADCAST_ID, Instruction.SYNC_WRITE, head + params.tobytes()))

    def sync_read(self, address: int, size: int, ids: Sequence[int]) -> dict[int, bytes]:
        """SYNC_READ (protocol 2.0): ``size`` bytes at ``address`` from each of ``ids``."""
        if self.protocol != 2:
            raise ValueError("protocol 1.0 has no SYNC_READ; use read() per servo or bulk_read()")
        head = self._addr(address, size)

        def plan(missing: Sequence[int]) -> _Plan:
            def make() -> _Plan:
                frame = self.codec.encode(BROADCAST_ID, Instruction.SYNC_READ, head + bytes(missing))
                return self._plan(f"SYNC_READ({address}, {size})", frame, dict.fromkeys(missing, size))

            return self._cached(("sync_read", address, size, tuple(missing)), make)

        replies = self._transact(plan(ids), plan)
        return {i: replies[i].data for i in ids}

    def bulk_read(self, requests: Sequence[tuple[int, int, int]]) -> dict[int, bytes]:
        """BULK_READ: ``(id, address, size)`` per servo, one transaction (models with ``bulk_read`` only)."""
        spec = {i: (a, s) for i, a, s in requests}
        if len(spec) != len(requests):
            raise ValueError("bulk_read: each servo id may appear once")

        def make(missing: Sequence[int]) -> _Plan:
            if self.protocol == 1:
                params = b"\x00" + b"".join(bytes((spec[i][1], i, spec[i][0])) for i in missing)
            else:
                params = b"".join(bytes((i,)) + self._addr(*spec[i]) for i in missing)
            frame = self.codec.encode(BROADCAST_ID, Instruction.BULK_READ, params)
            return self._plan("BULK_READ", frame, {i: spec[i][1] for i in missing})

        def plan(missing: Sequence[int]) -> _Plan:
            return self._cached(("bulk_read",) + tuple((i,) + spec[i] for i in missing), lambda: make(missing))

        ids = [i for i, _, _ in requests]
        replies = self._transact(plan(ids), plan)
        return {i: replies[i].data for i in ids}

    def read_block(self, address: int, size: int, ids: Sequence[int]) -> np.ndarray:
        """The same registers of many servos as an (N, size) uint8 array.

        Protocol 2.0 uses one SYNC_READ; protocol 1.0 one READ per servo.
        """
        if self.protocol == 2:
            replies = self.sync_read(address, size, ids)
            return np.frombuffer(b"".join(replies[i] for i in ids), np.uint8).reshape(len(ids), size)
        if self.status_return_level < 1:
            raise ValueError(f"servos {list(ids)}: status return level 0 means READ is never answered")
        return np.frombuffer(b"".join(self._read_each(address, size, ids)), np.uint8).reshape(len(ids), size)
