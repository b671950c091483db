"""A USB-serial adapter between the host and the bus: when the host's bytes reach the line, and the line's the host.

A Mini-Hubo talks to its servos through a USB adapter (an FTDI chip: ROBOTIS's
USB2Dynamixel, U2D2), not a pty. Two of its properties set what rate a real
robot can reach, and :class:`UsbSerialAdapter` models both:

- **USB frames.** The host controller moves bulk data in (micro)frames: every
  1 ms on a full-speed device (FT232R), every 125 µs on a high-speed one
  (FT232H). Received bytes reach the host at a frame; a write reaches the chip
  in the next frame after it is made (``same_frame=False``: any host takes
  some µs after the frame that brought it the reply) or, when the host
  controller still has room, in the frame it is made in (``same_frame=True``:
  the best case).
- **The latency timer.** The chip sends the bytes it received when it holds a
  full USB packet (62 bytes of data on the FT232R: 64 less 2 status bytes) or
  when its latency timer has run since the last packet it sent, whichever comes
  first. A status reply of a few bytes never fills a packet, so it waits for the
  timer: 16 ms by default, 1 ms tuned (``echo 1 >
  /sys/bus/usb-serial/devices/ttyUSB0/latency_timer``, or pyserial's
  ``set_low_latency_mode``). The timer runs from the last packet, and restarts
  each time it expires while the chip is idle.

So a request/reply round trip costs a frame to go out and waits for the timer
to come back: at 1 ms about 2 ms (1 ms in the best case), at 16 ms about 16 ms,
whatever the baud rate.
The model is the FTDI behaviour as its application notes describe it (AN232B-04),
frames aligned to time 0; it leaves out the host's own scheduling (the pty and
the emulator add that here) and transfers split across frames.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field


@dataclass
class UsbSerialAdapter:
    """The timing of one FTDI-like USB-serial adapter (see the module docstring).

    Attributes:
        latency_timer: the chip's latency timer [s] (FTDI default 16 ms, tuned 1 ms).
        frame: USB (micro)frame [s]: 1 ms full speed, 125 µs high speed.
        packet: serial data bytes one USB packet carries.
        same_frame: a write goes out in the frame it is made in (best case), else in the next.
    """

    latency_timer: float = 0.016
    frame: float = 0.001
    packet: int = 62
    same_frame: bool = False
    _last_packet: float = field(default=0.0, repr=False)  # when the chip last sent the host a packet [s]

    def __post_init__(self) -> None:
        if self.latency_timer <= 0 or self.frame <= 0 or self.packet < 1:
            raise ValueError(f"USB-serial adapter: latency timer {self.latency_timer} s, frame {self.frame} s and "
                             f"packet {self.packet} bytes must be positive")

    def to_line(self, t: float) -> float:
        """When bytes the host writes at ``t`` [s] start on the line: at once, or at the next USB frame."""
        if self.same_frame:
            return t
        return (math.floor(t / self.frame + 1e-9) + 1) * self.frame

    def to_host(self, arrivals: Iterable[tuple[float, bytes]], byte_time: float) -> list[tuple[float, bytes]]:
        """The packets that bring the bytes of ``arrivals`` to the host, as (when [s], bytes).

        Args:
            arrivals: (time its last byte is on the line [s], frame bytes), in order.
            byte_time: wire time of one byte [s] (a frame's bytes arrive one per ``byte_time``).
        """
        data = bytearray()
        stamps: list[float] = []
        for end, frame in arrivals:
            data += frame
            stamps += [end - (len(frame) - 1 - i) * byte_time for i in range(len(frame))]
        out: list[tuple[float, bytes]] = []
        i = 0
        while i < len(data):
            timer = self.latency_timer
            expiry = self._last_packet + timer * max(1, math.ceil((stamps[i] - self._last_packet) / timer - 1e-9))
            full = stamps[i + self.packet - 1] if i + self.packet <= len(data) else math.inf
            sent = self._next_frame(min(expiry, full))
            j = i
            while j < len(data) and j - i < self.packet and stamps[j] <= sent + 1e-12:
                j += 1
            out.append((sent, bytes(data[i:j])))
            self._last_packet = sent
            i = j
        return out

    def _next_frame(self, t: float) -> float:
        return math.ceil(t / self.frame - 1e-9) * self.frame


def ftdi(latency_ms: float, high_speed: bool = False, same_frame: bool = False) -> UsbSerialAdapter:
    """An FTDI adapter with its latency timer at ``latency_ms``: FT232R (full speed) or FT232H (``high_speed``)."""
    return UsbSerialAdapter(latency_ms * 1e-3, 125e-6 if high_speed else 1e-3, 510 if high_speed else 62, same_frame)
