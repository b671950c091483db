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
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow.dataset as ds
from matplotlib.figure import Figure
from scipy.spatial import ConvexHull

from conductor.config import load_config
from conductor.dashboard import sole_outline
from conductor.palette import LEFT_FOOT, MEASURED, PLANNED, PLANNED_RIGHT, RIGHT_FOOT, SUPPORT, ZMP_POINT
from conductor.platform import Platform
from conductor.runtime import load_platform, run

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
}


@dataclass
class Run:
    """One run's outputs, as a figure function sees them.

    Attributes:
        log: every recorded tick (``pandas.read_parquet(DIR / "log")``).
        summary: ``summary.json``.
        platform: the platform named in the log's schema metadata.
    """

    log: pd.DataFrame
    summary: dict
    platform: Platform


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
    return Run(pd.read_parquet(log_dir), json.loads((directory / "summary.json").read_text()), platform)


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
