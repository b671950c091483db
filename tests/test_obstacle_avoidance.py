"""One seeded obstacle field walked end to end on each simulator: camera, map, path, segments, stabilizer.

A small field (two boxes, the goal 0.9 m ahead, one box on the straight line) keeps the run
short; the ten full fields of ``configs/campaigns/obstacle_fields.yaml`` are a campaign, not a
test (``docs/vision.md``). Success is judged on simulator truth by the script's ``summarize``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_figures import assert_not_blank, make

from conductor.config import load_config
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "avoid_obstacles.py"
FIELD = ["world.terrain.kind=field", "world.terrain.field.seed=1", "world.terrain.field.count=2",
         "world.terrain.field.goal_x=0.9", "world.terrain.field.x_max=0.55", "record.robot=false"]


@pytest.mark.slow
@pytest.mark.parametrize("simulator", ["mujoco", "pybullet"])
def test_a_field_is_walked_to_the_goal_without_touching_a_box(tmp_path, simulator):
    config = ROOT / "configs" / f"mini_hubo_{simulator}.yaml"
    record = [] if simulator == "mujoco" else ["record.rerun=false"]  # MuJoCo's run.rrd makes the docs figure
    result = run(load_config(config, FIELD + record), SCRIPT, tmp_path / "out", config_name=str(config))
    assert result.ok, result.message
    figures = result.summary["script"]
    assert figures["outcome"] == "reached" and figures["success"], figures
    assert figures["goal_error_m"] <= 0.05 and figures["min_clearance_m"] > 0.02 and not figures["fell"]
    assert figures["zmp_inside_pct"] > 98.0
    avoid = result.summary["algorithms"]["avoid_obstacles"]
    assert avoid["walks"] >= 2 and avoid["frames_mapped"] == result.summary["camera"]["frames"]["head"]
    # the first path, planned from the start, already keeps the walking frame off the box on the straight line
    first = np.asarray(avoid["paths"][0])
    points = np.vstack([a + np.linspace(0.0, 1.0, 50)[:, None] * (b - a) for a, b in zip(first[:-1], first[1:])])
    box = load_config(config, FIELD).world.terrain.obstacles()[0]
    outside = np.maximum(np.abs(points - (box.x, box.y)) - (box.length / 2, box.width / 2), 0.0)
    assert np.hypot(outside[:, 0], outside[:, 1]).min() > 0.1
    if simulator == "mujoco":  # the docs' figure of such a run: the first frame's detections, the top view
        made = make("--log", f"field={tmp_path / 'out'}", "--only", "vision_field", "--out", str(tmp_path), timeout=300)
        assert made.returncode == 0, made.stderr
        assert_not_blank(tmp_path / "vision_field.png")
