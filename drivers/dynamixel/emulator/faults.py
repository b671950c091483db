"""Fault injection for the emulated servo chain.

Tests call these methods from their own thread while the emulator runs; the
emulator thread asks, per device and packet, whether the device is there,
which alarms it has and what happens to its reply. Counted faults
(``count=N``) apply to the next N replies; probabilistic ones draw from a
seeded generator so a failing test can be replayed.
"""

from __future__ import annotations

import enum
import random
import threading
from dataclasses import dataclass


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


_ALARMS = frozenset({"overload", "overheating", "input_voltage"})


class FaultInjector:
    """Thread-safe fault plans per device id.

    Args:
        seed: seed of the generator behind probabilistic faults.
    """

    def __init__(self, seed: int = 0):
        self._plans: dict[int, _Plan] = {}
        self._lock = threading.Lock()
        self._rng = random.Random(seed)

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
        unknown = set(alarms) - _ALARMS
        if unknown:
            raise ValueError(f"servo {device_id}: unknown alarm(s) {sorted(unknown)}; known: {sorted(_ALARMS)}")
        with self._lock:
            plan = self._plan(device_id)
            if after > 0:
                plan.alarms_after = (after, frozenset(alarms))
            else:
                plan.alarms, plan.alarms_after = frozenset(alarms), None

    def clear(self) -> None:
        """Remove every fault."""
        with self._lock:
            self._plans.clear()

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
