"""Fall detection stops a run cleanly, says so, and keeps the recording."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pandas as pd

from conductor.config import load_config
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]

# Bending both hips far forward with straight knees throws the CoM past the toes.
TOPPLE = """
def build(ctx):
    ctx.add("posture", pose={"LHP": -1.4, "RHP": -1.4, "LKN": 0.0, "RKN": 0.0, "LAP": 0.0, "RAP": 0.0})
    ctx.duration = 6.0
"""


def test_fall_is_detected_and_reported(tmp_path):
    script = tmp_path / "topple.py"
    script.write_text(textwrap.dedent(TOPPLE))
    config = load_config(ROOT / "configs" / "mini_hubo_mujoco.yaml", ["safety.max_tilt_deg=30"])
    result = run(config, script, tmp_path / "out")
    assert result.outcome == "fell", result.message
    assert "trunk tilt" in result.message or "base height" in result.message
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["outcome"] == "fell" and summary["message"] == result.message
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert len(log) == summary["rows_recorded"] > 0
    assert log["time"].iloc[-1] < 6.0  # stopped early
