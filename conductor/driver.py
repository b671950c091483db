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
device and joints; the loop then calls :meth:`Driver.safe_state`. The e-stop
latches: after ``safe_state()``, ``write()`` sends no new targets (a simulator
still advances time), so nothing can move the robot out of its safe state.

Defense in depth: ``write()`` takes its targets from :meth:`Driver.command`,
which rejects non-finite or out-of-limit values even though the safety layer
has already checked them.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from conductor.errors import SafetyError
from conductor.platform import Platform
from conductor.state import State, Variable

SafeMode = Literal["hold", "torque_off"]

#: Slack on joint limits in :meth:`Driver.command` [rad]: simulators and encoders
#: report a joint resting on its stop slightly beyond it, and holding that
#: measured pose must not count as an out-of-limit command.
LIMIT_TOLERANCE = 1e-3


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


class Driver(abc.ABC):
    """Base class of every driver plugin.

    Subclasses set :attr:`name`, :attr:`Options` (a dataclass validated from the
    config's ``driver.options``) and implement the lifecycle methods.
    """

    #: Registry name, e.g. ``"mujoco"``.
    name: ClassVar[str]
    #: Dataclass of the driver's config options.
    Options: ClassVar[type]

    def __init__(self, platform: Platform, options: Any, context: DriverContext):
        self.platform = platform
        self.options = options
        self.context = context

    def command(self, state: State) -> np.ndarray:
        """The ``joint.*.cmd`` vector [rad], checked against the platform.

        Raises:
            SafetyError: a command is NaN/inf or outside its joint's limits; the
                message names the joint. Nothing must be sent in that case.
        """
        cmd = state.view("joint.*.cmd")
        if not hasattr(self, "_lower"):
            self._lower = np.array([j.lower for j in self.platform.joints]) - LIMIT_TOLERANCE
            self._upper = np.array([j.upper for j in self.platform.joints]) + LIMIT_TOLERANCE
        bad = ~np.isfinite(cmd) | (cmd < self._lower) | (cmd > self._upper)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            j = self.platform.joints[i]
            raise SafetyError(f"{self.name}: refusing command {cmd[i]!r} rad for joint {j.name} "
                              f"(limits {j.lower}..{j.upper}); nothing was sent")
        return cmd

    def extra_variables(self) -> list[Variable]:
        """Variables beyond the platform's that this driver fills (e.g. ``truth.*``)."""
        return []

    def provides(self) -> list[str]:
        """Patterns of the variables :meth:`read` fills; the contract suite checks them."""
        patterns = ["joint.*.pos", "joint.*.vel", "joint.*.tau"]
        patterns += [f"ft.{s.name}.*" for s in self.platform.sensors_of("ft")]
        patterns += [f"imu.{s.name}.*" for s in self.platform.sensors_of("imu")]
        return patterns

    @abc.abstractmethod
    def configure(self) -> None:
        """Open the device and check it is complete; must not move the robot."""

    @abc.abstractmethod
    def activate(self) -> None:
        """Enable the actuators, holding the measured pose."""

    @abc.abstractmethod
    def read(self, state: State) -> None:
        """Fill the measured variables of ``state``."""

    @abc.abstractmethod
    def write(self, state: State) -> None:
        """Send ``joint.*.cmd`` (already checked by the safety layer)."""

    @abc.abstractmethod
    def safe_state(self) -> None:
        """Put every actuator in ``context.safe_mode``; idempotent and never raises."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release the device. Called once, after :meth:`safe_state` on faults."""

    def camera_image(self, sensor: str) -> np.ndarray | None:
        """An RGB image (H×W×3 uint8) from camera ``sensor``, or None if unsupported."""
        return None

    def metrics(self) -> dict[str, Any]:
        """Figures for ``summary.json`` (bus load, retries, ...)."""
        return {}
