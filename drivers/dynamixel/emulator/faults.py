"""Fault injection for the emulated servo chain, and the faults' one-line text form for the CLI.

Tests call these methods from their own thread while the emulator runs; the
emulator thread asks, per device and packet, whether the device is there,
which alarms and error flags it has, how far its encoder is off and what
happens to its reply. Counted faults (``count=N``) apply to the next N
replies; probabilistic ones draw from a seeded generator so a failing test can
be replayed.

Text form ``KIND:ID[:ARG]`` (``conductor emulate dynamixel --fault``), the same
shape as the Hubo emulator's:

- ``silent:6``: servo 6 goes off the bus (unpowered, unplugged): no action, no reply.
- ``drop:6:0.01``: each reply of servo 6 is lost with probability 0.01.
- ``checksum:6:0.01``: each reply arrives with a wrong checksum (CRC) with probability 0.01.
- ``error:6:checksum``: every reply carries these error flags (``+``-joined
  names of the protocol's flags: 1.0 ``input_voltage``, ``angle_limit``,
  ``overheating``, ``range``, ``checksum``, ``overload``, ``instruction``; 2.0
  one of ``result_fail``, ``instruction``, ``crc``, ``data_range``,
  ``data_length``, ``data_limit``, ``access``).
- ``alarm:6:overload+overheating``: hardware alarms (``input_voltage``,
  ``overheating``, ``overload``; X-series also ``motor_hall``,
  ``motor_encoder``, ``electrical_shock``), latched and possibly shutting the servo down.
- ``encoder_jump:6:200``: servo 6's present position reads 200 raw units off from now on.
- ``bus_off``: every device goes off the bus at once (the adapter lost the line).

``SPEC@CYCLE`` holds from the chain's ``CYCLE``-th goal-position group write,
one control tick of the driver (:meth:`FaultInjector.schedule`).
"""

from __future__ import annotations

import enum
import random
import threading
from collections.abc import Mapping
from dataclasses import dataclass

from conductor_drivers.emulation.faults import split_schedule

from ..status_error import HardwareError, P1Error, P2Error
from .device import EmulatedDevice


class ReplyFate(enum.Enum):
    """What the emulator does with one status packet."""

    SEND = 0
    DROP = 1
    CORRUPT = 2


@dataclass
class _Plan:
    drop_count: int = 0
    drop_probability: float = 0.0
    corrupt_count: int = 0
    corrupt_probability: float = 0.0
    silent_after: int | None = None
    missing: bool = False
    alarms: frozenset[str] = frozenset()
    alarms_after: tuple[int, frozenset[str]] | None = None  # instructions to go, then these alarms
    error_flags: tuple[str, ...] = ()
    encoder_offset: int = 0


#: Alarm names (the X-series Hardware Error Status bits; protocol 1.0 servos have the first three).
ALARMS = frozenset(f.name.lower() for f in HardwareError)
#: Error flag names a reply can be made to carry, per protocol.
ERROR_FLAGS = {1: tuple(f.name.lower() for f in P1Error), 2: tuple(e.name.lower() for e in P2Error)}
KINDS = ("silent", "drop", "checksum", "error", "alarm", "encoder_jump", "bus_off")


@dataclass(frozen=True)
class Fault:
    """One fault in the text form's terms (see the module docstring).

    Attributes:
        kind: one of :data:`KINDS`.
        device: the device id (None for ``bus_off``).
        rate: probability per reply (``drop``, ``checksum``).
        names: alarm or error flag names (``alarm``, ``error``).
        counts: raw position offset (``encoder_jump``).
    """

    kind: str
    device: int | None = None
    rate: float = 1.0
    names: tuple[str, ...] = ()
    counts: int = 0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r} (known: {', '.join(KINDS)})")
        if (self.kind == "bus_off") != (self.device is None):
            raise ValueError(f"{self.kind} fault: {'no device id' if self.kind == 'bus_off' else 'needs a device id'}")
        if not 0.0 < self.rate <= 1.0:
            raise ValueError(f"{self.kind} fault: rate must be in (0, 1], got {self.rate}")
        if self.kind == "alarm" and (not self.names or set(self.names) - ALARMS):
            raise ValueError(f"alarm fault: {'+'.join(self.names) or 'no alarm'}; known: {', '.join(sorted(ALARMS))}")
        known = set(ERROR_FLAGS[1] + ERROR_FLAGS[2])
        if self.kind == "error" and (not self.names or set(self.names) - known):
            raise ValueError(f"error fault: {'+'.join(self.names) or 'no flag'}; known: protocol 1.0 "
                             f"{', '.join(ERROR_FLAGS[1])}; 2.0 {', '.join(ERROR_FLAGS[2])}")


def parse_fault(text: str) -> Fault:
    """Parse the text form (see the module docstring); ``ValueError`` names the bad part."""
    kind, *args = text.split(":")
    try:
        if kind == "bus_off" and not args:
            return Fault(kind)
        if kind == "silent" and len(args) == 1:
            return Fault(kind, int(args[0]))
        if kind in ("drop", "checksum") and len(args) in (1, 2):
            return Fault(kind, int(args[0]), rate=float(args[1]) if len(args) == 2 else 1.0)
        if kind in ("error", "alarm") and len(args) == 2:
            return Fault(kind, int(args[0]), names=tuple(args[1].lower().split("+")))
        if kind == "encoder_jump" and len(args) == 2:
            return Fault(kind, int(args[0]), counts=int(args[1]))
    except ValueError as exc:
        raise ValueError(f"fault {text!r}: {exc}") from None
    raise ValueError(f"fault {text!r}: expected silent:ID, drop:ID[:RATE], checksum:ID[:RATE], error:ID:FLAG[+FLAG], "
                     "alarm:ID:ALARM[+ALARM], encoder_jump:ID:COUNTS or bus_off")


def parse_scheduled(spec: str) -> tuple[int, Fault]:
    """``SPEC[@CYCLE]`` → (cycle, fault); cycle 0 when not given."""
    text, at = split_schedule(spec)
    return at, parse_fault(text)


def check_fault(fault: Fault, devices: Mapping[int, EmulatedDevice], protocol: int) -> None:
    """``ValueError`` naming what in ``fault`` does not fit a chain of ``devices`` (by id) under ``protocol``."""
    if fault.device is None:
        return
    device = devices.get(fault.device)
    if device is None:
        raise ValueError(f"fault {fault.kind}: no device {fault.device} on the chain ({sorted(devices)})")
    if fault.kind == "alarm" and not set(fault.names) <= device.reportable():
        raise ValueError(f"fault alarm: {device.table.model} (device {fault.device}) reports only "
                         f"{', '.join(sorted(device.reportable()))}")
    if fault.kind == "error" and not set(fault.names) <= set(ERROR_FLAGS[protocol]):
        raise ValueError(f"fault error: protocol {protocol}.0 flags are {', '.join(ERROR_FLAGS[protocol])}")
    if fault.kind == "error" and protocol == 2 and len(fault.names) > 1:
        raise ValueError("fault error: a protocol 2.0 reply carries one error number")


class FaultInjector:
    """Thread-safe fault plans per device id.

    Args:
        seed: seed of the generator behind probabilistic faults.
    """

    def __init__(self, seed: int = 0):
        self._plans: dict[int, _Plan] = {}
        self._lock = threading.Lock()
        self._rng = random.Random(seed)
        self._scheduled: list[tuple[int, Fault]] = []  # (cycle, fault), by cycle

    def _plan(self, device_id: int) -> _Plan:
        return self._plans.setdefault(device_id, _Plan())

    def drop_replies(self, device_id: int, count: int = 0, probability: float = 0.0) -> None:
        """Lose the next ``count`` replies of ``device_id``, and each later one with ``probability``."""
        with self._lock:
            plan = self._plan(device_id)
            plan.drop_count, plan.drop_probability = count, probability

    def corrupt_replies(self, device_id: int, count: int = 0, probability: float = 0.0) -> None:
        """Send the next ``count`` replies with a wrong checksum/CRC, later ones with ``probability``."""
        with self._lock:
            plan = self._plan(device_id)
            plan.corrupt_count, plan.corrupt_probability = count, probability

    def remove(self, device_id: int) -> None:
        """Take the device off the bus (unplugged or unpowered): it neither acts nor replies."""
        with self._lock:
            self._plan(device_id).missing = True

    def restore(self, device_id: int) -> None:
        """Put a removed or silenced device back."""
        with self._lock:
            plan = self._plan(device_id)
            plan.missing, plan.silent_after = False, None

    def silence_after(self, device_id: int, packets: int) -> None:
        """The device handles ``packets`` more instructions addressed to it, then goes off the bus."""
        with self._lock:
            self._plan(device_id).silent_after = packets

    def set_alarms(self, device_id: int, *alarms: str, after: int = 0) -> None:
        """Raise hardware alarms (``"overload"``, ``"overheating"``, ``"input_voltage"``); none clears them.

        ``after``: the device handles that many more instructions addressed to it first (a fault mid-run
        at a point that does not depend on wall time).
        """
        unknown = set(alarms) - ALARMS
        if unknown:
            raise ValueError(f"servo {device_id}: unknown alarm(s) {sorted(unknown)}; known: {sorted(ALARMS)}")
        with self._lock:
            plan = self._plan(device_id)
            if after > 0:
                plan.alarms_after = (after, frozenset(alarms))
            else:
                plan.alarms, plan.alarms_after = frozenset(alarms), None

    def flag_errors(self, device_id: int, *names: str) -> None:
        """Every later reply of ``device_id`` carries these error flags (:data:`ERROR_FLAGS`); none clears them."""
        unknown = set(names) - set(ERROR_FLAGS[1] + ERROR_FLAGS[2])
        if unknown:
            raise ValueError(f"servo {device_id}: unknown error flag(s) {sorted(unknown)}")
        with self._lock:
            self._plan(device_id).error_flags = tuple(names)

    def encoder_jump(self, device_id: int, counts: int) -> None:
        """The present position of ``device_id`` reads ``counts`` raw units further off from now on."""
        with self._lock:
            self._plan(device_id).encoder_offset += int(counts)

    def apply(self, fault: Fault, devices: list[int]) -> None:
        """Inject a parsed ``fault`` now; ``devices`` are the chain's ids (``bus_off`` silences them all)."""
        if fault.kind == "bus_off":
            for device_id in devices:
                self.remove(device_id)
        elif fault.kind == "silent":
            self.remove(fault.device)
        elif fault.kind == "drop":
            self.drop_replies(fault.device, probability=fault.rate)
        elif fault.kind == "checksum":
            self.corrupt_replies(fault.device, probability=fault.rate)
        elif fault.kind == "error":
            self.flag_errors(fault.device, *fault.names)
        elif fault.kind == "alarm":
            self.set_alarms(fault.device, *fault.names)
        else:
            self.encoder_jump(fault.device, fault.counts)

    def schedule(self, fault: Fault, cycle: int) -> None:
        """Inject ``fault`` at the chain's ``cycle``-th goal-position group write (0: the next instruction)."""
        with self._lock:
            self._scheduled.append((cycle, fault))
            self._scheduled.sort(key=lambda item: item[0])

    def clear(self) -> None:
        """Remove every fault."""
        with self._lock:
            self._plans.clear()
            self._scheduled.clear()

    # -- queried by the emulator thread ---------------------------------------------------

    def present(self, device_id: int) -> bool:
        """True if the device is on the bus; counts one instruction toward :meth:`silence_after`."""
        with self._lock:
            plan = self._plans.get(device_id)
            if plan is None:
                return True
            if plan.missing:
                return False
            if plan.silent_after is not None:
                if plan.silent_after <= 0:
                    plan.missing = True
                    return False
                plan.silent_after -= 1
            return True

    def alarms(self, device_id: int) -> frozenset[str]:
        """Alarms in force on the device (asked once per instruction it handles)."""
        with self._lock:
            plan = self._plans.get(device_id)
            if plan is None:
                return frozenset()
            if plan.alarms_after is not None:
                left, alarms = plan.alarms_after
                if left <= 0:
                    plan.alarms, plan.alarms_after = alarms, None
                else:
                    plan.alarms_after = (left - 1, alarms)
            return plan.alarms

    def due(self, cycle: int) -> list[Fault]:
        """The scheduled faults whose cycle has come (removed from the schedule)."""
        if not self._scheduled:  # the common case, asked per instruction: no lock needed to see an empty list
            return []
        with self._lock:
            due = [fault for at, fault in self._scheduled if at <= cycle]
            self._scheduled = [(at, fault) for at, fault in self._scheduled if at > cycle]
            return due

    def error_flags(self, device_id: int) -> tuple[str, ...]:
        """Error flags every reply of the device carries."""
        with self._lock:
            plan = self._plans.get(device_id)
            return plan.error_flags if plan is not None else ()

    def encoder_offset(self, device_id: int) -> int:
        """Raw counts the device's present position is off."""
        with self._lock:
            plan = self._plans.get(device_id)
            return plan.encoder_offset if plan is not None else 0

    def fate(self, device_id: int) -> ReplyFate:
        """What happens to the device's next reply."""
        with self._lock:
            plan = self._plans.get(device_id)
            if plan is None:
                return ReplyFate.SEND
            if plan.drop_count > 0:
                plan.drop_count -= 1
                return ReplyFate.DROP
            if plan.corrupt_count > 0:
                plan.corrupt_count -= 1
                return ReplyFate.CORRUPT
            if plan.drop_probability and self._rng.random() < plan.drop_probability:
                return ReplyFate.DROP
            if plan.corrupt_probability and self._rng.random() < plan.corrupt_probability:
                return ReplyFate.CORRUPT
            return ReplyFate.SEND
