"""Loop clocks and per-tick timing statistics.

Two clocks drive the fixed-rate loop:

- :class:`WallClock` sleeps until each tick's deadline (real time);
- :class:`LockstepClock` never sleeps: simulated time advances one period per
  tick, as fast as the machine allows.

:class:`TickTimer` measures every tick's period, lateness and stage durations,
and writes them into ``loop.*`` state variables so they are logged like any
other signal. :func:`slow_loop_warning` says when a wall-clock run fell short of
its rate: below :data:`MIN_RATE_SHARE` of the target, or more than
:data:`MAX_OVERRUN_SHARE` of its ticks over their period. Such a run still
completes (the robot was commanded at every tick it ran, each command checked),
but its figures were not taken at the rate the config asked for, so the console
and ``summary.json`` say so.
"""

from __future__ import annotations

import time
from array import array
from collections.abc import Sequence

import numpy as np

from conductor.state import State, Variable

#: A wall-clock run achieving less than this share of its target rate is reported as slow.
MIN_RATE_SHARE = 0.95
#: A wall-clock run with more than this share of ticks over their period is reported as slow.
MAX_OVERRUN_SHARE = 0.01


class LockstepClock:
    """Simulated time: tick k starts at k·period; :meth:`wait` returns at once."""

    lockstep = True

    def __init__(self, period: float):
        self.period = period
        self.rephased = 0

    def wait(self, tick: int) -> float:
        """Lateness of tick ``tick`` [s] (always 0)."""
        return 0.0


class WallClock:
    """Real time: tick k is due at start + k·period.

    A tick that starts more than one period late re-phases the schedule (later
    ticks are due one period after it) instead of running the missed ticks in a
    burst: a robot must never receive commands faster than the control rate.
    :attr:`rephased` counts those events.
    """

    lockstep = False

    def __init__(self, period: float):
        self.period = period
        self.start = time.perf_counter()
        self.rephased = 0

    def wait(self, tick: int) -> float:
        """Sleep until tick ``tick`` is due; return how late it started [s]."""
        due = self.start + tick * self.period
        now = time.perf_counter()
        if due - now > 2e-4:
            time.sleep(due - now - 1e-4)
        while (now := time.perf_counter()) < due:  # spin the last 100 µs for precision
            pass
        late = now - due
        if late > self.period:
            self.start += late
            self.rephased += 1
        return late


def timing_variables(stages: Sequence[str]) -> list[Variable]:
    """``loop.*`` variables: period, lateness, overrun flag, stop request and one per stage."""
    return [
        Variable("loop.period", "s", "measured time since the previous tick started"),
        Variable("loop.lateness", "s", "start time minus due time"),
        Variable("loop.overrun", "1", "1 when the tick's work exceeded the period"),
        Variable("loop.stop", "1", "stop request seen at the end of the tick: 0 none, 1 SIGINT, "
                 "2 SIGTERM/SIGHUP, 3 e-stop (conductor.stopping.STOP_CODES)"),
        *(Variable(f"loop.stage.{s}", "s", f"duration of stage {s}") for s in stages),
    ]


class TickTimer:
    """Collects stage durations of the current tick and the run's statistics.

    Every tick's figures are kept for the percentiles of :meth:`summary`, as C doubles
    (``array("d")``: 8 B a value, a quarter of a list of floats): at 1 kHz with five stages
    that is 64 KiB per second of run, the memory a long wall-clock run grows by
    (``bench/soak.py``).
    """

    def __init__(self, stages: Sequence[str], period: float):
        self.stages = list(stages)
        self.period = period
        self.periods = array("d")
        self.lateness = array("d")
        self.work = array("d")
        self.stage_times: dict[str, array] = {s: array("d") for s in self.stages}
        self._published = [(s, f"loop.stage.{s}", self.stage_times[s]) for s in self.stages]  # named once
        self._tick_start: float | None = None
        self._mark = 0.0
        self._current: dict[str, float] = {}

    def begin(self, lateness: float) -> None:
        """Mark the start of a tick."""
        now = time.perf_counter()
        if self._tick_start is not None:
            self.periods.append(now - self._tick_start)
        self._tick_start = self._mark = now
        self.lateness.append(lateness)
        self._current = {}

    def lap(self, stage: str) -> None:
        """Close the stage ``stage`` (time since the previous lap or begin)."""
        now = time.perf_counter()
        self._current[stage] = self._current.get(stage, 0.0) + now - self._mark
        self._mark = now

    def end(self, state: State) -> None:
        """Close the tick and publish its figures into ``loop.*`` variables."""
        work = time.perf_counter() - self._tick_start
        self.work.append(work)
        for s, variable, times in self._published:
            v = self._current.get(s, 0.0)
            times.append(v)
            state[variable] = v
        state["loop.period"] = self.periods[-1] if self.periods else np.nan
        state["loop.lateness"] = self.lateness[-1]
        state["loop.overrun"] = float(work > self.period)

    def summary(self) -> dict:
        """Achieved rate, period/lateness percentiles [ms], overruns and per-stage means/p99 [ms]."""

        def ms(values: Sequence[float], q: float) -> float:
            return round(float(np.percentile(values, q)) * 1e3, 4) if values else float("nan")

        total = sum(self.periods)
        achieved = len(self.periods) / total if total > 0 else None
        overruns = int(sum(w > self.period for w in self.work))
        return {
            "ticks": len(self.work),
            "target_rate_hz": round(1.0 / self.period, 3),
            "achieved_rate_hz": round(achieved, 3) if achieved else None,
            "rate_share": round(achieved * self.period, 4) if achieved else None,
            "overrun_share": round(overruns / len(self.work), 4) if self.work else None,
            "period_ms": {"p50": ms(self.periods, 50), "p99": ms(self.periods, 99)},
            "lateness_ms": {"p50": ms(self.lateness, 50), "p99": ms(self.lateness, 99),
                            "max": ms(self.lateness, 100)},
            "overruns": overruns,
            "work_ms": {"p50": ms(self.work, 50), "p99": ms(self.work, 99)},
            "stages_ms": {s: {"mean": round(float(np.mean(v)) * 1e3, 4) if v else None, "p99": ms(v, 99)}
                          for s, v in self.stage_times.items()},
        }


def slow_loop_warning(loop: dict) -> str | None:
    """The warning for a wall-clock run's :meth:`TickTimer.summary` that fell short of its rate, else None."""
    share, overruns = loop.get("rate_share"), loop.get("overrun_share")
    slow = share is not None and share < MIN_RATE_SHARE
    late = overruns is not None and overruns > MAX_OVERRUN_SHARE
    if not (slow or late):
        return None
    return (f"the loop ran at {loop['achieved_rate_hz']} Hz of its {loop['target_rate_hz']} Hz target "
            f"({100 * share:.1f} %, threshold {100 * MIN_RATE_SHARE:.0f} %) and {100 * overruns:.1f} % of ticks "
            f"overran their period (threshold {100 * MAX_OVERRUN_SHARE:.0f} %): figures were not taken at the "
            "configured rate")
