"""The docs' figures: PNG plots made from runs, one function per figure.

    python docs/figures/make.py                       # the default walk, then every figure into docs/figures/
    python docs/figures/make.py --log walk=runs/walk  # plot an existing run instead of making one
    python docs/figures/make.py --set script.steps=2 --out /tmp/figures --only walk_top

Each figure is a function registered with :func:`figure`: it gets the Parquet log
of its run (a DataFrame), the run's ``summary.json`` and its platform, and returns
a matplotlib figure, saved headless (Agg) as ``<name>.png``. The runs of
:data:`RUNS` are made on demand, once each, under ``--runs`` (``runs/figures/``),
or read from a directory given with ``--log NAME=DIR``; ``--set`` overrides apply
to every run made here. A thesis reproduction (chapter 5 step responses, chapter
6 posture tables) adds a :class:`RunSpec` to :data:`RUNS` if it needs its own run,
and one ``@figure`` function that plots the thesis's number beside ours.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never opens a window
import cv2
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow.dataset as ds
from matplotlib.figure import Figure
from rerun.chunk import RrdReader
from scipy.spatial import ConvexHull

from conductor.config import load_config
from conductor.dashboard import sole_outline
from conductor.model import RobotModel
from conductor.palette import LEFT_FOOT, MEASURED, PLANNED, PLANNED_RIGHT, RIGHT_FOOT, SUPPORT, TRUTH, ZMP_POINT
from conductor.platform import Platform
from conductor.runtime import load_platform, run
from conductor_algorithms.vision.camera_model import camera_pose
from conductor_algorithms.vision.detect import ColourRule, detect
from conductor_algorithms.vision.obstacle_map import MapParams, floor_contacts

ROOT = Path(__file__).resolve().parents[2]
#: Sole sides: plan variable prefix, ``plan.support`` value when that foot alone supports, color.
SIDES = (("plan.lfoot", 1, LEFT_FOOT), ("plan.rfoot", 2, RIGHT_FOOT))


@dataclass(frozen=True)
class RunSpec:
    """A run the figures are made from.

    Attributes:
        config: run config, relative to the repository.
        script: script, relative to the repository.
        overrides: ``--set`` overrides of this run.
    """

    config: str
    script: str
    overrides: tuple[str, ...] = ()


#: The runs figures can ask for, by name.
RUNS: dict[str, RunSpec] = {
    "walk": RunSpec("configs/mini_hubo_mujoco.yaml", "scripts/walk.py", ("record.rerun=false",)),
    "field": RunSpec("configs/mini_hubo_mujoco.yaml", "scripts/avoid_obstacles.py",
                     ("world.terrain.kind=field", "world.terrain.field.seed=0", "record.robot=false")),
}


@dataclass
class Run:
    """One run's outputs, as a figure function sees them.

    Attributes:
        log: every recorded tick (``pandas.read_parquet(DIR / "log")``).
        summary: ``summary.json``.
        platform: the platform named in the log's schema metadata.
        directory: the run's output directory (``run.rrd`` is there when recorded).
    """

    log: pd.DataFrame
    summary: dict
    platform: Platform
    directory: Path


FigureFn = Callable[[Run], Figure]
#: Figure name (the PNG's stem) → (run name, function).
FIGURES: dict[str, tuple[str, FigureFn]] = {}


def figure(name: str, run_name: str) -> Callable[[FigureFn], FigureFn]:
    """Register ``fn(run) -> Figure`` as figure ``name`` (``name.png``) of run ``run_name``."""
    def register(fn: FigureFn) -> FigureFn:
        FIGURES[name] = (run_name, fn)
        return fn
    return register


def read_run(directory: Path) -> Run:
    """A finished run's log, summary and platform (from the log's ``platform`` metadata)."""
    log_dir = directory / "log"
    platform = load_platform(ds.dataset(log_dir).schema.metadata[b"platform"].decode())
    return Run(pd.read_parquet(log_dir), json.loads((directory / "summary.json").read_text()), platform, directory)


def make_run(spec: RunSpec, out: Path, overrides: list[str]) -> Run:
    """Run ``spec`` (plus ``overrides``) into ``out`` and read it back; exits naming the run if it failed."""
    config = load_config(ROOT / spec.config, [*spec.overrides, *overrides])
    result = run(config, ROOT / spec.script, out, config_name=spec.config)
    if not result.ok:
        raise SystemExit(f"{spec.config} {spec.script}: {result.outcome}: {result.message}")
    return read_run(out)


# -- walking: ZMP and CoM against the plan, with the support polygons -------------------------------


def planned_soles(log: pd.DataFrame, platform: Platform) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per foot: (supporting mask (n,), sole corners (n, 4, 2)) from the plan's foot poses and support phase."""
    foot = platform.foot("left")
    support = log["plan.support"].to_numpy()
    out = []
    for prefix, alone, _ in SIDES:
        x, y, yaw = (log[f"{prefix}.{a}"].to_numpy() for a in ("x", "y", "yaw"))
        corners = np.array([sole_outline(*p, foot.length, foot.width) for p in zip(x, y, yaw)])
        out.append(((support == 0) | (support == alone), corners))
    return out


def support_extent(log: pd.DataFrame, platform: Platform, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest coordinate ``axis`` (0 x, 1 y) of the planned support polygon per sample [m]."""
    lo, hi = np.full(len(log), np.inf), np.full(len(log), -np.inf)
    for supporting, corners in planned_soles(log, platform):
        lo = np.where(supporting, np.minimum(lo, corners[:, :, axis].min(axis=1)), lo)
        hi = np.where(supporting, np.maximum(hi, corners[:, :, axis].max(axis=1)), hi)
    return lo, hi


def _color(rgb: tuple[int, int, int]) -> tuple[float, float, float]:
    return tuple(c / 255 for c in rgb)


def _acceptance(summary: dict) -> str:
    s = summary.get("script", {})
    if "zmp_inside_pct" not in s:
        return ""
    return (f"ZMP inside the support polygon {s['zmp_inside_pct']:.2f} % of the samples, "
            f"CoM {100 * s['com_error_rms_m']:.2f} cm RMS from the plan, {s['steps']} steps")


@figure("walk_top", "walk")
def walk_top(r: Run) -> Figure:
    """Top view: planned footprints and double-support polygons, ZMP and CoM planned and measured."""
    log = r.log
    soles = planned_soles(log, r.platform)
    every = np.vstack([c[s].reshape(-1, 2) for s, c in soles])
    span = np.ptp(every, axis=0)
    fig, ax = plt.subplots(figsize=(11, float(np.clip(10 * span[1] / span[0] + 2.0, 3.0, 9.0))), layout="constrained")
    for (supporting, corners), (_, _, color) in zip(soles, SIDES):
        footprints = np.unique(np.round(corners[supporting], 5), axis=0)
        for c in footprints:
            ax.fill(c[:, 0], c[:, 1], facecolor=(*_color(color), 0.12), edgecolor=_color(color), lw=1.0)
    double = np.flatnonzero(np.diff(np.r_[0, (log["plan.support"].to_numpy() == 0).astype(int), 0]))
    for start, end in zip(double[::2], double[1::2]):
        mid = (start + end) // 2
        corners = np.vstack([c[mid] for _, c in soles])
        hull = corners[ConvexHull(corners).vertices]
        ax.fill(hull[:, 0], hull[:, 1], facecolor="none", edgecolor=_color(SUPPORT), lw=0.8, ls="--")
    ax.plot(log["plan.zmp.x"], log["plan.zmp.y"], color=_color(PLANNED), lw=1.2, label="ZMP reference (plan)")
    ax.plot(log["zmp.x"], log["zmp.y"], color=_color(ZMP_POINT), lw=0.6, alpha=0.8, label="ZMP measured (ankle F/T)")
    ax.plot(log["plan.com.x"], log["plan.com.y"], color=_color(PLANNED_RIGHT), lw=1.5, label="CoM planned")
    ax.plot(log["com.x"], log["com.y"], color=_color(MEASURED), lw=0.8, ls="--", label="CoM measured (estimator)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (forward)")
    ax.set_ylabel("y [m] (left)")
    ax.set_title(f"{r.platform.name}: top view. Soles: left blue, right purple; dashed grey: double support\n"
                 f"{_acceptance(r.summary)}", fontsize=10)
    fig.legend(loc="outside lower center", fontsize=8, ncols=4)
    ax.grid(alpha=0.3)
    return fig


@figure("walk_xy", "walk")
def walk_xy(r: Run) -> Figure:
    """ZMP and CoM x and y against time, inside the planned support polygon's extent (shaded)."""
    log = r.log
    t = log["time"].to_numpy()
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True, layout="constrained")
    for axis, (ax, name) in enumerate(zip(axes, "xy")):
        lo, hi = support_extent(log, r.platform, axis)
        ax.fill_between(t, lo, hi, color=_color(SUPPORT), alpha=0.3, lw=0, label="planned support polygon")
        ax.plot(t, log[f"plan.zmp.{name}"], color=_color(PLANNED), lw=1.2, label="ZMP reference")
        ax.plot(t, log[f"zmp.{name}"], color=_color(ZMP_POINT), lw=0.6, alpha=0.8, label="ZMP measured")
        ax.plot(t, log[f"plan.com.{name}"], color=_color(PLANNED_RIGHT), lw=1.5, label="CoM planned")
        ax.plot(t, log[f"com.{name}"], color=_color(MEASURED), lw=0.8, ls="--", label="CoM measured")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", fontsize=8, ncols=5)
    axes[0].set_title(f"{r.platform.name}: ZMP and CoM against the plan. {_acceptance(r.summary)}", fontsize=10)
    axes[1].set_xlabel("run time [s]")
    return fig


# -- obstacle avoidance: what the camera saw, and the walk around it ---------------------------------


def first_frame(directory: Path) -> tuple[float, np.ndarray]:
    """Run time [s] and RGB image of the first ``camera/head`` frame of ``run.rrd``."""
    for chunk in RrdReader(directory / "run.rrd").stream().to_chunks():
        if chunk.entity_path == "/camera/head" and not chunk.is_static:
            row = chunk.to_record_batch().to_pandas().sort_values("sim_time").iloc[0]
            image = cv2.imdecode(np.asarray(row["EncodedImage:blob"][0], dtype=np.uint8), cv2.IMREAD_COLOR)
            return row["sim_time"].total_seconds(), image[:, :, ::-1]
    raise SystemExit(f"{directory / 'run.rrd'}: no camera/head frame (run with record.rerun and camera.record)")


@figure("vision_field", "field")
def vision_field(r: Run) -> Figure:
    """The first head-camera frame with its detections, and the top view of the field walked."""
    s, avoid = r.summary["script"], r.summary["algorithms"]["avoid_obstacles"]
    stamp, image = first_frame(r.directory)
    row = r.log.iloc[int(np.argmin(np.abs(r.log["time"].to_numpy() - stamp)))]
    sensor = r.platform.sensors_of("camera")[0]
    pose = camera_pose(RobotModel(r.platform), sensor, row[[f"joint.{j}.pos" for j in r.platform.joint_names]],
                       row[[f"est.base.{a}" for a in "xyz"]], row[[f"imu.pelvis.q{a}" for a in "wxyz"]])
    fig, (cam, top) = plt.subplots(1, 2, figsize=(13, 5.2), layout="constrained", width_ratios=[1, 1.25])
    cam.imshow(image)
    for blob in detect(image, ColourRule()):
        cam.plot(*np.vstack([blob.contour, blob.contour[:1]]).T, color="yellow", lw=1.0)
        kept = floor_contacts(sensor.camera, pose, blob.foot, MapParams().vertical_deg)
        dropped = np.array([p for p in blob.foot if not (kept == p).all(axis=1).any()]).reshape(-1, 2)
        cam.plot(*kept.T, ".", color="lime", ms=3)
        cam.plot(*dropped.T, "x", color="magenta", ms=3)
    cam.set_title(f"head camera at t = {stamp:.1f} s: blobs (yellow), floor contacts (green),\n"
                  "foot line on vertical edges, dropped (magenta)", fontsize=9)
    cam.axis("off")
    for x, y, length, width, _ in s["boxes"]:
        top.add_patch(plt.Rectangle((x - length / 2, y - width / 2), length, width, color="tab:red", alpha=0.45))
    cells = np.asarray(avoid["map_cells"]).reshape(-1, 2)
    top.plot(*cells.T, "s", color="0.25", ms=1.5, label="obstacle map (final)")
    for k, path in enumerate(avoid["paths"]):
        top.plot(*np.asarray(path).T, color=_color(PLANNED), lw=0.7, alpha=0.5,
                 label="paths planned" if k == 0 else None)
    foot, support = r.platform.foot("left"), r.log["plan.support"].to_numpy()
    for prefix, alone, color in SIDES:  # the footholds: a foot's planned pose while it bears weight
        planted = (support == 0) | (support == alone)
        poses = r.log.loc[planted, [f"{prefix}.{a}" for a in ("x", "y", "yaw")]].to_numpy()
        for x, y, yaw in np.unique(np.round(poses, 4), axis=0):
            corners = sole_outline(x, y, yaw, foot.length, foot.width)
            top.fill(*corners.T, facecolor="none", edgecolor=_color(color), lw=0.6)
    top.plot(r.log["truth.base.x"], r.log["truth.base.y"], color=_color(TRUTH), lw=1.0, label="pelvis (truth)")
    top.plot(*avoid["goal"], "*", color="k", ms=12, label="goal")
    top.set_aspect("equal")
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="lower right")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title(f"{r.platform.name}, {r.summary['driver']}: {s['outcome']} in {s['walks']} segments, "
                  f"{s['walked_s']:.0f} s; goal error {100 * s['goal_error_m']:.1f} cm,\nclosest sole to a box "
                  f"{100 * s['min_clearance_m']:.1f} cm; footholds planned: left blue, right purple", fontsize=9)
    return fig


# -- command line ------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Make the docs' PNG figures.")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures", help="where the PNGs go")
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "figures", help="where runs are made")
    parser.add_argument("--log", action="append", default=[], metavar="NAME=DIR",
                        help=f"use an existing run for NAME (one of {', '.join(RUNS)})")
    parser.add_argument("--set", action="append", default=[], dest="overrides", metavar="KEY=VALUE",
                        help="config override for every run made here")
    parser.add_argument("--only", nargs="+", choices=sorted(FIGURES), help="make only these figures")
    args = parser.parse_args(argv)
    given = dict(item.split("=", 1) for item in args.log)
    unknown = sorted(set(given) - set(RUNS))
    if unknown:
        parser.error(f"--log: unknown run {unknown[0]!r} (runs: {', '.join(RUNS)})")
    runs: dict[str, Run] = {}
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.only or sorted(FIGURES):
        run_name, fn = FIGURES[name]
        if run_name not in runs:
            runs[run_name] = (read_run(Path(given[run_name])) if run_name in given
                              else make_run(RUNS[run_name], args.runs / run_name, args.overrides))
        fig = fn(runs[run_name])
        path = args.out / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
