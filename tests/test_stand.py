"""Acceptance: every platform stands 10 s in both simulators; ZMP from ankle F/T matches contact truth.

This runs the real path: config file -> runtime -> estimator (Eq. 3.7 / 6.11) -> safety -> driver.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from conductor.config import load_config
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("simulator", ["mujoco", "pybullet"])
@pytest.mark.parametrize("platform", ["mini_hubo", "hubo2", "drc_hubo"])
def test_stands_ten_seconds(platform, simulator, tmp_path):
    config = load_config(ROOT / "configs" / f"{platform}_{simulator}.yaml",
                         ["script.duration=10", "record.rerun=false"])
    result = run(config, ROOT / "scripts" / "stand.py", tmp_path)
    assert result.ok, result.message
    figures = result.summary["script"]
    assert result.summary["sim_time"] == pytest.approx(10.0)
    assert figures["zmp_error_max_m"] < 0.005, figures
    log = pd.read_parquet(tmp_path / "log")
    home = result.summary["rows_recorded"] and load_platform_height(platform)
    assert log["truth.base.z"].min() > 0.95 * home  # did not sag or fall
    assert result.summary["safety"]["max_tilt_deg"] < 2.0


def load_platform_height(name: str) -> float:
    from conductor.runtime import load_platform

    return load_platform(name).home_base_height
