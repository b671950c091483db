"""An in-memory pair of CAN buses straight into the emulated :class:`~.boards.Boards`, on a fake clock.

:class:`BoardsLink` is a :class:`~conductor_drivers.hubo_can.link.FrameLink` (by
shape; it imports nothing of the driver): a message sent on bus 0 or 1 is
handed to the boards at once, and each reply becomes receivable when the bus
has carried the request and the reply (their exact bit times at the table's
bitrate, one frame after the other per bus). A receive that finds nothing
advances the :class:`~conductor_drivers.emulation.clock.FakeClock` to the next
arrival or the deadline, so exchanges, bring-up waits (homing takes its
``home_duration`` of fake time), timeouts and fault detection run
deterministically, instantly and with no thread. A lockstep data request that
finds a reference cycle partly received waits ``defer_timeout`` of fake time,
then the cycle is closed without the missing references, as the threaded
server does when the references never come. Lockstep only.

Two failures of the route itself can be simulated: a route that does not
forward error frames (``forward_error_frames=False``: a bus-off then shows only
as silence), and a transport that dies (:meth:`BoardsLink.lose_transport`: as
when the remote hub's process is killed, sends to the bus fail and the receive
side reports the failure once).
"""

from __future__ import annotations

import heapq
import itertools

import can

from conductor_drivers.emulation.clock import FakeClock, OnFakeClock
from conductor_drivers.hubo_can.busload import frame_bits
from conductor_drivers.hubo_can.frame import Frame, FrameError
from conductor_drivers.hubo_can.transport import TransportLost

from .boards import Boards
from .faults import Fault, bus_off_message


class BoardsLink(OnFakeClock):
    """Bus 0 and bus 1 of ``boards`` on ``clock`` (see the module docstring).

    Args:
        boards: the emulated boards (their config must be lockstep).
        clock: shared fake time.
        forward_error_frames: False for a route that drops error frames.

    Attributes:
        sent: frames handed to the boards, per bus.
        lost: per bus, why its simulated transport failed (None while it works).
    """

    def __init__(self, boards: Boards, clock: FakeClock | None = None, forward_error_frames: bool = True):
        if not boards.config.lockstep:
            raise ValueError("the in-memory bus pair runs lockstep emulators only")
        self.boards = boards
        self.clock = clock or FakeClock()
        self.forward_error_frames = forward_error_frames
        self.sent = [0, 0]
        self.lost: list[str | None] = [None, None]
        self._unreported: list[int] = []  # buses whose loss the receive side has not reported yet
        self._bit_time = 1.0 / boards.table.bitrate
        self._line_free = [0.0, 0.0]  # when each bus is next idle [s]
        self._inbox: list[tuple[float, int, int, can.Message]] = []  # heap of (arrival, seq, bus, message)
        self._seq = itertools.count()

    def send(self, bus: int, message: can.Message) -> None:
        """Hand ``message`` to the boards; queue their replies (and any bus-off error frame)."""
        if self.lost[bus] is not None:
            raise TransportLost(bus, f"send: {self.lost[bus]}")
        if message.is_error_frame or message.is_remote_frame or message.is_extended_id:
            return
        try:
            frame = Frame(message.arbitration_id, bytes(message.data))
        except FrameError:
            return
        self.sent[bus] += 1
        t = self._carry(bus, frame, max(self.clock.now(), self._line_free[bus]))
        for reply in self.boards.handle(bus, frame, self.clock.now, self._wait_for_cycle):
            t = self._carry(bus, reply, max(t, self.clock.now()))
            self._deliver(t, bus, can.Message(arbitration_id=reply.can_id, data=reply.data, is_extended_id=False))
        self._announce()

    def inject(self, fault: Fault) -> None:
        """Inject ``fault`` now (see :mod:`.faults`)."""
        self.boards.inject(fault)
        self._announce()

    def lose_transport(self, bus: int, detail: str = "ConnectionResetError: [Errno 104] Connection reset by peer"
                       ) -> None:
        """Simulate the transport of ``bus`` dying now: its pending replies are lost, sends fail from now on."""
        self.lost[bus] = detail
        self._unreported.append(bus)
        self._inbox = [item for item in self._inbox if item[2] != bus]
        heapq.heapify(self._inbox)

    def receive(self, deadline: float) -> tuple[int, can.Message] | None:
        """The next (bus, message) arrived by ``deadline`` (advancing the clock to it), else None at the deadline."""
        if self._unreported:
            bus = self._unreported.pop(0)
            raise TransportLost(bus, f"receive: {self.lost[bus]}")
        if not self._inbox or self._inbox[0][0] > deadline:
            self.clock.advance_to(deadline)
            return None
        arrival, _, bus, message = heapq.heappop(self._inbox)
        self.clock.advance_to(arrival)
        return bus, message

    def _carry(self, bus: int, frame: Frame, start: float) -> float:
        """Put ``frame`` on ``bus`` from ``start``; returns when its last bit is through [s]."""
        end = start + frame_bits(frame) * self._bit_time
        self._line_free[bus] = end
        return end

    def _deliver(self, t: float, bus: int, message: can.Message) -> None:
        heapq.heappush(self._inbox, (t, next(self._seq), bus, message))

    def _announce(self) -> None:
        for bus in self.boards.take_notices():
            if self.forward_error_frames:
                self._deliver(self.clock.now(), bus, bus_off_message())

    def _wait_for_cycle(self) -> None:
        self.clock.sleep(self.boards.config.defer_timeout)
        self.boards.close_incomplete_cycle()
