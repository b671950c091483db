"""Chapter-6 figures: DIP pushing postures, wall pushing, CRPC on the Fig. 6.11 surfaces, peg-in-hole success.

    .venv/bin/python bench/posture.py                     # everything (about 15 min on an idle 2-core machine)
    .venv/bin/python bench/posture.py --only dip,push     # parts: dip, push, crpc, peg
    .venv/bin/python bench/posture.py --seeds 10 --out runs/bench_posture

Prints markdown tables (the ones in docs/posture.md) and writes every figure to ``OUT/posture.json``.
Simulated runs are lockstep, so their figures do not depend on the machine's load; the wall time does
(the load average is printed before and after).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from conductor.config import load_config
from conductor.runtime import load_platform, run
from conductor.world import Terrain
from conductor_algorithms.dip import DoubleInvertedPendulum
from conductor_algorithms.hole import trial_overrides
from conductor_algorithms.surfaces import surface_overrides, terrain_overrides
from conductor_algorithms.wall_push import default_wall

ROOT = Path(__file__).resolve().parents[1]
#: Ratios implied by the thesis's postures 2 and 3 (docs/posture.md).
THESIS = DoubleInvertedPendulum(m1=0.638, m2=0.362, l1=1.527, l2=1.0)
#: Pushing postures in simulation: (name, lean θ1 [deg], trunk pitch [deg], posture hold gain [1/s]).
PUSH_POSTURES = (("1 upright", 0.0, 0.0, 1.0), ("2 lean forward", 4.0, 4.0, 1.0), ("3 trunk forward", 0.0, 12.0, 1.0),
                 ("1 upright, no hold", 0.0, 0.0, 0.0))
#: Motion-capture qualities of the peg-in-hole trials: (label, noise [m], latency [s]).
MOCAP_QUALITIES = (("1 mm, 20 ms", 0.001, 0.02), ("3 mm, 100 ms", 0.003, 0.1), ("8 mm, 200 ms", 0.008, 0.2))
#: Disturbed start of the CRPC runs: CoM shift as a share of the sole length, pelvis pitch [deg].
START_SHIFT, START_PITCH = 0.09, 1.0


def load() -> str:
    """The load average as text."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


def table(header: list[str], rows: list[list]) -> str:
    """A markdown table."""
    def cell(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows])


def run_script(config: str, script: str, overrides: list[str], out: Path) -> dict:
    """One lockstep run; its summary."""
    result = run(load_config(ROOT / "configs" / config, ["record.rerun=false", *overrides]), ROOT / "scripts" / script,
                 out)
    return result.summary | {"ok": result.ok, "message": result.message}


def dip_figures() -> dict:
    """Fig. 6.2 and 6.3 from each platform's model and from the thesis's ratios."""
    out = {}
    initial = (math.radians(20.0), 0.0)
    for name, dip in [("thesis ratios", THESIS)] + [(p, DoubleInvertedPendulum.from_model(load_platform(p)))
                                                    for p in ("hubo2", "drc_hubo", "mini_hubo")]:
        height = float(dip.contact_height(*initial))
        t1, t2, f_max = dip.max_force_posture(height, (math.radians(-40.0), math.radians(20.0)))
        upright = dip.upright_posture(height)
        sweep = dip.posture_sweep(initial, 31)
        fig62 = {f"{a:+.0f}": {"zmp_m": dip.zmp(np.array([0.45, 0.575, 0.7]), math.radians(a)).tolist(),
                              "max_force_N": dip.max_force(np.array([0.45, 0.575, 0.7]), math.radians(a)).tolist()}
                 for a in (-20, -10, 0, 10, 20)}
        out[name] = {"m1": dip.m1, "m2": dip.m2, "l1": dip.l1, "l2": dip.l2, "height_m": height,
                     "posture1": {"t1_deg": 20.0, "t2_deg": 0.0, "zmp_m": float(dip.zmp(*initial)),
                                  "max_force_N": float(dip.max_force(*initial))},
                     "posture2": {"t1_deg": math.degrees(t1), "t2_deg": math.degrees(t2), "max_force_N": f_max,
                                  "zmp_m": float(dip.zmp(t1, t2))},
                     "posture3": {"t1_deg": math.degrees(upright[0]), "t2_deg": math.degrees(upright[1]),
                                  "max_force_N": float(dip.max_force(*upright)), "zmp_m": float(dip.zmp(*upright))},
                     "sweep_best": int(np.argmax(sweep["max_force"])) + 1,
                     "sweep": {k: v.tolist() for k, v in sweep.items()}, "fig_6_2": fig62}
    return out


def push_figures(out_dir: Path) -> dict:
    """Wall pushing on Hubo2+ and DRC-Hubo in the postures of :data:`PUSH_POSTURES`."""
    out = {}
    for platform in ("hubo2", "drc_hubo"):
        walls = terrain_overrides(Terrain(kind="boxes", boxes=[default_wall(load_platform(platform))]))
        for name, lean, trunk, hold in PUSH_POSTURES:
            s = run_script(f"{platform}_mujoco.yaml", "push_wall.py",
                           [*walls, "world.self_collision=false",
                            f"script.lean={lean}", f"script.trunk={trunk}", f"script.com_hold={hold}"],
                           out_dir / f"push_{platform}_{name.split()[0]}_{int(hold)}")
            out[f"{platform} {name}"] = {"ok": s["ok"], **s.get("script", {}), **s["algorithms"]["wall_push"],
                                         "wall_time_s": s["wall_time_s"]}
            print(f"  push {platform} {name}: {out[f'{platform} {name}'].get('slope_ratio')}", file=sys.stderr)
    return out


def crpc_figures(out_dir: Path) -> dict:
    """CRPC from a disturbed start on the three surfaces, three robots."""
    out = {}
    for platform in ("hubo2", "drc_hubo", "mini_hubo"):
        p = load_platform(platform)
        shift = START_SHIFT * p.foot("left").length
        for surface in ("rough", "incline", "uneven"):
            s = run_script(f"{platform}_mujoco.yaml", "crpc_stand.py",
                           [*surface_overrides(surface, p), "script.duration=35", f"script.start_shift={shift}",
                            f"script.start_pitch={START_PITCH}"], out_dir / f"crpc_{platform}_{surface}")
            out[f"{platform} {surface}"] = {"ok": s["ok"], **s.get("script", {}), "wall_time_s": s["wall_time_s"],
                                            "phase_start_s": s["algorithms"]["crpc"]["phase_start_s"]}
            print(f"  crpc {platform} {surface}: {out[f'{platform} {surface}'].get('robust')}", file=sys.stderr)
    return out


def peg_figures(out_dir: Path, seeds: int, qualities: list[int]) -> dict:
    """Peg-in-hole on Hubo2+ over seeded hole positions and grasps, for the motion-capture qualities chosen."""
    out = {}
    for label, noise, latency in (MOCAP_QUALITIES[i] for i in qualities):
        trials = []
        for seed in range(seeds):
            s = run_script("hubo2_peg.yaml", "peg_in_hole.py",
                           [*trial_overrides(seed), f"script.feed.noise={noise}", f"script.feed.latency={latency}"],
                           out_dir / f"peg_{seed}_{noise}_{latency}")
            task = pd.read_parquet(out_dir / f"peg_{seed}_{noise}_{latency}" / "log")
            task = task[(task["peg.phase"] >= 1) & (task["peg.phase"] <= 4)]
            trials.append({"seed": seed, "ok": s["ok"], **s.get("script", {}), "wall_time_s": s["wall_time_s"],
                           "task_zmp_max_m": float(task[["crpc.zmp.x", "crpc.zmp.y"]].abs().to_numpy().max()),
                           **s["algorithms"]["peg_in_hole"]})
            print(f"  peg {label} seed {seed}: {trials[-1].get('inserted')}", file=sys.stderr)
        done = [t for t in trials if t.get("inserted") and t.get("task_done")]
        out[label] = {"trials": trials, "success": len(done), "count": len(trials),
                      "time_to_insert_s": [t["time_to_insert_s"] for t in done]}
    return out


def report(figures: dict) -> None:
    """The tables of docs/posture.md."""
    if "dip" in figures:
        rows = []
        for name, d in figures["dip"].items():
            weight = (d["m1"] + d["m2"]) * 9.81
            rows.append([name, d["l1"] / d["l2"], d["m2"] / (d["m1"] + d["m2"]), d["posture2"]["t1_deg"],
                         d["posture2"]["t2_deg"], d["posture3"]["t1_deg"], d["posture3"]["t2_deg"],
                         *(d[f"posture{k}"]["max_force_N"] / weight for k in (1, 2, 3)),
                         d["posture2"]["max_force_N"], d["sweep_best"]])
        print(table(["model", "l1/l2", "m2/M", "P2 θ1 [°]", "P2 θ2 [°]", "P3 θ1 [°]", "P3 θ2 [°]", "F1 / mg",
                     "F2 / mg", "F3 / mg", "F2 [N]", "best of 31"], rows))
    if "push" in figures:
        rows = [[k, v.get("slope_m_per_N", math.nan) * 1e3, v["model_slope_m_per_N"] * 1e3, v.get("slope_ratio"),
                 v.get("r2"), v.get("feet_force_slope_ratio"), v.get("wrist_over_feet_force"),
                 v.get("zmp_at_zero_force_m", math.nan) * 1e3, v.get("force_max_N"), v["tipping_force_N"]]
                for k, v in figures["push"].items()]
        print(table(["run", "slope [mm/N]", "Eq. 6.6 [mm/N]", "ratio", "R²", "ratio (feet force)",
                     "wrist / feet force", "ZMP at 0 N [mm]", "max force [N]", "tipping force [N]"], rows))
    if "crpc" in figures:
        rows = [[k, v.get("robust"), v.get("time_to_robust_s"), v.get("force_difference_N_max"), v.get("moment_Nm_max"),
                 v.get("zmp_m_max", math.nan) * 1e3, v.get("orientation_deg_max")] for k, v in figures["crpc"].items()]
        print(table(["robot, surface", "robust", "time to robust [s]", "|F_l-F_r| max [N]", "|M| max [N·m]",
                     "|ZMP| max [mm]", "orientation max [°]"], rows))
    if "peg" in figures:
        rows = [[k, f"{v['success']}/{v['count']}",
                 float(np.mean(v["time_to_insert_s"])) if v["time_to_insert_s"] else None,
                 max((t.get("tip_off_axis_m") or 0.0) for t in v["trials"]) * 1e3,
                 max(t["task_zmp_max_m"] for t in v["trials"]) * 1e3] for k, v in figures["peg"].items()]
        print(table(["motion capture (noise, latency)", "inserted", "mean time to insert [s]",
                     "largest tip off-axis [mm]", "largest ZMP off center during the task [mm]"], rows))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="dip,push,crpc,peg", help="comma-separated parts")
    parser.add_argument("--seeds", type=int, default=10, help="peg-in-hole seeds per condition")
    parser.add_argument("--mocap", default="0,1,2", help="peg-in-hole: indices of MOCAP_QUALITIES to run")
    parser.add_argument("--out", default="runs/bench_posture", help="output directory")
    args = parser.parse_args(argv)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = set(args.only.split(","))
    print(f"before: {load()}")
    started = time.perf_counter()
    figures: dict = {}
    if "dip" in parts:
        figures["dip"] = dip_figures()
    if "push" in parts:
        figures["push"] = push_figures(out_dir)
    if "crpc" in parts:
        figures["crpc"] = crpc_figures(out_dir)
    if "peg" in parts:
        figures["peg"] = peg_figures(out_dir, args.seeds, [int(i) for i in args.mocap.split(",")])
    report(figures)
    print(f"after {time.perf_counter() - started:.0f} s: {load()}")
    (out_dir / "posture.json").write_text(json.dumps(figures, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
