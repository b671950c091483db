"""The algorithm contract: modules that read and write named state variables.

An algorithm declares the variables it reads and writes (names or glob
patterns) and any new variables it owns. :meth:`Algorithm.bind` resolves them
against the run's schema, so a platform that lacks one fails at start with an
error naming the variable and the platform. Algorithms never import a driver.

Outputs are addressed by name, never by position in one concatenated vector:
``writes`` declares output *groups*, ``bind`` resolves each group once into an
:class:`Output`, and ``step()`` assigns each group on its own
(``self.output("legs").write(state, joints)``). A group's values follow the
order of its declaration, so reordering ``writes`` cannot scramble an output,
and a write of the wrong length raises naming the algorithm and the group.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from conductor.errors import StateError
from conductor.platform import Platform
from conductor.state import Schema, State, Variable

if TYPE_CHECKING:
    from conductor.camera import Frame


@dataclass(frozen=True)
class Output:
    """One declared output group, resolved against the run's schema by :meth:`Algorithm.bind`.

    Attributes:
        algorithm: name of the algorithm that writes it (named in errors).
        group: the group's name.
        names: its variables, in the order :meth:`write` takes the values: a pattern's
            matches in schema order (``joint.*.ref``: the platform's joint order).
        index: where they sit in the state: a slice when contiguous, else indices.
    """

    algorithm: str
    group: str
    names: tuple[str, ...]
    index: slice | np.ndarray

    def write(self, state: State, values: Sequence[float] | np.ndarray | float) -> None:
        """Assign ``values`` (one per name; a number for a one-variable group).

        Raises:
            StateError: the number of values is not the group's, naming the algorithm and group.
        """
        count = 1 if isinstance(values, (float, int, np.generic)) else len(values)
        if count != len(self.names):
            raise StateError(f"algorithm {self.algorithm}: output {self.group!r} takes {len(self.names)} values "
                             f"({', '.join(self.names)}), got {count}")
        state.values[self.index] = values


class Algorithm(abc.ABC):
    """Base class of every algorithm plugin.

    Attributes:
        reads: variable names or patterns read each tick.
        writes: output groups written each tick: a mapping of group name to its variable
            names or patterns (in the order the values are written), or a sequence of names
            or patterns, each a group of its own named by itself.
        finite: True for algorithms with a task that ends (a walk); the run stops
            early once every finite algorithm is :meth:`done`.
        reads_images: cameras whose frames this algorithm reads (:mod:`conductor.camera`).
        frames: camera name → latest :class:`~conductor.camera.Frame`, filled by the run's
            camera feed for an algorithm with :attr:`reads_images`; no entry before the first frame.
    """

    #: Registry name, e.g. ``"posture"``.
    name: ClassVar[str]
    reads: Sequence[str] = ()
    writes: Mapping[str, str | Sequence[str]] | Sequence[str] = ()
    finite: bool = False
    reads_images: Sequence[str] = ()
    frames: Mapping[str, Frame] = MappingProxyType({})

    def __init__(self, platform: Platform):
        self.platform = platform

    def outputs(self) -> list[Variable]:
        """New variables this algorithm owns (added to the schema)."""
        return []

    def bind(self, schema: Schema) -> None:
        """Resolve :attr:`reads` and every group of :attr:`writes`; raise naming a missing variable."""
        groups = self.writes if isinstance(self.writes, Mapping) else {w: w for w in self.writes}
        try:
            self.read_index: np.ndarray = schema.resolve(list(self.reads))
            self._outputs = {group: _resolve(self.name, group, [patterns] if isinstance(patterns, str)
                                             else list(patterns), schema)
                             for group, patterns in groups.items()}
        except StateError as exc:
            raise StateError(f"algorithm {self.name}: {exc}") from None

    def output(self, group: str) -> Output:
        """The bound output group ``group``.

        Raises:
            StateError: before :meth:`bind`, or no such group (naming the algorithm and its groups).
        """
        try:
            return self._outputs[group]
        except AttributeError:
            raise StateError(f"algorithm {self.name}: output {group!r} used before bind()") from None
        except KeyError:
            raise StateError(f"algorithm {self.name}: no output group {group!r} "
                             f"(declared: {', '.join(self._outputs)})") from None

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


def _resolve(algorithm: str, group: str, patterns: list[str], schema: Schema) -> Output:
    index = schema.resolve(patterns)
    contiguous = len(index) > 0 and bool(np.all(np.diff(index) == 1))
    where = slice(int(index[0]), int(index[-1]) + 1) if contiguous else index
    names = schema.names
    return Output(algorithm, group, tuple(names[i] for i in index), where)
