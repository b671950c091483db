"""Loop benchmark: wall-clock timing at 1 kHz and lockstep real-time factors.

    python bench/loop.py [--seconds 30] [--lockstep-seconds 10]

1. The full loop (driver read -> no-op algorithm -> safety -> driver write, with
   recording) on the MuJoCo driver, Mini-Hubo, at 1 kHz wall clock: achieved rate,
   p50/p99 lateness, overruns.
2. Lockstep, per platform and simulator: the real-time factor of the Conductor
   loop at 200 Hz control / 1 kHz physics, next to the same simulator stepped
   bare (no Conductor: a plain loop calling the world's PD step), and the ratio.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.runtime import load_platform, run
from conductor.world import World

ROOT = Path(__file__).resolve().parents[1]
IDLE = ROOT / "scripts" / "idle.py"


def conductor_run(platform: str, driver: str, rate: float, clock: str, seconds: float) -> dict:
    """One Conductor run of the idle script; returns its summary."""
    cfg = RunConfig(platform=platform, driver=DriverConfig(name=driver, options={"physics_rate": 1000.0}),
                    loop=LoopConfig(rate=rate, clock=clock), safety=SafetyConfig(ramp_time=0.0),
                    record=RecordConfig(rerun=False), script={"duration": seconds})
    with tempfile.TemporaryDirectory() as out:
        result = run(cfg, IDLE, out)
    assert result.ok, result.message
    return result.summary


def bare_world_rtf(platform: str, driver: str, seconds: float) -> float:
    """Real-time factor of the simulator alone: targets set and stepped at 200 Hz, nothing else."""
    from conductor_drivers.sim.mujoco_world import MujocoWorld
    from conductor_drivers.sim.pybullet_world import PybulletWorld

    cls = {"mujoco": MujocoWorld, "pybullet": PybulletWorld}[driver]
    plat = load_platform(platform)
    world = cls(plat, World(), physics_rate=1000.0)
    q = np.array(plat.home_pose())
    start = time.perf_counter()
    for _ in range(int(seconds * 200)):
        world.set_targets(q)
        world.advance(0.005)
        world.joint_state()
    wall = time.perf_counter() - start
    world.close()
    return seconds / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0, help="wall-clock run length at 1 kHz")
    parser.add_argument("--lockstep-seconds", type=float, default=10.0, help="simulated seconds per lockstep run")
    args = parser.parse_args()

    s = conductor_run("mini_hubo", "mujoco", 1000.0, "wall", args.seconds)
    loop = s["loop"]
    print(f"wall clock, mujoco, mini_hubo, 1 kHz for {args.seconds:.0f} s:")
    print(f"  achieved {loop['achieved_rate_hz']:.1f} Hz, lateness p50 {loop['lateness_ms']['p50']:.3f} ms "
          f"p99 {loop['lateness_ms']['p99']:.3f} ms max {loop['lateness_ms']['max']:.3f} ms, "
          f"overruns {loop['overruns']} of {loop['ticks']}, re-phased {s['rephased_ticks']}, "
          f"work p50 {loop['work_ms']['p50']:.3f} ms "
          f"p99 {loop['work_ms']['p99']:.3f} ms")
    print(f"\nlockstep, 200 Hz control, 1 kHz physics, {args.lockstep_seconds:.0f} s simulated:")
    print(f"  {'platform':<10} {'simulator':<9} {'conductor RTF':>13} {'bare sim RTF':>12} {'ratio':>6}")
    for platform in ("mini_hubo", "hubo2", "drc_hubo"):
        for driver in ("mujoco", "pybullet"):
            rtf = conductor_run(platform, driver, 200.0, "lockstep", args.lockstep_seconds)["real_time_factor"]
            bare = bare_world_rtf(platform, driver, args.lockstep_seconds)
            print(f"  {platform:<10} {driver:<9} {rtf:13.2f} {bare:12.2f} {rtf / bare:6.2f}")


if __name__ == "__main__":
    main()
