"""Build typed dataclasses from plain YAML data, rejecting what does not fit.

Drake-style: configuration is plain dataclasses; :func:`from_data` applies a
mapping to one, checking types, ranges (``field(metadata={"min": .., "max": ..})``)
and unknown keys. Errors carry the dotted path of the offending field.

Numbers must be finite: YAML's ``.nan`` and ``.inf`` are rejected in every
numeric field (in lists and mapping values too), since a NaN compares false with
every range limit and would slip through them. A field that means something by
them says so with ``metadata={"allow_nonfinite": True}``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, Literal, get_args, get_origin

from conductor.errors import ConfigError


def from_data(cls: type, data: Any, path: str = "") -> Any:
    """Return an instance of dataclass ``cls`` built from mapping ``data``.

    Raises:
        ConfigError: ``"<path>: <what was wrong>"``, e.g. ``"loop.rate: expected a number, got 'fast'"``.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path or '<root>'}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{_join(path, unknown[0])}: unknown key (allowed: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], _join(path, name), f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{_join(path, name)}: required field is missing")
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{path or '<root>'}: {exc}") from None


def to_data(obj: Any) -> Any:
    """Plain (YAML/JSON-ready) data of a dataclass instance."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_data(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_data(v) for k, v in obj.items()}
    return obj


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _convert(hint: Any, value: Any, path: str, meta: Any = None) -> Any:
    origin = get_origin(hint)
    if origin is Literal:
        choices = get_args(hint)
        if value not in choices:
            raise ConfigError(f"{path}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(hint) if a is not type(None)]
        if value is None and len(args) < len(get_args(hint)):
            return None
        return _convert(args[0], value, path, meta)
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path}: expected a list, got {value!r}")
        (item,) = get_args(hint)[:1] or (Any,)
        return [_convert(item, v, f"{path}[{i}]", meta) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping, got {value!r}")
        item = (get_args(hint) or (Any, Any))[1]
        return {k: _convert(item, v, f"{path}.{k}", meta) for k, v in value.items()}
    if dataclasses.is_dataclass(hint):
        return from_data(hint, value, path)
    if hint is Any:
        return value
    return _scalar(hint, value, path, meta or {})


def _scalar(hint: type, value: Any, path: str, meta: Any) -> Any:
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if hint in (int, float):
        ok = isinstance(value, int) if hint is int else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok:
            raise ConfigError(f"{path}: expected {'an integer' if hint is int else 'a number'}, got {value!r}")
        try:
            value = hint(value)
        except OverflowError:  # an integer beyond float range
            raise ConfigError(f"{path}: expected a finite number, got {value!r}") from None
        if not math.isfinite(value):
            if meta.get("allow_nonfinite"):
                return value
            raise ConfigError(f"{path}: expected a finite number, got {value!r}")
        lo, hi = meta.get("min"), meta.get("max")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ConfigError(f"{path}: {value!r} is outside [{lo}, {hi}]")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{path}: unsupported field type {hint!r}")
