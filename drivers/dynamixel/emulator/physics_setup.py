"""Building a physics-backed emulator of a platform's servo chain.

The chain is the platform's servo table (ids, model, sensor nodes, optionally
one robot's calibration) and the physics is the MuJoCo or PyBullet world of
the virtual tier (:func:`~conductor_drivers.emulation.physics.physics_world`),
so the mini tier's driver moves the same simulated robot.
"""

from __future__ import annotations

from conductor.runtime import load_platform
from conductor_drivers.emulation.physics import physics_world
from conductor_platforms.dynamixel_tables import hardware_of

from ..calibration import load_calibration
from ..joint_map import JointMap
from .adapter import UsbSerialAdapter
from .backend import ServoJoints, ServoMap
from .chain import EmulatorConfig
from .server import DynamixelEmulator


def physics_emulator(physics: str, platform_name: str, **kwargs) -> DynamixelEmulator:
    """An emulator on a pty (not started) whose servos and sensor nodes are a simulated ``platform_name``.

    Arguments: those of :func:`robot_chain`.
    """
    return DynamixelEmulator(*robot_chain(physics, platform_name, **kwargs))


def robot_chain(
    physics: str, platform_name: str, variant: str | None = None, calibration: str | None = None,
    lockstep: bool = True, rate: float | None = None, physics_rate: float = 1000.0, baud: float = 1_000_000,
    return_delay_us: float = 0.0, model_wire_time: bool = True, protocol: int | None = None, world=None,
    adapter: UsbSerialAdapter | None = None,
) -> tuple[EmulatorConfig, ServoJoints]:
    """What to emulate and the physics behind it, for a simulated ``platform_name``.

    Give both to :class:`~.server.DynamixelEmulator` (a pty) or to
    :meth:`~.chain.ServoChain.from_config` and a :class:`~.link.ChainLink` (in memory).

    Args:
        physics: ``"mujoco"`` or ``"pybullet"``.
        platform_name: registered platform.
        variant: servo table variant (default: the platform's first).
        calibration: calibration YAML of the emulated robot, or None.
        lockstep: advance one period per goal SYNC_WRITE (True) or with wall time.
        rate: control rate of a lockstep tick [Hz] (default: the platform's).
        physics_rate: physics steps per second [Hz].
        baud: line rate [bit/s].
        return_delay_us: Return Delay Time of every device [µs].
        model_wire_time: False to answer at once.
        protocol: override of the table's protocol version.
        world: terrain (``conductor.world.World``), None for flat ground.
        adapter: the USB-serial adapter the pty server models, or None.
    """
    platform = load_platform(platform_name)
    table = hardware_of(platform).table(variant)
    robot = load_calibration(calibration) if calibration else None
    if robot is not None and robot.platform != platform.name:
        raise ValueError(f"{calibration}: calibration is for platform {robot.platform!r}, not {platform.name!r}")
    joints = JointMap(platform, table, robot)
    sim = physics_world(physics, platform, world, physics_rate)
    backend = ServoJoints(sim, ServoMap.of_robot(joints), "lockstep" if lockstep else "realtime",
                          period=1.0 / (rate or platform.control_rate))
    config = EmulatorConfig(
        protocol=protocol or table.protocol, ids=tuple(int(i) for i in joints.ids), model=joints.model.model,
        baud=baud, return_delay_us=return_delay_us, sensor_nodes={n.id: n.kind for n in table.sensor_nodes},
        model_wire_time=model_wire_time, adapter=adapter,
    )
    return config, backend
