"""The driver shared by the simulators: a physics world mapped to state variables.

Physics rate and control rate are independent: each :meth:`SimDriver.write`
sends ``joint.*.cmd`` as PD targets and advances the world by one control
period (``context.period``) in physics steps of ``1 / physics_rate``.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from conductor.driver import Driver, DriverContext
from conductor.errors import DriverError
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor.world import World
from conductor_drivers.sim.base_world import MAX_PHYSICS_RATE, MIN_PHYSICS_RATE, SimWorld
from conductor_drivers.sim.gains import JointGains, default_gains
from conductor_drivers.sim.props import peg_variables

#: Ground-truth variables every simulator driver fills, and their units.
TRUTH_VARIABLES = (
    Variable("truth.zmp.x", "m", "contact center of pressure, world frame"),
    Variable("truth.zmp.y", "m", "contact center of pressure, world frame"),
    Variable("truth.base.x", "m", "pelvis origin, world frame"),
    Variable("truth.base.y", "m", "pelvis origin, world frame"),
    Variable("truth.base.z", "m", "pelvis origin, world frame"),
    Variable("truth.base.roll", "rad", "pelvis roll (Rz·Ry·Rx convention)"),
    Variable("truth.base.pitch", "rad", "pelvis pitch"),
    Variable("truth.base.yaw", "rad", "pelvis yaw"),
    Variable("truth.com.x", "m", "whole-body center of mass, world frame"),
    Variable("truth.com.y", "m", "whole-body center of mass, world frame"),
    Variable("truth.com.z", "m", "whole-body center of mass, world frame"),
    Variable("truth.lfoot.fz", "N", "vertical contact force on the left foot"),
    Variable("truth.rfoot.fz", "N", "vertical contact force on the right foot"),
)


@dataclass
class SimOptions:
    """``driver.options`` of the simulator drivers.

    Attributes:
        physics_rate: physics steps per simulated second [Hz]; independent of the
            control rate.
        kp_scale: factor on the stiffness of the default joint gains
            (:func:`~conductor_drivers.sim.gains.default_gains`).
        kd_scale: factor on the damping of the default joint gains.
        camera_width: width of :meth:`SimDriver.camera_image` images [px].
        camera_height: height of :meth:`SimDriver.camera_image` images [px].
    """

    physics_rate: float = field(default=1000.0, metadata={"min": MIN_PHYSICS_RATE, "max": MAX_PHYSICS_RATE})
    kp_scale: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})
    kd_scale: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})
    camera_width: int = field(default=160, metadata={"min": 16, "max": 1280})
    camera_height: int = field(default=120, metadata={"min": 16, "max": 960})


class SimDriver(Driver):
    """Base of the MuJoCo and PyBullet drivers; a subclass builds its world.

    ``read()`` fills ``joint.*.pos/vel/tau``, every F/T and IMU sensor, and the
    ``truth.*`` variables of :data:`TRUTH_VARIABLES`.
    """

    Options: ClassVar[type] = SimOptions

    def __init__(self, platform: Platform, options: SimOptions, context: DriverContext):
        super().__init__(platform, options, context)
        self.world: SimWorld | None = None
        self._sim_time = 0.0  # simulated time stepped by write() [s]
        self._wall_time = 0.0  # wall time spent stepping [s]
        self._safe_state_error: str | None = None
        self._latched = False  # set by safe_state(), cleared by activate()

    def extra_variables(self) -> list[Variable]:
        """The ``truth.*`` variables (units: m, rad, N), with the peg's when the world holds one."""
        return list(TRUTH_VARIABLES) + peg_variables(self.context.world)

    def provides(self) -> list[str]:
        """Joint, F/T, IMU patterns and the ``truth.*`` variables."""
        return super().provides() + [v.name for v in self.extra_variables()]

    def configure(self) -> None:
        """Build the simulated robot standing in the configured terrain; nothing moves."""
        world = self.context.world if self.context.world is not None else World()
        if not isinstance(world, World):
            raise DriverError(f"{self.name}: context.world must be a conductor.world.World, got {type(world).__name__}")
        opts = self.options
        gains = default_gains(self.platform, opts.kp_scale, opts.kd_scale)
        try:
            self.world = self._make_world(world, gains)
        except (ValueError, KeyError, RuntimeError) as exc:
            raise DriverError(f"{self.name}: cannot build platform {self.platform.name}: {exc}") from exc
        self.world.set_torque_enabled(np.zeros(len(self.platform.joints), dtype=bool))

    def activate(self) -> None:
        """Enable every joint's PD, holding the measured pose."""
        world = self._require_world()
        world.set_targets(world.joint_state()[0])
        world.set_torque_enabled(np.ones(len(self.platform.joints), dtype=bool))
        self._latched = False

    def read(self, state: State) -> None:
        """Fill joint, F/T, IMU and ``truth.*`` variables from the current physics step."""
        world = self._require_world()
        q, v, tau = world.joint_state()
        state.assign("joint.*.pos", q)
        state.assign("joint.*.vel", v)
        state.assign("joint.*.tau", tau)
        for sensor in self.platform.sensors_of("ft"):
            state.assign(f"ft.{sensor.name}.*", world.wrench(sensor.name))
        for sensor in self.platform.sensors_of("imu"):
            state.assign(f"imu.{sensor.name}.*", np.concatenate(world.imu(sensor.name)))
        truth = world.truth()
        values = np.concatenate(
            [truth.zmp, truth.base_position, truth.base_rpy, truth.com, np.asarray(truth.foot_contact)]
        )
        for variable, value in zip(TRUTH_VARIABLES, values):
            state[variable.name] = value
        if self.context.world is not None and self.context.world.peg is not None:
            state.assign("truth.peg.tip.[xyz]", world.peg_tip())

    def write(self, state: State) -> None:
        """Send ``joint.*.cmd`` as PD targets and advance the world by one control period.

        After :meth:`safe_state` the commands are not even read (the e-stop
        latches until :meth:`activate`) but simulated time still advances.

        Raises:
            SafetyError: a command is NaN/inf or outside its joint's limits
                (:meth:`Driver.command`); nothing is sent and time does not advance.
        """
        world = self._require_world()
        if not self._latched:
            world.set_targets(self.command(state))
        start = time.perf_counter()
        world.advance(self.context.period)
        self._wall_time += time.perf_counter() - start
        self._sim_time = world.time

    def safe_state(self) -> None:
        """``hold``: PD on the last measured pose; ``torque_off``: every joint limp. Never raises.

        Latches: later :meth:`write` calls send no targets until :meth:`activate`.
        """
        if self.world is None or self._latched:
            return
        self._latched = True
        try:
            n = len(self.platform.joints)
            if self.context.safe_mode == "torque_off":
                self.world.set_torque_enabled(np.zeros(n, dtype=bool))
            else:
                self.world.set_targets(self.world.joint_state()[0])
                self.world.set_torque_enabled(np.ones(n, dtype=bool))
        except Exception as exc:
            self._safe_state_error = f"{type(exc).__name__}: {exc}"

    def close(self) -> None:
        """Free the simulator."""
        if self.world is not None:
            self.world.close()
            self.world = None

    def camera_image(self, sensor: str) -> np.ndarray | None:
        """The head camera image at the configured size (RGB, H×W×3 uint8)."""
        world = self._require_world()
        try:
            return world.camera_image(sensor, self.options.camera_width, self.options.camera_height)
        except (KeyError, ValueError, RuntimeError) as exc:
            raise DriverError(f"{self.name}: camera {sensor!r}: {exc}") from exc

    def metrics(self) -> dict[str, Any]:
        """Simulated time, physics rate and the real-time factor of the stepping (also after close)."""
        return {
            "simulator": self.name,
            "physics_rate": self.options.physics_rate,
            "sim_time": self._sim_time,
            "real_time_factor": self._sim_time / self._wall_time if self._wall_time > 0 else None,
            "safe_state_error": self._safe_state_error,
        }

    @abc.abstractmethod
    def _make_world(self, world: World, gains: JointGains) -> SimWorld:
        """Build the simulator for ``world`` with ``gains`` and the driver options."""

    def _require_world(self) -> SimWorld:
        if self.world is None:
            raise DriverError(f"{self.name}: used before configure() or after close()")
        return self.world
