"""The driver shared by the simulators: a physics world mapped to state variables.

Physics rate and control rate are independent: each :meth:`SimDriver.write`
sends ``joint.*.cmd`` as PD targets and advances the world by one control
period (``context.period``) in physics steps of ``1 / physics_rate``.
``read()`` passes the encoders, F/T and IMU through the sensor models of
``driver.options.sensors`` (:mod:`.sensor_models`, ideal by default); the
``truth.*`` variables are never perturbed.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np

from conductor.driver import Driver, DriverContext, Phase
from conductor.errors import DriverError
from conductor.platform import Platform
from conductor.state import Schema, State, Variable
from conductor.world import World
from conductor_drivers.sim.actuators import actuator_gains
from conductor_drivers.sim.base_world import MAX_PHYSICS_RATE, MIN_PHYSICS_RATE, SimWorld
from conductor_drivers.sim.gains import JointGains
from conductor_drivers.sim.props import peg_variables
from conductor_drivers.sim.sensor_models import SensorModels, SensorPipeline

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
    *(Variable(f"truth.{foot}.{axis}", "m", f"{side} sole centre, world frame")
      for foot, side in (("lfoot", "left"), ("rfoot", "right")) for axis in "xyz"),
    *(Variable(f"truth.{foot}.{angle}", "rad", f"{side} sole {angle} (Rz·Ry·Rx convention)")
      for foot, side in (("lfoot", "left"), ("rfoot", "right")) for angle in ("roll", "pitch", "yaw")),
    *(Variable(f"truth.comvel.{axis}", "m/s", "whole-body CoM velocity, world frame") for axis in "xyz"),
    *(Variable(f"truth.angmom.{axis}", "kg*m^2/s", "angular momentum about the whole-body CoM, world frame")
      for axis in "xyz"),
    *(Variable(f"truth.push.f{axis}", "N", "push force of the last physics step, world frame") for axis in "xyz"),
    Variable("truth.push.impulse", "N*s", "push impulse applied since reset (sum of |force| dt)"),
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
        sensors: noise, bias, quantisation and latency of the encoders, F/T and IMU
            (:mod:`~conductor_drivers.sim.sensor_models`; ideal by default).
    """

    physics_rate: float = field(default=1000.0, metadata={"min": MIN_PHYSICS_RATE, "max": MAX_PHYSICS_RATE})
    kp_scale: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})
    kd_scale: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})
    sensors: SensorModels = field(default_factory=SensorModels)


def rpy_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] (Rz·Ry·Rx) of a rotation matrix."""
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), np.arcsin(np.clip(-rot[2, 0], -1.0, 1.0)),
                     np.arctan2(rot[1, 0], rot[0, 0])])


SimOptionsT = TypeVar("SimOptionsT", bound=SimOptions)


class SimDriver(Driver[SimOptionsT]):
    """Base of the MuJoCo and PyBullet drivers; a subclass builds its world.

    ``read()`` fills ``joint.*.pos/vel/tau``, every F/T and IMU sensor, and the
    ``truth.*`` variables of :data:`TRUTH_VARIABLES`. After the e-stop latched,
    ``write()`` sets no targets but simulated time still advances.
    """

    Options: ClassVar[type] = SimOptions

    def __init__(self, platform: Platform, options: SimOptionsT, context: DriverContext):
        super().__init__(platform, options, context)
        self.world: SimWorld | None = None
        self._sim_time = 0.0  # simulated time stepped by write() [s]
        self._wall_time = 0.0  # wall time spent stepping [s]
        self._ft_patterns = [(s.name, f"ft.{s.name}.*") for s in platform.sensors_of("ft")]
        self._imu_patterns = [(s.name, f"imu.{s.name}.*") for s in platform.sensors_of("imu")]
        self._truth_schema: Schema | None = None  # the schema _truth_index was resolved in
        self._truth_index = np.empty(0, dtype=np.intp)

    def extra_variables(self) -> list[Variable]:
        """The ``truth.*`` variables (units: m, rad, N), with the peg's when the world holds one."""
        return list(TRUTH_VARIABLES) + peg_variables(self.context.world)

    def provides(self) -> list[str]:
        """Joint, F/T, IMU patterns and the ``truth.*`` variables."""
        return super().provides() + [v.name for v in self.extra_variables()]

    def _configure(self) -> None:
        """Build the simulated robot standing in the configured terrain; nothing moves."""
        world = self.context.world if self.context.world is not None else World()
        if not isinstance(world, World):
            raise DriverError.setup(self.name, f"context.world must be a conductor.world.World, "
                                               f"got {type(world).__name__}")
        opts = self.options
        self._sensors = SensorPipeline(opts.sensors)
        try:
            gains = actuator_gains(self.platform, world.actuators, opts.kp_scale, opts.kd_scale)
            self.world = self._make_world(world, gains)
        except (ValueError, KeyError, RuntimeError) as exc:
            raise DriverError.setup(self.name, f"platform {self.platform.name}: {exc}",
                                    hint="the platform's URDF and driver.options (physics_rate, gains)") from exc
        self.world.set_torque_enabled(np.zeros(len(self.platform.joints), dtype=bool))

    def _activate(self) -> None:
        """Enable every joint's PD, holding the measured pose."""
        self._hold()

    def _read(self, state: State) -> None:
        """Fill joint, F/T, IMU and ``truth.*`` variables from the current physics step."""
        world, sensors = self.world, self._sensors
        q, v, tau = sensors.encoders(*world.joint_state())
        state.assign("joint.*.pos", q)
        state.assign("joint.*.vel", v)
        state.assign("joint.*.tau", tau)
        for name, pattern in self._ft_patterns:
            state.assign(pattern, sensors.wrench(name, world.wrench(name)))
        for name, pattern in self._imu_patterns:
            state.assign(pattern, sensors.imu(name, *world.imu(name)))
        truth = world.truth()
        values = np.concatenate(
            [truth.zmp, truth.base_position, truth.base_rpy, truth.com, np.asarray(truth.foot_contact),
             truth.foot_positions[0], truth.foot_positions[1],
             rpy_from_matrix(truth.foot_rotations[0]), rpy_from_matrix(truth.foot_rotations[1]),
             truth.com_velocity, truth.angular_momentum, truth.push_force, [truth.push_impulse]]
        )
        if self._truth_schema is not state.schema:  # resolved once per run, not per tick and variable
            self._truth_index = state.schema.resolve([v.name for v in TRUTH_VARIABLES])
            self._truth_schema = state.schema
        state.values[self._truth_index] = values
        if self.context.world is not None and self.context.world.peg is not None:
            state.assign("truth.peg.tip.[xyz]", world.peg_tip())

    def _send_targets(self, cmd: np.ndarray) -> None:
        """PD targets, then one control period of physics."""
        self.world.set_targets(cmd)
        self._advance()

    def _send_held(self) -> None:
        """No targets: the latched PD holds (or the joints stay limp) while time advances."""
        self._advance()

    def _hold(self) -> None:
        """PD on the last measured pose, every joint enabled."""
        self.world.set_targets(self.world.joint_state()[0])
        self.world.set_torque_enabled(np.ones(len(self.platform.joints), dtype=bool))

    def _limp(self) -> None:
        """Every joint's PD off."""
        self.world.set_torque_enabled(np.zeros(len(self.platform.joints), dtype=bool))

    def _close(self) -> None:
        """Free the simulator."""
        if self.world is not None:
            self.world.close()
            self.world = None

    def _advance(self) -> None:
        start = time.perf_counter()
        self.world.advance(self.context.period)
        self._wall_time += time.perf_counter() - start
        self._sim_time = self.world.time

    def camera_image(self, sensor: str) -> np.ndarray | None:
        """Camera ``sensor``'s image at its declared size (RGB, H×W×3 uint8)."""
        self.require("camera_image()", Phase.CONFIGURED, Phase.ACTIVE, Phase.LATCHED)
        try:
            return self.world.camera_image(sensor)
        except (KeyError, ValueError, RuntimeError) as exc:
            raise DriverError.setup(f"{self.name} camera {sensor!r}", str(exc),
                                    hint="MUJOCO_GL=egl (headless) and the platform's camera sensors") from exc

    def _metrics(self) -> dict[str, Any]:
        """Simulated time, physics rate and the real-time factor of the stepping (also after close)."""
        return {
            "simulator": self.name,
            "physics_rate": self.options.physics_rate,
            "sim_time": self._sim_time,
            "real_time_factor": self._sim_time / self._wall_time if self._wall_time > 0 else None,
        }

    @abc.abstractmethod
    def _make_world(self, world: World, gains: JointGains) -> SimWorld:
        """Build the simulator for ``world`` with ``gains`` and the driver options."""
