"""Vision benchmark: what one head-camera frame costs, stage by stage, and what the camera costs a walk.

    python bench/vision.py [--repeats 30] [--seconds 10] [--pairs 3]

1. Per frame, Mini-Hubo at the start of obstacle field 0, median and p90 of ``--repeats``
   repetitions of each stage: rendering (MuJoCo, PyBullet), the colour rule and contours,
   the map update, and one path plan on the resulting map.
2. A lockstep MuJoCo walk of ``--seconds``, ``--pairs`` alternating runs in the same process of the
   same script with and without an algorithm that reads the camera at 5 Hz: the least wall time of
   each and the ratio.

The machine's load average is printed with the figures: on a shared machine they are
upper bounds; final figures need a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

from conductor.config import load_config
from conductor.model import RobotModel
from conductor.obstacle_field import ObstacleField
from conductor.runtime import load_platform, run
from conductor.world import Terrain, World
from conductor_algorithms.vision.camera_model import camera_pose
from conductor_algorithms.vision.detect import ColourRule, blobs_of, obstacle_mask
from conductor_algorithms.vision.obstacle_map import MapParams, ObstacleMap
from conductor_algorithms.vision.path import PathParams, PathPlanner, footprint_radius

ROOT = Path(__file__).resolve().parents[1]
#: A walk that also reads the head camera: the walking script plus a reader that touches each frame.
READER = """
from pathlib import Path

from conductor.algorithm import Algorithm
from conductor.script import load_script

WALK = load_script(Path({walk!r}))


class Reader(Algorithm):
    name = "reader"
    reads_images = ("head",)

    def step(self, state):
        frame = self.frames.get("head")
        if frame is not None:
            frame.image.mean()


def build(ctx):
    WALK.build(ctx)
    ctx.add(Reader(ctx.platform))
"""


def timed(fn, repeats: int) -> str:
    """Median and 90th percentile of ``fn()``'s wall time over ``repeats`` calls, as text [ms]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    ms = 1e3 * np.asarray(times)
    return f"median {np.median(ms):.1f} ms, p90 {np.percentile(ms, 90):.1f} ms ({repeats} runs)"


def frame_stages(repeats: int) -> None:
    from conductor_drivers.sim.mujoco_world import MujocoWorld
    from conductor_drivers.sim.pybullet_world import PybulletWorld

    platform = load_platform("mini_hubo")
    world_spec = World(terrain=Terrain(kind="field", field=ObstacleField(seed=0)))
    sensor = platform.sensors_of("camera")[0]
    rule = ColourRule()
    for name, cls in (("mujoco", MujocoWorld), ("pybullet", PybulletWorld)):
        world = cls(platform, world_spec)
        world.camera_image("head")  # the first render sets the renderer up
        size = f"{sensor.camera.width}x{sensor.camera.height}"
        print(f"  render {name:8s} {size}: {timed(lambda w=world: w.camera_image('head'), repeats)}")
        image = world.camera_image("head")
        position, quat = world.spawn_pose()
        pose = camera_pose(RobotModel(platform), sensor, world.joint_state()[0], position, quat)
        world.close()
    mask = obstacle_mask(image, rule)
    blobs = blobs_of(mask, rule)
    print(f"  colour rule + contours: {timed(lambda: blobs_of(obstacle_mask(image, rule), rule), repeats)}")
    obstacles = ObstacleMap(MapParams())
    print(f"  map update: {timed(lambda: obstacles.add_frame(sensor.camera, pose, blobs, mask), repeats)}")
    planner = PathPlanner(PathParams(), footprint_radius(platform, 0.044))
    plans = max(3, repeats // 5)
    print(f"  path plan, start to goal: {timed(lambda: planner.plan(obstacles, (0.0, 0.0), (1.3, 0.0)), plans)}")


def walk_with_and_without_camera(seconds: float, pairs: int) -> None:
    """``pairs`` alternating runs of each; the loop's wall time (``summary.json`` ``wall_time_s``: configure to
    close, the script's build excluded), the least of each."""
    config = ROOT / "configs" / "mini_hubo_mujoco.yaml"
    overrides = ["record.rerun=false", "script.steps=200", "camera.rate=5", f"loop.max_duration={seconds}"]
    with tempfile.TemporaryDirectory() as tmp:
        reader = Path(tmp) / "walk_reading_camera.py"
        reader.write_text(textwrap.dedent(READER.format(walk=str(ROOT / "scripts" / "walk.py"))))
        scripts = {"without camera": ROOT / "scripts" / "walk.py", "camera at 5 Hz": reader}
        walls: dict[str, list[float]] = {label: [] for label in scripts}
        camera: dict = {}
        for k in range(pairs):
            for label, script in scripts.items():
                out = Path(tmp) / f"{label.replace(' ', '_')}_{k}"
                result = run(load_config(config, overrides), script, out, config_name=str(config))
                assert result.ok, result.message
                walls[label].append(result.summary["wall_time_s"])
                camera = result.summary["camera"] or camera
        for label, values in walls.items():
            print(f"  {label:15s}: {seconds:g} s simulated, least wall time {min(values):.2f} s of {pairs}")
        frames, render = camera["frames"]["head"], camera["render_s_total"]
        print(f"  with the camera: {frames} frames, {render:.2f} s rendering (the first sets up the renderer)")
        ratio = min(walls["camera at 5 Hz"]) / min(walls["without camera"])
        print(f"  wall time with / without the camera: {ratio:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--pairs", type=int, default=3)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}")
    print("1. one frame of Mini-Hubo's head camera, field 0 from the start")
    frame_stages(args.repeats)
    print(f"2. a {args.seconds:g} s lockstep walk, MuJoCo, with and without a camera reader")
    walk_with_and_without_camera(args.seconds, args.pairs)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
