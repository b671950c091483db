"""The driver contract: how one kind of hardware or simulator meets the core.

Lifecycle (see ``docs/lifecycle.md``), called by the loop in this order::

    configure()  open the port / simulator, check every device answers; no motion
    activate()   enable actuators holding the measured pose
    read(state)  fill measured variables (joint pos/vel/tau, F/T, IMU)   ┐ every
    write(state) send ``joint.*.cmd``; a simulator advances one period    ┘ tick
    safe_state() e-stop: hold or torque off; idempotent, never raises
    close()      release the port / simulator

A driver maps state variables to its device and nothing else: it never plans,
filters or decides. Faults raise :class:`conductor.errors.DriverError` naming the
device and joints; the loop then calls :meth:`Driver.safe_state`.

The base class owns the safety path, so every driver follows it the same way:
the public lifecycle methods are final (a subclass that overrides one fails at
class creation) and call small hooks (``_configure``, ``_activate``, ``_read``,
``_send_targets``, ``_send_held``, ``_hold``, ``_limp``, ``_close``). One
lifecycle guard: a method called out of order raises ``DriverError`` naming the
driver. One command check (:meth:`Driver.command`, tolerance
:data:`LIMIT_TOLERANCE`). One order: once :meth:`Driver.safe_state` latched,
``write()`` neither reads nor checks the command and sends only the hold or limp
frames (``_send_held``) until the next :meth:`Driver.activate`.
"""

from __future__ import annotations

import abc
import enum
import logging
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Literal, TypeVar

import numpy as np

from conductor.errors import DriverError, SafetyError
from conductor.platform import Platform
from conductor.state import State, Variable

log = logging.getLogger(__name__)

SafeMode = Literal["hold", "torque_off"]
OptionsT = TypeVar("OptionsT")

#: Slack on joint limits in :meth:`Driver.command` [rad]: simulators and encoders
#: report a joint resting on its stop slightly beyond it, and holding that
#: measured pose must not count as an out-of-limit command.
LIMIT_TOLERANCE = 1e-3


class Phase(enum.Enum):
    """Where a driver is in its lifecycle (:attr:`Driver.phase`)."""

    NEW = "new"  # constructed; no device open
    CONFIGURED = "configured"  # device open and checked; actuators off
    ACTIVE = "active"  # actuators on, following commands
    LATCHED = "latched"  # e-stopped: only hold or limp frames go out
    CLOSED = "closed"  # device released


#: The public methods the base class owns; subclasses fill in the hooks instead.
FINAL_METHODS = ("configure", "activate", "read", "write", "safe_state", "close", "command", "metrics")


@dataclass
class DriverContext:
    """What the core tells a driver before :meth:`Driver.configure`.

    Attributes:
        period: control period [s] (1 / loop rate).
        lockstep: True when the loop runs on simulated time, as fast as possible.
        world: the world section of the run config (terrain), for simulators.
        safe_mode: what :meth:`Driver.safe_state` does: ``"hold"`` keeps the last
            measured pose stiff, ``"torque_off"`` makes every actuator limp.
    """

    period: float
    lockstep: bool
    world: Any = None
    safe_mode: SafeMode = "hold"


class Driver(abc.ABC, Generic[OptionsT]):
    """Base class of every driver plugin, generic in its options dataclass.

    Subclasses set :attr:`name` and :attr:`Options` (a dataclass validated from the
    config's ``driver.options``), subclass ``Driver[TheirOptions]`` so that
    :attr:`options` is typed, and implement the hooks.

    Attributes:
        platform: the robot.
        options: the validated ``driver.options``.
        context: period, clock, world and safe mode.
        phase: the lifecycle phase.
        latched_mode: what the latched e-stop applied (``"hold"`` or
            ``"torque_off"``), None while not latched. A failed :meth:`activate`
            and an e-stop before :meth:`activate` latch ``"torque_off"``: actuators
            that were never enabled are not switched on to hold.
        safe_state_error: the first error the e-stop met (also in :meth:`metrics`).
        lower: lower joint limits [rad], platform joint order.
        upper: upper joint limits [rad].
    """

    #: Registry name, e.g. ``"mujoco"``.
    name: ClassVar[str]
    #: Dataclass of the driver's config options.
    Options: ClassVar[type]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        overridden = [m for m in FINAL_METHODS if m in vars(cls)]
        if overridden:
            raise TypeError(f"driver {cls.__name__} overrides {', '.join(overridden)}: the base class owns the "
                            "lifecycle and the safety path; implement the hooks (_configure, _activate, _read, "
                            "_send_targets, _send_held, _hold, _limp, _close, _metrics) instead")

    def __init__(self, platform: Platform, options: OptionsT, context: DriverContext):
        options_type = getattr(type(self), "Options", None)
        if isinstance(options_type, type) and not isinstance(options, options_type):
            raise TypeError(f"driver {self.name}: options must be a {options_type.__name__}, "
                            f"got {type(options).__name__}")
        self.platform = platform
        self.options: OptionsT = options
        self.context = context
        self.phase = Phase.NEW
        self.latched_mode: SafeMode | None = None
        self.safe_state_error: str | None = None
        self.lower = np.array([j.lower for j in platform.joints], dtype=float)
        self.upper = np.array([j.upper for j in platform.joints], dtype=float)
        self._floor, self._ceiling = self.lower - LIMIT_TOLERANCE, self.upper + LIMIT_TOLERANCE

    # -- the lifecycle (final) --------------------------------------------------------------

    def configure(self) -> None:
        """Open the device and check it is complete; must not move the robot."""
        self.require("configure()", Phase.NEW)
        self._configure()
        self.phase = Phase.CONFIGURED

    def activate(self) -> None:
        """Enable the actuators holding the measured pose; also re-arms a latched e-stop.

        If enabling fails, every actuator is made limp (``_limp``) and the driver
        latches before the error propagates, so nothing is left half enabled.
        """
        self.require("activate()", Phase.CONFIGURED, Phase.LATCHED)
        try:
            self._activate()
        except BaseException:
            self._latch("torque_off")
            raise
        self.phase, self.latched_mode = Phase.ACTIVE, None

    def read(self, state: State) -> None:
        """Fill the measured variables of ``state``."""
        self.require("read()", Phase.CONFIGURED, Phase.ACTIVE, Phase.LATCHED)
        self._read(state)

    def write(self, state: State) -> None:
        """Send the checked ``joint.*.cmd``; once latched, only the hold or limp frames.

        Raises:
            SafetyError: (not latched) a command is NaN/inf or outside its joint's
                limits; nothing was sent (see :meth:`command`).
            DriverError: the device did not take the frames.
        """
        self.require("write()", Phase.ACTIVE, Phase.LATCHED)
        if self.phase is Phase.LATCHED:
            self._send_held()
            return
        self._send_targets(self.command(state))

    def safe_state(self, mode: SafeMode | None = None) -> None:
        """E-stop: ``mode`` (default ``context.safe_mode``) on every actuator, then latch. Idempotent; never raises.

        Before :meth:`activate` it latches ``"torque_off"``; unconfigured or
        closed, there is nothing to make safe. A latched ``hold`` may be escalated
        to ``torque_off`` (a driver server's policy after its controller is lost),
        never the other way. Errors go to :attr:`safe_state_error`.
        """
        if self.phase is Phase.ACTIVE:
            self._latch(mode or self.context.safe_mode)
        elif self.phase is Phase.CONFIGURED:
            self._latch("torque_off")
        elif self.phase is Phase.LATCHED and mode == "torque_off" and self.latched_mode == "hold":
            self._latch("torque_off")

    def close(self) -> None:
        """Release the device; idempotent, and also after a failed :meth:`configure`."""
        if self.phase is Phase.CLOSED:
            return
        try:
            self._close()
        finally:
            self.phase = Phase.CLOSED

    def command(self, state: State) -> np.ndarray:
        """The ``joint.*.cmd`` vector [rad], checked against the platform.

        Raises:
            SafetyError: a command is NaN/inf or outside its joint's limits by more
                than :data:`LIMIT_TOLERANCE`; the message names every such joint.
                Nothing must be sent in that case.
        """
        cmd = state.view("joint.*.cmd")
        bad = ~np.isfinite(cmd) | (cmd < self._floor) | (cmd > self._ceiling)
        if bad.any():
            joints = self.platform.joints
            named = ", ".join(f"{joints[i].name}={float(cmd[i]):.6g} (limits {joints[i].lower}..{joints[i].upper})"
                              for i in np.flatnonzero(bad))
            raise SafetyError(f"{self.name}: refusing joint.*.cmd [rad] {named}; nothing was sent")
        return cmd

    def metrics(self) -> dict[str, Any]:
        """Figures for ``summary.json`` (:meth:`_metrics`) and the e-stop's error, also after :meth:`close`."""
        return {**self._metrics(), "safe_state_error": self.safe_state_error}

    def require(self, what: str, *phases: Phase) -> None:
        """Raise :class:`DriverError` (kind ``lifecycle``) naming the driver unless in one of ``phases``."""
        if self.phase in phases:
            return
        if self.phase is Phase.NEW:
            when = "before configure()"
        elif self.phase is Phase.CLOSED:
            when = "after close()"
        elif Phase.ACTIVE in phases:
            when = "before activate()"
        else:
            when = f"while {self.phase.value}"
        raise DriverError.lifecycle(self.name, f"{what} used {when}")

    # -- what a driver declares -------------------------------------------------------------

    def extra_variables(self) -> list[Variable]:
        """Variables beyond the platform's that this driver fills (e.g. ``truth.*``)."""
        return []

    def provides(self) -> list[str]:
        """Patterns of the variables :meth:`read` fills; the contract suite checks them."""
        patterns = ["joint.*.pos", "joint.*.vel", "joint.*.tau"]
        patterns += [f"ft.{s.name}.*" for s in self.platform.sensors_of("ft")]
        patterns += [f"imu.{s.name}.*" for s in self.platform.sensors_of("imu")]
        return patterns

    def camera_image(self, sensor: str) -> np.ndarray | None:
        """An RGB image (H×W×3 uint8) from camera ``sensor``, or None if unsupported."""
        return None

    # -- hooks ------------------------------------------------------------------------------

    @abc.abstractmethod
    def _configure(self) -> None:
        """Open the device, check it is complete (raise naming what is missing); no motion."""

    @abc.abstractmethod
    def _activate(self) -> None:
        """Enable the actuators holding the measured pose (the base makes them limp if this raises)."""

    @abc.abstractmethod
    def _read(self, state: State) -> None:
        """Fill the measured variables of ``state``."""

    @abc.abstractmethod
    def _send_targets(self, cmd: np.ndarray) -> None:
        """Send checked joint targets ``cmd`` [rad] (a simulator also advances one period)."""

    def _send_held(self) -> None:
        """One tick after the latch: re-send the hold or limp frames (:attr:`latched_mode`), never new targets.

        A simulator advances time here; a wire driver may re-send what the latch
        sent (it is what advances a lockstep emulator's clock).
        """

    @abc.abstractmethod
    def _hold(self) -> None:
        """E-stop ``hold``: keep the last measured pose stiff. May raise; the base records it."""

    @abc.abstractmethod
    def _limp(self) -> None:
        """E-stop ``torque_off``: make every actuator limp. May raise; the base records it."""

    @abc.abstractmethod
    def _close(self) -> None:
        """Release what :meth:`_configure` opened, also after it failed half way."""

    def _metrics(self) -> dict[str, Any]:
        """The driver's figures for ``summary.json`` (bus load, retries, ...)."""
        return {}

    def _note_safe_state_error(self, exc: BaseException) -> None:
        """Record an error met while making the robot safe (the first is kept) and carry on."""
        text = f"{type(exc).__name__}: {exc}"
        log.error("%s safe_state: %s", self.name, text)
        if self.safe_state_error is None:
            self.safe_state_error = text

    def _latch(self, mode: SafeMode) -> None:
        self.phase, self.latched_mode = Phase.LATCHED, mode
        try:
            if mode == "hold":
                self._hold()
            else:
                self._limp()
        except Exception as exc:
            self._note_safe_state_error(exc)
