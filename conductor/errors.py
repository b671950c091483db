"""Exception types. Each message names what was wrong: a file and field, a joint, a packet."""

from errno import errorcode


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
    fault as data (:attr:`fault`), not only as text.

    Args:
        message: the whole human message.
        kind: short machine name of the fault (``no_reply``, ``status``, ``bus_off``, ...).
        device: what failed: ``"servo 6"``, ``"board EJMC2 on bus 0"``, ``"mujoco"``.
        ids: device ids concerned (servo ids, board numbers).
        joints: joint names concerned.
        hint: what to check (port, baud, power, ``conductor emulate ...``).
    """

    def __init__(self, message: str, *, kind: str = "driver", device: str | None = None,
                 ids: tuple[int, ...] = (), joints: tuple[str, ...] = (), hint: str | None = None):
        super().__init__(message)
        self.kind = kind
        self.device = device
        self.ids = tuple(ids)
        self.joints = tuple(joints)
        self.hint = hint

    @property
    def fault(self) -> dict:
        """The fault as JSON-ready fields: kind, device, ids, joints, hint, message."""
        return {"kind": self.kind, "device": self.device, "ids": list(self.ids), "joints": list(self.joints),
                "hint": self.hint, "message": str(self)}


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
