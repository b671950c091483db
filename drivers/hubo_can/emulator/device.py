"""Emulated Hubo boards: the JMC/EJMC motor controllers and the power board.

Each board turns one request or command into its reply frames, in the
protocol of :mod:`~conductor_drivers.hubo_can.codec`. The joints themselves
live in a :class:`~.backend.Joints` shared by the boards (targets, enables and
the backend that moves them); the F/T and IMU boards are in :mod:`.sensors`.

Modelled: bring-up (initialize clears flags and stops the controller; homing
runs ``home_duration`` wall seconds, then reports HME = 6 without moving the
joint; controller on latches the measured position unless a reference
arrived), references (clamped to enabled position limits, which sets the
limit-error flag), encoder zeroing, currents from the backend torque
(``|tau| / (Kt · gear ratio)``), F/T and IMU from the backend, sensor nulling.
Reported but not modelled: current mode, position gains (the backend keeps its
own servo). Not answered: foot tilt (the backend has no foot accelerometer),
open-loop PWM.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conductor_drivers.hubo_can import codec, commands, sensors, status
from conductor_drivers.hubo_can.commands import Cmd, Command
from conductor_drivers.hubo_can.emulator.backend import Joints
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.status import ERROR_FLAGS, HOME_OK, MotorStatus
from conductor_platforms.hubo_can_boards import MOTOR_TORQUE_CONSTANT, JointChannel, MotorBoard


@dataclass
class BoardConfig:
    """Behaviour shared by the emulated boards.

    Attributes:
        home_duration: wall time a homing search takes [s].
        torque_constant: motor torque constant for the current replies [N·m/A].
        supply_voltage: bus voltage the power board reports [V].
    """

    home_duration: float = 0.05
    torque_constant: float = MOTOR_TORQUE_CONSTANT
    supply_voltage: float = 48.0


class EmulatedMotorBoard:
    """One JMC/EJMC board.

    Args:
        board: the board's table entry.
        channels: the joint on each channel (None for an unused channel).
        indices: each channel's joint index in platform order (None if unused).
        joints: the shared joints.
        config: board behaviour.
    """

    def __init__(self, board: MotorBoard, channels: list[JointChannel | None], indices: list[int | None],
                 joints: Joints, config: BoardConfig):
        self.board = board
        self.channels = channels
        self.indices = indices
        self.joints = joints
        self.config = config
        n = board.channels
        narrow = board.kind != "2ch"
        self.status = [MotorStatus(home_state=None if narrow else 0) for _ in range(n)]
        self.offsets = [0] * n
        self.jumps = [0] * n
        self.forced: list[set[str]] = [set() for _ in range(n)]
        self.limits: list[list[int | None]] = [[None, None] for _ in range(n)]
        self.gains: dict[int, tuple[int, int, int]] = {}
        self.referenced = [False] * n
        self._parts_seen: set[int] = set()
        self.homing_until: list[float | None] = [None] * n
        self.can_rate_ms = 0
        self.unsupported = 0

    @property
    def running(self) -> bool:
        """True while any used channel's controller is on."""
        return any(s.controller_on for s, j in zip(self.status, self.channels) if j is not None)

    def true_counts(self, q: np.ndarray) -> list[int]:
        """Encoder counts of every channel from the joint positions ``q`` (0 on unused channels)."""
        return [j.to_counts(q[i]) if j is not None else 0 for j, i in zip(self.channels, self.indices)]

    def raw_counts(self, q: np.ndarray) -> list[int]:
        """Encoder counts of every channel as the board reads them (zero offset and faults applied)."""
        return [c - o + jump for c, o, jump in zip(self.true_counts(q), self.offsets, self.jumps)]

    def reference(self, frame: Frame) -> bool:
        """Apply a reference frame: store, clamp to limits, move the joint's target.

        Returns True when the frame completes the board's references (a
        5-channel board needs both of its frames).
        """
        first, counts = codec.decode_reference(self.board, frame)
        self._parts_seen.add(first)
        for ch, value in enumerate(counts, start=first):
            joint = self.channels[ch]
            if joint is None:
                continue
            lower, upper = self.limits[ch]
            if lower is not None and value < lower:
                value, self.status[ch] = lower, self.status[ch].with_flags(lower_limit_error=True)
            if upper is not None and value > upper:
                value, self.status[ch] = upper, self.status[ch].with_flags(upper_limit_error=True)
            self.referenced[ch] = True
            self.joints.set_target(self.indices[ch], joint.to_rad(value + self.offsets[ch]))
        if len(self._parts_seen) < codec.encoder_parts(self.board):
            return False
        self._parts_seen.clear()
        return True

    def command(self, cmd: Command, now: float, q: np.ndarray, tau: np.ndarray) -> list[Frame]:
        """Execute a board command; returns the reply frames."""
        code, n = cmd.code, self.board.channels
        if code == Cmd.INITIALIZE:
            for ch in range(n):
                self._set_controller(ch, False)
                self.status[ch] = self.status[ch].with_flags(driver_on=False, **{f: False for f in ERROR_FLAGS})
            return [self.info()]
        if code == Cmd.BOARD_INFO:
            self.can_rate_ms = cmd.arg(0, 0)
            return [self.info()]
        if code == Cmd.STATUS:
            return [status.status_frame(self.board, self.reported_status(now))]
        if code == Cmd.ENCODER:
            part = cmd.arg(0, 0) if self.board.kind == "5ch" else 0
            return [codec.encoder_frame(self.board, self.raw_counts(q), min(part, 1))]
        if code == Cmd.CURRENT:
            return [codec.current_frame(self.board, self.currents(tau))]
        if code == Cmd.ZERO_ENCODER:
            true = self.true_counts(q)
            for ch in commands.zero_channels(cmd, n):
                self.offsets[ch] = true[ch] + self.jumps[ch]
                self.status[ch] = self.status[ch].with_flags(**{f: False for f in ERROR_FLAGS})
        elif code in (Cmd.POS_GAIN_0, Cmd.POS_GAIN_1):
            channel, kp, ki, kd = commands.gains_of(cmd)
            self.gains[channel] = (kp, ki, kd)
        elif code == Cmd.DRIVER:
            on = bool(cmd.arg(0))
            for ch in range(n):
                self.status[ch] = self.status[ch].with_flags(driver_on=on)
                if not on:
                    self._set_controller(ch, False)
        elif code in (Cmd.CONTROLLER_ON, Cmd.CONTROLLER_OFF):
            for ch in range(n):
                self._set_controller(ch, code == Cmd.CONTROLLER_ON, q)
        elif code == Cmd.CONTROL_MODE:
            for ch in range(n):
                self.status[ch] = self.status[ch].with_flags(current_mode=bool(cmd.arg(0)))
        elif code == Cmd.HOME:
            for ch in commands.home_channels(cmd, n):
                self.homing_until[ch] = now + self.config.home_duration
                if self.status[ch].home_state is not None:
                    self.status[ch] = self.status[ch].with_flags(home_state=1)
        elif Cmd.LOWER_LIMIT <= code < Cmd.UPPER_LIMIT + commands.LIMIT_CHANNELS:
            upper, channel, enable, update, counts = commands.limit_of(cmd)
            if channel < n and update:
                self.limits[channel][int(upper)] = counts if enable else None
        else:
            self.unsupported += 1
        return []

    def _set_controller(self, ch: int, on: bool, q: np.ndarray | None = None) -> None:
        joint, index = self.channels[ch], self.indices[ch]
        flags = {"controller_on": on, "driver_on": True} if on else {"controller_on": False}
        self.status[ch] = self.status[ch].with_flags(**flags)
        if joint is None:
            return
        if on and not self.referenced[ch] and q is not None:
            self.joints.set_target(index, float(q[index]))
        self.joints.set_enabled(index, on)

    def reported_status(self, now: float) -> list[MotorStatus]:
        """Status of every channel as the board reports it (homing progress and forced flags applied)."""
        out = []
        for ch, s in enumerate(self.status):
            until = self.homing_until[ch]
            if until is not None and now >= until:
                self.homing_until[ch] = None
                s = self.status[ch] = s.with_flags(home_state=None if s.home_state is None else HOME_OK)
            out.append(s.with_flags(**{f: True for f in self.forced[ch]}))
        return out

    def currents(self, tau: np.ndarray) -> list[float]:
        """Motor current magnitude of every channel [A] for joint torques ``tau``."""
        return [abs(float(tau[i])) / (self.config.torque_constant * j.gear_ratio) if j is not None else 0.0
                for j, i in zip(self.channels, self.indices)]

    def info(self) -> Frame:
        """The board-info reply."""
        return codec.info_frame(self.board.bno, codec.BoardInfo(self.board.channels, self.can_rate_ms))


class EmulatedPowerBoard:
    """The smart power board (JMC14): board info and the voltage/current reading."""

    def __init__(self, bno: int, config: BoardConfig):
        self.bno = bno
        self.config = config
        self.unsupported = 0

    def command(self, cmd: Command, total_current: float) -> list[Frame]:
        """A board command addressed to the power board."""
        if cmd.code in (Cmd.INITIALIZE, Cmd.BOARD_INFO):
            return [codec.info_frame(self.bno, codec.BoardInfo(0, 0))]
        if cmd.code == Cmd.POWER_READ:
            return [sensors.power_frame(sensors.PowerReading(self.config.supply_voltage, total_current))]
        self.unsupported += 1
        return []
