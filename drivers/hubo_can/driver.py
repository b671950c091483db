"""``hubo_can``: Hubo2+ and DRC-Hubo motor boards on two CAN buses.

One control cycle::

    write()  reference frame(s) to every motor board              0x10 + BNO
    read()   encoder requests (5-channel boards: 2 parts)          0x01 [BNO, 0x03]
             F/T and IMU requests                                  0x02 [SBNO, ...]
             a status request to one board per bus, round robin    0x01 [BNO, 0x02]
             a current request where the bus budget leaves room    0x01 [BNO, 0x04]
             then one wait for all replies of the cycle

Which requests go out in which cycle is :class:`~.schedule.PollSchedule`'s
choice: dividers per kind, staggered, and currents only within the per-cycle
bus budget (``bus_budget``). The frame budget of the configs' schedule is in
``docs/full-size-tier.md``.

Bring-up (:mod:`.bringup`): :meth:`HuboCanDriver.configure` initializes every
board and checks it answers (what each board kind must answer, and what is
only a warning, is :mod:`.bringup`'s table); :meth:`HuboCanDriver.activate` homes the boards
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
(``encoder_jump``), a bus-off error frame or a bus silent as a whole
(``bus_off``), a failed send or a dead receive thread (``transport_lost``).
Status is polled round robin, so a status flag shows within
``boards on the bus · status_divider`` cycles. The buses are a
:class:`~.link.FrameLink` (:meth:`HuboCanDriver._open_link`). A bus found down
stays down: the e-stop's frames to it are reported in ``safe_state_error``,
not silently dropped, and :meth:`HuboCanDriver.close` never raises (what
failed while releasing the buses is in ``driver_metrics.close_errors``).
"""

from __future__ import annotations

import logging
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
from conductor_drivers.hubo_can.schedule import PollSchedule
from conductor_drivers.hubo_can.state_map import BoardMap, References, board_maps
from conductor_drivers.hubo_can.tables import board_table
from conductor_drivers.hubo_can.transport import open_buses
from conductor_platforms.hubo_can_boards import MOTOR_TORQUE_CONSTANT

log = logging.getLogger(__name__)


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
            this many cycles (references still go out every cycle). The defaults
            (every other cycle; F/T and IMU too; one status per bus per cycle)
            keep every cycle within ``bus_budget`` on both robots: references
            and every encoder every cycle alone fill 58.5 % of bus 0.
        current_divider: each board's currents are read at most every this many
            cycles, when the bus budget leaves room.
        status_divider: one status request per bus every this many cycles, round robin.
        ft_divider: each F/T board is read every this many cycles.
        imu_divider: the IMU is read every this many cycles.
        max_joint_step: largest credible encoder change in one cycle [rad].
        torque_constant: motor torque constant for ``joint.*.tau`` [N·m/A].
        bus_budget: share of each bus's bit times per control cycle the driver
            plans to fill, worst-case bit stuffing, references included; current
            polls wait for a cycle with room (a share, 0.6 = 60 %).
        exact_load_every: the bus meters count exact bit stuffing in one cycle of
            this many (worst-case stuffing in every cycle): exact stuffing costs
            14 µs of Python per frame, 0.5 ms of a cycle's 1 ms budget.
    """

    interface: Literal["socketcan", "virtual", "remote"] = "socketcan"
    channels: list[str] = field(default_factory=lambda: ["can0", "can1"])
    reply_timeout: float = field(default=0.004, metadata={"min": 0.0002, "max": 1.0})
    lockstep_reply_timeout: float = field(default=2.0, metadata={"min": 0.001, "max": 30.0})
    bringup_timeout: float = field(default=1.0, metadata={"min": 0.001, "max": 60.0})
    home: bool = True
    home_timeout: float = field(default=30.0, metadata={"min": 0.01, "max": 300.0})
    encoder_divider: list[int] = field(default_factory=lambda: [2, 2], metadata={"min": 1, "max": 100})
    current_divider: int = field(default=20, metadata={"min": 1, "max": 1000})
    status_divider: int = field(default=1, metadata={"min": 1, "max": 1000})
    ft_divider: int = field(default=2, metadata={"min": 1, "max": 100})
    imu_divider: int = field(default=2, metadata={"min": 1, "max": 100})
    max_joint_step: float = field(default=0.35, metadata={"min": 0.001, "max": 10.0})
    torque_constant: float = field(default=MOTOR_TORQUE_CONSTANT, metadata={"min": 1e-5, "max": 10.0})
    bus_budget: float = field(default=0.6, metadata={"min": 0.05, "max": 1.0})
    exact_load_every: int = field(default=10, metadata={"min": 1, "max": 10000})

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
        #: What bring-up tolerated (a board without an info or current reply), also in :meth:`metrics`.
        self.bringup_warnings: list[str] = []
        self.schedule = self._schedule()
        self._references = References(self.maps)
        self._close_errors: list[str] = []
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
        self.io = BusIO(self.table, link, opts.channels, opts.exact_load_every)
        self.poller = Poller(self.io, self.maps, self.context.period, opts.max_joint_step, opts.torque_constant)
        hint = (f"power and CAN wiring of these boards and the bitrate ({self.table.bitrate / 1e6:g} Mbit/s) on "
                f"{', '.join(opts.channels)}; without hardware: {self.emulate_command}")
        timeout = max(self.timeout, opts.bringup_timeout)
        self._warn(bringup.initialize(self.io, self.table, self.maps, self.ft + self.imu, opts.bringup_timeout))
        bringup.check_present(self.poller, self.maps, self.ft, self.imu, timeout, hint)
        silent, warnings = bringup.probe_currents(self.poller, self.maps, opts.bringup_timeout)
        self.schedule.current_boards -= {bm.board.name for bm in silent}
        self._warn(warnings)
        capacity = self.table.bitrate * self.context.period
        for bus, bits in enumerate(self.schedule.busiest()):
            if bits > opts.bus_budget * capacity:
                self._warn([f"bus {bus}: the polls of its busiest cycle take {bits / capacity:.1%} of the bus "
                            f"(worst-case stuffing), over bus_budget {opts.bus_budget:.0%}; raise "
                            "encoder_divider, ft_divider, imu_divider or status_divider"])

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
        poller.exchange(timeout=timeout, currents=[bm for bm in self.maps
                                                   if bm.board.name in self.schedule.current_boards])
        self.cycle = 0
        self.hold_pose = None
        self.io.reset_counts()  # the frame budget counts control cycles only

    def _read(self, state: State) -> None:
        """Poll this cycle's encoders, sensors, status and currents (:class:`~.schedule.PollSchedule`)."""
        poller = self.poller
        if self.cycle > 0:
            self.io.end_cycle()
        polls = self.schedule.polls(self.cycle)
        poller.exchange(timeout=self.timeout, encoders=polls.encoders, ft=polls.ft, imu=polls.imu,
                        currents=polls.currents, status=polls.status, running=self.phase is Phase.ACTIVE,
                        velocity=True)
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
            for bm, frames in self._references.frames(self.hold_pose):
                for frame in frames:
                    self._send_quietly(bm.board.bus, frame)

    def _limp(self) -> None:
        """Every controller off (a bus that fails does not stop the others; its boards are reported)."""
        for bm in self.maps:
            self._send_quietly(bm.board.bus, commands.controller_off(bm.board.bno))

    def _close(self) -> None:
        """Stop the bus threads and close both buses; never raises (failures go to ``close_errors``)."""
        if self.io is not None:
            self._close_errors = self.io.close()
            for problem in self._close_errors:
                log.warning("hubo_can close: %s", problem)
            self._final_metrics = self._metrics()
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
            "buses_down": {str(bus): why for bus, why in enumerate(io.down) if why is not None},
            "cycles": self.cycle,
            "max_reply_latency_s": poller.max_latency,
            "timeouts": poller.timeouts,
            "error_frames": io.error_frames,
            "unexpected_frames": io.unexpected,
            "torque_constant_n_m_per_a": self.options.torque_constant,
            "bringup_warnings": list(self.bringup_warnings),
            "close_errors": list(self._close_errors),
        }

    # -- helpers -------------------------------------------------------------------

    def _schedule(self) -> PollSchedule:
        """The poll schedule of the options (see :mod:`.schedule`)."""
        opts = self.options
        return PollSchedule(self.maps, self.ft, self.imu, encoder_divider=opts.encoder_divider,
                            ft_divider=opts.ft_divider, imu_divider=opts.imu_divider,
                            status_divider=opts.status_divider, current_divider=opts.current_divider,
                            budget=opts.bus_budget * self.table.bitrate * self.context.period)

    def _warn(self, warnings: list[str]) -> None:
        for warning in warnings:
            log.warning("hubo_can bring-up: %s", warning)
        self.bringup_warnings += warnings

    def _send_quietly(self, bus: int, frame: Frame) -> None:
        """Send during the e-stop: a failure is recorded and the next frame still goes out."""
        try:
            self.io.send(bus, frame, "safe_state")
        except DriverError as exc:
            self._note_safe_state_error(exc)

    def _send_references(self, rad: np.ndarray) -> None:
        try:
            boards = self._references.frames(rad)
        except ValueError as exc:
            raise DriverError.setup(self.name, f"a reference does not encode: {exc}",
                                    hint="the board table's gear ratios and encoder resolution") from exc
        for bm, frames in boards:
            for frame in frames:
                self.io.send(bm.board.bus, frame, "reference")
