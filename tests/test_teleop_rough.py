"""Thesis §7.3: an operator walks the robot across rough ground with a sequence of commanded steps.

Mini-Hubo in MuJoCo, lockstep, ``scripts/teleop_walk.py`` on a thread
(``tests/teleop_fixtures.py``), on the world's seeded rough ground (``conductor.world.Rough``:
0.1 m tiles of random height up to 5 mm) that begins 0.13 m ahead of the robot. The operator
sends two walks at once (6 strides each; the second waits in the queue and starts from where
the first ended, on the rough tiles); the robot must walk both, 0.35 m of it over the tiles,
stand where the commands put it and stay upright (simulator truth) all along.

Measured limits (``docs/teleop-and-streaming.md``): on 15 mm tiles the robot falls, as the
walking script itself nearly does there (16° of tilt); on 5 mm tiles a sidestep walk between
the two falls in the walk after it.
"""

from __future__ import annotations

import numpy as np
import pytest
from teleop_fixtures import Run, tilt_deg

from conductor.world import Rough
from conductor_platforms import mini_hubo

PATCH = Rough(height=0.005, tile=0.1, start_x=0.13, length=2.0, width=1.0, seed=0)
#: Two walks of 6 strides of 0.04 m.
COMMANDS = [{"steps": 6, "stride": 0.04, "id": "A"}, {"steps": 6, "stride": 0.04, "id": "C"}]


@pytest.mark.slow
def test_commanded_steps_cross_rough_ground_upright(tmp_path, operator):
    rough = (f"world.terrain={{kind: rough, rough: {{height: {PATCH.height}, tile: {PATCH.tile}, "
             f"start_x: {PATCH.start_x}, length: {PATCH.length}, width: {PATCH.width}, seed: {PATCH.seed}}}}}")
    robot = Run(tmp_path / "run", operator, 24.0, rough)
    robot.wait(lambda s: s["status"] == "idle")
    for command in COMMANDS:
        operator.send(command)
    done = robot.wait(lambda s: s["status"] == "idle" and s["walks"] == 2)
    result, log = robot.finish()
    assert result.ok, result.message
    assert done["rejected"] == 0 and done["stance"][:2] == pytest.approx([0.48, 0.0], abs=1e-6)
    tiles = [box.height for box in PATCH.boxes() if box.x - box.length / 2 < 0.55 and abs(box.y) < 0.1]
    assert max(tiles) > 0.004 and min(tiles) < 0.002  # uneven where it walked
    final = log[log["time"] >= log["time"].iloc[-1] - 1.0]
    assert final["truth.base.x"].iloc[-1] == pytest.approx(0.48, abs=0.03)  # it walked the commands' 0.48 m
    assert final["truth.base.y"].iloc[-1] == pytest.approx(0.0, abs=0.02)
    assert tilt_deg(log).max() < 6.0
    assert log["truth.base.z"].min() > 0.9 * mini_hubo.PLATFORM.home_base_height
    assert np.ptp(final[["truth.base.x", "truth.base.y"]].to_numpy(), axis=0).max() < 0.003  # it stands
