"""Counters of a Dynamixel bus, and how late its replies came (read by the allowance and by faults).

:class:`Lateness` keeps how late each complete transaction was past its wire time; a missing
reply's error quotes it, and the adaptive reply allowance of :mod:`.transactions` follows its
99th percentile.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


@dataclass
class Lateness:
    """How late complete transactions were: last reply byte in, minus the wire time's end [s].

    Attributes:
        worst: the largest lateness seen.
        recent: the latest :data:`LATENESS_WINDOW` values.
    """

    worst: float = 0.0
    recent: deque = field(default_factory=lambda: deque(maxlen=LATENESS_WINDOW))
    _p99: float | None = field(default=None, repr=False)
    _added: int = field(default=0, repr=False)  # additions since _p99 was computed

    def add(self, late: float) -> None:
        """Record one transaction's lateness [s] (a reply cannot be early: rounding below 0 counts as 0)."""
        late = max(late, 0.0)
        self.recent.append(late)
        self._added += 1
        if late > self.worst:
            self.worst = late

    def p99(self) -> float:
        """99th percentile of :attr:`recent` [s] (0 before any); recomputed every :data:`P99_EVERY` additions."""
        if self._p99 is None or self._added >= P99_EVERY:
            ordered = sorted(self.recent)
            self._p99 = ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))] if ordered else 0.0
            self._added = 0
        return self._p99

    def describe(self) -> str:
        """``"replies so far came up to 2.10 ms late, 99 % within 0.80 ms (1024 transactions)"``."""
        if not self.recent:
            return "no transaction completed before"
        return (f"replies so far came up to {self.worst * 1e3:.2f} ms late, 99 % within {self.p99() * 1e3:.2f} ms "
                f"(last {len(self.recent)} transactions)")


#: Transactions whose lateness :class:`Lateness` keeps for its percentile.
LATENESS_WINDOW = 1024
#: Additions after which :meth:`Lateness.p99` sorts its window again.
P99_EVERY = 32


@dataclass
class BusStats:
    """Counters since the bus opened (for ``Driver.metrics``)."""

    transactions: int = 0
    retries: int = 0
    timeouts: int = 0
    corrupt: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0
    lateness: Lateness = field(default_factory=Lateness)
