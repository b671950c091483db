"""The driver's side of the two buses: send frames, collect the replies of one exchange.

The buses are a :class:`~.link.FrameLink` (python-can, or the emulator's
in-memory pair in unit tests); deadlines are on the link's clock.

Requests of a cycle are sent back to back and their replies collected together
until all arrived or the deadline passed, so a cycle costs one wait rather
than one per board (the boards answer within 180 µs; a Python thread cannot
poll that tightly). Every frame sent and received is counted by a per-bus
:class:`~conductor_drivers.hubo_can.busload.BusMeter` under a category, which
gives the per-cycle frame budget.

A bus is *down* once it reported bus-off, its transport failed, or it fell
silent as a whole (:meth:`BusIO.mark_down`); a later send to it raises at once
rather than vanishing, so the e-stop reports the controller-off frames that
could not reach its boards.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import can

from conductor.errors import DriverError
from conductor_drivers.hubo_can.busload import BusMeter
from conductor_drivers.hubo_can.decoder import Reply, ReplyDecoder
from conductor_drivers.hubo_can.frame import CAN_ERR_BUSOFF, Frame, FrameError
from conductor_drivers.hubo_can.link import FrameLink
from conductor_drivers.hubo_can.transport import TransportLost
from conductor_platforms.hubo_can_boards import HuboCanTable

#: A reply is identified by (kind, source, first channel); first channel is 0 except 5-channel encoder part 1.
ReplyKey = tuple[str, str, int]


def as_message(frame: Frame) -> can.Message:
    """``frame`` as a python-can message (standard id)."""
    return can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False)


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
        heard: buses any frame arrived on during the collect.
    """

    replies: dict[ReplyKey, Reply]
    missing: set[ReplyKey]
    latency: float
    heard: set[int]


class BusIO:
    """Two buses, their meters, and the robot's reply decoders.

    Args:
        table: the robot's boards (joint names for error messages).
        link: bus 0 and bus 1.
        names: human names of the buses for messages (e.g. the channels).
        exact_every: the meters count exact bit stuffing in one cycle of this many (:class:`BusMeter`).
    """

    def __init__(self, table: HuboCanTable, link: FrameLink, names: Sequence[str], exact_every: int = 1):
        self.table = table
        self.link = link
        self.names = list(names)
        self.exact_every = exact_every
        self.meters = [BusMeter(table.bitrate, exact_every) for _ in self.names]
        self.categories = [Counter() for _ in self.names]
        self.decoders = [ReplyDecoder(table, bus) for bus in range(len(self.names))]
        self.unexpected = 0
        self.error_frames = 0
        #: Why each bus is down (None while it works), see :meth:`mark_down`.
        self.down: list[str | None] = [None] * len(self.names)

    def close(self) -> list[str]:
        """Release the link (stops its threads, shuts the buses down); never raises, returns what failed."""
        return list(self.link.close() or [])

    def bus_name(self, bus: int) -> str:
        """``"bus 0 (can0)"``, for messages."""
        return f"bus {bus} ({self.names[bus]})"

    def mark_down(self, bus: int, why: str) -> None:
        """Remember that ``bus`` is unusable (the first reason is kept)."""
        if self.down[bus] is None:
            self.down[bus] = why

    def on_bus(self, bus: int) -> tuple[list[str], list[str]]:
        """The boards on ``bus`` and their joints, for messages."""
        boards = [b.name for b in self.table.boards if b.bus == bus]
        return boards, [j.joint for j in self.table.joints if j.board in boards]

    def send(self, bus: int, frame: Frame, category: str, message: can.Message | None = None) -> None:
        """Send ``frame`` on ``bus`` (``message``: the frame as a python-can message, if made already).

        Raises:
            DriverError: ``transport_lost`` naming the bus when the send fails or
                the bus is down (:attr:`down`): the frame did not reach the boards.
        """
        if self.down[bus] is not None:
            raise self._lost(bus, f"{frame} not sent: the bus is down ({self.down[bus]})")
        try:
            self.link.send(bus, message or as_message(frame))
        except (TransportLost, can.CanError) as exc:
            self.mark_down(bus, f"transport lost: {exc}")
            raise self._lost(bus, f"send of {frame}: {exc}") from exc
        self.meters[bus].add(frame)
        self.categories[bus][category] += 1

    def _lost(self, bus: int, detail: str) -> DriverError:
        _, joints = self.on_bus(bus)
        return DriverError.transport_lost(self.bus_name(bus), detail, joints=joints)

    def _receive(self, deadline: float) -> tuple[int, can.Message] | None:
        """The link's next message; a failed transport raises ``transport_lost`` naming its bus."""
        try:
            return self.link.receive(deadline)
        except TransportLost as exc:
            self.mark_down(exc.bus, f"transport lost: {exc.detail}")
            raise self._lost(exc.bus, exc.detail) from exc

    def drain(self) -> None:
        """Drop replies that arrived after their exchange ended (counted as unexpected).

        Error frames are not dropped: a bus-off that arrived between two exchanges raises here.
        """
        while (item := self._receive(self.link.now())) is not None:
            bus, msg = item
            if msg.is_error_frame:
                self._error_frame(bus, msg)
                continue
            self._account(bus, msg)
            self.unexpected += 1

    def collect(self, expected: set[ReplyKey], timeout: float, category: str = "reply") -> Exchange:
        """Wait up to ``timeout`` seconds for the replies ``expected``.

        Raises:
            DriverError: a bus reported bus-off, or a reply frame did not fit its
                layout (the message names the board and its joints).
        """
        link = self.link
        start = link.now()
        deadline = start + timeout
        replies: dict[ReplyKey, Reply] = {}
        heard: set[int] = set()
        latency = 0.0
        waiting = set(expected)
        while waiting:
            item = self._receive(deadline)
            if item is None:
                break
            heard.add(item[0])
            reply = self._decode(*item, category)
            if reply is None:
                continue
            key = reply_key(reply)
            replies[key] = reply
            if key in waiting:
                waiting.discard(key)
                latency = link.now() - start
        return Exchange(replies, waiting, latency, heard)

    def _account(self, bus: int, msg: can.Message) -> Frame | None:
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id or msg.dlc > 8:
            return None
        frame = Frame(msg.arbitration_id, bytes(msg.data))
        self.meters[bus].add(frame)
        return frame

    def _error_frame(self, bus: int, msg: can.Message) -> None:
        """Count an error frame; raise ``bus_off`` naming the bus, its boards and joints if it says so."""
        self.error_frames += 1
        if msg.arbitration_id & CAN_ERR_BUSOFF:
            boards, joints = self.on_bus(bus)
            self.mark_down(bus, "bus-off")
            raise DriverError.bus_off(self.bus_name(bus), f"error frame 0x{msg.arbitration_id:03X}; "
                                      f"unreachable boards {' '.join(boards)}", joints=joints)

    def _decode(self, bus: int, msg: can.Message, category: str) -> Reply | None:
        if msg.is_error_frame:
            self._error_frame(bus, msg)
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
            raise DriverError.corrupt_reply(
                f"board {source} on {self.bus_name(bus)}", f"(garbled frame 0x{frame.can_id:03X}: {exc})",
                ids=[b.bno for b in self.table.boards if b.name == source],
                joints=[j.joint for j in self.table.joints if j.board == source],
            ) from exc
        if reply is None:
            self.unexpected += 1
        return reply

    def end_cycle(self) -> None:
        """Close one control cycle on both meters."""
        for meter in self.meters:
            meter.end_cycle()

    def reset_counts(self) -> None:
        """Start the meters and frame categories afresh (after bring-up)."""
        self.meters = [BusMeter(self.table.bitrate, self.exact_every) for _ in self.names]
        self.categories = [Counter() for _ in self.names]
