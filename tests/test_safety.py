"""The safety layer: NaN rejection, start-up ramp, velocity and position limits, falls."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pandas as pd
import pytest

from conductor.config import DriverConfig, LoopConfig, RunConfig, SafetyConfig
from conductor.errors import FallDetected
from conductor.runtime import run
from conductor.safety import Safety
from conductor.state import Schema, State

CONSTANT_REF = """
from conductor.algorithm import Algorithm

class Constant(Algorithm):
    name = "constant"
    writes = ("joint.J1.ref",)
    def step(self, state):
        state["joint.J1.ref"] = {value} if state["time"] >= {at} else 0.1

def build(ctx):
    ctx.add(Constant(ctx.platform))
    ctx.duration = 2.0
"""


def run_constant(tmp_path, value: str, at: float = 0.0, ramp: float = 0.0):
    script = tmp_path / "s.py"
    script.write_text(textwrap.dedent(CONSTANT_REF.format(value=value, at=at)))
    cfg = RunConfig(platform="toy_arm", driver=DriverConfig(name="toy_kinematic"), loop=LoopConfig(rate=100.0),
                    safety=SafetyConfig(ramp_time=ramp))
    result = run(cfg, script, tmp_path / "out")
    return result, pd.read_parquet(tmp_path / "out" / "log")


def test_nan_reference_is_never_sent(toy_plugin, tmp_path):
    result, log = run_constant(tmp_path, "float('nan')", at=0.5)
    assert result.outcome == "safety_stop"
    assert "joint(s) J1" in result.message and "t=0.500" in result.message
    assert np.isfinite(log["joint.J1.cmd"]).all() and np.isfinite(log["joint.J1.pos"]).all()
    assert len(log) == 50  # every tick before the bad one is recorded


def test_position_clamped_and_speed_limited(toy_plugin, tmp_path):
    result, log = run_constant(tmp_path, "5.0")
    assert result.ok
    cmd = log["joint.J1.cmd"].to_numpy()
    assert cmd.max() == pytest.approx(1.0)  # upper limit of J1
    assert np.abs(np.diff(cmd)).max() <= 2.0 / 100.0 + 1e-12  # 2 rad/s at 100 Hz
    assert result.summary["safety"]["clamped_ticks"]["J1"] > 0
    assert result.summary["safety"]["rate_limited_ticks"]["J1"] > 0


def test_startup_ramp_blends_from_measured_pose(toy_plugin, tmp_path):
    result, log = run_constant(tmp_path, "0.5", ramp=1.0)
    cmd = log.set_index("time")["joint.J1.cmd"]
    assert cmd.iloc[0] == pytest.approx(0.1, abs=1e-3)  # home pose of J1
    assert cmd.loc[0.49] == pytest.approx(0.3, abs=0.01)  # half way through the ramp
    assert cmd.loc[1.5] == pytest.approx(0.5)


def test_fall_detection_on_tilt(toy_plugin):
    from conductor.runtime import load_platform

    platform = load_platform("toy_arm")
    state = State(Schema.for_platform(platform))
    safety = Safety(platform, SafetyConfig(max_tilt_deg=30.0), 0.01)
    state["time"] = 1.0
    for deg, falls in ((10.0, False), (29.0, False), (31.0, True)):
        half = math.radians(deg) / 2
        state.assign("imu.pelvis.*", [math.cos(half), math.sin(half), 0, 0, 0, 0, 0, 0, 0, 9.81])
        if falls:
            with pytest.raises(FallDetected, match=r"trunk tilt 31.0 deg exceeds 30.0"):
                safety.check_fall(state, home_height=0.0)
        else:
            safety.check_fall(state, home_height=0.0)
    assert safety.max_tilt == pytest.approx(31.0, abs=1e-6)
