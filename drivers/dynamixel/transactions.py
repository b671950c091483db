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

How late each complete transaction was past its wire time is kept
(:class:`~.bus_stats.Lateness`): a missing reply's error says what allowance it had and
what the bus measured so far, so a fault and a busy machine read differently.
With ``max_latency`` set, the allowance follows the machine: the first attempt
is allowed twice the recent 99th-percentile lateness (at least the timing's
latency), each retry twice the attempt before, never more than ``max_latency``.
A machine that got busy survives with retries that wait longer; a servo that is
gone costs the sum of the attempts' allowances.
A reply whose error byte says the servo saw a garbled instruction (CHECKSUM,
INSTRUCTION, CRC) is retried; if every attempt ends so, it is reported as that
status, not as a corrupt reply. A protocol 2.0 alert makes the bus read the
servo's Hardware Error Status (``hardware_error_address``) and name the cause.
Each device answers per its status return level (:meth:`Transactions.set_level`):
at level 1 no WRITE is answered, at level 0 only PING.
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Sequence
from dataclasses import dataclass

from . import status_error
from .bus_stats import BusStats
from .errors import CorruptReplyError, NoReplyError, ServoStatusError, servos
from .link import ByteLink
from .packets import BROADCAST_ID, Instruction, Packet
from .protocol import codec_for
from .timing import BusTiming


class Verdict(enum.Enum):
    """What one status packet means for its transaction (:meth:`Transactions._verdict`)."""

    CLEAN = "clean"  # an answer
    FLAGGED = "flagged"  # an answer with error flags to report
    TRANSIENT = "transient"  # the servo saw a garbled instruction: retried
    WRONG_SIZE = "wrong size"  # a clean reply that does not fit the request: retried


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


class Transactions:
    """Transactions on one serial bus; :class:`~.bus.DynamixelBus` adds the instructions.

    Args:
        link: the byte link and its clock (see :mod:`.link`).
        protocol: 1 or 2.
        timing: wire-time model used for timeouts.
        retries: extra attempts after a missing or corrupt reply.
        status_return_level: what the devices answer unless :meth:`set_level`
            says otherwise (0 PING only, 1 also READ, 2 everything, the factory default).
        hardware_error_address: the Hardware Error Status register (protocol 2.0
            X-series: 70), read to name an alert's cause; None not to read it.
        max_latency: the most an attempt's allowance may grow to with the measured
            lateness and each retry [s]; 0 (or at most the timing's latency) keeps it fixed.
    """

    def __init__(self, link: ByteLink, protocol: int, timing: BusTiming, retries: int = 2,
                 status_return_level: int = 2, hardware_error_address: int | None = None, max_latency: float = 0.0):
        if retries < 0:
            raise ValueError(f"bus retries must be >= 0, got {retries}")
        self.link = link
        self.codec = codec_for(protocol)
        self.protocol = protocol
        self.timing = timing
        self.retries = retries
        self.status_return_level = status_return_level
        self.hardware_error_address = hardware_error_address
        self.max_latency = max_latency
        self.levels: dict[int, int] = {}
        self.stats = BusStats()
        self._parser = self.codec.parser(status=True)
        self._lock = threading.Lock()
        self._plans: dict[tuple, Plan] = {}
        self._dirty = False
        self._line_free = 0.0  # when our last frame leaves the line (link clock) [s]

    def level_of(self, device_id: int) -> int:
        """The status return level ``device_id`` answers at."""
        return self.levels.get(device_id, self.status_return_level)

    def set_level(self, device_id: int, level: int) -> None:
        """``device_id`` answers at status return ``level`` (0, 1 or 2) from now on."""
        if level not in (0, 1, 2):
            raise ValueError(f"servo {device_id}: status return level must be 0, 1 or 2, got {level}")
        self.levels[device_id] = level

    def retime(self, timing: BusTiming) -> None:
        """Use ``timing`` for the deadlines from now on (planned transactions are planned again)."""
        with self._lock:
            self.timing = timing
            self._plans.clear()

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

    def _extra(self, attempt: int) -> float:
        """What attempt ``attempt`` (0 first) is allowed beyond the timing's latency [s] (see the module docstring)."""
        latency = self.timing.latency
        if self.max_latency <= latency:
            return 0.0
        base = max(latency, 2.0 * self.stats.lateness.p99())
        return min(self.max_latency, base * 2**attempt) - latency

    def _exchange(self, plan: Plan, extra: float = 0.0) -> tuple[dict[int, Packet], int]:
        """Send the plan's frame; collect its status packets until all came or time ran out.

        Returns the packets by id and the number of corrupt frames seen.
        """
        return self._collect(plan, self._transmit(plan.frame), extra)

    def _collect(self, plan: Plan, start: float, extra: float = 0.0) -> tuple[dict[int, Packet], int]:
        """The status packets of the plan's frame, sent at ``start``, and the corrupt frames seen.

        ``extra`` [s] is allowed beyond the plan's timeout (:meth:`_extra`).
        """
        link, parser, stats, lengths = self.link, self._parser, self.stats, plan.lengths
        if not lengths:
            self._line_free = start + self.timing.wire_time(len(plan.frame))
            return {}, 0
        deadline = start + plan.timeout + extra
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
                    stats.lateness.add(link.now() - start - plan.expected)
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

    def _transact(self, plan: Plan, replan=None, tried: int = 0, corrupt: int = 0,
                  rejected: dict[int, Packet] | None = None) -> dict[int, Packet]:
        """Run a planned transaction with retries; ``replan(ids)`` plans the ids still missing (else: resend).

        ``tried`` attempts were made elsewhere (:meth:`_read_each`) and count against the retries, as do
        the ``corrupt`` frames they saw and the replies ``rejected`` for a transient error flag.
        """
        ids = plan.sizes
        rejected = dict(rejected or {})  # servo id → its last reply flagging a garbled instruction
        with self._lock:
            results: dict[int, Packet] = {}
            flagged = False  # a reply carries error flags
            for attempt in range(tried, self.retries + 1):
                if attempt:
                    self.stats.retries += 1
                    # late replies to the failed attempt must not answer this one
                    self._drain(plan.timeout + self._extra(attempt - 1))
                    if replan is not None:
                        plan = replan([i for i in ids if i not in results])
                got, bad = self._exchange(plan, self._extra(attempt))
                corrupt += bad
                for servo_id, packet in got.items():
                    verdict = self._verdict(packet, ids[servo_id])
                    if verdict is Verdict.TRANSIENT:
                        rejected[servo_id] = packet
                        continue
                    if verdict is Verdict.WRONG_SIZE:
                        corrupt += 1
                        continue
                    flagged |= verdict is Verdict.FLAGGED
                    results[servo_id] = packet
                if len(results) == len(ids):
                    break
            else:
                self._drain(plan.timeout + self._extra(self.retries))  # nor answer the next request
        if len(results) < len(ids):
            raise self._failed(plan, tuple(i for i in ids if i not in results), corrupt, rejected)
        if flagged:
            self._check_errors(plan.what, results)
        return results

    def _failed(self, plan: Plan, missing: tuple[int, ...], corrupt: int, rejected: dict[int, Packet]):
        """The error of ``missing`` servos after the last attempt: a flagged status, corrupt or missing replies."""
        tries = f"{self.retries + 1} attempts"
        garbled = [i for i in missing if i in rejected]
        if garbled:
            status = status_error.decode(self.protocol, rejected[garbled[0]].error)
            return ServoStatusError.status(
                servos(garbled), f"{status} in reply to {plan.what} on its last attempt ({tries}): it received the "
                "instruction garbled", ids=garbled, status=status, data=rejected[garbled[0]].data,
                hint="noise on the line to the servo: cabling, termination, the baud rate")
        if corrupt:
            return CorruptReplyError.corrupt_reply(
                servos(missing), f"to {plan.what} ({corrupt} bad frames, {tries})", ids=missing)
        allowances = [(plan.timeout + self._extra(k) - plan.expected) * 1e3 for k in range(self.retries + 1)]
        if len(set(allowances)) == 1:
            allowed = f"each allowed {allowances[0]:.1f} ms"
        else:
            allowed = (f"allowed {', '.join(f'{a:.1f}' for a in allowances)} ms (with the lateness measured, at most "
                       f"{self.max_latency * 1e3:g} ms)")
        return NoReplyError.no_reply(
            servos(missing), f"to {plan.what} ({tries}, {allowed} past its "
            f"{plan.expected * 1e3:.2f} ms of wire time; {self.stats.lateness.describe()})", ids=missing)

    def _verdict(self, packet: Packet, size: int) -> Verdict:
        """What ``packet``, a reply of ``size`` data bytes, means (see :class:`Verdict`)."""
        error = packet.params[0]
        if error:
            return Verdict.TRANSIENT if status_error.decode(self.protocol, error).transient else Verdict.FLAGGED
        return Verdict.CLEAN if len(packet.params) == 1 + size else Verdict.WRONG_SIZE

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
        """Raise :class:`ServoStatusError` for the flagged replies, alarms first (an alert's cause read and named)."""
        bad = [(i, p) for i, p in results.items() if p.error]
        bad.sort(key=lambda item: not status_error.decode(self.protocol, item[1].error).alarm)
        servo_id, packet = bad[0]
        status = status_error.decode(self.protocol, packet.error)
        also = f" (also servo {', '.join(str(i) for i, _ in bad[1:])})" if len(bad) > 1 else ""
        causes: tuple[str, ...] = ()
        detail = f"{status} in reply to {what}{also}"
        if status.alarm and self.protocol == 1:
            causes = tuple(n for n in status.names if n in status_error.ALARM_CHECKS)
        elif status.alarm and self.hardware_error_address is not None:
            raw = self._hardware_error(servo_id)
            if raw is None:
                detail += " (its Hardware Error Status did not answer)"
            else:
                causes = status_error.hardware_flags(raw)
                detail = (f"{status}: hardware error {'+'.join(causes) or 'none set'} (Hardware Error Status "
                          f"0x{raw:02X}) in reply to {what}{also}")
        hint = (status_error.alarm_hint(causes, self.protocol) if status.alarm
                else "the instruction's address, length and value against the servo's control table")
        raise ServoStatusError.status(servos([servo_id]), detail, ids=[i for i, _ in bad], hint=hint, status=status,
                                      data=packet.data, hardware=causes)

    def _hardware_error(self, servo_id: int) -> int | None:
        """The Hardware Error Status byte of ``servo_id`` (one attempt; its reply is flagged too), or None."""
        frame = self.codec.encode(servo_id, Instruction.READ, self._addr(self.hardware_error_address, 1))
        with self._lock:
            got, _ = self._exchange(self._plan("READ(Hardware Error Status)", frame, {servo_id: 1}))
            if servo_id not in got:
                self._drain(self.timing.timeout(len(frame), self.codec.status_overhead + 1, 1))
        packet = got.get(servo_id)
        return packet.data[0] if packet is not None and len(packet.data) == 1 else None

    def _replies_to(self, device_id: int, level: int) -> bool:
        return device_id != BROADCAST_ID and self.level_of(device_id) >= level

    def _addr(self, address: int, size: int) -> bytes:
        if self.protocol == 1:
            if not (0 <= address <= 0xFF and 0 <= size <= 0xFF):
                raise ValueError(f"protocol 1.0: address {address} / length {size} must fit one byte")
            return bytes((address, size))
        return address.to_bytes(2, "little") + size.to_bytes(2, "little")
