"""Faults the emulator can inject, and their one-line text form for the CLI.

Text form ``KIND:TARGET[:ARG]``:

- ``silent:JMC3``: the board stops replying (it still obeys commands).
- ``garble:JMC3[:RATE]``: the board's replies arrive truncated, with random
  bytes (each with probability RATE, default 1: a checksum error rate).
- ``encoder_jump:JMC3:0:100000``: channel 0 reads 100000 counts off from now on.
- ``status:JMC3:0:jam``: channel 0 reports the JAM error flag (any
  :data:`~conductor_drivers.hubo_can.status.ERROR_FLAGS` name, e.g. ``big_error``).
- ``bus_off:0``: bus 0 goes bus-off: one error frame (:func:`bus_off_message`), then no traffic.
- ``mute:JMC3:current``: the board never sends that kind of reply (``info``,
  ``current``, ``status``, ``encoder``, ``ft``, ``imu``), as a board whose
  firmware lacks it; the board may be a sensor board or ``power``.

A fault can be scheduled for a cycle: ``SPEC@CYCLE`` on the command line,
:meth:`~.boards.Boards.schedule` in code (a cycle is one reference cycle, one
control period).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import can

from conductor_drivers.emulation.faults import split_schedule
from conductor_drivers.hubo_can.frame import CAN_ERR_BUSOFF
from conductor_drivers.hubo_can.status import ERROR_FLAGS

FaultKind = Literal["silent", "garble", "encoder_jump", "status", "bus_off", "mute"]
KINDS = ("silent", "garble", "encoder_jump", "status", "bus_off", "mute")
#: Reply kinds a ``mute`` fault can withhold.
REPLY_KINDS = ("info", "current", "status", "encoder", "ft", "imu")
#: Aliases accepted for status flags in the text form.
FLAG_ALIASES = {"jam": "jam", "big": "big_error", "enc": "encoder_error", "pwm": "pwm_saturated"}


@dataclass(frozen=True)
class Fault:
    """One injected fault.

    Attributes:
        kind: see the module docstring.
        board: board name (all kinds but ``bus_off``).
        bus: bus index (``bus_off`` only).
        channel: motor channel (``encoder_jump``, ``status``).
        counts: encoder offset (``encoder_jump``).
        flag: :class:`~conductor_drivers.hubo_can.status.MotorStatus` error field (``status``).
        rate: probability that a reply is garbled (``garble``).
        reply: the reply kind withheld (``mute``, one of :data:`REPLY_KINDS`).
    """

    kind: FaultKind
    board: str | None = None
    bus: int | None = None
    channel: int = 0
    counts: int = 0
    flag: str = "jam"
    rate: float = 1.0
    reply: str = "info"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r} (known: {', '.join(KINDS)})")
        if self.kind == "bus_off":
            if self.bus not in (0, 1):
                raise ValueError(f"bus_off fault needs bus 0 or 1, got {self.bus}")
        elif not self.board:
            raise ValueError(f"{self.kind} fault needs a board name")
        if self.kind == "status" and self.flag not in ERROR_FLAGS:
            raise ValueError(f"status fault flag {self.flag!r} is not one of {', '.join(ERROR_FLAGS)}")
        if not 0.0 < self.rate <= 1.0:
            raise ValueError(f"garble rate must be in (0, 1], got {self.rate}")
        if self.kind == "mute" and self.reply not in REPLY_KINDS:
            raise ValueError(f"mute fault reply {self.reply!r} is not one of {', '.join(REPLY_KINDS)}")


def parse_fault(text: str) -> Fault:
    """Parse the text form (see the module docstring); ``ValueError`` names the bad part."""
    parts = text.split(":")
    kind = parts[0]
    try:
        if kind == "bus_off" and len(parts) == 2:
            return Fault("bus_off", bus=int(parts[1]))
        if kind in ("silent", "garble") and len(parts) == 2:
            return Fault(kind, board=parts[1])
        if kind == "garble" and len(parts) == 3:
            return Fault(kind, board=parts[1], rate=float(parts[2]))
        if kind == "mute" and len(parts) == 3:
            return Fault(kind, board=parts[1], reply=parts[2])
        if kind == "encoder_jump" and len(parts) == 4:
            return Fault(kind, board=parts[1], channel=int(parts[2]), counts=int(parts[3]))
        if kind == "status" and len(parts) == 4:
            return Fault(kind, board=parts[1], channel=int(parts[2]), flag=FLAG_ALIASES.get(parts[3], parts[3]))
    except ValueError as exc:
        raise ValueError(f"fault {text!r}: {exc}") from None
    raise ValueError(f"fault {text!r}: expected silent:BOARD, garble:BOARD[:RATE], encoder_jump:BOARD:CH:COUNTS, "
                     "status:BOARD:CH:FLAG, bus_off:BUS or mute:BOARD:REPLY")


def bus_off_message() -> can.Message:
    """The SocketCAN error frame a controller reports when its bus went bus-off."""
    return can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, is_extended_id=False, dlc=8,
                       data=bytes(8))


def parse_scheduled(spec: str) -> tuple[int, Fault]:
    """``SPEC[@CYCLE]`` → (cycle, fault); cycle 0 when not given."""
    text, at = split_schedule(spec)
    return at, parse_fault(text)
