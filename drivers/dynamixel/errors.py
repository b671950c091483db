"""Bus errors; each names the servo ids and the transaction that failed.

All derive from :class:`conductor.errors.DriverError` and are built by its kind
constructors (``NoReplyError.no_reply(...)``, ...), so the control loop treats
them as hardware faults (safe state, then stop) and their fields (kind, ids)
travel with them. The driver re-raises them with the joint names, the port and
a hint added (:meth:`~conductor.errors.DriverError.located`).
"""

from __future__ import annotations

from conductor.errors import DriverError

from .status_error import StatusError


def servos(ids) -> str:
    """``"servo 5"`` or ``"servos 5, 6"`` for messages."""
    ids = [int(i) for i in ids]
    return f"servo{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))}"


class DynamixelError(DriverError):
    """A Dynamixel bus transaction failed (:attr:`ids` are the servo ids it concerns)."""

    @property
    def servo_ids(self) -> tuple[int, ...]:
        """The servo ids the failure concerns (:attr:`ids`)."""
        return self.ids


class NoReplyError(DynamixelError):
    """No complete status packet arrived in time, on every attempt (kind ``no_reply``)."""


class CorruptReplyError(DynamixelError):
    """Status packets arrived but kept failing their checksum or CRC (kind ``corrupt_reply``)."""


class ServoStatusError(DynamixelError):
    """A servo answered with error flags set, an alarm or a rejected instruction (kind ``status``).

    Attributes:
        status: the decoded error byte of the first flagged servo (alarms first).
        data: the payload that came with it (present values are still valid).
        hardware: the alarm's causes (``"OVERLOAD"``, ``"MOTOR_HALL"``, ...): protocol 1.0
            error flags, or the protocol 2.0 Hardware Error Status bits the bus read.
    """

    def __init__(self, message: str, *, status: StatusError, data: bytes = b"", hardware: tuple[str, ...] = (),
                 **fields):
        super().__init__(message, **fields)
        self.status = status
        self.data = data
        self.hardware = hardware
