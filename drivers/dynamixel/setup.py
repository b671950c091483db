"""Configure-time set-up of a Dynamixel chain: status return levels, model numbers, return delays.

A device answers PING at every status return level, READ from level 1 and
everything (WRITE too) at level 2, the factory default. :func:`read_levels`
reads each device's level; a device that answers PING but no READ is at
level 0, where the driver can never read it: :func:`raise_levels` sets it to
2 when the driver is allowed to (an option), else the driver refuses it by id.
The bus then knows which devices answer WRITEs (:meth:`~.transactions.Transactions.set_level`).

:func:`set_return_delays` writes the wanted Return Delay Time where a device
differs (a factory RX-28 has 250, i.e. 500 µs) and reads it back, since a
device at level 1 does not acknowledge the write; one that keeps another value
is refused by id. Until then the bus's deadlines allow the longest return
delay a device can have (:data:`MAX_RETURN_DELAY`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from .bus import DynamixelBus
from .control_table import ControlTable
from .errors import DynamixelError, NoReplyError, servos
from .models import RETURN_DELAY_UNIT

#: Longest Return Delay Time a device can be set to (register value 254) [s].
MAX_RETURN_DELAY = 254 * RETURN_DELAY_UNIT
#: Status return level the driver sets on a device found at level 0 (when allowed).
FULL_LEVEL = 2


def read_levels(bus: DynamixelBus, tables: Mapping[int, ControlTable]) -> dict[int, int]:
    """Each device's status return level: its register, or 0 when it answers PING but no READ."""
    levels = {}
    for device_id, table in tables.items():
        reg = table["status_return_level"]
        try:
            levels[device_id] = bus.read(device_id, reg.address, 1)[0]
        except NoReplyError:
            levels[device_id] = 0
        bus.set_level(device_id, levels[device_id])
    return levels


def raise_levels(bus: DynamixelBus, tables: Mapping[int, ControlTable], silent: Sequence[int], allowed: bool,
                 where: str) -> None:
    """Set the devices ``silent`` (level 0) to level 2 if ``allowed``, checked by a READ; else refuse them.

    ``where`` names the option that allows it, for the error's hint.

    Raises:
        DynamixelError: (kind ``setup``) naming the devices left at level 0.
    """
    if not silent:
        return
    if allowed:
        for device_id in silent:
            reg = tables[device_id]["status_return_level"]
            bus.write(device_id, reg.address, bytes((FULL_LEVEL,)))  # unanswered at level 0
            bus.set_level(device_id, FULL_LEVEL)
        still = [i for i, level in read_levels(bus, {i: tables[i] for i in silent}).items() if level != FULL_LEVEL]
        if not still:
            return
        silent = still
    addresses = sorted({f"{tables[i].model} {tables[i]['status_return_level'].address}" for i in silent})
    action = ("writing level 2 did not take" if allowed
              else f"the driver may set it to 2 with {where}=true")
    raise DynamixelError.setup(
        servos(silent), "status return level 0: it answers PING only, so its position can never be read",
        ids=silent, hint=f"the Status Return Level register ({', '.join(addresses)}): {action}, or set it to 1 "
        "or 2 with Dynamixel Wizard")


def set_return_delays(bus: DynamixelBus, tables: Mapping[int, ControlTable], delay: float) -> None:
    """Give every device the Return Delay Time ``delay`` [s] (written only where it differs), checked by a READ.

    Raises:
        DynamixelError: (kind ``setup``) naming the devices that kept another value.
    """
    want = round(delay / RETURN_DELAY_UNIT)
    kept: dict[int, int] = {}
    for device_id, table in tables.items():
        reg = table["return_delay_time"]
        if bus.read(device_id, reg.address, 1)[0] == want:
            continue
        bus.write(device_id, reg.address, bytes((want,)))
        got = bus.read(device_id, reg.address, 1)[0]
        if got != want:
            kept[device_id] = got
    if kept:
        ids = list(kept)
        got = ", ".join(f"{i}: {v * RETURN_DELAY_UNIT * 1e6:.0f} µs" for i, v in kept.items())
        raise DynamixelError.setup(
            servos(ids), f"return delay stays at {got} after writing {want * RETURN_DELAY_UNIT * 1e6:.0f} µs",
            ids=ids, hint="the Return Delay Time register (EEPROM: the RX-28's Lock register 47 must be 0; "
            "X-series: torque off), or set driver.options.return_delay_us to the servos' value")
