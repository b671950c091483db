"""One run, start to finish: assemble → execute → summarize.

:func:`run` is what ``conductor run`` calls; it reads as its steps:

- :func:`~conductor.assembly.assemble` resolves the plugins, validates every
  option and the script's parameters, builds the schema and binds every
  algorithm. It touches no device, opens no socket and writes nothing:
  ``conductor check`` runs exactly this, so the two accept and reject the same input.
- :func:`~conductor.rundir.claim` takes the output directory (one run at a
  time; an earlier run's outputs are archived).
- :func:`execute` owns the driver lifecycle of ``docs/lifecycle.md``: it opens
  the recording, configures and activates the driver and runs the loop until it
  ends — completed, a fault, a fall, a stop signal or e-stop, a record error —
  and on *every* path puts the driver in its safe state when it did not complete,
  then closes the streamer, the algorithms, the recording and the driver.
- :func:`summarize` writes ``summary.json`` from how the run ended.

Every way a run ends, its outcome and exit status: ``docs/lifecycle.md``.
"""

from __future__ import annotations

import json
import math
import signal
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from conductor.assembly import Assembly, assemble, build_driver, load_platform, run_schema
from conductor.config import RunConfig
from conductor.errors import (
    ConductorError,
    ConfigError,
    DriverError,
    FallDetected,
    PluginError,
    RecordError,
    SafetyError,
)
from conductor.loop import LoopResult, run_loop
from conductor.recording import Recorder
from conductor.robot_view import attach_robot_view
from conductor.rundir import RunDir, claim
from conductor.safety import Safety
from conductor.state import State
from conductor.stopping import StopRequest
from conductor.streaming import StateStreamer
from conductor.timing import TickTimer, slow_loop_warning

#: Re-exported: drivers, emulators and tests load platforms and build drivers through the runtime.
__all__ = ["Assembly", "Ending", "RunResult", "assemble", "build_driver", "execute", "load_platform", "run",
           "run_schema", "summarize"]

#: Outcome of each error class that ends a run (first match wins; anything else is ``error``).
OUTCOMES = {
    SafetyError: "safety_stop",
    FallDetected: "fell",
    DriverError: "driver_fault",
    RecordError: "record_error",
    ConfigError: "bad_input",
    PluginError: "bad_input",
}
#: Exit status of each outcome; any other is 1, and a stop by signal is 128 + its number.
EXIT_STATUS = {"completed": 0, "bad_input": 2}
#: A wall-clock run needs this many tick periods before its rate is judged.
MIN_TIMED_PERIODS = 10


@dataclass
class RunResult:
    """What :func:`run` returns (its ``summary`` is also ``summary.json``).

    Attributes:
        outcome: ``completed``, ``interrupted``, ``terminated``, ``e-stop``, ``fell``,
            ``safety_stop``, ``driver_fault``, ``record_error``, ``bad_input`` or ``error``.
        message: human text; for failures, the error message.
        summary: the full summary mapping.
        written: the outputs on disk, as paths (``summary.json``, ``log/``, ``run.rrd``).
    """

    outcome: str
    message: str
    summary: dict[str, Any] = field(default_factory=dict)
    written: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.outcome == "completed"

    @property
    def exit_status(self) -> int:
        """0 completed, 2 bad input, 128 + N stopped by signal N (130 SIGINT, 143 SIGTERM, 129 SIGHUP), else 1."""
        if self.outcome in ("interrupted", "terminated") and self.summary.get("signal_number"):
            return 128 + self.summary["signal_number"]
        return EXIT_STATUS.get(self.outcome, 1)


@dataclass
class Ending:
    """How :func:`execute` ended: what :func:`summarize` reports.

    Attributes:
        outcome: see :class:`RunResult`.
        message: human text.
        loop: the loop's result, None when it never ran.
        fault: a driver fault's fields (:attr:`DriverError.fault`), or None.
        record_error: a record failure's fields (:attr:`RecordError.details`), or None.
        signal: name of the stop signal, or None.
        wall_time: seconds from the start of :func:`execute` to the end of cleanup [s].
        cleanup_errors: what failed while shutting down (each step still ran).
        recorder: the run's recorder, None if it could not be opened.
        streamer: the state streamer, None when streaming is off or it could not start.
        safety: the safety layer (its metrics go into the summary).
        timer: the loop's timing statistics.
    """

    outcome: str = "completed"
    message: str = ""
    loop: LoopResult | None = None
    fault: dict | None = None
    record_error: dict | None = None
    signal: str | None = None
    wall_time: float = 0.0
    cleanup_errors: list[str] = field(default_factory=list)
    recorder: Recorder | None = None
    streamer: StateStreamer | None = None
    safety: Safety | None = None
    timer: TickTimer | None = None


def open_recording(assembly: Assembly, out_dir: Path) -> Recorder:
    """The run's recorder in ``out_dir``, with the script's views, static geometry and blueprint."""
    a = assembly
    recorder = Recorder(a.schema, out_dir, a.config.record, a.period, application=f"conductor_{a.platform.name}")
    for entity, (x, y) in a.ctx.points2d.items():
        recorder.add_points2d(entity, x, y)
    if recorder.rec is not None and a.config.record.robot:
        attach_robot_view(recorder, a.platform, a.schema)
    for entity, archetype in a.ctx.static:
        recorder.log_static(entity, archetype)
    if a.camera is not None:
        a.camera.attach(recorder)
    if recorder.rec is not None and a.blueprint is not None:
        recorder.rec.send_blueprint(a.blueprint)
    return recorder


def first_state(assembly: Assembly) -> State:
    """Tick 0's state: the first read, references at the measured pose, every algorithm started."""
    state = State(assembly.schema)
    state["time"] = 0.0
    assembly.driver.read(state)
    state.assign("joint.*.ref", np.nan_to_num(state.view("joint.*.pos")))
    for algorithm in assembly.ctx.algorithms:
        algorithm.start(state)
    return state


def _end_by_error(ending: Ending, exc: BaseException) -> None:
    if isinstance(exc, ConductorError):
        ending.outcome = next((v for k, v in OUTCOMES.items() if isinstance(exc, k)), "error")
        ending.message = str(exc)
    else:  # a bug in a plugin: still stop the robot and keep the log
        ending.outcome, ending.message = "error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
    if isinstance(exc, DriverError):
        ending.fault = exc.fault
    if isinstance(exc, RecordError):
        ending.record_error = exc.details


def _shut_down(assembly: Assembly, ending: Ending, configured: bool) -> None:
    """Safe state unless completed, then close everything; every step runs whatever the previous one did."""
    a = assembly
    steps = [("driver.safe_state()", a.driver.safe_state)] if configured and ending.outcome != "completed" else []
    steps += [("stream", ending.streamer.close)] if ending.streamer is not None else []
    steps += [(f"algorithm {alg.name}", alg.close) for alg in a.ctx.algorithms]
    steps += [("recording", ending.recorder.close)] if ending.recorder is not None else []
    steps += [("driver.close()", a.driver.close)]
    for name, step in steps:
        try:
            step()
        except Exception as exc:
            ending.cleanup_errors.append(f"{name}: {type(exc).__name__}: {exc}")
    failure = ending.recorder.failure if ending.recorder is not None else None
    if failure is not None and ending.record_error is None:  # e.g. the final flush hit a full disk
        ending.record_error = failure.details
        if ending.outcome == "completed":
            ending.outcome, ending.message = "record_error", str(failure)


def execute(assembly: Assembly, *, out_dir: Path, stop: StopRequest | None = None, progress: bool = False) -> Ending:
    """Run an assembled run into ``out_dir``: the whole driver lifecycle, and the cleanup on every path.

    ``stop`` (installed by the caller) ends the loop at the next tick boundary; None: the script
    context's (``assembly.ctx.stop``, on which algorithms request stops), with no signal handlers.
    """
    a = assembly
    stop = stop or a.ctx.stop
    ending = Ending(safety=Safety(a.platform, a.config.safety, a.period), timer=TickTimer(a.stages, a.period))
    started, configured = time.perf_counter(), False
    try:
        ending.recorder = open_recording(a, out_dir)
        ending.streamer = StateStreamer(a.schema, a.config.stream) if a.config.stream.enabled else None
        a.driver.configure()
        configured = True
        a.driver.activate()
        state = first_state(a)
        ending.loop = run_loop(a.driver, a.ctx.algorithms, ending.safety, ending.recorder, state, ending.timer,
                               period=a.period, lockstep=a.driver.context.lockstep, duration=a.ctx.duration,
                               max_duration=a.config.loop.max_duration, home_height=a.platform.home_base_height,
                               progress=progress, expected_duration=a.ctx.expected_duration(), stop=stop,
                               on_tick=ending.streamer.publish if ending.streamer else None, camera=a.camera)
        ending.message = f"ran {ending.loop.sim_time:.2f} s ({ending.loop.reason})"
    except KeyboardInterrupt:  # Ctrl-C where no handler is installed, or a second stop signal
        ending.outcome, ending.signal = "interrupted", "SIGINT"
        ending.message = "interrupted by the user"
    except Exception as exc:
        _end_by_error(ending, exc)
    finally:
        stop.urgent = False  # from here on signals are only recorded: the cleanup must finish
        stopped_loop = ending.loop is not None and ending.loop.reason == "stop"
        if stop.code and (stopped_loop or ending.outcome == "interrupted"):
            ending.outcome, ending.signal = stop.outcome, stop.signal
            ending.message = _stop_message(stop, ending, a, at_once=not stopped_loop, configured=configured)
        _shut_down(a, ending, configured)
        ending.wall_time = time.perf_counter() - started
    return ending


def _stop_message(stop: StopRequest, ending: Ending, assembly: Assembly, *, at_once: bool, configured: bool) -> str:
    """``e-stop (SIGUSR1, conductor estop) at t=2.35 s; the driver is latched in its safe state (hold)``."""
    e_stop = stop.outcome == "e-stop"
    if stop.source:
        cause = f"{stop.outcome} ({stop.source})"
    else:
        cause = f"e-stop ({stop.signal}, conductor estop)" if e_stop else f"{stop.outcome} by {stop.signal}"
    if at_once:
        when = ", at once by a second signal"
    else:
        when = f" at t={ending.loop.sim_time:.2f} s" if ending.loop.ticks else " before the first tick"
    safe = f"; the driver is latched in its safe state ({assembly.config.safety.safe_mode})" if configured else ""
    return cause + when + safe


def summarize(assembly: Assembly, ending: Ending, *, out: RunDir) -> RunResult:
    """Write ``summary.json`` (atomically, into the space reserved for it) and return the result."""
    a, recorder = assembly, ending.recorder
    loop = ending.timer.summary()
    summary: dict[str, Any] = {
        "outcome": ending.outcome,
        "message": ending.message,
        "platform": a.platform.name,
        "driver": a.driver.name,
        "config": a.config_name,
        "script": str(a.script_path),
        "clock": a.config.loop.clock,
        "rate_hz": 1.0 / a.period,
        "expected_duration_s": a.ctx.expected_duration(),
        "wall_time_s": round(ending.wall_time, 3),
        "rows_recorded": recorder.rows_written if recorder else 0,
        "signal": ending.signal,
        "signal_number": _signal_number(ending.signal),
        "fault": ending.fault,
        "record_error": ending.record_error,
        "timing_warning": None,
        "cleanup_errors": ending.cleanup_errors,
        "archived_previous_run": str(out.archived) if out.archived else None,
        "warnings": [out.warning] if out.warning else [],
    }
    ticks = ending.loop.ticks if ending.loop else len(ending.timer.work)  # an error ends the loop early
    summary.update(ticks=ticks, sim_time=round(ticks * a.period, 9),
                   end=ending.loop.reason if ending.loop else ending.outcome,
                   rephased_ticks=ending.loop.rephased if ending.loop else None)
    if ticks:
        summary["real_time_factor"] = round(summary["sim_time"] / max(ending.wall_time, 1e-9), 3)
    if a.config.loop.clock == "wall" and len(ending.timer.periods) >= MIN_TIMED_PERIODS:
        summary["timing_warning"] = slow_loop_warning(loop)
    summary.update(loop=loop, safety=ending.safety.metrics(), driver_metrics=_guarded(a.driver.metrics),
                   algorithms={alg.name: _guarded(alg.metrics) for alg in a.ctx.algorithms},
                   stream=ending.streamer.metrics() if ending.streamer else None,
                   camera=_guarded(a.camera.metrics) if a.camera else None)
    if a.script is not None and hasattr(a.script, "summarize") and summary["rows_recorded"] and a.config.record.parquet:
        import pandas as pd

        figures = _guarded(lambda: a.script.summarize(pd.read_parquet(recorder.log_dir), a.ctx))
        summary["script"] = {"path": str(a.script_path), **figures}
    written = [str(p) for p in _outputs(recorder)]
    try:
        written.insert(0, str(out.write_summary(json.dumps(_clean(summary), indent=2) + "\n")))
    except OSError as exc:
        summary["summary_error"] = f"{out.path / 'summary.json'}: {exc.strerror} (errno {exc.errno})"
    return RunResult(ending.outcome, ending.message, summary, written)


def _signal_number(name: str | None) -> int | None:
    return signal.Signals[name].value if name else None


def _guarded(figures: Any) -> dict:
    """``figures()``, or the error it raised: a bug in a metrics hook must not cost the summary."""
    try:
        return dict(figures())
    except Exception as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}


def _outputs(recorder: Recorder | None) -> list[Path]:
    """The recorder's outputs that exist and hold data."""
    if recorder is None:
        return []
    found = [recorder.log_dir] if recorder.config.parquet and any(recorder.log_dir.glob("part-*.parquet")) else []
    return found + ([recorder.rrd_path] if recorder.config.rerun and recorder.rrd_path.is_file() else [])


def run(config: RunConfig, script_path: str | Path, out_dir: str | Path, *,
        config_name: str = "<config>", progress: bool = False) -> RunResult:
    """Run ``script_path`` on the robot described by ``config``; write outputs to ``out_dir``.

    Bad input (unknown plugin, bad field, missing state variable, a broken script,
    a busy or unwritable ``out_dir``) raises before any device is touched and
    before anything is written; faults during the run end it with an outcome.
    """
    assembly = assemble(config=config, script=script_path, config_name=config_name)  # validate; touch nothing
    # signals and e-stop are handled before the run can be found; then lock --out, archive the earlier run
    with assembly.ctx.stop as stop, claim(out_dir, config=config_name, script=str(assembly.script_path)) as out:
        ending = execute(assembly, out_dir=out.path, stop=stop, progress=progress)  # safe state on every path
        return summarize(assembly, ending, out=out)  # summary.json


def _clean(obj: Any) -> Any:
    """JSON-safe copy: NaN/inf become null, numpy scalars become Python numbers."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
