"""The Dynamixel driver: a platform's joints on a serial servo bus (the mini tier).

Per tick, :meth:`DynamixelDriver.read` fetches present position, velocity and
load (or current) of every servo in one register block — one SYNC_READ under
protocol 2.0, one READ per servo under 1.0 — and the sensor nodes' F/T and IMU
data with one BULK_READ; :meth:`DynamixelDriver.write` sends every goal
position in one SYNC_WRITE. Joint ↔ servo conversion is the
:class:`~.joint_map.JointMap` of the platform's servo table and the robot's
calibration file. Bus faults are retried within the bus's bounded timeouts,
then raised as :class:`~conductor.errors.DriverError` of their kind
(``no_reply``, ``corrupt_reply``, ``status``) naming servo ids, joints and the
port; configure-time faults (``cannot_open``, ``device_missing``,
``wrong_model``) add the ``conductor emulate dynamixel`` command that stands in.
The bus runs on a :class:`~.link.ByteLink` (:meth:`DynamixelDriver._open_link`:
the serial port). :meth:`DynamixelDriver.configure` sets 1 ns timer slack on the
calling thread (the control loop's) so the bus's sub-millisecond sleeps end on time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from conductor.driver import Driver, DriverContext
from conductor.errors import ConfigError, DriverError
from conductor.platform import Platform
from conductor.state import State
from conductor_platforms.dynamixel_tables import ServoTable, hardware_of

from .bus import DynamixelBus
from .calibration import load_calibration
from .errors import DynamixelError, servos
from .joint_map import JointMap
from .link import ByteLink, SerialLink, open_serial
from .models import RETURN_DELAY_UNIT
from .sensor_node import DATA_ADDRESS, NODE_TABLES, NodeData
from .timing import BusTiming, fine_timer_slack
from .transactions import BusStats


@dataclass
class DynamixelOptions:
    """``driver.options`` of the Dynamixel driver.

    Attributes:
        port: serial device (``/dev/ttyUSB0``, an emulator's ``/dev/pts/N``) or pyserial URL.
        variant: servo table variant of the platform (default: its first).
        protocol: protocol version; 0 takes the variant's.
        baud: line rate [bit/s].
        return_delay_us: Return Delay Time the driver sets on every device at
            configure (written only where it differs) [µs].
        retries: extra attempts after a missing or corrupt reply.
        timeout_scale: factor on the expected wire time of a reply.
        latency_ms: fixed allowance per transaction for the adapter and OS [ms].
        calibration: the robot's calibration YAML (zero trims), or empty.
    """

    port: str = "/dev/ttyUSB0"
    variant: str | None = None
    protocol: int = field(default=0, metadata={"min": 0, "max": 2})
    baud: float = field(default=1_000_000, metadata={"min": 9600, "max": 4_500_000})
    return_delay_us: float = field(default=0.0, metadata={"min": 0.0, "max": 508.0})
    retries: int = field(default=2, metadata={"min": 0, "max": 10})
    timeout_scale: float = field(default=1.5, metadata={"min": 1.0, "max": 100.0})
    latency_ms: float = field(default=5.0, metadata={"min": 0.0, "max": 1000.0})
    calibration: str = ""


class DynamixelDriver(Driver[DynamixelOptions]):
    """Mini tier: joints on Dynamixel servos, ankle F/T and pelvis IMU on bus sensor nodes.

    After the e-stop latched, each ``write()`` re-sends the held goals (harmless on
    hardware; it is what advances a lockstep emulator's clock).
    """

    name: ClassVar[str] = "dynamixel"
    Options: ClassVar[type] = DynamixelOptions

    def __init__(self, platform: Platform, options: DynamixelOptions, context: DriverContext):
        super().__init__(platform, options, context)
        try:
            hardware = hardware_of(platform)
            self.table: ServoTable = hardware.table(options.variant)
        except KeyError as exc:
            raise ConfigError(f"driver.options: {exc.args[0]}") from None
        #: The servo table variant in use.
        self.variant = options.variant or next(iter(hardware.variants))
        calibration = load_calibration(options.calibration) if options.calibration else None
        if calibration is not None and calibration.platform != platform.name:
            raise ConfigError(
                f"{options.calibration}: calibration is for {calibration.platform!r}, not {platform.name!r}"
            )
        self.joints = JointMap(platform, self.table, calibration)
        self.protocol = options.protocol or self.table.protocol
        sensors = {s.name: s.kind for s in platform.sensors}
        for node in self.table.sensor_nodes:
            if sensors.get(node.sensor) != node.kind:
                raise ConfigError(f"servo table: sensor node {node.id} measures {node.kind} {node.sensor!r}, "
                                  f"which platform {platform.name} does not declare")
        self._nodes = [(n, NodeData(NODE_TABLES[n.kind])) for n in self.table.sensor_nodes]
        model = self.joints.model
        regs = [model["present_position"], model["present_velocity"], model[model.effort_register]]
        self._block = (min(r.address for r in regs), max(r.end for r in regs) - min(r.address for r in regs))
        self._regs = regs
        self._ids = [int(i) for i in self.joints.ids]
        self.bus: DynamixelBus | None = None
        self._stats = BusStats()
        self._link: ByteLink | None = None
        self._last_raw: np.ndarray | None = None
        self._held: np.ndarray | None = None
        self._clipped = 0

    def provides(self) -> list[str]:
        """Joint variables and the sensors the table's nodes measure."""
        nodes = [f"{n.kind}.{n.sensor}.*" for n in self.table.sensor_nodes]
        return ["joint.*.pos", "joint.*.vel", "joint.*.tau"] + nodes

    @property
    def emulate_command(self) -> str:
        """The ``conductor emulate`` command that stands in for this robot's bus."""
        return (f"`conductor emulate dynamixel --physics mujoco --platform {self.platform.name} "
                f"--variant {self.variant}` (then driver.options.port=<the /dev/pts/N it prints>)")

    # -- hooks ----------------------------------------------------------------------------

    def _configure(self) -> None:
        """Open the port, check every servo and node answers with the right model, set return delays."""
        opts = self.options
        fine_timer_slack()
        try:
            self._link = self._open_link()
        except (OSError, ValueError) as exc:
            raise DriverError.cannot_open(f"port {opts.port}", str(exc), hint=(
                f"the path and its permissions (dialout group); without hardware: {self.emulate_command}")) from exc
        timing = BusTiming(opts.baud, opts.return_delay_us * 1e-6, opts.latency_ms * 1e-3, opts.timeout_scale)
        self.bus = DynamixelBus(self._link, self.protocol, timing, retries=opts.retries)
        self._stats = self.bus.stats
        expected = {i: self.joints.model.model_number for i in self._ids}
        expected |= {n.id: NODE_TABLES[n.kind].model_number for n, _ in self._nodes}
        found = self.bus.scan(list(expected), retries=opts.retries)
        missing = [i for i in expected if i not in found]
        if missing:
            raise DriverError.device_missing(servos(missing), f"no reply to PING on {opts.port}", ids=missing,
                                             joints=self.joints.names_of(missing), hint=(
                f"power and wiring of these devices, their ids and baud rate ({opts.baud:.0f}); "
                f"without hardware: {self.emulate_command}"))
        wrong = [i for i, model in expected.items() if found[i] not in (model, None)]
        if wrong:
            raise DriverError.wrong_model(servos(wrong), want=expected[wrong[0]], got=found[wrong[0]], ids=wrong,
                                          joints=self.joints.names_of(wrong),
                                          hint=f"driver.options.variant ({self.variant}) against the robot's servos")
        self._guard(self._set_return_delays)
        self._last_raw = self._guard(self._read_servos)[0]

    def _open_link(self) -> ByteLink:
        """The byte link to the bus: the configured serial port (tests substitute an in-memory link)."""
        return SerialLink(open_serial(self.options.port, self.options.baud))

    def _set_return_delays(self) -> None:
        value = round(self.options.return_delay_us * 1e-6 / RETURN_DELAY_UNIT)
        tables = [(i, self.joints.model) for i in self._ids] + [(n.id, NODE_TABLES[n.kind]) for n, _ in self._nodes]
        for device_id, table in tables:
            reg = table["return_delay_time"]
            if self.bus.read(device_id, reg.address, 1)[0] != value:
                self.bus.write(device_id, reg.address, bytes((value,)))

    def _activate(self) -> None:
        """Goals := present positions, then torque on: the robot holds where it stands."""
        raw, _, _ = self._guard(self._read_servos)
        self._guard(self._send_goals, raw)
        self._guard(self._torque, True)

    def _read(self, state: State) -> None:
        """Fill ``joint.*.pos/vel/tau`` and the sensor nodes' ``ft.*`` / ``imu.*``."""
        position, velocity, effort = self._guard(self._read_servos)
        joints = self.joints
        state.assign("joint.*.pos", joints.positions(position))
        state.assign("joint.*.vel", joints.velocities(velocity))
        state.assign("joint.*.tau", joints.torques(effort))
        if self._nodes:
            data = self._guard(self._read_nodes)
            for node, codec in self._nodes:
                state.assign(f"{node.kind}.{node.sensor}.*", codec.decode(data[node.id]))

    def _send_targets(self, cmd: np.ndarray) -> None:
        """Goal positions in one SYNC_WRITE (joints narrowed to their servo's travel are clipped, counted)."""
        limits = self.joints.limits
        self._clipped += int(np.count_nonzero((cmd < limits[:, 0]) | (cmd > limits[:, 1])))
        self._guard(self._send_goals, self.joints.goals(cmd))

    def _send_held(self) -> None:
        """Re-send the goals the latch held (also after ``torque_off``: limp servos ignore them)."""
        if self._held is not None:
            self._guard(self._send_goals, self._held)

    def _hold(self) -> None:
        """Goals := last measured positions (re-read if the bus allows), torque on."""
        try:
            self._last_raw = self._read_servos()[0]
        except DynamixelError as exc:  # hold the last pose we saw
            self._note_safe_state_error(exc)
        self._held = self._last_raw
        if self._held is not None:
            self._send_goals(self._held)
        self._torque(True)

    def _limp(self) -> None:
        """Torque off on every servo."""
        self._held = self._last_raw
        self._torque(False)

    def _close(self) -> None:
        """Close the port."""
        if self._link is not None:
            self._link.close()
            self._link = None
            self.bus = None

    def _metrics(self) -> dict[str, Any]:
        """Bus counters, joints narrowed to their servo travel, clipped commands."""
        stats = self._stats
        return {
            "port": self.options.port,
            "protocol": self.protocol,
            "transactions": stats.transactions,
            "retries": stats.retries,
            "timeouts": stats.timeouts,
            "corrupt_frames": stats.corrupt,
            "joints_narrowed_to_servo_travel": self.joints.narrowed,
            "clipped_commands": self._clipped,
        }

    # -- bus helpers ----------------------------------------------------------------------

    def _guard(self, fn, *args):
        """Run a bus operation; re-raise bus errors with the joints and the port added."""
        try:
            return fn(*args)
        except DynamixelError as exc:
            opts = self.options
            hint = f"{exc.hint}; port {opts.port} at {opts.baud:.0f} baud"
            raise exc.located(joints=self.joints.names_of(exc.ids), hint=hint) from exc

    def _read_servos(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        address, size = self._block
        block = self.bus.read_block(address, size, self._ids)
        raw = [r.decode_array(block[:, r.address - address : r.end - address]) for r in self._regs]
        self._last_raw = raw[0]
        return raw[0], raw[1], raw[2]

    def _read_nodes(self) -> dict[int, bytes]:
        return self.bus.bulk_read([(n.id, DATA_ADDRESS, codec.size) for n, codec in self._nodes])

    def _send_goals(self, raw: np.ndarray) -> None:
        goal = self.joints.model["goal_position"]
        self.bus.sync_write(goal.address, goal.size, self._ids, goal.encode_array(raw))

    def _torque(self, on: bool) -> None:
        reg = self.joints.model["torque_enable"]
        self.bus.sync_write(reg.address, 1, self._ids, bytes([int(on)] * len(self._ids)))
