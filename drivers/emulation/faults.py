"""The text form both emulators' command-line faults share: ``SPEC[@CYCLE]``.

``SPEC`` is a fault of the emulator's tier (``silent:JMC3``, ``silent:6``, ...);
``CYCLE`` the control cycle from which it holds: for the Hubo boards a
reference cycle, for a Dynamixel chain a goal-position SYNC_WRITE (both one
control period of the driver). Without ``@CYCLE`` the fault holds from the start.
"""

from __future__ import annotations


def split_schedule(spec: str) -> tuple[str, int]:
    """``"SPEC@CYCLE"`` → (``"SPEC"``, cycle); cycle 0 without ``@``. ``ValueError`` names a bad cycle."""
    text, _, cycle = spec.partition("@")
    try:
        at = int(cycle) if cycle else 0
    except ValueError:
        raise ValueError(f"fault {spec!r}: cycle {cycle!r} is not an integer") from None
    if at < 0:
        raise ValueError(f"fault {spec!r}: cycle {at} is negative")
    return text, at
