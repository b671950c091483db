"""A motion-capture stand-in: marker positions with noise, at a frame rate, after a latency (thesis §6.7).

The thesis's peg-in-hole task (Fig. 6.21–6.22) located the robot, the pipe and
the bar with a motion-capture system. :class:`PoseFeed` plays that system: at
``rate`` frames per second it samples each marker, adds Gaussian noise of
``noise`` metres per axis (one seeded generator, so a run is repeatable), and
publishes a frame ``latency`` seconds after it was taken as
``mocap.<marker>.x/y/z``. Until the first frame arrives the outputs are NaN.

A marker is either a moving body, given as the prefix of three state
variables (``truth.peg.tip`` → ``truth.peg.tip.x/y/z``, which a simulator
fills), or a fixed point (a static fixture such as the hole). On a real robot
a motion-capture client would write the same ``mocap.*`` variables.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor_algorithms.ranges import check_ranges


@dataclass
class PoseFeedParams:
    """The motion-capture system's imperfections.

    Attributes:
        noise: standard deviation of each coordinate [m].
        latency: delay from a frame's sampling to its publication [s].
        rate: frames per second [Hz].
        seed: seed of the noise.
    """

    noise: float = field(default=0.001, metadata={"min": 0.0, "max": 0.1})
    latency: float = field(default=0.02, metadata={"min": 0.0, "max": 2.0})
    rate: float = field(default=100.0, metadata={"min": 1.0, "max": 10000.0})
    seed: int = field(default=0, metadata={"min": 0, "max": 2**31 - 1})

    def __post_init__(self) -> None:
        check_ranges(self)


class PoseFeed(Algorithm):
    """Publish ``mocap.<marker>.x/y/z`` (see the module docstring).

    Args:
        platform: the robot.
        markers: marker name → state-variable prefix of a moving body, or a fixed (x, y, z) [m].
        params: noise, latency, rate and seed.
        rate: control rate [Hz]; the platform's by default.
    """

    name = "pose_feed"

    def __init__(self, platform: Platform, markers: Mapping[str, str | Sequence[float]],
                 params: PoseFeedParams | None = None, rate: float | None = None):
        super().__init__(platform)
        if not markers:
            raise ValueError("pose_feed: no markers")
        self.params = params or PoseFeedParams()
        self.dt = 1.0 / (rate or platform.control_rate)
        self.sources = {name: src for name, src in markers.items() if isinstance(src, str)}
        self.fixed = {name: np.asarray(src, dtype=float) for name, src in markers.items() if not isinstance(src, str)}
        self.names = list(markers)
        self.reads = ("time",) + tuple(f"{src}.[xyz]" for src in self.sources.values())
        self.writes = {name: tuple(f"mocap.{name}.{a}" for a in "xyz") for name in self.names}
        self._rng = np.random.default_rng(self.params.seed)
        self._pending: collections.deque[tuple[float, np.ndarray]] = collections.deque()
        self._published = np.full((len(self.names), 3), np.nan)
        self._next_frame = 0.0
        self.frames = 0
        """Frames sampled so far."""

    def outputs(self) -> list[Variable]:
        """Each marker's published position."""
        return [Variable(f"mocap.{name}.{a}", "m", "motion-capture marker, world frame") for name in self.names
                for a in "xyz"]

    def _sample(self, state: State) -> np.ndarray:
        truth = np.array([np.asarray(state.view(f"{self.sources[n]}.[xyz]"), dtype=float) if n in self.sources
                          else self.fixed[n] for n in self.names])
        return truth + self._rng.normal(0.0, self.params.noise, truth.shape)

    def step(self, state: State) -> None:
        """Sample when a frame is due, publish the frames whose latency has passed."""
        now = state["time"]
        if now + 1e-9 >= self._next_frame:
            self._pending.append((now, self._sample(state)))
            self.frames += 1
            self._next_frame += 1.0 / self.params.rate
            if self._next_frame <= now:  # the control loop is slower than the frame rate
                self._next_frame = now + 1.0 / self.params.rate
        while self._pending and self._pending[0][0] + self.params.latency <= now + 1e-9:
            self._published = self._pending.popleft()[1]
        for i, name in enumerate(self.names):
            self.output(name).write(state, self._published[i])

    def metrics(self) -> dict:
        """Frames sampled and the settings."""
        p = self.params
        return {"frames": self.frames, "noise_m": p.noise, "latency_s": p.latency, "rate_hz": p.rate,
                "seed": p.seed, "latency_ticks": math.ceil(p.latency / self.dt - 1e-9)}
