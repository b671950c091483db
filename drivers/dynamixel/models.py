"""Control tables of the supported servo models (ROBOTIS e-manual facts).

- RX-28 (protocol 1.0): the Mini-Hubo servo; 0–1023 over 300°, no BULK_READ.
- XM430-W350 and XL430-W250 (protocol 2.0, also 1.0 through their protocol
  type register): 4096 counts per turn; XM measures current, XL load.

Register names are shared across models where the meaning matches, so the
driver and the emulator address ``"goal_position"`` rather than a number.
"""

from __future__ import annotations

import math

from .control_table import ControlTable, Register

RPM = 2.0 * math.pi / 60.0
RX_POSITION = math.radians(300.0) / 1024.0
X_POSITION = 2.0 * math.pi / 4096.0
#: Return delay register unit [s].
RETURN_DELAY_UNIT = 2e-6


def _r(name, address, size, access="RW", default=0, **kw) -> Register:
    return Register(name, address, size, access, default, **kw)


RX28 = ControlTable(
    model="RX-28",
    model_number=28,
    protocols=(1,),
    baud_rates={v: 2_000_000 / (v + 1) for v in range(250)},
    bulk_read=False,
    effort_register="present_load",
    torque_per_effort=2.8,  # stall torque 28.3 kg·cm at full load
    registers=(
        _r("model_number", 0, 2, "R", 28),
        _r("firmware_version", 2, 1, "R", 36),
        _r("id", 3, 1, "RW", 1, maximum=253, eeprom=True),
        _r("baud_rate", 4, 1, "RW", 34, maximum=249, eeprom=True),
        _r("return_delay_time", 5, 1, "RW", 250, scale=RETURN_DELAY_UNIT, unit="s", maximum=254, eeprom=True),
        _r("cw_angle_limit", 6, 2, "RW", 0, scale=RX_POSITION, unit="rad", maximum=1023, eeprom=True),
        _r("ccw_angle_limit", 8, 2, "RW", 1023, scale=RX_POSITION, unit="rad", maximum=1023, eeprom=True),
        _r("temperature_limit", 11, 1, "RW", 80, unit="degC", maximum=150, eeprom=True),
        _r("min_voltage_limit", 12, 1, "RW", 60, scale=0.1, unit="V", minimum=50, maximum=250, eeprom=True),
        _r("max_voltage_limit", 13, 1, "RW", 240, scale=0.1, unit="V", minimum=50, maximum=250, eeprom=True),
        _r("max_torque", 14, 2, "RW", 1023, scale=1 / 1023, maximum=1023, eeprom=True),
        _r("status_return_level", 16, 1, "RW", 2, maximum=2, eeprom=True),
        _r("alarm_led", 17, 1, "RW", 36, maximum=127, eeprom=True),
        _r("shutdown", 18, 1, "RW", 36, maximum=127, eeprom=True),
        _r("torque_enable", 24, 1, "RW", 0, maximum=1),
        _r("led", 25, 1, "RW", 0, maximum=1),
        _r("cw_compliance_margin", 26, 1, "RW", 1),
        _r("ccw_compliance_margin", 27, 1, "RW", 1),
        _r("cw_compliance_slope", 28, 1, "RW", 32, minimum=1, maximum=254),
        _r("ccw_compliance_slope", 29, 1, "RW", 32, minimum=1, maximum=254),
        _r("goal_position", 30, 2, "RW", 512, scale=RX_POSITION, unit="rad", maximum=1023),
        _r("moving_speed", 32, 2, "RW", 0, scale=0.111 * RPM, unit="rad/s", maximum=1023),
        _r("torque_limit", 34, 2, "RW", 1023, scale=1 / 1023, maximum=1023),
        _r("present_position", 36, 2, "R", 512, scale=RX_POSITION, unit="rad"),
        _r("present_velocity", 38, 2, "R", 0, scale=0.111 * RPM, unit="rad/s", encoding="sign_bit10"),
        _r("present_load", 40, 2, "R", 0, scale=1 / 1023, encoding="sign_bit10"),
        _r("present_voltage", 42, 1, "R", 120, scale=0.1, unit="V"),
        _r("present_temperature", 43, 1, "R", 32, unit="degC"),
        _r("registered", 44, 1, "R", 0),
        _r("moving", 46, 1, "R", 0),
        _r("lock", 47, 1, "RW", 0, maximum=1),
        _r("punch", 48, 2, "RW", 32, maximum=1023),
    ),
)

_X_BAUD = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000, 7: 4_500_000}


def _x_series(model: str, number: int, current: bool, p_gain: int, velocity_limit: int) -> ControlTable:
    """The X-series table; XM models sense current, XL models load."""
    effort = (
        _r("present_current", 126, 2, "R", 0, scale=2.69e-3, unit="A", encoding="signed")
        if current
        else _r("present_load", 126, 2, "R", 0, scale=1e-3, encoding="signed")
    )
    optional = (
        (
            _r("current_limit", 38, 2, "RW", 1193, scale=2.69e-3, unit="A", maximum=1193, eeprom=True),
            _r("goal_current", 102, 2, "RW", 0, scale=2.69e-3, unit="A", encoding="signed"),
        )
        if current
        else ()
    )
    return ControlTable(
        model=model,
        model_number=number,
        protocols=(1, 2),
        baud_rates=_X_BAUD,
        bulk_read=True,
        effort_register=effort.name,
        torque_per_effort=1.78 if current else 1.4,  # XM: N·m/A; XL: stall torque at full load
        eeprom_needs_torque_off=True,
        registers=(
            _r("model_number", 0, 2, "R", number),
            _r("model_information", 2, 4, "R", 0),
            _r("firmware_version", 6, 1, "R", 46),
            _r("id", 7, 1, "RW", 1, maximum=252, eeprom=True),
            _r("baud_rate", 8, 1, "RW", 1, maximum=7, eeprom=True),
            _r("return_delay_time", 9, 1, "RW", 250, scale=RETURN_DELAY_UNIT, unit="s", maximum=254, eeprom=True),
            _r("drive_mode", 10, 1, "RW", 0, eeprom=True),
            _r("operating_mode", 11, 1, "RW", 3, maximum=16, eeprom=True),
            _r("secondary_id", 12, 1, "RW", 255, eeprom=True),
            _r("protocol_type", 13, 1, "RW", 2, minimum=1, maximum=2, eeprom=True),
            _r("homing_offset", 20, 4, "RW", 0, scale=X_POSITION, unit="rad", encoding="signed", eeprom=True),
            _r("moving_threshold", 24, 4, "RW", 10, scale=0.229 * RPM, unit="rad/s", maximum=1023, eeprom=True),
            _r("temperature_limit", 31, 1, "RW", 80, unit="degC", maximum=100, eeprom=True),
            _r("max_voltage_limit", 32, 2, "RW", 160, scale=0.1, unit="V", minimum=60, maximum=160, eeprom=True),
            _r("min_voltage_limit", 34, 2, "RW", 95, scale=0.1, unit="V", minimum=60, maximum=160, eeprom=True),
            _r("pwm_limit", 36, 2, "RW", 885, maximum=885, eeprom=True),
            *optional[:1],
            _r("velocity_limit", 44, 4, "RW", velocity_limit, scale=0.229 * RPM, unit="rad/s", maximum=1023,
               eeprom=True),
            _r("max_position_limit", 48, 4, "RW", 4095, scale=X_POSITION, unit="rad", maximum=4095, eeprom=True),
            _r("min_position_limit", 52, 4, "RW", 0, scale=X_POSITION, unit="rad", maximum=4095, eeprom=True),
            _r("shutdown", 63, 1, "RW", 52, eeprom=True),
            _r("torque_enable", 64, 1, "RW", 0, maximum=1),
            _r("led", 65, 1, "RW", 0, maximum=1),
            _r("status_return_level", 68, 1, "RW", 2, maximum=2),
            _r("registered_instruction", 69, 1, "R", 0),
            _r("hardware_error_status", 70, 1, "R", 0),
            _r("velocity_i_gain", 76, 2, "RW", 1920, maximum=16383),
            _r("velocity_p_gain", 78, 2, "RW", 100, maximum=16383),
            _r("position_d_gain", 80, 2, "RW", 0, maximum=16383),
            _r("position_i_gain", 82, 2, "RW", 0, maximum=16383),
            _r("position_p_gain", 84, 2, "RW", p_gain, maximum=16383),
            _r("feedforward_2nd_gain", 88, 2, "RW", 0, maximum=16383),
            _r("feedforward_1st_gain", 90, 2, "RW", 0, maximum=16383),
            _r("bus_watchdog", 98, 1, "RW", 0, maximum=127),
            _r("goal_pwm", 100, 2, "RW", 0, encoding="signed", minimum=-885, maximum=885),
            *optional[1:],
            _r("goal_velocity", 104, 4, "RW", 0, scale=0.229 * RPM, unit="rad/s", encoding="signed"),
            _r("profile_acceleration", 108, 4, "RW", 0, maximum=32767),
            _r("profile_velocity", 112, 4, "RW", 0, scale=0.229 * RPM, unit="rad/s", maximum=32767),
            _r("goal_position", 116, 4, "RW", 2048, scale=X_POSITION, unit="rad", encoding="signed",
               minimum=-1_048_575, maximum=1_048_575),
            _r("realtime_tick", 120, 2, "R", 0, scale=1e-3, unit="s"),
            _r("moving", 122, 1, "R", 0),
            _r("moving_status", 123, 1, "R", 0),
            _r("present_pwm", 124, 2, "R", 0, encoding="signed"),
            effort,
            _r("present_velocity", 128, 4, "R", 0, scale=0.229 * RPM, unit="rad/s", encoding="signed"),
            _r("present_position", 132, 4, "R", 2048, scale=X_POSITION, unit="rad", encoding="signed"),
            _r("velocity_trajectory", 136, 4, "R", 0, encoding="signed"),
            _r("position_trajectory", 140, 4, "R", 0, encoding="signed"),
            _r("present_voltage", 144, 2, "R", 120, scale=0.1, unit="V"),
            _r("present_temperature", 146, 1, "R", 32, unit="degC"),
        ),
    )


XM430_W350 = _x_series("XM430-W350", 1020, current=True, p_gain=800, velocity_limit=200)
XL430_W250 = _x_series("XL430-W250", 1060, current=False, p_gain=640, velocity_limit=265)

#: Servo control tables by model name.
SERVO_MODELS: dict[str, ControlTable] = {t.model: t for t in (RX28, XM430_W350, XL430_W250)}


def servo_model(name: str) -> ControlTable:
    """The control table of model ``name``; ``KeyError`` listing the known models."""
    try:
        return SERVO_MODELS[name]
    except KeyError:
        raise KeyError(f"unknown Dynamixel model {name!r}; known: {', '.join(SERVO_MODELS)}") from None
