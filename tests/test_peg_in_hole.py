"""Peg-in-hole while standing (thesis §6.7): the hole's geometry, the motion-capture stand-in's noise and
latency, the held peg in MuJoCo, and one peg inserted, checked on simulator truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conductor.config import load_config
from conductor.errors import ConfigError
from conductor.props import HeldPeg
from conductor.runtime import load_platform, run
from conductor.state import Schema, State, Variable
from conductor.world import Terrain, World
from conductor_algorithms.hole import Hole, seeded_trial, trial_overrides
from conductor_algorithms.peg_in_hole import DONE
from conductor_algorithms.pose_feed import PoseFeed, PoseFeedParams
from conductor_drivers.sim.mujoco_world import MujocoWorld
from conductor_drivers.sim.pybullet_world import PybulletWorld

ROOT = Path(__file__).resolve().parents[1]
HUBO2 = load_platform("hubo2")


def test_the_hole_is_an_opening_in_a_block_of_terrain_boxes():
    hole = Hole(x=0.3, y=-0.1, rim=0.6, half_width=0.02, depth=0.08, wall=0.03)
    terrain = Terrain(kind="boxes", boxes=hole.boxes())
    assert terrain.height_at(0.3, -0.1) == pytest.approx(0.52)  # the bottom, depth below the rim
    for dx, dy in ((0.021, 0.0), (-0.021, 0.0), (0.0, 0.021), (0.0, -0.021), (0.021, 0.021)):
        assert terrain.height_at(0.3 + dx, -0.1 + dy) == pytest.approx(0.6)  # walls all around
    assert terrain.height_at(0.3 + 0.051, -0.1) == 0.0
    assert hole.inserted(np.array([0.31, -0.09, 0.55]), 0.04) and not hole.inserted(np.array([0.33, -0.1, 0.55]), 0.04)
    assert hole.missing_from(terrain.boxes) == [] and len(Hole().missing_from(terrain.boxes)) == 5
    moved, grasp = seeded_trial(4)
    assert moved != Hole() and moved == seeded_trial(4)[0] and max(map(abs, grasp)) <= 0.005


def feed_state(feed: PoseFeed) -> State:
    schema = Schema.for_platform(HUBO2, [Variable(f"truth.peg.tip.{a}", "m") for a in "xyz"] + feed.outputs())
    feed.bind(schema)
    return State(schema)


def test_pose_feed_delays_by_its_latency_and_adds_its_noise():
    params = PoseFeedParams(noise=0.002, latency=0.05, rate=100.0, seed=11)
    feed = PoseFeed(HUBO2, {"peg": "truth.peg.tip", "hole": (0.2, -0.2, 0.6)}, params, rate=200.0)
    state = feed_state(feed)
    published, truth = [], []
    for k in range(2000):
        t = k * 0.005
        state["time"] = t
        state.assign("truth.peg.tip.[xyz]", [0.1 * t, 0.0, 0.5])  # moving at 0.1 m/s along x
        feed.step(state)
        published.append(state.view("mocap.peg.[xyz]").copy())
        truth.append(0.1 * t)
    published = np.array(published)
    assert np.all(np.isnan(published[:10, 0])) and np.isfinite(published[10, 0])  # nothing before 50 ms
    lag = (np.array(truth)[200:] - published[200:, 0]) / 0.1  # seconds behind the body
    assert lag.mean() == pytest.approx(0.05 + 0.005 / 2, abs=0.003)  # latency, plus half a 10 ms frame
    noise = published[200:, 1]  # the y coordinate does not move
    assert noise.std() == pytest.approx(0.002, rel=0.1) and abs(noise.mean()) < 3e-4
    assert state.view("mocap.hole.[xyz]") == pytest.approx([0.2, -0.2, 0.6], abs=0.01)
    again = PoseFeed(HUBO2, {"peg": "truth.peg.tip", "hole": (0.2, -0.2, 0.6)}, params, rate=200.0)
    state2 = feed_state(again)
    state2["time"], state2["truth.peg.tip.x"], state2["truth.peg.tip.y"], state2["truth.peg.tip.z"] = 0.0, 0, 0, 0
    for _ in range(11):
        again.step(state2)
        state2["time"] += 0.005
    assert state2["mocap.peg.y"] == pytest.approx(published[10, 1])  # seeded: the same draws


def test_the_peg_sits_in_the_hand_in_mujoco_and_pybullet_refuses_it():
    peg = HeldPeg(length=0.15, grip=0.1, offset_x=0.004)
    world = MujocoWorld(HUBO2, World(peg=peg))
    try:
        hand = world.data.xpos[world.model.body("right_hand").id]
        assert world.peg_tip() == pytest.approx(hand + np.array([0.004, 0.0, -0.25]), abs=1e-9)  # zero pose: hangs
    finally:
        world.close()
    with pytest.raises(ValueError, match="world.peg: pybullet has no held peg"):
        PybulletWorld(HUBO2, World(peg=peg))


def test_the_script_names_a_world_without_the_hole(tmp_path):
    config = load_config(ROOT / "configs" / "hubo2_peg.yaml", ["record.rerun=false", "script.hole.x=0.3"])
    with pytest.raises(ConfigError, match="world.terrain.boxes lacks the block of script.hole"):
        run(config, ROOT / "scripts" / "peg_in_hole.py", tmp_path)


@pytest.mark.slow
def test_one_peg_goes_in_on_simulator_truth(tmp_path):
    config = load_config(ROOT / "configs" / "hubo2_peg.yaml", ["record.rerun=false", *trial_overrides(5)])
    result = run(config, ROOT / "scripts" / "peg_in_hole.py", tmp_path)
    assert result.ok and result.summary["end"] == "done", result.message
    figures = result.summary["script"]
    assert figures["task_done"] and figures["inserted"], figures
    log = pd.read_parquet(tmp_path / "log")
    hole = Hole(x=config.script["hole"]["x"], y=config.script["hole"]["y"])
    tip = log[["truth.peg.tip.x", "truth.peg.tip.y", "truth.peg.tip.z"]].to_numpy()[-1]
    assert tip[2] < hole.rim - 0.02  # below the rim ...
    assert np.hypot(tip[0] - hole.x, tip[1] - hole.y) < hole.half_width - config.world.peg.radius  # ... inside
    assert (log["peg.phase"] == DONE).any()
    assert figures["stance_zmp_max_m"] < 0.01  # CRPC kept the ZMP centered while the arm worked
