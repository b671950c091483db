"""Plugin registry over Python entry points.

Platforms, drivers, algorithms and emulators are found through entry-point
groups, so a third-party package adds one by declaring it in its own metadata,
without editing Conductor. Conductor's built-ins register the same way (see
``setup.cfg``). Groups:

- ``conductor.platforms``: name → a :class:`~conductor.platform.Platform` object
- ``conductor.drivers``: name → a :class:`~conductor.driver.Driver` subclass
- ``conductor.algorithms``: name → an :class:`~conductor.algorithm.Algorithm` subclass
- ``conductor.emulators``: name → ``main(argv) -> int`` for ``conductor emulate NAME``
"""

from __future__ import annotations

from importlib.metadata import EntryPoint, entry_points
from typing import Any

from conductor.errors import PluginError

GROUPS = {
    "platform": "conductor.platforms",
    "driver": "conductor.drivers",
    "algorithm": "conductor.algorithms",
    "emulator": "conductor.emulators",
}


def available(kind: str) -> dict[str, EntryPoint]:
    """Entry points of one kind (``platform``, ``driver``, ``algorithm``, ``emulator``) by name."""
    return {ep.name: ep for ep in entry_points(group=GROUPS[kind])}


def load(kind: str, name: str) -> Any:
    """Load the plugin ``name`` of ``kind``.

    Raises:
        PluginError: the name is unknown (the message lists the known ones) or
            the plugin failed to import.
    """
    eps = available(kind)
    if name not in eps:
        known = ", ".join(sorted(eps)) or "none installed"
        raise PluginError(f"unknown {kind} {name!r} (known: {known})")
    try:
        return eps[name].load()
    except Exception as exc:  # a broken third-party plugin must not look like "unknown"
        raise PluginError(f"{kind} {name!r} ({eps[name].value}) failed to load: {exc}") from exc


def describe(kind: str) -> list[tuple[str, str, str]]:
    """(name, source module, one-line description) of every plugin of ``kind``."""
    rows = []
    for name, ep in sorted(available(kind).items()):
        try:
            obj = ep.load()
            text = getattr(obj, "description", None) or (obj.__doc__ or "").strip().splitlines()[0]
        except Exception as exc:
            text = f"(failed to load: {exc})"
        rows.append((name, ep.value, text))
    return rows
