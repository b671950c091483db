"""Exception types. Each message names what was wrong: a file and field, a joint, a packet."""

from __future__ import annotations

from collections.abc import Iterable
from errno import errorcode
from typing import Any, Literal

#: Short machine names of driver faults (:attr:`DriverError.kind`).
FaultKind = Literal[
    "driver", "lifecycle", "setup", "cannot_open", "device_missing", "wrong_model", "no_reply", "corrupt_reply",
    "status", "bus_off", "transport_lost", "encoder_jump", "bringup",
]


class ConductorError(Exception):
    """Base class of every error Conductor raises on purpose."""


class ConfigError(ConductorError):
    """A config file or ``--set`` override is malformed; the message names file and field."""


class PluginError(ConductorError):
    """An unknown or broken platform, driver or algorithm plugin."""


class StateError(ConductorError):
    """A state variable is missing or misused; the message names the variable and platform."""


class SafetyError(ConductorError):
    """A command was rejected (NaN, inf) or a limit tripped; the robot went to its safe state."""


class FallDetected(ConductorError):
    """Trunk tilt or base height left the allowed range; the run stopped cleanly."""


class DriverError(ConductorError):
    """Hardware or simulator fault; the message names the device (servo, board) and joints.

    The fields behind the message travel with it, so ``summary.json`` can carry the
    fault as data (:attr:`fault`), not only as text. Raise sites use one
    constructor per kind (:meth:`no_reply`, :meth:`status`, :meth:`bus_off`, ...),
    which composes the message ``"<device> (joints ...): <what>; check <hint>"``
    from the fields, so every fault of a kind reads the same and says what to check.

    Args:
        message: the whole human message.
        kind: short machine name of the fault (:data:`FaultKind`).
        device: what failed: ``"servo 6"``, ``"board EJMC2 on bus 0"``, ``"mujoco"``.
        ids: device ids concerned (servo ids, board numbers).
        joints: joint names concerned.
        hint: what to check (port, baud, power, ``conductor emulate ...``).
        what: the message without device, joints and hint (kept to re-compose it
            when a caller adds the joints, see :meth:`located`).
    """

    def __init__(self, message: str, *, kind: str = "driver", device: str | None = None,
                 ids: tuple[int, ...] = (), joints: tuple[str, ...] = (), hint: str | None = None,
                 what: str | None = None):
        super().__init__(message)
        self.kind = kind
        self.device = device
        self.ids = tuple(ids)
        self.joints = tuple(joints)
        self.hint = hint
        self.what = what if what is not None else message

    @property
    def fault(self) -> dict:
        """The fault as JSON-ready fields: kind, device, ids, joints, hint, message."""
        return {"kind": self.kind, "device": self.device, "ids": list(self.ids), "joints": list(self.joints),
                "hint": self.hint, "message": str(self)}

    # -- one constructor per kind ----------------------------------------------------------

    @classmethod
    def compose(cls, kind: FaultKind, device: str, what: str, *, ids: Iterable[int] = (),
                joints: Iterable[str] = (), hint: str | None = None, **extra: Any) -> DriverError:
        """A ``cls`` of ``kind`` whose message is built from the fields (the kind constructors call this).

        ``extra`` goes to the constructor of a subclass with more fields.
        """
        ids, joints = tuple(int(i) for i in ids), tuple(joints)
        where = device
        if joints:
            where += f" (joint{'s' if len(joints) > 1 else ''} {' '.join(joints)})"
        message = f"{where}: {what}" + (f"; check {hint}" if hint else "")
        return cls(message, kind=kind, device=device, ids=ids, joints=joints, hint=hint, what=what, **extra)

    def located(self, *, device: str | None = None, joints: Iterable[str] = (), hint: str | None = None,
                ) -> DriverError:
        """The same fault as a plain :class:`DriverError` with the device renamed, joints and a hint added.

        A bus layer knows servo ids; the driver above it knows the joints and the port.
        """
        return DriverError.compose(self.kind, device or self.device or "driver", self.what, ids=self.ids,
                                   joints=tuple(joints) or self.joints, hint=hint or self.hint)

    @classmethod
    def lifecycle(cls, driver: str, what: str) -> DriverError:
        """A lifecycle method called out of order (``read()`` before ``configure()``, after ``close()``)."""
        return cls.compose("lifecycle", driver, what, hint="the lifecycle order in docs/lifecycle.md")

    @classmethod
    def setup(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
              hint: str | None = None) -> DriverError:
        """The simulator or device cannot be set up as configured (model, world, gains, tables)."""
        return cls.compose("setup", device, f"cannot be set up: {detail}", ids=ids, joints=joints, hint=hint)

    @classmethod
    def cannot_open(cls, device: str, detail: str, *, hint: str | None = None) -> DriverError:
        """A port or bus cannot be opened."""
        return cls.compose("cannot_open", device, f"cannot be opened: {detail}",
                           hint=hint or "the path and its permissions, or stand in an emulator (`conductor emulate`)")

    @classmethod
    def device_missing(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                       hint: str | None = None) -> DriverError:
        """A device of the platform's table does not answer at configure time."""
        return cls.compose("device_missing", device, detail, ids=ids, joints=joints,
                           hint=hint or "its power, wiring, id and baud rate")

    @classmethod
    def wrong_model(cls, device: str, *, want: int | str, got: int | str, ids: Iterable[int] = (),
                    joints: Iterable[str] = (), hint: str | None = None) -> DriverError:
        """A device answers with another model than the table declares."""
        return cls.compose("wrong_model", device, f"model {got} where the table declares {want}", ids=ids,
                           joints=joints, hint=hint or "the table variant (driver.options.variant) against the robot")

    @classmethod
    def no_reply(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                 hint: str | None = None, **extra: Any) -> DriverError:
        """An expected reply did not arrive in time (after the retries there are)."""
        return cls.compose("no_reply", device, f"no reply {detail}", ids=ids, joints=joints,
                           hint=hint or "power and wiring of the device, and the reply allowance", **extra)

    @classmethod
    def corrupt_reply(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                      hint: str | None = None, **extra: Any) -> DriverError:
        """Replies arrived but failed their checksum, CRC or layout."""
        return cls.compose("corrupt_reply", device, f"corrupt reply {detail}", ids=ids, joints=joints,
                           hint=hint or "cabling, termination and the line rate", **extra)

    @classmethod
    def status(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
               hint: str | None = None, **extra: Any) -> DriverError:
        """The device reports an error or alarm flag, or switched itself off."""
        return cls.compose("status", device, f"reports {detail}", ids=ids, joints=joints,
                           hint=hint or "the device's load, temperature and supply; clear it by a reboot", **extra)

    @classmethod
    def bus_off(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                hint: str | None = None) -> DriverError:
        """A CAN controller reported bus-off: nothing on that bus is reachable."""
        return cls.compose("bus_off", device, f"is bus-off ({detail})", ids=ids, joints=joints,
                           hint=hint or "CAN wiring, termination, bitrate and board power")

    @classmethod
    def transport_lost(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                       hint: str | None = None) -> DriverError:
        """A send or receive on the port or bus failed (adapter unplugged, bus closed)."""
        return cls.compose("transport_lost", device, f"transport failed: {detail}", ids=ids, joints=joints,
                           hint=hint or "that the adapter is connected and nothing else holds the port")

    @classmethod
    def encoder_jump(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                     hint: str | None = None) -> DriverError:
        """An encoder changed more in one cycle than the joint can move."""
        return cls.compose("encoder_jump", device, f"encoder jump {detail}", ids=ids, joints=joints,
                           hint=hint or "the encoder cable and connector of the joint")

    @classmethod
    def bringup(cls, device: str, detail: str, *, ids: Iterable[int] = (), joints: Iterable[str] = (),
                hint: str | None = None) -> DriverError:
        """A bring-up step (initialize, homing, controller on) did not finish."""
        return cls.compose("bringup", device, detail, ids=ids, joints=joints,
                           hint=hint or "board power, the homing switches and the step's timeout")

class RecordError(ConductorError):
    """Writing the run's outputs failed (disk full, file size limit); the run stopped, the robot is safe.

    Args:
        message: the whole human message, naming the file and the error.
        file: the file (or folder) that could not be written.
        errno: the OS error number, when known (28 ``ENOSPC``, 27 ``EFBIG``).
        tick: the loop's latest tick when the failure happened, when known.
    """

    def __init__(self, message: str, *, file: str, errno: int | None = None, tick: int | None = None):
        super().__init__(message)
        self.file = file
        self.errno = errno
        self.tick = tick

    @property
    def details(self) -> dict:
        """JSON-ready fields: file, errno, errno_name, tick, message."""
        name = errorcode.get(self.errno) if self.errno else None
        return {"file": self.file, "errno": self.errno, "errno_name": name, "tick": self.tick, "message": str(self)}
