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

import inspect
import re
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


def summary_line(doc: str | None) -> str:
    """The first paragraph of a docstring as one line, without reST markup (``x`` → x)."""
    paragraph = " ".join(inspect.cleandoc(doc or "").split("\n\n")[0].split())
    return re.sub(r":\w+:`~?([^`]+)`|``([^`]+)``", lambda m: m.group(1) or m.group(2), paragraph)


def description(obj: Any) -> str:
    """One line saying what a plugin is: its ``description``, else its docstring's summary.

    A function (an emulator's ``main``) documents how it is called, and a class
    docstring may defer to its module (``see the module docstring``): both take
    the module docstring's summary instead, without its leading ``name:`` label.
    """
    text = getattr(obj, "description", None)
    if isinstance(text, str) and text:
        return text
    own = summary_line(getattr(obj, "__doc__", None))
    if own and inspect.isclass(obj) and "module docstring" not in own:
        return own
    module = inspect.getmodule(obj)
    from_module = re.sub(r"^[^:]{1,60}: ", "", summary_line(module.__doc__ if module else None))
    text = from_module or own
    return text[:1].upper() + text[1:]


def describe(kind: str) -> list[tuple[str, str, str]]:
    """(name, source module, one-line description) of every plugin of ``kind``."""
    rows = []
    for name, ep in sorted(available(kind).items()):
        try:
            text = description(ep.load())
        except Exception as exc:
            text = f"(failed to load: {exc})"
        rows.append((name, ep.value, text))
    return rows
