"""Wall pushing in simulation (thesis §6.3, Fig. 6.5): the ZMP from the ankle F/T moves back linearly with
the wrist-measured force, with the slope of Eq. 6.6 within 10 %."""

from __future__ import annotations

from pathlib import Path

import pytest

from conductor.config import load_config
from conductor.errors import ConfigError
from conductor.runtime import load_platform, run
from conductor.world import Box, Terrain
from conductor_algorithms.surfaces import terrain_overrides
from conductor_algorithms.wall_push import PushParams, WallPush, default_wall, wall_face

ROOT = Path(__file__).resolve().parents[1]


def wall_config(platform: str):
    """The platform's MuJoCo config with its default wall ahead."""
    walls = terrain_overrides(Terrain(kind="boxes", boxes=[default_wall(load_platform(platform))]))
    return load_config(ROOT / "configs" / f"{platform}_mujoco.yaml", ["record.rerun=false", *walls,
                                                                     "world.self_collision=false"])


@pytest.mark.slow
@pytest.mark.parametrize("platform", ["hubo2", "drc_hubo"])
def test_zmp_moves_back_with_the_push_as_eq_6_6_predicts(platform, tmp_path):
    result = run(wall_config(platform), ROOT / "scripts" / "push_wall.py", tmp_path)
    assert result.ok and result.summary["end"] == "done", result.message
    figures = result.summary["script"]
    assert figures["completed"]
    assert figures["force_max_N"] > 0.5 * result.summary["algorithms"]["wall_push"]["target_force_N"]
    assert figures["zmp_shift_m"] < -0.04  # the ZMP really moved back
    assert figures["r2"] > 0.98
    assert figures["slope_ratio"] == pytest.approx(1.0, abs=0.10), figures
    assert figures["wrist_over_feet_force"] == pytest.approx(1.0, abs=0.05)  # wrist F/T against the feet's reaction


def test_the_wall_comes_from_the_terrain_and_its_absence_is_named():
    p = load_platform("hubo2")
    wall = default_wall(p)
    assert wall_face(Terrain(kind="boxes", boxes=[Box(x=-1.0, height=2.0), wall]), 0.9, 0.15) == pytest.approx(
        wall.x - wall.length / 2)
    with pytest.raises(ConfigError, match="world.terrain.boxes: no box ahead"):
        WallPush(p, Terrain(), PushParams())
    with pytest.raises(ConfigError, match="cannot reach the wall"):
        WallPush(p, Terrain(kind="boxes", boxes=[Box(x=1.5, length=0.2, width=1.2, height=1.5)]), PushParams())


def test_mini_hubo_has_no_wrist_ft_and_the_push_says_so(tmp_path):
    with pytest.raises(ConfigError, match=r"mini_hubo has no wrist F/T sensor \['lwrist', 'rwrist'\]"):
        run(wall_config("mini_hubo"), ROOT / "scripts" / "push_wall.py", tmp_path)


def test_the_push_refuses_self_collision_whose_forearm_hand_contact_loads_the_wrist(tmp_path):
    import mujoco

    from conductor.world import World
    from conductor_drivers.sim.mujoco_world import MujocoWorld

    p = load_platform("hubo2")
    wall = default_wall(p)
    push = WallPush(p, Terrain(kind="boxes", boxes=[wall]), PushParams())
    world = MujocoWorld(p, World(self_collision=True))
    try:  # the pushing posture's arms: the forearm and hand boxes overlap
        world.data.qpos[world._qadr] = push._final_q
        mujoco.mj_forward(world.model, world.data)
        m = world.model
        pairs = {tuple(sorted((m.body(m.geom_bodyid[c.geom1]).name, m.body(m.geom_bodyid[c.geom2]).name)))
                 for c in world.data.contact[:world.data.ncon]}
    finally:
        world.close()
    assert ("left_forearm", "left_hand") in pairs and ("right_forearm", "right_hand") in pairs
    walls = terrain_overrides(Terrain(kind="boxes", boxes=[wall]))
    config = load_config(ROOT / "configs" / "hubo2_mujoco.yaml", ["record.rerun=false", "world.self_collision=true",
                                                                  *walls])
    with pytest.raises(ConfigError, match="world.self_collision: the pushing experiment needs it false"):
        run(config, ROOT / "scripts" / "push_wall.py", tmp_path)
