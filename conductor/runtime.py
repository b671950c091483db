"""One run, start to finish: build everything from a config, run the loop, report.

:func:`run` is what ``conductor run`` calls. Its steps are the driver lifecycle
of ``docs/lifecycle.md``: resolve plugins and validate options (no device is
touched), build the schema and bind every algorithm (a missing variable fails
here), configure and activate the driver, run the loop, and on *every* exit
path put the driver in its safe state when needed, close the recording and
write ``summary.json``.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from conductor import registry
from conductor.config import RunConfig
from conductor.driver import Driver, DriverContext
from conductor.errors import ConductorError, ConfigError, DriverError, FallDetected, PluginError, SafetyError
from conductor.loop import run_loop, stage_names
from conductor.platform import Platform
from conductor.recording import Recorder
from conductor.robot_view import attach_robot_view
from conductor.safety import Safety
from conductor.script import ScriptContext, load_script
from conductor.state import Schema, State
from conductor.streaming import StateStreamer
from conductor.timing import TickTimer, timing_variables
from conductor.typed import from_data

OUTCOMES = {
    SafetyError: "safety_stop",
    FallDetected: "fell",
    DriverError: "driver_fault",
}


@dataclass
class RunResult:
    """What :func:`run` returns (also written as ``summary.json``).

    Attributes:
        outcome: ``completed``, ``fell``, ``safety_stop``, ``driver_fault``,
            ``interrupted`` or ``error``.
        message: human text; for failures, the error message.
        summary: the full summary mapping.
    """

    outcome: str
    message: str
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.outcome == "completed"


def load_platform(name: str) -> Platform:
    """The registered platform ``name``."""
    platform = registry.load("platform", name)
    if not isinstance(platform, Platform):
        raise PluginError(f"platform {name!r} entry point does not give a conductor.platform.Platform")
    return platform


def build_driver(config: RunConfig, platform: Platform, period: float, config_name: str) -> Driver:
    """Resolve and construct the driver; options are validated, no device is opened."""
    cls = registry.load("driver", config.driver.name)
    try:
        options = from_data(cls.Options, config.driver.options, "driver.options")
    except ConfigError as exc:
        raise ConfigError(f"{config_name}: {exc}") from None
    context = DriverContext(period=period, lockstep=config.loop.clock == "lockstep", world=config.world,
                            safe_mode=config.safety.safe_mode)
    return cls(platform, options, context)


def run(config: RunConfig, script_path: str | Path, out_dir: str | Path, *,
        config_name: str = "<config>", progress: bool = False) -> RunResult:
    """Run ``script_path`` on the robot described by ``config``; write outputs to ``out_dir``.

    Configuration errors (unknown plugin, bad field, missing state variable) raise
    before any device is touched; faults during the run end it with an outcome.
    """
    out_dir = Path(out_dir)
    platform = load_platform(config.platform)
    period = 1.0 / (config.loop.rate or platform.control_rate)
    driver = build_driver(config, platform, period, config_name)
    script = load_script(script_path)
    ctx = ScriptContext(platform=platform, config=config, period=period, config_name=config_name)
    script.build(ctx)
    algorithms = ctx.algorithms
    stages = stage_names(algorithms)
    extra = driver.extra_variables() + [v for a in algorithms for v in a.outputs()] + timing_variables(stages)
    schema = Schema.for_platform(platform, extra)
    for a in algorithms:
        a.bind(schema)
    schema.resolve(driver.provides())
    state = State(schema)
    try:
        streamer = StateStreamer(schema, config.stream) if config.stream.enabled else None
    except ConfigError as exc:
        raise ConfigError(f"{config_name}: {exc}") from None
    safety = Safety(platform, config.safety, period)
    timer = TickTimer(stages, period)
    recorder = Recorder(schema, out_dir, config.record, period, application=f"conductor_{platform.name}")
    for entity, (x, y) in ctx.points2d.items():
        recorder.add_points2d(entity, x, y)
    if recorder.rec is not None and config.record.robot:
        attach_robot_view(recorder, platform, schema)
    for entity, archetype in ctx.static:
        recorder.log_static(entity, archetype)
    if recorder.rec is not None and hasattr(script, "blueprint"):
        recorder.rec.send_blueprint(script.blueprint(ctx))

    outcome, message, loop_info = "completed", "", {}
    started = time.perf_counter()
    active = False
    try:
        driver.configure()
        driver.activate()
        active = True
        state["time"] = 0.0
        driver.read(state)
        state.assign("joint.*.ref", np.nan_to_num(state.view("joint.*.pos")))
        for a in algorithms:
            a.start(state)
        result = run_loop(driver, algorithms, safety, recorder, state, timer, period=period,
                          lockstep=driver.context.lockstep,
                          duration=ctx.duration, max_duration=config.loop.max_duration,
                          home_height=platform.home_base_height, progress=progress,
                          on_tick=streamer.publish if streamer else None)
        loop_info = {"ticks": result.ticks, "sim_time": result.sim_time, "end": result.reason,
                     "rephased_ticks": result.rephased}
        message = f"ran {result.sim_time:.2f} s ({result.reason})"
    except KeyboardInterrupt:
        outcome, message = "interrupted", "interrupted by the user"
    except ConductorError as exc:
        outcome = next((v for k, v in OUTCOMES.items() if isinstance(exc, k)), "error")
        message = str(exc)
    except Exception as exc:  # a bug in a plugin: still stop the robot and keep the log
        outcome, message = "error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
    finally:
        if outcome != "completed" and active:
            driver.safe_state()
        if streamer is not None:
            streamer.close()
        for a in algorithms:
            a.close()
        recorder.close()
        driver.close()

    summary = {
        "outcome": outcome,
        "message": message,
        "platform": platform.name,
        "driver": driver.name,
        "config": config_name,
        "script": str(script_path),
        "clock": config.loop.clock,
        "rate_hz": 1.0 / period,
        "wall_time_s": round(time.perf_counter() - started, 3),
        "rows_recorded": recorder.rows_written,
        **loop_info,
        "loop": timer.summary(),
        "safety": safety.metrics(),
        "driver_metrics": driver.metrics(),
        "algorithms": {a.name: a.metrics() for a in algorithms},
        "stream": streamer.metrics() if streamer else None,
    }
    if loop_info.get("sim_time"):
        summary["real_time_factor"] = round(loop_info["sim_time"] / max(summary["wall_time_s"], 1e-9), 3)
    if hasattr(script, "summarize") and recorder.rows_written and config.record.parquet:
        import pandas as pd

        summary["script"] = {"path": str(script_path), **script.summarize(pd.read_parquet(recorder.log_dir), ctx)}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(_clean(summary), indent=2) + "\n")
    return RunResult(outcome, message, summary)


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
