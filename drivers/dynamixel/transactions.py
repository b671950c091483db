"""The transaction engine under :class:`~.bus.DynamixelBus`: frames out, status packets back.

Every transaction computes the bytes its replies will take, reads them against a
deadline derived from :class:`~.timing.BusTiming` (counted from when the line
is free of our earlier frames), retries what went missing (only the missing
servos, for SYNC_READ and BULK_READ) a bounded number of times, each retry
after a drain of late answers, then raises an error naming the servo ids. One
reply is awaited in ``select``, which wakes when it comes; a chain of replies
is slept through but its last :data:`WAKE_EARLY`. Transactions without
variable content (READ, SYNC_READ, BULK_READ, PING) are planned once (frame,
reply sizes, timeout) and cached.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

from . import status_error
from .errors import ALARM_HINT, CorruptReplyError, NoReplyError, ServoStatusError, servos
from .link import ByteLink
from .packets import BROADCAST_ID, Packet
from .protocol import codec_for
from .timing import BusTiming

#: How long before a chain of replies should be complete the bus stops sleeping and waits
#: in ``select`` [s]. ``time.sleep`` ends 20–60 µs late on the project's VM even with 1 ns
#: timer slack; waking early costs a wake-up or two for replies still coming instead.
WAKE_EARLY = 150e-6


@dataclass(frozen=True)
class Plan:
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


class Transactions:
    """Transactions on one serial bus; :class:`~.bus.DynamixelBus` adds the instructions.

    Args:
        link: the byte link and its clock (see :mod:`.link`).
        protocol: 1 or 2.
        timing: wire-time model used for timeouts.
        retries: extra attempts after a missing or corrupt reply.
        status_return_level: what the servos answer (0 PING only, 1 also READ,
            2 everything, the factory default).
    """

    def __init__(self, link: ByteLink, protocol: int, timing: BusTiming, retries: int = 2,
                 status_return_level: int = 2):
        if retries < 0:
            raise ValueError(f"bus retries must be >= 0, got {retries}")
        self.link = link
        self.codec = codec_for(protocol)
        self.protocol = protocol
        self.timing = timing
        self.retries = retries
        self.status_return_level = status_return_level
        self.stats = BusStats()
        self._parser = self.codec.parser(status=True)
        self._lock = threading.Lock()
        self._plans: dict[tuple, Plan] = {}
        self._dirty = False
        self._line_free = 0.0  # when our last frame leaves the line (link clock) [s]

    def _plan(self, what: str, frame: bytes, sizes: dict[int, int]) -> Plan:
        """The plan of an encoded instruction answered by ``sizes`` (servo id → data bytes)."""
        lengths = {i: self.codec.status_overhead + s for i, s in sizes.items()}
        total = sum(lengths.values())
        expected = self.timing.expected(len(frame), total, len(lengths))
        timeout = self.timing.timeout(len(frame), total, len(lengths))
        return Plan(what, frame, sizes, lengths, total, expected, timeout)

    def _cached(self, key: tuple, make) -> Plan:
        """The plan stored under ``key``, made by ``make()`` the first time."""
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = make()
        return plan

    def _transmit(self, frame: bytes) -> float:
        """Write ``frame``; returns when it starts on the line, after our earlier frames (link clock)."""
        if self._dirty:
            self.link.discard_input()
            self._parser.reset()
            self._dirty = False
        now = self.link.now()  # before the write: the frame cannot reach the line sooner
        self.link.write(frame)
        self.stats.transactions += 1
        self.stats.bytes_sent += len(frame)
        return self._line_free if self._line_free > now else now

    def _send(self, frame: bytes) -> None:
        """Send a frame nobody answers."""
        with self._lock:
            self._line_free = self._transmit(frame) + self.timing.wire_time(len(frame))

    def _exchange(self, plan: Plan) -> tuple[dict[int, Packet], int]:
        """Send the plan's frame; collect its status packets until all came or time ran out.

        Returns the packets by id and the number of corrupt frames seen.
        """
        return self._collect(plan, self._transmit(plan.frame))

    def _collect(self, plan: Plan, start: float) -> tuple[dict[int, Packet], int]:
        """The status packets of the plan's frame, sent at ``start``, and the corrupt frames seen."""
        link, parser, stats, lengths = self.link, self._parser, self.stats, plan.lengths
        if not lengths:
            self._line_free = start + self.timing.wire_time(len(plan.frame))
            return {}, 0
        deadline = start + plan.timeout
        if len(lengths) > 1:
            # Sleep through a chain of replies but its last part, so select wakes for few of them.
            pause = start + plan.expected - WAKE_EARLY - link.now()
            if pause > 0:
                link.sleep(pause)
        got: dict[int, Packet] = {}
        corrupt_before = parser.corrupt
        want = plan.total
        while True:
            chunk = link.read(max(want - parser.pending, 1), deadline)
            if chunk:
                stats.bytes_received += len(chunk)
                for packet in parser.feed(chunk):
                    if packet.id in lengths and packet.id not in got:
                        got[packet.id] = packet
                        want -= lengths[packet.id]
                if len(got) == len(lengths):
                    break
            elif link.now() >= deadline:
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

        def plan(missing: Sequence[int]) -> Plan:
            return self._plan(what, build(missing), {i: size_of[i] for i in missing})

        return self._transact(plan(list(ids)), plan)

    def _transact(self, plan: Plan, replan=None, tried: int = 0, corrupt: int = 0) -> dict[int, Packet]:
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
            tries = f"{self.retries + 1} attempts"
            if corrupt:
                raise CorruptReplyError.corrupt_reply(
                    servos(missing), f"to {plan.what} ({corrupt} bad frames, {tries})", ids=missing)
            raise NoReplyError.no_reply(servos(missing), f"to {plan.what} ({tries})", ids=missing)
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
        now = self.link.now()
        until, limit = now + quiet, now + 2 * quiet
        while now < limit:
            chunk = self.link.read(4096, min(until, limit))
            now = self.link.now()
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
        hint = (ALARM_HINT if status.alarm
                else "the instruction's address, length and value against the servo's control table")
        raise ServoStatusError.status(servos([servo_id]), f"{status} in reply to {what}{also}",
                                      ids=[i for i, _ in bad], hint=hint, status=status, data=packet.data)

    def _replies_to(self, device_id: int, level: int) -> bool:
        return device_id != BROADCAST_ID and self.status_return_level >= level

    def _addr(self, address: int, size: int) -> bytes:
        if self.protocol == 1:
            if not (0 <= address <= 0xFF and 0 <= size <= 0xFF):
                raise ValueError(f"protocol 1.0: address {address} / length {size} must fit one byte")
            return bytes((address, size))
        return address.to_bytes(2, "little") + size.to_bytes(2, "little")
