"""``hubo_can``: Hubo2+ and DRC-Hubo motor boards on two CAN buses.

One control cycle::

    write()  reference frame(s) to every motor board              0x10 + BNO
    read()   encoder request to every board (5-channel: 2 parts)   0x01 [BNO, 0x03]
             F/T request per F/T board, IMU request                0x02 [SBNO, ...]
             status request to one board per bus every ``status_divider`` cycles, round robin
             current request to each board every ``current_divider`` cycles
             then one wait for all replies of the cycle

Slow polls are staggered (board ``i`` is due when ``(cycle + i) % divider == 0``)
so every cycle carries about the same number of frames.

Bring-up (:mod:`.bringup`): :meth:`HuboCanDriver.configure` initializes every
board and checks it answers; :meth:`HuboCanDriver.activate` homes the boards
that are not homed (option ``home``), sends the measured pose as reference and
turns every controller on (if that fails, every controller is switched off
again). :meth:`HuboCanDriver.safe_state` turns every controller off
(``torque_off``; later cycles send the measured pose as reference, as
hubo-ach's compliant mode did) or keeps sending the last measured pose
(``hold``); later commands are ignored.

Faults raise :class:`~conductor.errors.DriverError` naming board, bus and
joints in the cycle whose replies show them (see :mod:`.poll`): a missing
reply (``no_reply``), a garbled frame (``corrupt_reply``), a status error flag
or a controller that switched itself off (``status``), an encoder jump
(``encoder_jump``), a bus-off error frame (``bus_off``) or a failed send
(``transport_lost``). Status is polled round robin, so a status flag shows
within ``boards on the bus · status_divider`` cycles. The buses are a
:class:`~.link.FrameLink` (:meth:`HuboCanDriver._open_link`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from conductor.driver import Driver, DriverContext, Phase
from conductor.errors import DriverError
from conductor.platform import Platform
from conductor.state import State
from conductor_drivers.hubo_can import bringup, commands
from conductor_drivers.hubo_can.bus_io import BusIO
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.link import CanLink, FrameLink
from conductor_drivers.hubo_can.poll import Poller
from conductor_drivers.hubo_can.state_map import BoardMap, board_maps, reference_frames
from conductor_drivers.hubo_can.tables import board_table
from conductor_drivers.hubo_can.transport import open_buses
from conductor_platforms.hubo_can_boards import MOTOR_TORQUE_CONSTANT


@dataclass
class HuboCanOptions:
    """``driver.options`` of the ``hubo_can`` driver.

    Attributes:
        interface: ``socketcan``, ``virtual`` (emulator in the same process) or
            ``remote`` (emulator in another process; channels ``ws://127.0.0.1:PORT/``).
        channels: bus 0 (lower body) and bus 1 (upper body).
        reply_timeout: longest wait for a cycle's replies, wall clock [s].
        lockstep_reply_timeout: the same when the loop runs in lockstep [s].
        bringup_timeout: longest wait for initialize and controller-on [s].
        home: home the boards that do not report "homed" in :meth:`HuboCanDriver.activate`.
        home_timeout: longest homing search [s].
        encoder_divider: encoders of the boards on bus 0 / bus 1 are read every
            this many cycles (references still go out every cycle).
        current_divider: each board's currents are read every this many cycles.
        status_divider: one status request per bus every this many cycles, round robin.
        ft_divider: each F/T board is read every this many cycles.
        imu_divider: the IMU is read every this many cycles.
        max_joint_step: largest credible encoder change in one cycle [rad].
        torque_constant: motor torque constant for ``joint.*.tau`` [N·m/A].
    """

    interface: Literal["socketcan", "virtual", "remote"] = "socketcan"
    channels: list[str] = field(default_factory=lambda: ["can0", "can1"])
    reply_timeout: float = field(default=0.004, metadata={"min": 0.0002, "max": 1.0})
    lockstep_reply_timeout: float = field(default=2.0, metadata={"min": 0.001, "max": 30.0})
    bringup_timeout: float = field(default=1.0, metadata={"min": 0.001, "max": 60.0})
    home: bool = True
    home_timeout: float = field(default=30.0, metadata={"min": 0.01, "max": 300.0})
    encoder_divider: list[int] = field(default_factory=lambda: [1, 1], metadata={"min": 1, "max": 100})
    current_divider: int = field(default=20, metadata={"min": 1, "max": 1000})
    status_divider: int = field(default=1, metadata={"min": 1, "max": 1000})
    ft_divider: int = field(default=1, metadata={"min": 1, "max": 100})
    imu_divider: int = field(default=1, metadata={"min": 1, "max": 100})
    max_joint_step: float = field(default=0.35, metadata={"min": 0.001, "max": 10.0})
    torque_constant: float = field(default=MOTOR_TORQUE_CONSTANT, metadata={"min": 1e-5, "max": 10.0})

    def __post_init__(self) -> None:
        if len(self.channels) != 2:
            raise ValueError(f"channels: need bus 0 and bus 1, got {self.channels}")
        if len(self.encoder_divider) != 2:
            raise ValueError(f"encoder_divider: need bus 0 and bus 1, got {self.encoder_divider}")


class HuboCanDriver(Driver[HuboCanOptions]):
    """The ``hubo_can`` driver (see the module docstring)."""

    name: ClassVar[str] = "hubo_can"
    Options: ClassVar[type] = HuboCanOptions

    def __init__(self, platform: Platform, options: HuboCanOptions, context: DriverContext):
        super().__init__(platform, options, context)
        try:
            self.table = board_table(platform)
            self.maps: list[BoardMap] = board_maps(platform, self.table)
            self.ft = [self.table.sensor(s.name) for s in platform.sensors_of("ft")]
            self.imu = [self.table.sensor(s.name) for s in platform.sensors_of("imu")]
        except (KeyError, ValueError) as exc:
            raise DriverError.setup(self.name, str(exc), hint="the platform's hardware['hubo_can'] board table") \
                from exc
        self.io: BusIO | None = None
        self.poller: Poller | None = None
        self.cycle = 0
        self.hold_pose: np.ndarray | None = None
        self._status_next = [0, 0]
        self._on_bus = [[bm for bm in self.maps if bm.board.bus == b] for b in (0, 1)]
        self._final_metrics: dict[str, Any] = {}

    @property
    def timeout(self) -> float:
        """Reply deadline of one exchange [s]."""
        return self.options.lockstep_reply_timeout if self.context.lockstep else self.options.reply_timeout

    @property
    def emulate_command(self) -> str:
        """The ``conductor emulate`` command that stands in for this robot's boards."""
        return (f"`conductor emulate hubo-can --platform {self.platform.name} --interface remote --physics mujoco` "
                "(then driver.options.interface=remote and its bus0/bus1 URLs as driver.options.channels)")

    # -- hooks -----------------------------------------------------------------------

    def _configure(self) -> None:
        """Open both buses, initialize every board, read encoders, sensors and currents; nothing moves."""
        opts = self.options
        try:
            link = self._open_link()
        except Exception as exc:  # python-can raises interface-specific errors (CanError, OSError, ...)
            raise DriverError.cannot_open(f"{opts.interface} buses {', '.join(opts.channels)}", str(exc), hint=(
                f"the interfaces are up (`ip link`), or without hardware: {self.emulate_command}")) from exc
        self.io = BusIO(self.table, link, opts.channels)
        self.poller = Poller(self.io, self.maps, self.context.period, opts.max_joint_step, opts.torque_constant)
        hint = (f"power and CAN wiring of these boards and the bitrate ({self.table.bitrate / 1e6:g} Mbit/s) on "
                f"{', '.join(opts.channels)}; without hardware: {self.emulate_command}")
        bringup.initialize(self.io, self.table, self.maps, self.ft + self.imu, opts.bringup_timeout, hint)
        self.poller.exchange(timeout=max(self.timeout, opts.bringup_timeout), ft=self.ft, imu=self.imu,
                             currents=self.maps)

    def _open_link(self) -> FrameLink:
        """Bus 0 and bus 1 of ``options.interface`` (tests substitute the emulator's in-memory pair)."""
        return CanLink(open_buses(self.options.interface, self.options.channels))

    def _activate(self) -> None:
        """Home (option ``home``), send the measured pose as reference, turn every controller on.

        On a fault the base class switches every controller off again (:meth:`_limp`).
        """
        poller = self.poller
        opts = self.options
        timeout = max(self.timeout, opts.bringup_timeout)
        if opts.home:
            bringup.home(poller, self.maps, timeout, opts.home_timeout)
        poller.exchange(timeout=timeout)
        self._send_references(poller.readings.pos)
        bringup.controllers_on(poller, self.maps, timeout, opts.bringup_timeout)
        poller.exchange(timeout=timeout, currents=self.maps)
        self.cycle = 0
        self.hold_pose = None
        self.io.reset_counts()  # the frame budget counts control cycles only

    def _read(self, state: State) -> None:
        """Poll encoders, sensors, a few statuses and the due currents; fill the measured variables."""
        poller = self.poller
        opts = self.options
        if self.cycle > 0:
            self.io.end_cycle()
        k = self.cycle
        encoders = [bm for b in (0, 1) for bm in _due(self._on_bus[b], k, opts.encoder_divider[b])]
        poller.exchange(timeout=self.timeout, encoders=encoders, ft=_due(self.ft, k, opts.ft_divider),
                        imu=_due(self.imu, k, opts.imu_divider), currents=_due(self.maps, k, opts.current_divider),
                        status=self._status_boards(k), running=self.phase is Phase.ACTIVE, velocity=True)
        self.cycle += 1
        r = poller.readings
        state.assign("joint.*.pos", r.pos)
        state.assign("joint.*.vel", r.vel)
        state.assign("joint.*.tau", r.tau)
        for pattern, values in r.sensors.items():
            state.assign(pattern, values)

    def _send_targets(self, cmd: np.ndarray) -> None:
        """``joint.*.cmd`` as references to every board."""
        self._send_references(cmd)

    def _send_held(self) -> None:
        """``hold``: the held pose; ``torque_off``: the measured pose of the limp joints (hubo-ach compliant mode)."""
        pose = self.hold_pose if self.latched_mode == "hold" else self.poller.readings.pos
        if pose is not None and np.all(np.isfinite(pose)):
            self._send_references(pose)

    def _hold(self) -> None:
        """The last measured pose (within the limits) as reference to every board; controllers stay on."""
        pos = self.poller.readings.pos
        if self.hold_pose is None and np.all(np.isfinite(pos)):
            self.hold_pose = np.clip(pos, self.lower, self.upper)
        if self.hold_pose is not None:
            for bm in self.maps:
                for frame in reference_frames(bm, self.hold_pose):
                    self._send_quietly(bm.board.bus, frame)

    def _limp(self) -> None:
        """Every controller off (a bus that fails does not stop the others)."""
        for bm in self.maps:
            self._send_quietly(bm.board.bus, commands.controller_off(bm.board.bno))

    def _close(self) -> None:
        """Stop the bus threads and close both buses."""
        if self.io is not None:
            self._final_metrics = self._metrics()
            self.io.close()
            self.io = None
            self.poller = None

    def _metrics(self) -> dict[str, Any]:
        """Per-bus load and frame budget per control cycle, reply latency, timeouts, error frames."""
        if self.io is None:
            return self._final_metrics
        io, poller = self.io, self.poller
        buses = []
        for bus, (meter, categories) in enumerate(zip(io.meters, io.categories)):
            summary = meter.summary(self.context.period)
            summary["channel"] = self.options.channels[bus]
            cycles = max(meter.cycles, 1)
            summary["frames_per_cycle_by_kind"] = {k: round(v / cycles, 3) for k, v in sorted(categories.items())}
            buses.append(summary)
        return {
            "buses": buses,
            "cycles": self.cycle,
            "max_reply_latency_s": poller.max_latency,
            "timeouts": poller.timeouts,
            "error_frames": io.error_frames,
            "unexpected_frames": io.unexpected,
            "torque_constant_n_m_per_a": self.options.torque_constant,
        }

    # -- helpers -------------------------------------------------------------------

    def _send_quietly(self, bus: int, frame: Frame) -> None:
        """Send during the e-stop: a failure is recorded and the next frame still goes out."""
        try:
            self.io.send(bus, frame, "safe_state")
        except DriverError as exc:
            self._note_safe_state_error(exc)

    def _send_references(self, rad: np.ndarray) -> None:
        for bm in self.maps:
            try:
                frames = reference_frames(bm, rad)
            except ValueError as exc:
                raise DriverError.setup(f"board {bm.board.name}", f"reference does not encode: {exc}",
                                        ids=[bm.board.bno], joints=[j.joint for j, _ in bm.joints],
                                        hint="the board table's gear ratios and encoder resolution") from exc
            for frame in frames:
                self.io.send(bm.board.bus, frame, "reference")

    def _status_boards(self, cycle: int) -> list[BoardMap]:
        if cycle % self.options.status_divider:
            return []
        picked = []
        for bus, on_bus in enumerate(self._on_bus):
            if on_bus:
                picked.append(on_bus[self._status_next[bus] % len(on_bus)])
                self._status_next[bus] += 1
        return picked


def _due(items: list, cycle: int, divider: int) -> list:
    """The items due this cycle when each is read every ``divider`` cycles, staggered."""
    return [item for i, item in enumerate(items) if (cycle + i) % divider == 0]
