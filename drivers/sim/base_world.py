"""What the MuJoCo and PyBullet worlds share: PD targets, stepping, sensor lookup, contact sums."""

from __future__ import annotations

import abc
import math

import numpy as np

from conductor.platform import CameraIntrinsics, Foot, Platform, Sensor, SensorKind
from conductor.world import World
from conductor_drivers.sim.actuators import actuator_gains
from conductor_drivers.sim.gains import JointGains, PdController, check_stable
from conductor_drivers.sim.pushes import PushPlayer
from conductor_drivers.sim.spawn import highest_ground_under_soles

#: Accepted physics rates [Hz]; the default gains are stable down to the minimum.
MIN_PHYSICS_RATE = 200.0
MAX_PHYSICS_RATE = 20000.0


class SimWorld(abc.ABC):
    """Base of :class:`~conductor_drivers.sim.world.PhysicsWorld` implementations.

    Holds the platform, the terrain, the PD targets, the pushes and the clock; a subclass
    builds the simulator (with the world's payloads and self-collision setting) and
    implements :meth:`_step` and the sensor methods.

    Args:
        platform: the robot.
        world: terrain, gravity, pushes, payloads, actuators; ``None`` means flat ground.
        physics_rate: physics steps per simulated second [Hz].
        gains: joint PD gains; ``None`` takes those of ``world.actuators``
            (:func:`~conductor_drivers.sim.actuators.actuator_gains`), so the physics behind
            the wire emulators gets the realistic servos from the world config too.
    """

    def __init__(self, platform: Platform, world: World | None, physics_rate: float, gains: JointGains | None):
        if not MIN_PHYSICS_RATE <= physics_rate <= MAX_PHYSICS_RATE:
            raise ValueError(
                f"physics_rate {physics_rate} Hz is outside [{MIN_PHYSICS_RATE}, {MAX_PHYSICS_RATE}]"
            )
        self.platform = platform
        self.world = world if world is not None else World()
        self.timestep = 1.0 / physics_rate
        self.time = 0.0
        self._pending = 0.0  # requested but not yet stepped time [s]
        self.gains = gains if gains is not None else actuator_gains(platform, self.world.actuators)
        check_stable(self.gains, self.timestep, platform.joint_names)
        self.pd = PdController(self.gains, np.array(platform.home_pose()))
        self.pushes = PushPlayer(self.world.push_schedule(), platform.base_link)

    def spawn_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the pelvis starts: position [m] and (w, x, y, z) orientation.

        The sole centers stand on the ground under the origin in the home pose:
        the pelvis is ``home_base_height`` above that point along the ground
        normal, so on a slope the robot starts perpendicular to the incline.
        Where the ground differs under the two soles (a plate under one foot), the
        higher carries the robot and the other foot hangs above the lower ground; on
        ``boxes`` terrain that is the highest box anywhere under either sole
        (:func:`~conductor_drivers.sim.spawn.highest_ground_under_soles`: a plate under the toes).
        """
        terrain = self.world.terrain
        hip_y = self.platform.legs.hip_y
        ground = max(terrain.height_at(0.0, 0.0), terrain.height_at(0.0, hip_y), terrain.height_at(0.0, -hip_y))
        on_slope = terrain.kind == "slope" and ground > 0.0
        if terrain.kind == "boxes":
            ground = highest_ground_under_soles(terrain, self.platform)
        pitch = -math.radians(terrain.slope_deg) if on_slope else 0.0
        height = self.platform.home_base_height
        position = np.array([height * math.sin(pitch), 0.0, ground + height * math.cos(pitch)])
        return position, np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets of the PD controllers [rad]."""
        self.pd.set_targets(positions)

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable; a disabled joint is limp (no PD torque)."""
        self.pd.set_enabled(enabled)

    def advance(self, duration: float) -> None:
        """Step physics for ``duration`` seconds in whole steps.

        The rounding remainder carries over to the next call, so a control
        period that is not a multiple of the physics step keeps the simulated
        clock within half a step of the requested time.
        """
        if not duration >= 0.0:
            raise ValueError(f"cannot advance a simulation by {duration} s")
        self._pending += duration
        steps = int(math.floor(self._pending / self.timestep + 0.5))
        self._pending -= steps * self.timestep
        self._step(steps)
        self.time += steps * self.timestep

    @property
    def feet(self) -> tuple[Foot, Foot]:
        """The (left, right) feet, the order of every per-foot array of :class:`Truth`."""
        return self.platform.foot("left"), self.platform.foot("right")

    def sensor_origin(self, sensor: Sensor) -> np.ndarray:
        """Sensor origin in its link frame [m]: a foot's F/T sensor sits ``ft_height``
        above the sole-center frame of its foot link; other sensors at the link origin."""
        for foot in self.platform.feet:
            if sensor.kind == "ft" and foot.ft_sensor == sensor.name and foot.link == sensor.link:
                return np.array([0.0, 0.0, foot.ft_height])
        return np.zeros(3)

    def camera(self, name: str) -> tuple[Sensor, CameraIntrinsics]:
        """The camera sensor ``name`` and its declared intrinsics (both simulators render from them)."""
        sensor = self.sensor(name, "camera")
        return sensor, sensor.camera

    def sensor(self, name: str, kind: SensorKind) -> Sensor:
        """The platform sensor ``name`` of ``kind``; ``KeyError`` names the platform otherwise."""
        for s in self.platform.sensors_of(kind):
            if s.name == name:
                return s
        known = [s.name for s in self.platform.sensors_of(kind)]
        raise KeyError(f"platform {self.platform.name} has no {kind} sensor {name!r} (has {known})")

    @abc.abstractmethod
    def _step(self, steps: int) -> None:
        """Run ``steps`` physics steps with the PD active."""


def center_of_pressure(points: np.ndarray, normal_forces: np.ndarray) -> np.ndarray:
    """Center of pressure (x, y) of contact ``points`` (N, 3) weighted by ``normal_forces`` (N,).

    NaN when the forces sum to zero (nothing touches the ground).
    """
    total = float(np.sum(normal_forces))
    if total <= 0.0:
        return np.full(2, np.nan)
    return (normal_forces @ points[:, :2]) / total
