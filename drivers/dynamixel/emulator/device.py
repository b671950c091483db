"""One emulated device: control-table memory with the semantics of a real one.

A device validates reads and writes against its :class:`~..control_table.ControlTable`
(access, range, EEPROM lock, angle limits), keeps a staged REG_WRITE, and
composes the status error byte of its protocol. :class:`EmulatedServo` maps
goal/torque/speed registers to a :class:`~.backend.ServoState` and present
registers back from it; alarms set the error bits (protocol 1.0 has bits for
overload, overheating and input voltage; protocol 2.0 an alert bit), latch the
X-series Hardware Error Status (which also has motor hall, motor encoder and
electrical shock) and, when the Shutdown register says so, drop the torque. An
encoder offset (fault injection) shifts the present position a servo reports.
:class:`EmulatedSensorNode` serves a data block filled from the backend.
"""

from __future__ import annotations

import enum

from ..control_table import ControlTable
from ..models import RETURN_DELAY_UNIT
from ..status_error import P2_ALERT, HardwareError, P1Error, P2Error
from .backend import ServoState


class Outcome(enum.Enum):
    """Result of one instruction on one device, before protocol encoding."""

    OK = 0
    RANGE = 1
    ACCESS = 2
    LENGTH = 3
    LIMIT = 4
    INSTRUCTION = 5
    CHECKSUM = 6


_P1_CODE = {
    Outcome.OK: 0, Outcome.RANGE: P1Error.RANGE, Outcome.ACCESS: P1Error.RANGE, Outcome.LENGTH: P1Error.RANGE,
    Outcome.LIMIT: P1Error.ANGLE_LIMIT, Outcome.INSTRUCTION: P1Error.INSTRUCTION, Outcome.CHECKSUM: P1Error.CHECKSUM,
}
_P2_CODE = {
    Outcome.OK: 0, Outcome.RANGE: P2Error.DATA_RANGE, Outcome.ACCESS: P2Error.ACCESS,
    Outcome.LENGTH: P2Error.DATA_LENGTH, Outcome.LIMIT: P2Error.DATA_LIMIT, Outcome.INSTRUCTION: P2Error.INSTRUCTION,
    Outcome.CHECKSUM: P2Error.CRC,
}
#: Alarm names and their bit in the X-series Hardware Error Status and Shutdown registers.
HARDWARE_BITS = {f.name.lower(): int(f) for f in HardwareError}
#: The alarms a protocol 1.0 error byte (and the RX Shutdown register) has a bit for.
P1_ALARM_BITS = {"input_voltage": int(P1Error.INPUT_VOLTAGE), "overheating": int(P1Error.OVERHEATING),
                 "overload": int(P1Error.OVERLOAD)}


class EmulatedDevice:
    """Register memory and instruction semantics shared by servos and sensor nodes.

    Args:
        table: the model's control table.
        device_id: initial id.
        protocol: 1 or 2 (selects the error byte encoding).
        baud: line rate the device is set to [bit/s].
        return_delay: initial return delay [s] (rounded to 2 µs units).
    """

    def __init__(self, table: ControlTable, device_id: int, protocol: int, baud: float, return_delay: float):
        if protocol not in table.protocols:
            raise ValueError(f"{table.model} does not speak protocol {protocol}.0")
        self.table = table
        self.protocol = protocol
        self.memory = table.defaults()
        self.alarms: frozenset[str] = frozenset()
        #: Raw counts added to the present position it reports (an encoder fault).
        self.encoder_offset = 0
        self.registered: tuple[int, bytes] | None = None
        #: Current id (kept in step with the id register).
        self.id = device_id
        #: True after a write changed the id, until the chain reindexes.
        self.id_changed = False
        self.set_raw("id", device_id)
        self.set_raw("baud_rate", table.baud_code(baud))
        self.set_raw("return_delay_time", round(return_delay / RETURN_DELAY_UNIT))

    # -- registers ------------------------------------------------------------------------

    def raw(self, name: str) -> int:
        """Signed raw value of register ``name``."""
        reg = self.table[name]
        return reg.decode(self.memory, reg.address)

    def set_raw(self, name: str, value: int) -> None:
        """Store raw ``value`` in register ``name`` (no checks)."""
        reg = self.table[name]
        self.memory[reg.address : reg.end] = reg.encode(value)

    @property
    def return_delay(self) -> float:
        """Return delay [s]."""
        return self.raw("return_delay_time") * RETURN_DELAY_UNIT

    @property
    def status_return_level(self) -> int:
        """0 PING only, 1 PING and READ, 2 everything."""
        return self.raw("status_return_level")

    def ping_data(self) -> bytes:
        """Protocol 2.0 PING reply payload: model number and firmware version."""
        return self.memory[0:2] + bytes((self.raw("firmware_version"),))

    def hears(self, baud: float) -> bool:
        """True if the device's baud register matches the line rate (within 3 %)."""
        rate = self.table.baud_rates.get(self.raw("baud_rate"))
        return rate is not None and abs(rate - baud) <= 0.03 * baud

    def error_byte(self, outcome: Outcome) -> int:
        """Status error byte for ``outcome`` plus the alarms in force."""
        if self.protocol == 1:
            return int(_P1_CODE[outcome]) | sum(P1_ALARM_BITS.get(a, 0) for a in self.alarms)
        return int(_P2_CODE[outcome]) | (P2_ALERT if self.alarms else 0)

    def alarm_bits(self, alarms: frozenset[str]) -> int:
        """``alarms`` as this model's Shutdown and Hardware Error Status bits (X-series), else protocol 1.0's."""
        bits = HARDWARE_BITS if "hardware_error_status" in self.table else P1_ALARM_BITS
        return sum(bits.get(a, 0) for a in alarms)

    def reportable(self) -> frozenset[str]:
        """The alarms this device can report."""
        return frozenset(HARDWARE_BITS if "hardware_error_status" in self.table else P1_ALARM_BITS)

    # -- instructions ---------------------------------------------------------------------

    def read(self, address: int, size: int) -> tuple[Outcome, bytes]:
        """READ: the outcome and ``size`` bytes from ``address`` (empty on error)."""
        if size <= 0 or address + size > len(self.memory):
            return Outcome.RANGE, b""
        self.refresh(address, size)
        return Outcome.OK, bytes(self.memory[address : address + size])

    def write(self, address: int, data: bytes) -> Outcome:
        """WRITE: check every touched register, then store all bytes or none."""
        if not data or address + len(data) > len(self.memory):
            return Outcome.RANGE
        touched = self.table.overlapping(address, len(data))
        if not touched:
            return Outcome.ACCESS
        scratch = bytearray(self.memory)
        scratch[address : address + len(data)] = data
        for reg in touched:
            if reg.access == "R":
                return Outcome.ACCESS
            if reg.eeprom and self.table.eeprom_needs_torque_off and self.raw("torque_enable"):
                return Outcome.ACCESS
            if not reg.accepts(reg.decode(scratch, reg.address)):
                return Outcome.RANGE
        outcome = self.check(scratch, touched)
        if outcome is Outcome.OK:
            self.memory[:] = scratch
            self._stored({r.name for r in touched})
        return outcome

    def reg_write(self, address: int, data: bytes) -> Outcome:
        """REG_WRITE: stage a write for ACTION."""
        if not data or address + len(data) > len(self.memory):
            return Outcome.RANGE
        self.registered = (address, bytes(data))
        self._set_registered(1)
        return Outcome.OK

    def action(self) -> Outcome:
        """ACTION: apply the staged write; INSTRUCTION error if none."""
        if self.registered is None:
            return Outcome.INSTRUCTION
        address, data = self.registered
        self.registered = None
        self._set_registered(0)
        return self.write(address, data)

    def reset(self, keep_id: bool, keep_baud: bool) -> None:
        """Factory reset, optionally keeping the id and baud rate (protocol 2.0 options)."""
        current_id, baud = self.id, self.raw("baud_rate")
        self.memory[:] = self.table.defaults()
        if keep_id:
            self.set_raw("id", current_id)
        if keep_baud:
            self.set_raw("baud_rate", baud)
        self.registered = None
        self._stored({r.name for r in self.table.registers})

    def reboot(self) -> None:
        """REBOOT: RAM back to defaults (EEPROM kept), latched errors cleared."""
        defaults = self.table.defaults()
        for reg in self.table.registers:
            if not reg.eeprom:
                self.memory[reg.address : reg.end] = defaults[reg.address : reg.end]
        self.registered = None
        self._stored({r.name for r in self.table.registers})

    def _set_registered(self, value: int) -> None:
        for name in ("registered", "registered_instruction"):
            if name in self.table:
                self.set_raw(name, value)

    def _stored(self, names: set[str]) -> None:
        if "id" in names and self.raw("id") != self.id:
            self.id = self.raw("id")
            self.id_changed = True
        self.applied(names)

    # -- hooks ----------------------------------------------------------------------------

    def check(self, scratch: bytearray, touched) -> Outcome:
        """Model-specific checks of a write about to be stored."""
        return Outcome.OK

    def applied(self, names: set[str]) -> None:
        """Registers ``names`` were written (side effects)."""

    def refresh(self, address: int, size: int) -> None:
        """Update measured registers in ``[address, address + size)`` before a read."""

    def set_alarms(self, alarms: frozenset[str]) -> None:
        """Alarms in force (from fault injection)."""
        self.alarms = alarms


class EmulatedServo(EmulatedDevice):
    """A servo: goal and torque registers drive a :class:`ServoState`, present registers read it."""

    def __init__(self, table: ControlTable, device_id: int, protocol: int, baud: float, return_delay: float):
        super().__init__(table, device_id, protocol, baud, return_delay)
        goal = table["goal_position"]
        self.state = ServoState(goal=goal.to_si(goal.default), position=goal.to_si(goal.default))
        self._present = (table["present_position"].address, table["present_temperature"].end)
        self._speed = "moving_speed" if "moving_speed" in table else "profile_velocity"
        rx_limits = "cw_angle_limit" in table
        self._limits = (("cw_angle_limit", "ccw_angle_limit") if rx_limits
                        else ("min_position_limit", "max_position_limit"))
        #: True when a write changed goal, speed or torque since the emulator last looked.
        self.motion_changed = False

    def hold_position(self) -> None:
        """Set the goal register and state to the present position."""
        goal = self.table["goal_position"]
        raw = min(max(goal.from_si(self.state.position), goal.low), goal.high)
        self.set_raw("goal_position", raw)
        self.state.goal = goal.to_si(raw)

    def check(self, scratch: bytearray, touched) -> Outcome:
        """Goals outside the angle limits are refused (RX: Angle Limit error, X: Data Limit)."""
        if any(r.name == "goal_position" for r in touched):
            goal = self.table["goal_position"]
            low, high = (self.table[n] for n in self._limits)
            value = goal.decode(scratch, goal.address)
            if not low.decode(scratch, low.address) <= value <= high.decode(scratch, high.address):
                return Outcome.LIMIT
        return Outcome.OK

    def applied(self, names: set[str]) -> None:
        """Copy goal, speed and torque enable into the servo state."""
        if not names & {"goal_position", "torque_enable", self._speed}:
            return
        table, state = self.table, self.state
        state.goal = table["goal_position"].to_si(self.raw("goal_position"))
        state.speed_limit = table[self._speed].to_si(self.raw(self._speed))
        self._apply_torque()
        self.motion_changed = True

    def _apply_torque(self) -> None:
        shutdown = self.raw("shutdown") & self.alarm_bits(self.alarms)
        if shutdown:
            self.set_raw("torque_enable", 0)
        self.state.torque_enabled = bool(self.raw("torque_enable"))

    def set_alarms(self, alarms: frozenset[str]) -> None:
        """Set error bits, latch the hardware error, heat up or sag the supply, maybe shut down."""
        if alarms == self.alarms:
            return
        self.alarms = alarms
        if "hardware_error_status" in self.table:
            self.set_raw("hardware_error_status", self.alarm_bits(alarms))
        hot = "overheating" in alarms
        self.set_raw("present_temperature", self.raw("temperature_limit") + 5 if hot else 32)
        low = "input_voltage" in alarms
        self.set_raw("present_voltage", self.raw("min_voltage_limit") - 5 if low else 120)
        before = self.state.torque_enabled
        self._apply_torque()
        self.motion_changed |= before != self.state.torque_enabled

    def refresh(self, address: int, size: int) -> None:
        """Encode the servo state into the present registers a read touches."""
        start, end = self._present
        if address >= end or address + size <= start:
            return
        table, state = self.table, self.state
        position = table["present_position"]
        raw = position.from_si(state.position) + self.encoder_offset
        if "cw_angle_limit" in table:  # RX position reads saturate at the ends of the 300° range
            raw = min(max(raw, 0), 1023)
        self.set_raw("present_position", raw)
        self.set_raw("present_velocity", table["present_velocity"].from_si(state.velocity))
        effort = table[table.effort_register]
        self.set_raw(effort.name, effort.from_si(state.torque / table.torque_per_effort))
        self.set_raw("moving", int(abs(state.velocity) > 0.01))
