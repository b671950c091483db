"""Decoding the error byte of status packets into named flags.

Protocol 1.0 packs seven independent flags into the byte. Protocol 2.0 uses
bit 7 as an *alert* (a hardware fault latched in the Hardware Error Status
register, address 70 on the X-series) and the low seven bits as one error
number. Errors split three ways for the bus: *transient* ones (the servo saw a
garbled or unknown packet) are retried; *alarms* (overload, overheating, input
voltage, alert) are faults of the servo; the rest reject the command. Under
protocol 2.0 the cause of an alert is in the Hardware Error Status register
(:class:`HardwareError`), which the bus reads to name it; :func:`alarm_hint`
says what to check for each cause.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class P1Error(enum.IntFlag):
    """Protocol 1.0 status error flags."""

    INPUT_VOLTAGE = 0x01
    ANGLE_LIMIT = 0x02
    OVERHEATING = 0x04
    RANGE = 0x08
    CHECKSUM = 0x10
    OVERLOAD = 0x20
    INSTRUCTION = 0x40


class P2Error(enum.IntEnum):
    """Protocol 2.0 error numbers (low seven bits of the error byte)."""

    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7


#: Bit 7 of a protocol 2.0 error byte: see the Hardware Error Status register.
P2_ALERT = 0x80


class HardwareError(enum.IntFlag):
    """X-series Hardware Error Status flags (address 70)."""

    INPUT_VOLTAGE = 0x01
    MOTOR_HALL = 0x02
    OVERHEATING = 0x04
    MOTOR_ENCODER = 0x08
    ELECTRICAL_SHOCK = 0x10
    OVERLOAD = 0x20


#: What to check per alarm cause (protocol 1.0 error flags and X-series hardware errors share the names).
ALARM_CHECKS = {
    "INPUT_VOLTAGE": "the supply voltage against the servo's voltage limits",
    "MOTOR_HALL": "the motor's hall sensors (the servo needs service)",
    "OVERHEATING": "the servo's temperature: let it cool, lower its load or duty",
    "MOTOR_ENCODER": "the motor encoder (the servo needs service)",
    "ELECTRICAL_SHOCK": "the motor and its driver (a short or a damaged motor)",
    "OVERLOAD": "the load on the joint: a stall, a collision or a pose beyond the servo's torque",
}


_P1_TRANSIENT = P1Error.CHECKSUM | P1Error.INSTRUCTION
_P1_ALARM = P1Error.INPUT_VOLTAGE | P1Error.OVERHEATING | P1Error.OVERLOAD
_P2_TRANSIENT = (P2Error.CRC, P2Error.INSTRUCTION)


@dataclass(frozen=True)
class StatusError:
    """A decoded status error byte.

    Attributes:
        protocol: 1 or 2.
        raw: the error byte.
        names: flag names set, e.g. ``("OVERHEATING", "OVERLOAD")``.
    """

    protocol: int
    raw: int
    names: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True when the servo reported no error."""
        return self.raw == 0

    @property
    def transient(self) -> bool:
        """True when only packet-level errors are set: resending may succeed."""
        if self.protocol == 1:
            return self.raw != 0 and not self.raw & ~_P1_TRANSIENT
        return not self.raw & P2_ALERT and (self.raw & 0x7F) in _P2_TRANSIENT

    @property
    def alarm(self) -> bool:
        """True when the servo reports a hardware fault (overload, overheating, voltage)."""
        if self.protocol == 1:
            return bool(self.raw & _P1_ALARM)
        return bool(self.raw & P2_ALERT)

    def __str__(self) -> str:
        return "+".join(self.names) if self.names else "OK"


def decode(protocol: int, raw: int) -> StatusError:
    """Name the flags of error byte ``raw`` under ``protocol`` (1 or 2)."""
    if protocol == 1:
        names = tuple(f.name for f in P1Error if raw & f)
    else:
        names = ("ALERT",) if raw & P2_ALERT else ()
        code = raw & 0x7F
        if code:
            try:
                names += (P2Error(code).name,)
            except ValueError:
                names += (f"ERROR_{code}",)
    return StatusError(protocol, raw, names)


def hardware_flags(raw: int) -> tuple[str, ...]:
    """Names of the X-series Hardware Error Status bits set in ``raw``."""
    return tuple(f.name for f in HardwareError if raw & f)


def alarm_hint(causes: tuple[str, ...], protocol: int) -> str:
    """What to check for alarm ``causes`` (flag names), and how the alarm clears under ``protocol``."""
    checks = [ALARM_CHECKS[c] for c in causes if c in ALARM_CHECKS] or [
        "the servo's load, temperature and supply voltage"]
    clears = "a power cycle" if protocol == 1 else "REBOOT"
    return f"{'; '.join(checks)}; the alarm clears by {clears}"
