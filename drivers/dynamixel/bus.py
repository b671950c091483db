"""A Dynamixel bus over pyserial: instructions out, status packets back.

One :class:`DynamixelBus` owns one port and speaks one protocol. Every
transaction computes the bytes its replies will take, reads them against a
deadline derived from :class:`~.timing.BusTiming`, retries what went missing
(only the missing servos, for SYNC_READ and BULK_READ) a bounded number of
times, then raises an error naming the servo ids. Packets without variable
content (READ, SYNC_READ, BULK_READ, PING) are encoded once and cached.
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
        self._cache: dict[tuple, bytes] = {}
        self._dirty = False

    # -- transactions ---------------------------------------------------------------------

    def _exchange(self, frame: bytes, ids: Sequence[int], sizes: Sequence[int]) -> tuple[dict[int, Packet], int]:
        """Send ``frame``; collect status packets from ``ids`` (data ``sizes``) until all came or time ran out.

        Returns the packets by id and the number of corrupt frames seen.
        """
        port, parser, stats = self.port, self._parser, self.stats
        if self._dirty:
            port.discard_input()
            parser.reset()
            self._dirty = False
        port.write(frame)
        stats.transactions += 1
        stats.bytes_sent += len(frame)
        if not ids:
            return {}, 0
        overhead = self.codec.status_overhead
        expected = {i: overhead + s for i, s in zip(ids, sizes)}
        total = sum(expected.values())
        start = time.perf_counter()
        deadline = start + self.timing.timeout(len(frame), total, len(ids))
        # Nothing complete can arrive before the wire time has passed: sleep through it
        # rather than wake for every reply of a SYNC_READ.
        pause = self.timing.expected(len(frame), total, len(ids)) - (time.perf_counter() - start)
        if pause > 0:
            time.sleep(pause)
        got: dict[int, Packet] = {}
        corrupt_before = parser.corrupt
        want = total
        while True:
            chunk = port.read(max(want - parser.pending, 1), deadline)
            if chunk:
                stats.bytes_received += len(chunk)
                for packet in parser.feed(chunk):
                    if packet.id in expected and packet.id not in got:
                        got[packet.id] = packet
                        want -= expected[packet.id]
                if len(got) == len(expected):
                    break
            elif time.perf_counter() >= deadline:
                break
        corrupt = parser.corrupt - corrupt_before
        if len(got) < len(expected) or parser.pending:
            self._dirty = True
            stats.timeouts += len(got) < len(expected)
        stats.corrupt += corrupt
        return got, corrupt

    def _request(self, what: str, build, ids: Sequence[int], sizes: Sequence[int]) -> dict[int, Packet]:
        """Run a transaction with retries; ``build(ids)`` encodes the frame for the ids still missing."""
        with self._lock:
            results: dict[int, Packet] = {}
            missing = list(ids)
            size_of = dict(zip(ids, sizes))
            corrupt = 0
            for attempt in range(self.retries + 1):
                if attempt:
                    self.stats.retries += 1
                got, bad = self._exchange(build(missing), missing, [size_of[i] for i in missing])
                corrupt += bad
                for servo_id, packet in got.items():
                    status = status_error.decode(self.protocol, packet.error)
                    if status.transient or (status.ok and len(packet.data) != size_of[servo_id]):
                        corrupt += 1  # the servo saw a garbled instruction, or the reply has the wrong size
                        continue
                    results[servo_id] = packet
                missing = [i for i in missing if i not in results]
                if not missing:
                    break
        if missing:
            attempts = self.retries + 1
            who = ", ".join(str(i) for i in missing)
            if corrupt:
                raise CorruptReplyError(
                    f"servo {who}: corrupt status replies to {what} ({corrupt} bad frames, {attempts} attempts)",
                    tuple(missing),
                )
            raise NoReplyError(f"servo {who}: no status reply to {what} ({attempts} attempts)", tuple(missing))
        self._check_errors(what, results)
        return results

    def _check_errors(self, what: str, results: dict[int, Packet]) -> None:
        bad = [(i, p) for i, p in results.items() if p.error]
        if not bad:
            return
        bad.sort(key=lambda item: not status_error.decode(self.protocol, item[1].error).alarm)
        servo_id, packet = bad[0]
        status = status_error.decode(self.protocol, packet.error)
        also = f" (also servo {', '.join(str(i) for i, _ in bad[1:])})" if len(bad) > 1 else ""
        error = ServoStatusError(f"servo {servo_id}: {status} in reply to {what}{also}", servo_id, status, packet.data)
        error.servo_ids = tuple(i for i, _ in bad)
        raise error

    def _static(self, key: tuple, device_id: int, instruction: int, params: bytes) -> bytes:
        frame = self._cache.get(key)
        if frame is None:
            frame = self._cache[key] = self.codec.encode(device_id, instruction, params)
        return frame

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
        frame = self._static(("ping", device_id), device_id, Instruction.PING, b"")
        size = 3 if self.protocol == 2 else 0
        reply = self._request("PING", lambda _: frame, [device_id], [size])[device_id]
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
        check_id(device_id, self.codec.max_id, allow_broadcast=False)
        if self.status_return_level < 1:
            raise ValueError(f"servo {device_id}: status return level 0 means READ is never answered")
        frame = self._static(("read", device_id, address, size), device_id, Instruction.READ, self._addr(address, size))
        what = f"READ({address}, {size})"
        return self._request(what, lambda _: frame, [device_id], [size])[device_id].data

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
        what = f"{instruction.name}({address}, {len(data)})"
        if self._replies_to(device_id, 2):
            self._request(what, lambda _: frame, [device_id], [0])
        else:
            with self._lock:
                self._exchange(frame, [], [])

    def action(self, device_id: int = BROADCAST_ID) -> None:
        """ACTION: apply staged REG_WRITEs (broadcast by default)."""
        check_id(device_id, self.codec.max_id)
        frame = self._static(("action", device_id), device_id, Instruction.ACTION, b"")
        if self._replies_to(device_id, 2):
            self._request("ACTION", lambda _: frame, [device_id], [0])
        else:
            with self._lock:
                self._exchange(frame, [], [])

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
        frame = self.codec.encode(BROADCAST_ID, Instruction.SYNC_WRITE, self._addr(address, size) + params.tobytes())
        with self._lock:
            self._exchange(frame, [], [])

    def sync_read(self, address: int, size: int, ids: Sequence[int]) -> dict[int, bytes]:
        """SYNC_READ (protocol 2.0): ``size`` bytes at ``address`` from each of ``ids``."""
        if self.protocol != 2:
            raise ValueError("protocol 1.0 has no SYNC_READ; use read() per servo or bulk_read()")
        head = self._addr(address, size)

        def build(missing: Sequence[int]) -> bytes:
            key = ("sync_read", address, size, tuple(missing))
            return self._static(key, BROADCAST_ID, Instruction.SYNC_READ, head + bytes(missing))

        replies = self._request(f"SYNC_READ({address}, {size})", build, list(ids), [size] * len(ids))
        return {i: replies[i].data for i in ids}

    def bulk_read(self, requests: Sequence[tuple[int, int, int]]) -> dict[int, bytes]:
        """BULK_READ: ``(id, address, size)`` per servo, one transaction (models with ``bulk_read`` only)."""
        spec = {i: (a, s) for i, a, s in requests}
        if len(spec) != len(requests):
            raise ValueError("bulk_read: each servo id may appear once")

        def build(missing: Sequence[int]) -> bytes:
            if self.protocol == 1:
                params = b"\x00" + b"".join(bytes((spec[i][1], i, spec[i][0])) for i in missing)
            else:
                params = b"".join(bytes((i,)) + self._addr(*spec[i]) for i in missing)
            return self._static(("bulk_read", tuple(missing)) + tuple(spec[i] for i in missing), BROADCAST_ID,
                                Instruction.BULK_READ, params)

        ids = [i for i, _, _ in requests]
        replies = self._request("BULK_READ", build, ids, [s for _, _, s in requests])
        return {i: replies[i].data for i in ids}

    def read_block(self, address: int, size: int, ids: Sequence[int]) -> np.ndarray:
        """The same registers of many servos as an (N, size) uint8 array.

        Protocol 2.0 uses one SYNC_READ; protocol 1.0 one READ per servo.
        """
        if self.protocol == 2:
            replies = self.sync_read(address, size, ids)
            return np.frombuffer(b"".join(replies[i] for i in ids), np.uint8).reshape(len(ids), size)
        return np.frombuffer(b"".join(self.read(i, address, size) for i in ids), np.uint8).reshape(len(ids), size)
