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
``wrong_model``, ``setup``) add the ``conductor emulate dynamixel`` command that stands in.
The bus runs on a :class:`~.link.ByteLink` (:meth:`DynamixelDriver._open_link`:
the serial port). :meth:`DynamixelDriver.configure` sets 1 ns timer slack on the
calling thread (the control loop's) so the bus's sub-millisecond sleeps end on time.

Configure reads each device's status return level and sets its return delay
(:mod:`.setup`); a device at level 0 is refused by id unless
``set_status_return_level`` allows the driver to raise it. Each transaction
is allowed ``latency_ms`` past its wire time, ``lockstep_latency_ms`` when
the loop runs lockstep: there the emulator shares the CPU with the loop and
nothing is late in simulated time, so a busy machine must not fail the run.
On the wall clock the allowance follows the machine up to ``max_latency_ms``:
twice the measured 99th-percentile lateness, doubled on each retry. A missing
reply's error gives the allowances and the lateness the bus measured.
A joint whose reading moved faster than ``max_joint_speed`` since the last
reading (a control period in lockstep, the time measured otherwise) is an
``encoder_jump``: no servo moves that fast.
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

from . import setup
from .bus import DynamixelBus
from .bus_stats import BusStats
from .calibration import load_calibration
from .errors import DynamixelError, servos
from .joint_map import JointMap
from .link import ByteLink, SerialLink, open_serial
from .sensor_node import DATA_ADDRESS, NODE_TABLES, NodeData
from .timing import BusTiming, fine_timer_slack


@dataclass
class DynamixelOptions:
    """``driver.options`` of the Dynamixel driver.

    Attributes:
        port: serial device (``/dev/ttyUSB0``, an emulator's ``/dev/pts/N``) or pyserial URL.
        variant: servo table variant of the platform (default: its first).
        protocol: protocol version; 0 takes the variant's.
        baud: line rate [bit/s].
        return_delay_us: Return Delay Time the driver sets on every device at
            configure (written only where it differs, then read back) [µs].
        retries: extra attempts after a missing or corrupt reply.
        timeout_scale: factor on the expected wire time of a reply.
        latency_ms: allowance per transaction for the adapter and OS [ms] (the least, see ``max_latency_ms``).
        lockstep_latency_ms: the same when the loop runs lockstep [ms]: generous,
            because the emulator and the loop share the CPU and nothing is late
            in simulated time (the CAN driver's ``lockstep_reply_timeout``).
        max_latency_ms: on the wall clock, the most a transaction's allowance grows to
            [ms]: from ``latency_ms`` to twice the measured 99th-percentile lateness,
            doubled on each retry (a busy host or adapter is waited for, a missing
            servo costs the sum); ``latency_ms`` or less keeps ``latency_ms`` fixed.
        set_status_return_level: a device found at status return level 0 (it
            answers PING only) is set to 2 at configure (RX-28 and the sensor
            nodes: EEPROM, kept; X-series: RAM, until power off); False refuses it.
        max_joint_speed: fastest credible change of a joint's reading [rad/s]
            (RX-28 and XM430: about 6 rad/s with no load; five times that leaves
            room for a simulated servo's stiffer tracking and a reading's timing).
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
    lockstep_latency_ms: float = field(default=500.0, metadata={"min": 0.0, "max": 10000.0})
    max_latency_ms: float = field(default=100.0, metadata={"min": 0.0, "max": 10000.0})
    set_status_return_level: bool = False
    max_joint_speed: float = field(default=30.0, metadata={"min": 0.1, "max": 1000.0})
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
        self._last_read: float | None = None  # link clock of the last servo reading in read() [s]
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
        """Open the port; check every device answers, its model, status return level and return delay."""
        opts = self.options
        fine_timer_slack()
        try:
            self._link = self._open_link()
        except (OSError, ValueError) as exc:
            raise DriverError.cannot_open(f"port {opts.port}", str(exc), hint=(
                f"the path and its permissions (dialout group); without hardware: {self.emulate_command}")) from exc
        allowance = (opts.lockstep_latency_ms if self.context.lockstep else opts.latency_ms) * 1e-3
        model = self.joints.model
        hardware = (model["hardware_error_status"].address if self.protocol == 2 and "hardware_error_status" in model
                    else None)
        self.bus = DynamixelBus(self._link, self.protocol,
                                BusTiming(opts.baud, setup.MAX_RETURN_DELAY, allowance, opts.timeout_scale),
                                retries=opts.retries, hardware_error_address=hardware,
                                max_latency=0.0 if self.context.lockstep else opts.max_latency_ms * 1e-3)
        self._stats = self.bus.stats
        tables = {i: model for i in self._ids} | {n.id: NODE_TABLES[n.kind] for n, _ in self._nodes}
        found = self.bus.scan(list(tables), retries=opts.retries, models=False)
        missing = [i for i in tables if i not in found]
        if missing:
            raise DriverError.device_missing(servos(missing), f"no reply to PING on {opts.port}", ids=missing,
                                             joints=self.joints.names_of(missing), hint=(
                f"power and wiring of these devices, their ids and baud rate ({opts.baud:.0f}); "
                f"without hardware: {self.emulate_command}"))
        levels = self._guard(setup.read_levels, self.bus, tables)
        self._guard(setup.raise_levels, self.bus, tables, [i for i, v in levels.items() if v == 0],
                    opts.set_status_return_level, "driver.options.set_status_return_level")
        wrong = {i: got for i, t in tables.items() if (got := self._model_number(i, found[i])) != t.model_number}
        if wrong:
            first = next(iter(wrong))
            raise DriverError.wrong_model(servos(wrong), want=tables[first].model_number, got=wrong[first],
                                          ids=list(wrong), joints=self.joints.names_of(list(wrong)),
                                          hint=f"driver.options.variant ({self.variant}) against the robot's servos")
        self._guard(setup.set_return_delays, self.bus, tables, opts.return_delay_us * 1e-6)
        self.bus.retime(BusTiming(opts.baud, opts.return_delay_us * 1e-6, allowance, opts.timeout_scale))
        self._last_raw = self._guard(self._read_servos)[0]

    def _model_number(self, device_id: int, pinged: int | None) -> int:
        """The model number: the protocol 2.0 PING reply's, else register 0."""
        if pinged is not None:
            return pinged
        return int.from_bytes(self._guard(self.bus.read, device_id, 0, 2), "little")

    def _open_link(self) -> ByteLink:
        """The byte link to the bus: the configured serial port (tests substitute an in-memory link)."""
        return SerialLink(open_serial(self.options.port, self.options.baud))

    def _activate(self) -> None:
        """Goals := present positions, then torque on: the robot holds where it stands."""
        raw, _, _ = self._guard(self._read_servos)
        self._guard(self._send_goals, raw)
        self._guard(self._torque, True)

    def _read(self, state: State) -> None:
        """Fill ``joint.*.pos/vel/tau`` and the sensor nodes' ``ft.*`` / ``imu.*``."""
        previous, since = self._last_raw, self._last_read
        position, velocity, effort = self._guard(self._read_servos)
        self._last_read = self.bus.link.now()
        joints = self.joints
        pos = joints.positions(position)
        if previous is not None and since is not None:
            elapsed = self.context.period
            if not self.context.lockstep:
                elapsed = max(self._last_read - since, elapsed)
            self._check_steps(pos - joints.positions(previous), elapsed)
        state.assign("joint.*.pos", pos)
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
        """Bus counters, reply lateness past the wire time, joints narrowed to their servo travel, clipped commands."""
        stats = self._stats
        return {
            "port": self.options.port,
            "protocol": self.protocol,
            "transactions": stats.transactions,
            "retries": stats.retries,
            "timeouts": stats.timeouts,
            "corrupt_frames": stats.corrupt,
            "reply_lateness_ms": {"max": round(stats.lateness.worst * 1e3, 3),
                                  "p99": round(stats.lateness.p99() * 1e3, 3)},
            "joints_narrowed_to_servo_travel": self.joints.narrowed,
            "clipped_commands": self._clipped,
        }

    # -- bus helpers ----------------------------------------------------------------------

    def _check_steps(self, step: np.ndarray, elapsed: float) -> None:
        """``encoder_jump`` naming every joint whose reading moved ``step`` [rad] in ``elapsed`` [s], too fast."""
        largest = self.options.max_joint_speed * elapsed
        jumped = np.flatnonzero(np.abs(step) > largest)
        if jumped.size:
            ids = [self._ids[k] for k in jumped]
            moves = "; ".join(f"servo {self._ids[k]} {step[k]:+.3f} rad" for k in jumped)
            raise DriverError.encoder_jump(
                servos(ids), f"larger than {largest:.3f} rad in {elapsed * 1e3:.1f} ms "
                f"({self.options.max_joint_speed:g} rad/s): {moves}", ids=ids, joints=self.joints.names_of(ids),
                hint="the servo's potentiometer or encoder, and its cable")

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
