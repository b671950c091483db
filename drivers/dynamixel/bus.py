"""A Dynamixel bus on a byte link: the instructions of both protocols on :class:`~.transactions.Transactions`.

PING and scan, READ, WRITE, REG_WRITE/ACTION, SYNC_WRITE, SYNC_READ and
BULK_READ. A protocol 1.0 tick is 22 READs, and the Python between a reply and
the next instruction is dead bus time: a block of READs sends each READ as soon
as the previous reply is in and checks the replies once all are
(:meth:`DynamixelBus.read_block`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import CorruptReplyError, NoReplyError, ServoStatusError, servos
from .packets import BROADCAST_ID, Instruction, Packet, check_id
from .transactions import Plan, Transactions, Verdict


class DynamixelBus(Transactions):
    """Instructions and replies on one serial bus (arguments: those of :class:`~.transactions.Transactions`)."""

    def ping(self, device_id: int, model: bool = True) -> int | None:
        """PING ``device_id``; its model number (protocol 2.0 reply; protocol 1.0 reads address 0).

        A PING is answered at every status return level. Returns None with
        ``model`` False under protocol 1.0 (nothing read beyond the PING), or
        when the device's status return level forbids the READ.
        """
        check_id(device_id, self.codec.max_id, allow_broadcast=False)
        size = 3 if self.protocol == 2 else 0

        def make() -> Plan:
            return self._plan("PING", self.codec.encode(device_id, Instruction.PING), {device_id: size})

        reply = self._transact(self._cached(("ping", device_id), make))[device_id]
        if self.protocol == 2:
            return int.from_bytes(reply.data[:2], "little")
        if not model or self.level_of(device_id) < 1:
            return None
        return int.from_bytes(self.read(device_id, 0, 2), "little")

    def scan(self, ids: Sequence[int], retries: int = 0, models: bool = True) -> dict[int, int | None]:
        """Ping each id with ``retries`` extra attempts; the ids that answered and their model numbers.

        A device answering with error flags set counts as found (model None), as
        does every device under protocol 1.0 with ``models`` False (PING only).
        """
        found: dict[int, int | None] = {}
        saved, self.retries = self.retries, retries
        try:
            for device_id in ids:
                try:
                    found[device_id] = self.ping(device_id, model=models)
                except ServoStatusError:
                    found[device_id] = None
                except (NoReplyError, CorruptReplyError):
                    continue
        finally:
            self.retries = saved
        return found

    def read(self, device_id: int, address: int, size: int) -> bytes:
        """READ ``size`` bytes from ``address`` of ``device_id``."""
        if self.level_of(device_id) < 1:
            raise ValueError(f"servo {device_id}: status return level 0 means READ is never answered")
        return self._transact(self._read_plan(device_id, address, size))[device_id].data

    def _read_plan(self, device_id: int, address: int, size: int) -> Plan:
        """The cached plan of a READ."""
        key = ("read", device_id, address, size)
        plan = self._plans.get(key)
        if plan is None:
            check_id(device_id, self.codec.max_id, allow_broadcast=False)
            frame = self.codec.encode(device_id, Instruction.READ, self._addr(address, size))
            plan = self._plans[key] = self._plan(f"READ({address}, {size})", frame, {device_id: size})
        return plan

    def _read_each(self, address: int, size: int, ids: Sequence[int]) -> list[bytes]:
        """One READ per servo, each sent the moment the previous reply is in.

        Checking a reply and the retries wait until the block's replies are in,
        so only the parse is between a reply and the next READ. A reply that is
        missing, corrupt or of the wrong size goes through :meth:`read`'s
        retries (this attempt counted); flagged replies raise as one
        transaction's would.
        """
        plans = [self._read_plan(i, address, size) for i in ids]
        got: list[Packet | None] = [None] * len(plans)
        corrupt = [0] * len(plans)
        with self._lock:
            start = self._transmit(plans[0].frame)
            for k, plan in enumerate(plans):
                replies, corrupt[k] = self._collect(plan, start, self._extra(0))
                if k + 1 < len(plans):
                    start = self._transmit(plans[k + 1].frame)
                got[k] = replies.get(ids[k])
        results: dict[int, Packet] = {}
        flagged = False
        nothing = all(packet is None for packet in got)  # the whole block unanswered: a dead bus, not a servo
        for k, packet in enumerate(got):
            verdict = None if packet is None else self._verdict(packet, size)
            if verdict in (None, Verdict.TRANSIENT, Verdict.WRONG_SIZE):
                rejected = {ids[k]: packet} if verdict is Verdict.TRANSIENT else None
                try:
                    packet = self._transact(plans[k], tried=1, corrupt=corrupt[k] + (verdict is Verdict.WRONG_SIZE),
                                            rejected=rejected)[ids[k]]
                except NoReplyError as exc:
                    if nothing:
                        raise self._silent_block(exc, ids[k], list(ids[k + 1:])) from None
                    raise
            flagged |= verdict is Verdict.FLAGGED
            results[ids[k]] = packet
        if flagged:
            self._check_errors(plans[0].what, results)
        return [results[i].data for i in ids]

    def _silent_block(self, error: NoReplyError, servo_id: int, after: list[int]) -> NoReplyError:
        """``error`` of ``servo_id``, naming also the servos ``after`` it: none of the block answered.

        A dead bus or a power cut silences every servo at once; naming them all
        spares each its own retries (seconds in lockstep) and says what happened.
        """
        if not after:
            return error
        missing = [servo_id, *after]
        return NoReplyError.no_reply(servos(missing), f"{error.what.removeprefix('no reply ')}; "
                                     f"{servos(after)} did not answer the same block either", ids=missing)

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

        def plan(missing: Sequence[int]) -> Plan:
            def make() -> Plan:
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

        def make(missing: Sequence[int]) -> Plan:
            if self.protocol == 1:
                params = b"\x00" + b"".join(bytes((spec[i][1], i, spec[i][0])) for i in missing)
            else:
                params = b"".join(bytes((i,)) + self._addr(*spec[i]) for i in missing)
            frame = self.codec.encode(BROADCAST_ID, Instruction.BULK_READ, params)
            return self._plan("BULK_READ", frame, {i: spec[i][1] for i in missing})

        def plan(missing: Sequence[int]) -> Plan:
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
        silent = [i for i in ids if self.level_of(i) < 1]
        if silent:
            raise ValueError(f"servos {silent}: status return level 0 means READ is never answered")
        return np.frombuffer(b"".join(self._read_each(address, size, ids)), np.uint8).reshape(len(ids), size)
