"""Balance baseline with today's stabilizer: largest survived pushes, the RX-28 walk, the §5.7 terrains.

    python bench/balance.py [--platforms mini_hubo drc_hubo] [--seeds 2] [--iterations 6] [--out runs/balance]
                            [--set world.self_collision=false ...]

Every trial is one ``conductor run configs/<platform>_mujoco.yaml scripts/walk.py`` in lockstep,
judged by its ``summary.json`` (``survived``: completed without a fall).

1. Pushes: per platform, standing (0 steps) and walking (4 steps), forward (+x) and sideways (+y),
   a 0.1 s push on the pelvis given as a CoM velocity change; a bisection per seed between 0 and
   ``--max-dv`` finds the largest survived velocity change. The seed moves the push time: standing,
   within 0.5 s after the start; walking, within the SSP of the second step. Reported: the smallest
   over seeds of the largest survived Δv [m/s], and its impulse m·Δv [N·s].
2. Mini-Hubo, 20 steps on RX-28 stiffness (``world.actuators.model=realistic``): touchdowns against
   steps, distance against the plan.
3. Each terrain once (thesis §5.7): a 1/2 in. plate under the right foot's track, a 4×4 in. bar
   stepped over, a 6 in. cinder block (10 in. long) stepped onto and off, seeded rough ground,
   a 15° ramp, the 5.35 kg tool box on the trunk (standing and walking). DRC-Hubo at the thesis
   sizes; Mini-Hubo scaled by the leg-length ratio (the tool box by the mass ratio).

The figures are robustness, not speed; the machine's load average is printed since a loaded
machine only slows the runs (lockstep), it does not change them.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]

from conductor.cli import main
from conductor.config import load_config
from conductor.runtime import load_platform
from conductor_algorithms.walk_setup import WalkSettings, platform_defaults, walk_params

#: Push duration [s].
PUSH_DURATION = 0.1
#: DRC-Hubo's leg length (thigh + shin), the scale of the thesis's obstacles [m].
INCH = 0.0254
SLOWDOWN = 1.5


#: ``--set`` overrides added to every run (the command line's ``--set``).
EXTRA: list[str] = []


def run(platform: str, sets: list[str], out: Path) -> dict:
    """One walk; its ``summary.json`` figures (``{}`` when the run was rejected)."""
    args = ["run", str(ROOT / "configs" / f"{platform}_mujoco.yaml"), str(ROOT / "scripts" / "walk.py"),
            "--out", str(out), "--quiet", "--set", "record.rerun=false"]
    for item in sets + EXTRA:
        args += ["--set", item]
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
        code = main(args)
    path = out / "summary.json"
    if not path.exists():
        return {"rejected": err.getvalue().strip().splitlines()[-1] if err.getvalue() else f"exit {code}"}
    return json.loads(path.read_text()).get("script") or {}


def push_time(platform, walking: bool, seed: int, seeds: int) -> float:
    """When the push starts [s]: standing, in the first 0.5 s after the ramp and settle; walking,
    within the second step's SSP (spread over the seeds)."""
    share = (seed + 0.5) / seeds
    ramp = load_config(ROOT / "configs" / f"{platform.name}_mujoco.yaml").safety.ramp_time
    walk = walk_params(WalkSettings(steps=4), platform, ramp_time=ramp)
    if not walking:
        return walk.stand_before + 0.5 * share
    return walk.stand_before + walk.dsp + (walk.ssp + walk.dsp) + share * walk.ssp


def push_sets(platform, walking: bool, direction: str, dv: float, time: float) -> list[str]:
    vector = [dv, 0.0, 0.0] if direction == "forward" else [0.0, dv, 0.0]
    sets = [f"world.pushes=[{{time: {time:.4f}, velocity_change: {vector}, duration: {PUSH_DURATION}}}]"]
    return sets + (["script.steps=4"] if walking else ["script.steps=0", "script.stand_after=2.0"])


def largest_push(name: str, walking: bool, direction: str, seeds: int, iterations: int, max_dv: float,
                 scratch: Path) -> dict:
    """Bisection per seed of the largest survived velocity change [m/s]."""
    platform = load_platform(name)
    found = []
    for seed in range(seeds):
        time = push_time(platform, walking, seed, seeds)
        lo, hi = 0.0, max_dv
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            summary = run(name, push_sets(platform, walking, direction, mid, time), scratch / f"{seed}-{mid:.4f}")
            lo, hi = (mid, hi) if summary.get("survived") else (lo, mid)
        found.append(lo)
    worst = min(found)
    return {"platform": name, "mode": "walk" if walking else "stand", "direction": direction,
            "largest_dv_m_s": worst, "per_seed": found, "impulse_Ns": worst * platform.mass,
            "resolution_m_s": max_dv / 2**iterations}


def terrain_cases(name: str) -> dict[str, list[str]]:
    """``--set`` overrides of each §5.7 terrain for ``name``, thesis sizes scaled by its leg length."""
    platform = load_platform(name)
    drc = load_platform("drc_hubo")
    scale = (platform.legs.thigh + platform.legs.shin) / (drc.legs.thigh + drc.legs.shin)
    sole = platform.foot("left").length
    d = platform_defaults(platform)
    slow = [f"script.{k}={SLOWDOWN * d[k]:.3f}" for k in ("ssp", "dsp")]
    tread = 1.2 * sole
    plate = (f"{{x: {0.5 * sole + 1.0:.4f}, y: {-platform.legs.hip_y:.4f}, length: 2.0, "
             f"width: {1.5 * platform.foot('right').width:.4f}, height: {0.5 * INCH * scale:.4f}}}")
    bar = 3.5 * INCH * scale
    bar_stride = (sole + bar + 0.2 * sole) / 2.0
    bar_box = f"{{x: {bar_stride:.4f}, y: 0, length: {bar:.4f}, width: 1.0, height: {bar:.4f}}}"
    block = 10 * INCH * scale
    block_box = f"{{x: {block:.4f}, y: 0, length: {block:.4f}, width: 1.0, height: {6 * INCH * scale:.4f}}}"
    box_mass = 5.35 * platform.mass / drc.mass
    toolbox = (f"world.payloads=[{{body: torso, mass: {box_mass:.3f}, offset: [{0.15 * scale:.4f}, 0, 0], "
               f"size: [{0.3 * scale:.4f}, {0.2 * scale:.4f}, {0.15 * scale:.4f}]}}]")
    return {
        "plate (1/2 in., right foot)": ["script.steps=6", "world.terrain.kind=boxes", f"world.terrain.boxes=[{plate}]"],
        "bar (4x4 in.)": [*slow, "script.steps=4", "script.step_to=true", f"script.stride={bar_stride:.4f}",
                          f"script.foot_lift={0.5 * bar:.4f}", "world.terrain.kind=boxes",
                          f"world.terrain.boxes=[{bar_box}]"],
        "cinder block (6 in.)": [*slow, "script.steps=4", "script.step_to=true", f"script.stride={block / 2:.4f}",
                                 "world.terrain.kind=boxes", f"world.terrain.boxes=[{block_box}]"],
        "rough ground": ["script.steps=8", "world.terrain.kind=rough",
                         f"world.terrain.rough.height={0.015 * scale:.4f}",
                         f"world.terrain.rough.tile={0.1 * scale:.4f}",
                         f"world.terrain.rough.start_x={0.6 * sole:.4f}"],
        "ramp 15°": ["script.steps=8", "world.terrain.kind=slope", "world.terrain.slope_deg=15",
                     f"world.terrain.slope_start_x={0.6 * sole + 0.5 * tread:.4f}"],
        "tool box, standing": ["script.steps=0", "script.stand_after=3.0", toolbox],
        "tool box, walking": ["script.steps=6", toolbox],
    }


FIGURES = ("survived", "fell", "steps", "planned_steps", "distance_m", "planned_distance_m", "zmp_inside_pct",
           "zmp_margin_p5_m", "zmp_near_edge_pct", "com_error_rms_m", "com_error_truth_rms_m",
           "multibody_zmp_margin_p5_m", "max_foot_tilt_deg", "walked_s", "rejected")


def main_bench() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--platforms", nargs="+", default=["mini_hubo", "drc_hubo"])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--max-dv", type=float, default=1.6, help="bisection upper bound [m/s]")
    parser.add_argument("--only", choices=["pushes", "rx28", "terrain"], nargs="+",
                        default=["pushes", "rx28", "terrain"])
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "balance")
    parser.add_argument("--set", action="append", default=[], help="override added to every run (KEY=VALUE)")
    args = parser.parse_args()
    EXTRA[:] = args.set
    args.out.mkdir(parents=True, exist_ok=True)
    results: dict = {"load_average_start": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        scratch = Path(tmp)
        if "pushes" in args.only:
            results["pushes"] = []
            for name in args.platforms:
                for walking in (False, True):
                    for direction in ("forward", "sideways"):
                        row = largest_push(name, walking, direction, args.seeds, args.iterations, args.max_dv,
                                           scratch / f"{name}-{walking}-{direction}")
                        results["pushes"].append(row)
                        print(json.dumps(row), flush=True)
        if "rx28" in args.only and "mini_hubo" in args.platforms:
            figures = run("mini_hubo", ["script.steps=20", "world.actuators.model=realistic"], scratch / "rx28")
            results["rx28_walk"] = {k: figures.get(k) for k in FIGURES}
            print("rx28", json.dumps(results["rx28_walk"]), flush=True)
        if "terrain" in args.only:
            results["terrain"] = []
            for name in args.platforms:
                for terrain, sets in terrain_cases(name).items():
                    figures = run(name, sets, scratch / f"{name}-{len(results['terrain'])}")
                    row = {"platform": name, "terrain": terrain, **{k: figures.get(k) for k in FIGURES}}
                    results["terrain"].append(row)
                    print(json.dumps(row), flush=True)
    results["load_average_end"] = os.getloadavg()
    (args.out / "balance.json").write_text(json.dumps(results, indent=1) + "\n")
    print(f"load average {results['load_average_start']} -> {results['load_average_end']}; "
          f"wrote {args.out / 'balance.json'}")


if __name__ == "__main__":
    main_bench()
