"""Loop benchmark: the 1 kHz wall clock against timer-loop floors, lockstep against the bare simulator.

    python bench/loop.py [--seconds 30] [--slice 5] [--lockstep-seconds 10] [--repeat 3] [--only wall|lockstep]

1. **Wall clock**: the full loop (driver read -> no-op algorithm -> safety -> driver write,
   Parquet recording) on the MuJoCo driver, Mini-Hubo, at 1 kHz, next to two floors: the loop's
   own clock (:class:`conductor.timing.WallClock`, sleep then spin the last 100 µs) ticking in
   plain Python with no work, and ``timer_floor.c``, the same clock in C. The three take turns
   in slices of ``--slice`` seconds until each ran ``--seconds``, so a load change hits them
   alike; every figure is over all ticks of all slices. Figures: lateness p50/p99/max, late
   ticks (start > 100 µs late), re-phased ticks (start > 1 period late), and Conductor's
   overruns (work > period) and work p99.
2. **Lockstep**, per platform and simulator: the real-time factor of a Conductor run of the
   idle script at 200 Hz control / 1 kHz physics with the full recording (Parquet, rerun and
   the 3D robot view), next to the same world stepped bare: the same model at the same physics
   rate, the same number of steps, the same PD targets, nothing else (set targets, advance one
   period, read the joints). Conductor's time runs from its first tick to the recording closed
   (the writer's backlog and the ``.rrd`` footer included); the set-up before the first tick
   (model compile, recording opened) is printed beside it, not in the ratio. A third run with
   ``record.robot`` off says what the 3D view costs the loop. The runs alternate ``--repeat``
   times; every figure is the median of its repetitions, given as wall-time and as CPU-time
   real-time factors (CPU of the whole process, the recorder's writer thread included: on a
   loaded machine the wall figures mostly measure the other processes).

Every figure line ends with the load average when it was taken: final figures need a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.runtime import assemble, execute, load_platform
from conductor.timing import WallClock
from conductor.world import World

ROOT = Path(__file__).resolve().parents[1]
IDLE = ROOT / "scripts" / "idle.py"
PLATFORMS = ("mini_hubo", "hubo2", "drc_hubo")
LOCKSTEP_RATE = 200.0
PHYSICS_RATE = 1000.0
WALL_RATE = 1000.0
#: A tick starting later than this counts as late [s].
LATE = 100e-6


def load() -> str:
    """The 1-minute load average, for every printed figure."""
    return f"load {os.getloadavg()[0]:.2f}"


def build_timer_floor(workdir: str) -> str | None:
    """Compile ``timer_floor.c`` into ``workdir``; its path, or None without a C compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    binary = os.path.join(workdir, "timer_floor")
    done = subprocess.run([cc, "-O2", "-o", binary, str(Path(__file__).with_name("timer_floor.c"))],
                          capture_output=True, text=True)
    return binary if done.returncode == 0 else None


def c_floor(binary: str, seconds: float) -> dict:
    """The C timer loop for ``seconds``: every tick's lateness [s]."""
    out = subprocess.run([binary, str(WALL_RATE), str(seconds), "100"], capture_output=True, check=True).stdout
    return {"lateness": np.frombuffer(out, dtype=np.float64)}


def python_floor(seconds: float) -> dict:
    """Conductor's wall clock ticking with no work for ``seconds``: every tick's lateness [s]."""
    clock = WallClock(1.0 / WALL_RATE)
    return {"lateness": np.array([clock.wait(k) for k in range(int(round(seconds * WALL_RATE)))])}


def conductor_wall(seconds: float) -> dict:
    """The idle script at 1 kHz wall clock, Parquet recording: lateness and work of every tick [s]."""
    cfg = RunConfig(platform="mini_hubo", driver=DriverConfig(name="mujoco", options={"physics_rate": WALL_RATE}),
                    loop=LoopConfig(rate=WALL_RATE, clock="wall"), safety=SafetyConfig(ramp_time=0.0),
                    record=RecordConfig(parquet=True, rerun=False, robot=False), script={"duration": seconds})
    assembly = assemble(config=cfg, script=IDLE)
    with tempfile.TemporaryDirectory() as out:
        ending = execute(assembly, out_dir=Path(out))
    assert ending.outcome == "completed", ending.message
    return {"lateness": np.asarray(ending.timer.lateness), "work": np.asarray(ending.timer.work)}


def wall(seconds: float, slice_seconds: float) -> None:
    """Print the wall-clock table: Conductor and the two timer floors, in alternating slices."""
    rounds = max(1, int(round(seconds / slice_seconds)))
    with tempfile.TemporaryDirectory() as build:
        binary = build_timer_floor(build)
        loops = {"C timer floor": (lambda t: c_floor(binary, t)) if binary else None,
                 "Python timer floor": python_floor, "Conductor, full loop": conductor_wall}
        runs: dict[str, list[dict]] = {name: [] for name, run in loops.items() if run is not None}
        for _ in range(rounds):
            for name in runs:
                runs[name].append(loops[name](seconds / rounds))
    print(f"wall clock, {WALL_RATE:.0f} Hz, mujoco, mini_hubo, {rounds} slices of {seconds / rounds:g} s per loop, "
          f"taken in turns  {load()}")
    print(f"  {'loop':<22} {'ticks':>6} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} {'late':>7} {'re-phased':>9} "
          f"{'overruns':>8} {'work p99':>8}")
    for name, slices in runs.items():
        late = np.concatenate([r["lateness"] for r in slices])
        p50, p99, top = np.percentile(late, [50, 99, 100]) * 1e3
        overruns, work = "-", "-"
        if "work" in slices[0]:
            done = np.concatenate([r["work"] for r in slices])
            overruns, work = f"{int(np.sum(done > 1.0 / WALL_RATE))}", f"{np.percentile(done, 99) * 1e3:.3f}"
        print(f"  {name:<22} {len(late):6d} {p50:7.3f} {p99:7.3f} {top:7.2f} {np.mean(late > LATE):6.2%} "
              f"{int(np.sum(late > 1.0 / WALL_RATE)):9d} {overruns:>8} {work:>8}  {load()}")


def lockstep_config(platform: str, simulator: str, seconds: float, robot: bool) -> RunConfig:
    """The idle script in lockstep with the full recording (``robot``: the 3D view too)."""
    return RunConfig(platform=platform, driver=DriverConfig(name=simulator, options={"physics_rate": PHYSICS_RATE}),
                     loop=LoopConfig(rate=LOCKSTEP_RATE, clock="lockstep"), safety=SafetyConfig(ramp_time=0.0),
                     record=RecordConfig(parquet=True, rerun=True, robot=robot), script={"duration": seconds})


def conductor_lockstep(platform: str, simulator: str, seconds: float, robot: bool = True) -> dict:
    """One Conductor lockstep run: real-time factor from the first tick to the recording closed, set-up [s]."""
    assembly = assemble(config=lockstep_config(platform, simulator, seconds, robot), script=IDLE)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        ending = execute(assembly, out_dir=Path(out))
        total = time.perf_counter() - start
    assert ending.outcome == "completed", ending.message
    looped = ending.loop.wall_time + ending.recorder.close_seconds
    cpu = ending.loop.cpu_time + ending.recorder.close_cpu_seconds
    return {"rtf": ending.loop.sim_time / looped, "cpu_rtf": ending.loop.sim_time / cpu, "setup": total - looped}


def bare_lockstep(platform: str, simulator: str, seconds: float) -> dict:
    """The simulator alone: targets set, one control period stepped and the joints read, per tick."""
    from conductor_drivers.sim.mujoco_world import MujocoWorld
    from conductor_drivers.sim.pybullet_world import PybulletWorld

    cls = {"mujoco": MujocoWorld, "pybullet": PybulletWorld}[simulator]
    plat = load_platform(platform)
    world = cls(plat, World(), physics_rate=PHYSICS_RATE)
    q = np.array(plat.home_pose())
    ticks = int(round(seconds * LOCKSTEP_RATE))
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(ticks):
        world.set_targets(q)
        world.advance(1.0 / LOCKSTEP_RATE)
        world.joint_state()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    world.close()
    return {"rtf": ticks / LOCKSTEP_RATE / wall, "cpu_rtf": ticks / LOCKSTEP_RATE / cpu}


def lockstep(platforms: list[str], simulators: list[str], seconds: float, repeat: int) -> None:
    """Print the lockstep table: median RTF of each side over ``repeat`` alternating runs, and the ratios."""
    print(f"\nlockstep, {LOCKSTEP_RATE:.0f} Hz control, {PHYSICS_RATE:.0f} Hz physics, {seconds:g} s simulated, "
          f"median of {repeat} alternating runs per side; conductor records Parquet + rerun (+ 3D robot)  {load()}")
    print(f"  {'platform':<10} {'simulator':<9} {'clock':<5} {'bare RTF':>9} {'conductor':>9} {'ratio':>6} "
          f"{'no robot':>9} {'ratio':>6} {'set-up s':>8}")
    for platform in platforms:
        for simulator in simulators:
            runs: dict[str, list[dict]] = {"bare": [], "full": [], "no_robot": []}
            for _ in range(repeat):
                runs["bare"].append(bare_lockstep(platform, simulator, seconds))
                runs["full"].append(conductor_lockstep(platform, simulator, seconds, robot=True))
                runs["no_robot"].append(conductor_lockstep(platform, simulator, seconds, robot=False))
            setup = statistics.median(r["setup"] for r in runs["full"])
            for clock, key in (("wall", "rtf"), ("CPU", "cpu_rtf")):
                bare, full, plain = (statistics.median(r[key] for r in runs[k]) for k in ("bare", "full", "no_robot"))
                print(f"  {platform:<10} {simulator:<9} {clock:<5} {bare:9.2f} {full:9.2f} {full / bare:6.3f} "
                      f"{plain:9.2f} {plain / bare:6.3f} {setup:8.2f}  {load()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0, help="wall-clock run length at 1 kHz per loop [s]")
    parser.add_argument("--slice", type=float, default=5.0, help="wall-clock slice per loop and turn [s]")
    parser.add_argument("--lockstep-seconds", type=float, default=10.0, help="simulated seconds per lockstep run")
    parser.add_argument("--repeat", type=int, default=3, help="alternating lockstep runs per side")
    parser.add_argument("--platforms", nargs="+", default=list(PLATFORMS), choices=PLATFORMS)
    parser.add_argument("--simulators", nargs="+", default=["mujoco", "pybullet"], choices=("mujoco", "pybullet"))
    parser.add_argument("--only", choices=("wall", "lockstep"), help="run one part only")
    args = parser.parse_args()
    print(time.strftime("%Y-%m-%d %H:%M"), load())
    if args.only != "lockstep":
        wall(args.seconds, args.slice)
    if args.only != "wall":
        lockstep(args.platforms, args.simulators, args.lockstep_seconds, args.repeat)


if __name__ == "__main__":
    main()
