"""Config paths as ``--set`` writes them, plus list indices: ``world.pushes[0].force[1]``.

A campaign sweeps values over paths into a run config's raw data. The syntax is
``conductor run --set``'s (dotted keys, values parsed as YAML by
:func:`conductor.config.parse_override`) with one addition: ``[i]`` after a key
indexes a list, so a sweep can reach the items of ``world.pushes``. Indexing
one past the end appends (``pushes[0]`` on a config without pushes creates the
first one); further is an error naming the path.
"""

from __future__ import annotations

import re
from typing import Any

from conductor.config import parse_override
from conductor.errors import ConfigError

#: One dotted part: a key, then any number of ``[index]`` suffixes.
_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_-]*)((?:\[\d+\])*)$")

Key = str | int


def parse_path(path: str) -> tuple[Key, ...]:
    """``"world.pushes[0].force"`` → ``("world", "pushes", 0, "force")``.

    Raises:
        ConfigError: ``"<path>: ..."`` naming the malformed part.
    """
    keys: list[Key] = []
    for part in path.split("."):
        match = _PART.match(part.strip())
        if match is None:
            raise ConfigError(f"{path}: {part!r} is not a key or key[index]")
        keys.append(match.group(1))
        keys.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return tuple(keys)


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` in raw config ``data`` to ``value``, creating mappings (and a list's next item) as needed."""
    keys = parse_path(path)
    node: Any = data
    for key, child_key in zip(keys[:-1], keys[1:]):
        _open(node, key, path)
        if node[key] is None:
            node[key] = [] if isinstance(child_key, int) else {}
        node = node[key]
    _open(node, keys[-1], path)
    node[keys[-1]] = value


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"script.stride=0.04"`` → (``"script.stride"``, ``0.04``): the value parses as ``--set`` parses it."""
    keys, value = parse_override(text)
    path = ".".join(keys)
    parse_path(path)
    return path, value


def _open(node: Any, key: Key, path: str) -> None:
    """Make ``node[key]`` assignable: a mapping's key, a list's index or the list's next item (``None``)."""
    if isinstance(key, int):
        if not isinstance(node, list):
            raise ConfigError(f"{path}: [{key}] indexes something that is not a list")
        if key > len(node):
            raise ConfigError(f"{path}: index {key} is beyond the list's {len(node)} items")
        if key == len(node):
            node.append(None)
    elif not isinstance(node, dict):
        raise ConfigError(f"{path}: {key} is under something that is not a mapping")
    else:
        node.setdefault(key, None)
