"""Range checks for typed parameter dataclasses.

Parameters declare their valid range once, as ``field(metadata={"min": .., "max": ..})``
(and ``"choices"`` for a string picked from a list); :func:`conductor.typed.from_data`
enforces ranges when a config is loaded and :func:`check_ranges` enforces the same
metadata when code builds the dataclass directly, so a bad value is rejected however
it arrives.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


def check_ranges(obj: Any) -> None:
    """Raise ``ValueError("<field>: ...")`` for a value outside its declared range or choices.

    Numbers must be finite and inside ``[min, max]``; a field with ``choices``
    metadata must hold one of them.
    """
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        choices = f.metadata.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(f"{f.name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if not math.isfinite(value):
            raise ValueError(f"{f.name}: expected a finite number, got {value!r}")
        lo, hi = f.metadata.get("min"), f.metadata.get("max")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ValueError(f"{f.name}: {value!r} is outside [{lo}, {hi}]")
