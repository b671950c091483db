"""Cost of the 3D robot in the recording: forward kinematics per flushed block, and what the run pays.

    python bench/robot_view.py [--config configs/mini_hubo_mujoco.yaml] [--steps 4] [--clock lockstep]

Runs ``scripts/walk.py`` twice with the same config, ``record.robot`` on and off, and prints:

- per flushed block, the robot view's CPU time in the recorder's writer thread (FK
  of every link for every row, support hulls, rerun encoding; ``time.thread_time``,
  so other processes do not count): median and max over the blocks, with the rows
  per block;
- for both runs, the wall time, the control loop's work per tick (p50, p99) and
  lateness p99 from ``summary.json`` (the writer thread shares the interpreter with
  the loop, so that is where a cost would show), and the ``.rrd`` size.

Both runs use the same repetitions and statistics; the load average is printed
before and after. Figures need a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import conductor.runtime as runtime
from conductor.config import load_config
from conductor.robot_view import RobotView

ROOT = Path(__file__).resolve().parents[1]


def walk(config: Path, overrides: list[str], out: Path) -> tuple[dict, float, list[RobotView]]:
    """One run of the walking script; returns its summary, wall time and the robot views it attached."""
    views: list[RobotView] = []
    attach = runtime.attach_robot_view

    def recording_attach(*args):
        views.append(attach(*args))
        return views[-1]

    runtime.attach_robot_view = recording_attach
    try:
        start = time.perf_counter()
        result = runtime.run(load_config(config, overrides), ROOT / "scripts" / "walk.py", out)
        wall = time.perf_counter() - start
    finally:
        runtime.attach_robot_view = attach
    if not result.ok:
        raise SystemExit(f"run failed: {result.message}")
    return result.summary, wall, views


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "configs" / "mini_hubo_mujoco.yaml")
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--clock", choices=["lockstep", "wall"], default="lockstep")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}")
    base = [f"script.steps={args.steps}", f"loop.clock={args.clock}"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for robot in (True, False):
            out = Path(tmp) / f"robot-{robot}"
            summary, wall, views = walk(args.config, [*base, f"record.robot={str(robot).lower()}"], out)
            loop = summary["loop"]
            rows.append((robot, wall, loop["work_ms"]["p50"], loop["work_ms"]["p99"], loop["lateness_ms"]["p99"],
                         (out / "run.rrd").stat().st_size / 1e6, summary["ticks"]))
            if views:
                view = views[0]
                blocks = np.array(view.block_seconds) * 1e3
                per_block = summary["ticks"] / len(blocks)
                print(f"robot view: {len(view.links)} links, {len(blocks)} blocks of ~{per_block:.0f} rows: "
                      f"CPU median {np.median(blocks):.1f} ms, max {blocks.max():.1f} ms per block "
                      f"({np.median(blocks) / per_block * 1e3:.0f} µs per row), base pose from {view.base_source}")
    print(f"{'record.robot':>12} {'wall s':>7} {'work p50 ms':>11} {'work p99 ms':>11} {'late p99 ms':>11} "
          f"{'rrd MB':>7} {'ticks':>6}")
    for robot, wall, p50, p99, late, size, ticks in rows:
        print(f"{str(robot):>12} {wall:7.2f} {p50:11.3f} {p99:11.3f} {late:11.3f} {size:7.1f} {ticks:6d}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
