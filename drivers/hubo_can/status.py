"""Board status replies (0x150 + BNO) as named flags.

Two layouts:

- 2-channel JMC boards, 4 bytes per motor:
  byte0 b0 HIP (driver on), b1 RUN (controller on), b2 MOD (current mode),
  b3 LIM (limit switch), b4–7 HME (homing: 1–5 searching, 6 homed, 0xD–0xF failed);
  byte1 b0 JAM, b1 PWM saturation, b2 BIG error, b3 ENC, b4 FLT, b5 MO0, b6 MO1;
  byte2 b0 lower-limit error, b1 upper-limit error, b2 VEL, b3 ACC, b4 TMP; byte3 unused.
- 3- and 5-channel boards, one byte per motor: HIP RUN MOD LIM JAM PWM BIG ENC (b0..b7),
  no homing state.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from conductor_drivers.hubo_can.frame import STATUS_BASE, Frame, expect_dlc
from conductor_platforms.hubo_can_boards import MotorBoard

HOME_SEARCHING = range(1, 6)
HOME_OK = 6
HOME_FAILED = (0xD, 0xE, 0xF)

#: Bit positions (byte, bit) of the flags in the 4-byte layout.
WIDE_BITS = {
    "driver_on": (0, 0), "controller_on": (0, 1), "current_mode": (0, 2), "limit_switch": (0, 3),
    "jam": (1, 0), "pwm_saturated": (1, 1), "big_error": (1, 2), "encoder_error": (1, 3),
    "driver_fault": (1, 4), "motor_fail0": (1, 5), "motor_fail1": (1, 6),
    "lower_limit_error": (2, 0), "upper_limit_error": (2, 1), "velocity_error": (2, 2),
    "acceleration_error": (2, 3), "temperature_error": (2, 4),
}
#: Bit order of the 1-byte layout.
NARROW_BITS = ("driver_on", "controller_on", "current_mode", "limit_switch", "jam", "pwm_saturated",
                "big_error", "encoder_error")
#: Flags that mean the motor is faulted (hubo-ach ``isError`` counts the same ones).
ERROR_FLAGS = ("jam", "pwm_saturated", "big_error", "encoder_error", "driver_fault", "motor_fail0",
               "motor_fail1", "lower_limit_error", "upper_limit_error", "velocity_error",
               "acceleration_error", "temperature_error")
#: Short names used in error messages.
FLAG_NAMES = {
    "jam": "JAM", "pwm_saturated": "PWM", "big_error": "BIG", "encoder_error": "ENC", "driver_fault": "FLT",
    "motor_fail0": "MO0", "motor_fail1": "MO1", "lower_limit_error": "LLE", "upper_limit_error": "ULE",
    "velocity_error": "VEL", "acceleration_error": "ACC", "temperature_error": "TMP",
}


@dataclass(frozen=True)
class MotorStatus:
    """Status of one motor channel.

    Attributes:
        driver_on: HIP, the FET driver is enabled.
        controller_on: RUN, the position controller is running.
        current_mode: MOD, current control instead of position control.
        limit_switch: LIM, the limit switch is pressed.
        home_state: HME homing state (0 not homed, 1–5 searching, 6 homed OK,
            0xD–0xF failed); None on 3/5-channel boards, which do not report it.
        jam, pwm_saturated, big_error, encoder_error, driver_fault, motor_fail0,
        motor_fail1, lower_limit_error, upper_limit_error, velocity_error,
        acceleration_error, temperature_error: error flags (the last five only
        exist in the 4-byte layout).
    """

    driver_on: bool = False
    controller_on: bool = False
    current_mode: bool = False
    limit_switch: bool = False
    home_state: int | None = 0
    jam: bool = False
    pwm_saturated: bool = False
    big_error: bool = False
    encoder_error: bool = False
    driver_fault: bool = False
    motor_fail0: bool = False
    motor_fail1: bool = False
    lower_limit_error: bool = False
    upper_limit_error: bool = False
    velocity_error: bool = False
    acceleration_error: bool = False
    temperature_error: bool = False

    @property
    def errors(self) -> list[str]:
        """Short names of the error flags that are set, e.g. ``["JAM", "BIG"]``."""
        return [FLAG_NAMES[f] for f in ERROR_FLAGS if getattr(self, f)]

    @property
    def homed(self) -> bool | None:
        """True once homed OK, False while not homed or failed, None when not reported."""
        return None if self.home_state is None else self.home_state == HOME_OK

    def with_flags(self, **flags: bool | int | None) -> MotorStatus:
        """A copy with some fields changed."""
        return replace(self, **flags)


def status_frame(board: MotorBoard, motors: list[MotorStatus]) -> Frame:
    """Status reply of ``board`` with one :class:`MotorStatus` per channel."""
    if len(motors) != board.channels:
        raise ValueError(f"{board.name} has {board.channels} channels, got {len(motors)} statuses")
    if board.kind != "2ch":
        data = bytes(sum(1 << i for i, f in enumerate(NARROW_BITS) if getattr(m, f)) for m in motors)
        return Frame(STATUS_BASE + board.bno, data)
    data = bytearray(8)
    for ch, m in enumerate(motors):
        for name, (byte, bit) in WIDE_BITS.items():
            if getattr(m, name):
                data[4 * ch + byte] |= 1 << bit
        data[4 * ch] |= ((m.home_state or 0) & 0xF) << 4
    return Frame(STATUS_BASE + board.bno, bytes(data))


def decode_status(board: MotorBoard, frame: Frame) -> list[MotorStatus]:
    """One :class:`MotorStatus` per channel of ``board`` from its status reply."""
    what = f"status reply from {board.name}"
    if board.kind != "2ch":
        expect_dlc(frame, board.channels, what)
        return [MotorStatus(home_state=None, **{f: bool(b >> i & 1) for i, f in enumerate(NARROW_BITS)})
                for b in frame.data]
    expect_dlc(frame, 8, what)
    out = []
    for ch in range(2):
        chunk = frame.data[4 * ch:4 * ch + 4]
        flags = {name: bool(chunk[byte] >> bit & 1) for name, (byte, bit) in WIDE_BITS.items()}
        out.append(MotorStatus(home_state=chunk[0] >> 4, **flags))
    return out

