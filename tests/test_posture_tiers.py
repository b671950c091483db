"""The pushing and CRPC scripts unchanged on the other tiers: Hubo CAN (emulated boards behind the real
driver, 3-axis F/T frames at the wrists and ankles) and Mini-Hubo's virtual tier (no wrist F/T: CRPC only;
``tests/test_push_wall.py`` checks the push's error there)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from hubo_can_fixtures import running_emulator

from conductor.config import load_config
from conductor.runtime import load_platform, run
from conductor.world import Terrain
from conductor_algorithms.surfaces import surface_overrides, terrain_overrides
from conductor_algorithms.wall_push import default_wall
from conductor_drivers.hubo_can.emulator.physics_setup import make_backend

ROOT = Path(__file__).resolve().parents[1]


def run_on_can(platform: str, script: str, overrides: list[str], out: Path):
    """Run ``script`` with ``configs/<platform>_can.yaml`` against boards backed by MuJoCo in the same world."""
    p = load_platform(platform)
    base = ["record.rerun=false", "loop.clock=lockstep", *overrides]
    world = load_config(ROOT / "configs" / f"{platform}_can.yaml", base).world
    backend = make_backend(p, "mujoco", world, 1000.0)
    try:
        with running_emulator(platform, backend=backend) as robot:
            channels = "[" + ", ".join(robot.channels) + "]"
            config = load_config(ROOT / "configs" / f"{platform}_can.yaml",
                                 base + ["driver.options.interface=virtual", f"driver.options.channels={channels}"])
            return run(config, ROOT / "scripts" / script, out)
    finally:
        backend.close()


@pytest.mark.slow
def test_push_runs_unchanged_on_the_can_tier_with_the_wrist_ft_frames(tmp_path):
    walls = terrain_overrides(Terrain(kind="boxes", boxes=[default_wall(load_platform("hubo2"))]))
    result = run_on_can("hubo2", "push_wall.py", [*walls, "world.self_collision=false", "script.ramp_time=6",
                                                 "script.hold_time=0.5"], tmp_path)
    assert result.ok and result.summary["end"] == "done", result.message
    figures = result.summary["script"]
    assert figures["slope_ratio"] == pytest.approx(1.0, abs=0.10) and figures["r2"] > 0.98, figures
    log = pd.read_parquet(tmp_path / "log")
    assert (log["ft.lwrist.fx"] == 0.0).all() and (log["ft.rwrist.mz"] == 0.0).all()  # 3-axis boards
    assert log["ft.lwrist.fz"].max() > 10.0 and log["ft.rwrist.fz"].max() > 10.0  # the push came over CAN
    assert figures["force_max_N"] > 20.0
    for bus in result.summary["driver_metrics"]["buses"]:
        assert bus["frames_per_cycle_by_kind"]["ft"] > 0 and bus["load"] <= 0.60


@pytest.mark.slow
def test_crpc_runs_unchanged_on_the_can_tier(tmp_path):
    platform = "drc_hubo"
    overrides = [*surface_overrides("uneven", load_platform(platform)), "script.duration=25"]
    result = run_on_can(platform, "crpc_stand.py", overrides, tmp_path)
    assert result.ok, result.message
    figures = result.summary["script"]
    assert figures["robust"] and figures["final_phase"] == 4, figures


@pytest.mark.slow
def test_crpc_runs_on_mini_hubos_virtual_tier(tmp_path):
    p = load_platform("mini_hubo")
    overrides = ["record.rerun=false", "script.duration=25", "script.start_shift=0.007", "script.start_pitch=1",
                 *surface_overrides("rough", p)]
    result = run(load_config(ROOT / "configs" / "mini_hubo_mujoco.yaml", overrides), ROOT / "scripts" /
                 "crpc_stand.py", tmp_path)
    assert result.ok, result.message
    assert result.summary["script"]["robust"], result.summary["script"]
