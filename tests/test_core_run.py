"""End-to-end runs of the core on the third-party toy plugin (ideal kinematic driver)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

from conductor.config import DriverConfig, LoopConfig, RunConfig, SafetyConfig
from conductor.errors import PluginError, StateError
from conductor.runtime import run

WAVE_SCRIPT = """
def build(ctx):
    ctx.add("toy_wave", amplitude={amp})
    ctx.duration = {duration}
"""


def toy_config(**loop) -> RunConfig:
    return RunConfig(platform="toy_arm", driver=DriverConfig(name="toy_kinematic"),
                     loop=LoopConfig(rate=100.0, **loop), safety=SafetyConfig(ramp_time=0.0))


def write_script(tmp_path, body: str, name: str = "script.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def test_plugin_runs_through_entry_points(toy_plugin, tmp_path):
    script = write_script(tmp_path, WAVE_SCRIPT.format(amp=0.3, duration=2.0))
    result = run(toy_config(), script, tmp_path / "out")
    assert result.ok, result.message
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert len(log) == 200 and result.summary["rows_recorded"] == 200
    # the ideal driver tracks the command one tick later: once the speed limit has
    # caught up with the start offset (home J1 = 0.1 rad), position follows the sine wave
    expected = 0.3 * np.sin(2 * np.pi * log["time"].to_numpy()[:-1])
    np.testing.assert_allclose(log["joint.J1.pos"].to_numpy()[1:][5:], expected[5:], atol=1e-9)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["outcome"] == "completed" and summary["loop"]["ticks"] == 200
    assert (tmp_path / "out" / "run.rrd").stat().st_size > 0


def test_cli_lists_plugin(toy_plugin):
    code = f"import sys; sys.path.insert(0, {str(toy_plugin)!r}); from conductor.cli import main; main(['platforms'])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "toy_arm" in out and "third-party" in out


def test_wall_clock_keeps_rate(toy_plugin, tmp_path):
    script = write_script(tmp_path, WAVE_SCRIPT.format(amp=0.1, duration=1.0))
    result = run(toy_config(clock="wall"), script, tmp_path / "out")
    loop = result.summary["loop"]
    assert result.ok and loop["ticks"] == 100
    assert 90.0 < loop["achieved_rate_hz"] < 110.0  # loose: CI machines are noisy
    assert result.summary["wall_time_s"] >= 0.98


def test_missing_variable_names_variable_and_platform(toy_plugin, tmp_path):
    script = write_script(tmp_path, """
        from conductor.algorithm import Algorithm

        class NeedsFeet(Algorithm):
            name = "needs_feet"
            reads = ("joint.*.pos", "ft.lfoot.*")
            def step(self, state):
                pass

        def build(ctx):
            ctx.add(NeedsFeet(ctx.platform))
        """)
    with pytest.raises(StateError, match=r"algorithm needs_feet: platform toy_arm has no .*'ft\.lfoot\.\*'"):
        run(toy_config(), script, tmp_path / "out")
    assert not (tmp_path / "out" / "summary.json").exists()  # failed before touching the robot


def test_unknown_algorithm(toy_plugin, tmp_path):
    script = write_script(tmp_path, """
        def build(ctx):
            ctx.add("moonwalk")
        """)
    with pytest.raises(PluginError, match="unknown algorithm 'moonwalk'.*known:.*posture"):
        run(toy_config(), script, tmp_path / "out")


def test_crash_keeps_recording_and_stops_robot(toy_plugin, tmp_path):
    script = write_script(tmp_path, """
        from conductor.algorithm import Algorithm

        class Bomb(Algorithm):
            name = "bomb"
            writes = ("joint.J2.ref",)
            def step(self, state):
                if state["time"] >= 1.234:
                    raise RuntimeError("bug in a plugin")
                state["joint.J2.ref"] = 0.2

        def build(ctx):
            ctx.add(Bomb(ctx.platform))
            ctx.duration = 5.0
        """)
    cfg = toy_config()
    cfg.record.flush_period = 10.0  # nothing flushed before the crash: close() must flush
    result = run(cfg, script, tmp_path / "out")
    assert result.outcome == "error" and "bug in a plugin" in result.message
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert len(log) == 124 and log["time"].iloc[-1] == pytest.approx(1.23)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["outcome"] == "error"
