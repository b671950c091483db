"""The fixed-rate control loop: read → algorithms → safety → write, every tick.

One tick (see ``docs/architecture.md``)::

    clock.wait(k)          wall clock: sleep to the deadline; lockstep: no wait
    driver.read(state)     measured joints, F/T, IMU
    camera.capture         every N ticks, the cameras' frames (only when a camera is read)
    algorithm.step(state)  each algorithm in script order
    safety.apply(state)    joint.*.ref -> joint.*.cmd (NaN rejected, ramp, limits)
    safety.check_fall      tilt / base height
    driver.write(state)    send joint.*.cmd (a simulator advances one period)
    stop request           a signal or e-stop received so far -> loop.stop
    recorder.record        the tick's variables, incl. loop.* timing

Any :class:`~conductor.errors.ConductorError` stops the loop; the caller puts
the driver in its safe state and closes the recording. A stop request
(:mod:`conductor.stopping`) ends the loop after the tick that saw it, with
``reason`` ``"stop"``: the tick is complete, its row records ``loop.stop``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from conductor.algorithm import Algorithm
from conductor.camera import CameraFeed
from conductor.driver import Driver
from conductor.recording import Recorder
from conductor.safety import Safety
from conductor.state import State
from conductor.stopping import StopRequest
from conductor.timing import LockstepClock, TickTimer, WallClock


def stage_names(algorithms: Sequence[Algorithm]) -> list[str]:
    """Timing stage names: ``read``, ``alg_<name>`` per algorithm, ``safety``, ``write``."""
    names, seen = [], set()
    for a in algorithms:
        name = f"alg_{a.name}"
        while name in seen:
            name += "_"
        seen.add(name)
        names.append(name)
    return ["read", *names, "safety", "write"]


@dataclass
class LoopResult:
    """How the loop ended.

    Attributes:
        ticks: ticks completed.
        sim_time: run time reached [s].
        reason: ``"duration"``, ``"done"``, ``"max_duration"`` or ``"stop"`` (a stop request).
        rephased: wall-clock ticks that started over a period late and shifted the schedule.
        wall_time: wall time from the first tick's start to the loop's end [s].
        cpu_time: CPU time of the process (every thread: the recorder's too) over the same span [s].
    """

    ticks: int
    sim_time: float
    reason: str
    rephased: int = 0
    wall_time: float = 0.0
    cpu_time: float = 0.0


class Progress:
    """Prints run progress to stderr about once a second of wall time.

    Args:
        total: the script's expected run time [s] (``t=…/total``), None when unknown.
        enabled: print at all.
    """

    def __init__(self, total: float | None, enabled: bool):
        self.total = total
        self.enabled = enabled
        self.start = time.perf_counter()
        self.next_print = self.start + 1.0

    def update(self, sim_time: float, force: bool = False) -> None:
        """Print ``t=… s`` with the real-time factor if a second has passed."""
        now = time.perf_counter()
        if not self.enabled or (now < self.next_print and not force):
            return
        self.next_print = now + 1.0
        wall = max(now - self.start, 1e-9)
        total = f"/{self.total:.1f}" if self.total else ""
        try:
            print(f"\r  t={sim_time:7.2f}{total} s  real-time x{sim_time / wall:5.2f}", end="\n" if force else "",
                  file=sys.stderr, flush=True)
        except OSError:  # the terminal went away (SIGHUP): the run goes on to its safe stop without a progress line
            self.enabled = False


def run_loop(driver: Driver, algorithms: Sequence[Algorithm], safety: Safety, recorder: Recorder,
             state: State, timer: TickTimer, *, period: float, lockstep: bool, duration: float | None,
             max_duration: float, home_height: float, progress: bool = False,
             expected_duration: float | None = None, stop: StopRequest | None = None,
             on_tick: Callable[[int, State], None] | None = None,
             camera: CameraFeed | None = None) -> LoopResult:
    """Run ticks until ``duration`` (or every algorithm is done, ``max_duration``, or a stop request).

    The driver must be active and ``state`` must hold a first read. ``camera`` takes
    its frames right after the read (its time counts in the ``read`` stage).
    ``expected_duration`` [s] is what the progress line counts to (default: the limit).
    """
    clock = LockstepClock(period) if lockstep else WallClock(period)
    stages = timer.stages
    limit = min(duration if duration is not None else max_duration, max_duration)
    n_ticks = int(round(limit / period))
    bar = Progress(min(expected_duration, limit) if expected_duration else limit, progress)
    stop = stop or StopRequest()
    tasks = [a for a in algorithms if a.finite]
    tick = 0
    reason = "duration" if duration is not None and duration <= max_duration else "max_duration"
    if stop.code:  # requested while the driver was starting: run no tick
        n_ticks, reason = 0, "stop"
    started, cpu_started = time.perf_counter(), time.process_time()
    while tick < n_ticks:
        timer.begin(clock.wait(tick))
        state["time"] = tick * period
        driver.read(state)
        if camera is not None:
            camera.capture(tick, state)
        timer.lap("read")
        for stage, algorithm in zip(stages[1:-2], algorithms):
            algorithm.step(state)
            timer.lap(stage)
        safety.check_fall(state, home_height)
        safety.apply(state)
        timer.lap("safety")
        driver.write(state)
        timer.lap("write")
        timer.end(state)
        state["loop.stop"] = stop.code
        recorder.record(tick, state)
        if on_tick is not None:
            on_tick(tick, state)
        tick += 1
        bar.update(tick * period)
        if stop.code:
            reason = "stop"
            break
        if tasks and all(a.done() for a in tasks):
            reason = "done"
            break
    bar.update(tick * period, force=True)
    return LoopResult(ticks=tick, sim_time=tick * period, reason=reason, rephased=clock.rephased,
                      wall_time=time.perf_counter() - started, cpu_time=time.process_time() - cpu_started)
