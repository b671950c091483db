"""Bus errors; each names the servo ids and the transaction that failed.

All derive from :class:`conductor.errors.DriverError`, so the control loop
treats them as hardware faults (safe state, then stop). The driver re-raises
them with the joint names added.
"""

from __future__ import annotations

from conductor.errors import DriverError

from .status_error import StatusError


class DynamixelError(DriverError):
    """A Dynamixel bus transaction failed.

    Attributes:
        servo_ids: the ids the failure concerns.
    """

    def __init__(self, message: str, servo_ids: tuple[int, ...]):
        super().__init__(message)
        self.servo_ids = servo_ids


class NoReplyError(DynamixelError):
    """No complete status packet arrived in time, on every attempt."""


class CorruptReplyError(DynamixelError):
    """Status packets arrived but kept failing their checksum or CRC."""


class ServoStatusError(DynamixelError):
    """A servo answered with error flags set (alarm or rejected instruction).

    Attributes:
        status: the decoded error byte.
        data: the payload that came with it (present values are still valid).
    """

    def __init__(self, message: str, servo_id: int, status: StatusError, data: bytes = b""):
        super().__init__(message, (servo_id,))
        self.status = status
        self.data = data
