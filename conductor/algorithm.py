"""The algorithm contract: modules that read and write named state variables.

An algorithm declares the variables it reads and writes (names or glob
patterns) and any new variables it owns. :meth:`Algorithm.bind` resolves them
against the run's schema, so a platform that lacks one fails at start with an
error naming the variable and the platform. Algorithms never import a driver.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from conductor.errors import StateError
from conductor.platform import Platform
from conductor.state import Schema, State, Variable


class Algorithm(abc.ABC):
    """Base class of every algorithm plugin.

    Attributes:
        reads: variable names or patterns read each tick.
        writes: variable names or patterns written each tick.
        finite: True for algorithms with a task that ends (a walk); the run stops
            early once every finite algorithm is :meth:`done`.
    """

    #: Registry name, e.g. ``"posture"``.
    name: ClassVar[str]
    reads: Sequence[str] = ()
    writes: Sequence[str] = ()
    finite: bool = False

    def __init__(self, platform: Platform):
        self.platform = platform

    def outputs(self) -> list[Variable]:
        """New variables this algorithm owns (added to the schema)."""
        return []

    def bind(self, schema: Schema) -> None:
        """Resolve :attr:`reads` and :attr:`writes`; raise naming a missing variable."""
        try:
            self.read_index: np.ndarray = schema.resolve(list(self.reads))
            self.write_index: np.ndarray = schema.resolve(list(self.writes))
        except StateError as exc:
            raise StateError(f"algorithm {self.name}: {exc}") from None

    def start(self, state: State) -> None:  # noqa: B027 - optional hook, empty by default
        """Called once after the driver is active and the first read is in ``state``."""

    @abc.abstractmethod
    def step(self, state: State) -> None:
        """One tick: read ``state``, write the declared outputs. ``state['time']`` is run time."""

    def done(self) -> bool:
        """True when the algorithm's task has finished (ends the run early)."""
        return False

    def expected_duration(self) -> float | None:
        """How long a finite algorithm's task takes [s] (the progress line counts to it); None if unknown."""
        return None

    def close(self) -> None:  # noqa: B027 - optional hook, empty by default
        """Release resources (sessions, threads) at the end of the run, on every exit path."""

    def metrics(self) -> dict[str, Any]:
        """Figures for ``summary.json``."""
        return {}
