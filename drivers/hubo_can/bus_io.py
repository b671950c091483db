"""The driver's side of the two buses: send frames, collect the replies of one exchange.

Requests of a cycle are sent back to back and their replies collected together
until all arrived or the deadline passed, so a cycle costs one wait rather
than one per board (the boards answer within 180 µs; a Python thread cannot
poll that tightly). Every frame sent and received is counted by a per-bus
:class:`~conductor_drivers.hubo_can.busload.BusMeter` under a category, which
gives the per-cycle frame budget.
"""

from __future__ import annotations

import queue
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import can

from conductor.errors import DriverError
from conductor_drivers.hubo_can.busload import BusMeter
from conductor_drivers.hubo_can.decoder import Reply, ReplyDecoder
from conductor_drivers.hubo_can.frame import CAN_ERR_BUSOFF, Frame, FrameError
from conductor_platforms.hubo_can_boards import HuboCanTable

#: A reply is identified by (kind, source, first channel); first channel is 0 except 5-channel encoder part 1.
ReplyKey = tuple[str, str, int]


def reply_key(reply: Reply) -> ReplyKey:
    """The key a reply is expected under."""
    first = reply.value[0] if reply.kind == "encoder" else 0
    return reply.kind, reply.source, first


@dataclass
class Exchange:
    """The replies of one collect.

    Attributes:
        replies: replies by key, the last one if a key came twice.
        missing: expected keys that did not arrive.
        latency: time from the call to the last expected reply [s].
    """

    replies: dict[ReplyKey, Reply]
    missing: set[ReplyKey]
    latency: float


class BusIO:
    """Two buses, their notifier threads and meters, and the robot's reply decoders.

    Args:
        table: the robot's boards (joint names for error messages).
        buses: bus 0 and bus 1.
        names: human names of the buses for messages (e.g. the channels).
    """

    def __init__(self, table: HuboCanTable, buses: Sequence[can.BusABC], names: Sequence[str]):
        self.table = table
        self.buses = list(buses)
        self.names = list(names)
        self.meters = [BusMeter(table.bitrate) for _ in buses]
        self.categories = [Counter() for _ in buses]
        self.decoders = [ReplyDecoder(table, bus) for bus in range(len(buses))]
        self.unexpected = 0
        self.error_frames = 0
        self._inbox: queue.Queue[tuple[int, can.Message]] = queue.Queue()
        self._notifiers = [can.Notifier(bus, [lambda msg, i=i: self._inbox.put((i, msg))], timeout=0.05)
                           for i, bus in enumerate(self.buses)]

    def close(self) -> None:
        """Stop the notifier threads and shut the buses down."""
        for notifier in self._notifiers:
            notifier.stop(timeout=1.0)
        for bus in self.buses:
            bus.shutdown()

    def joints_of(self, source: str) -> str:
        """The joints on board ``source`` as text, for error messages."""
        joints = [j.joint for j in self.table.joints if j.board == source]
        return " ".join(joints) if joints else "no joints"

    def send(self, bus: int, frame: Frame, category: str) -> None:
        """Send ``frame`` on ``bus``; a failed send raises :class:`DriverError` naming the bus."""
        try:
            self.buses[bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))
        except can.CanError as exc:
            raise DriverError(f"hubo_can: send on bus {bus} ({self.names[bus]}) failed, frame {frame}: {exc}") from exc
        self.meters[bus].add(frame)
        self.categories[bus][category] += 1

    def drain(self) -> None:
        """Drop replies that arrived after their exchange ended (counted as unexpected)."""
        while True:
            try:
                bus, msg = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._account(bus, msg)
            self.unexpected += 1

    def collect(self, expected: set[ReplyKey], timeout: float, category: str = "reply") -> Exchange:
        """Wait up to ``timeout`` seconds for the replies ``expected``.

        Raises:
            DriverError: a bus reported bus-off, or a reply frame did not fit its
                layout (the message names the board and its joints).
        """
        start = time.perf_counter()
        deadline = start + timeout
        replies: dict[ReplyKey, Reply] = {}
        latency = 0.0
        while not expected <= replies.keys():
            remaining = deadline - time.perf_counter()
            if remaining <= 0.0:
                break
            try:
                bus, msg = self._inbox.get(timeout=remaining)
            except queue.Empty:
                break
            reply = self._decode(bus, msg, category)
            if reply is None:
                continue
            key = reply_key(reply)
            replies[key] = reply
            if key in expected:
                latency = time.perf_counter() - start
        return Exchange(replies, expected - replies.keys(), latency)

    def _account(self, bus: int, msg: can.Message) -> Frame | None:
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id or msg.dlc > 8:
            return None
        frame = Frame(msg.arbitration_id, bytes(msg.data))
        self.meters[bus].add(frame)
        return frame

    def _decode(self, bus: int, msg: can.Message, category: str) -> Reply | None:
        if msg.is_error_frame:
            self.error_frames += 1
            if msg.arbitration_id & CAN_ERR_BUSOFF:
                boards = [b.name for b in self.table.boards if b.bus == bus]
                joints = [j.joint for j in self.table.joints if j.board in boards]
                raise DriverError(f"hubo_can: bus {bus} ({self.names[bus]}) is bus-off (error frame "
                                  f"0x{msg.arbitration_id:03X}); unreachable boards {' '.join(boards)}, "
                                  f"joints {' '.join(joints)}")
            return None
        frame = self._account(bus, msg)
        if frame is None:
            self.unexpected += 1
            return None
        self.categories[bus][category] += 1
        try:
            reply = self.decoders[bus].decode(frame)
        except FrameError as exc:
            source = self.decoders[bus].source(frame.can_id)
            raise DriverError(f"hubo_can: garbled frame on bus {bus} ({self.names[bus]}) from {source} "
                              f"(joints {self.joints_of(source)}): {exc}") from exc
        if reply is None:
            self.unexpected += 1
        return reply

    def end_cycle(self) -> None:
        """Close one control cycle on both meters."""
        for meter in self.meters:
            meter.end_cycle()

    def reset_counts(self) -> None:
        """Start the meters and frame categories afresh (after bring-up)."""
        self.meters = [BusMeter(self.table.bitrate) for _ in self.buses]
        self.categories = [Counter() for _ in self.buses]
