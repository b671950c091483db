"""Run the loop with a no-op algorithm: the robot holds its start pose (benchmarks, smoke tests)."""

from dataclasses import dataclass, field


@dataclass
class Params:
    """Idle parameters.

    Attributes:
        duration: run length [s].
    """

    duration: float = field(default=10.0, metadata={"min": 0.0, "max": 86400.0})


def build(ctx):
    """One no-op algorithm; references stay at the measured start pose."""
    ctx.add("noop")
    ctx.duration = ctx.params(Params).duration
