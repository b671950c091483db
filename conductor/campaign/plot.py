"""The headline plot: the headline figure against the x parameter, one line per ``plot.lines`` value.

Written headless (matplotlib's Agg backend) as ``headline.png`` beside the results
table, and logged with the per-trial figures into ``campaign.rrd`` (saved, never
spawned: ``rerun OUT/campaign.rrd`` opens it).

In ``campaign.rrd``: ``headline`` is the plot (``rr.Image``); ``headline/<line>`` are
its series as ``rr.Scalars`` on the timeline ``x_rank`` (the x values' rank: rerun
timelines are integers or times, and the swept values may be neither), whose
values ``table`` (``rr.TextDocument``, markdown) lists; ``trials/<y>`` is each
trial's headline value on the timeline ``trial`` (its index).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from conductor.campaign.results import SUCCESS, headline, text_table, x_axis
from conductor.campaign.spec import LoadedSpec


def line_label(row: pd.Series, lines: list[str]) -> str:
    """``"kp_scale=0.5, stabilize=True"``: a line's values, each path by its last part."""
    return ", ".join(f"{k.split('.')[-1]}={row[f'param.{k}']}" for k in lines) or "all trials"


def draw(frame: pd.DataFrame, loaded: LoadedSpec, path: Path) -> np.ndarray:
    """Plot the headline to ``path`` (PNG); the image as an RGB array."""
    agg = headline(frame, loaded)
    x = x_axis(loaded)
    column = f"param.{x}" if x else None
    categorical = column is not None and (pd.api.types.is_bool_dtype(agg[column])
                                          or not pd.api.types.is_numeric_dtype(agg[column]))
    ticks = sorted(agg[column].unique(), key=_order) if categorical else []
    lines = loaded.spec.plot.lines
    fig = Figure(figsize=(7, 4.5), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.subplots()
    groups = agg.groupby([f"param.{k}" for k in lines], sort=True) if lines else [((), agg)]
    for _, group in groups:
        if column is None:
            xs = [0] * len(group)
        else:
            group = group.sort_values(column, key=lambda s: s.map(_order))
            xs = [ticks.index(v) for v in group[column]] if categorical else list(group[column])
        ax.plot(xs, group["value"], marker="o", label=line_label(group.iloc[0], lines))
    if categorical:
        ax.set_xticks(range(len(ticks)), [str(t) for t in ticks])
    ax.set_xlabel(x or "(nothing swept)")
    y = loaded.spec.plot.y
    ax.set_ylabel("success rate [%]" if y == SUCCESS else f"mean {y}")
    if y == SUCCESS:
        ax.set_ylim(-5, 105)
    ax.set_title(f"{loaded.name}: {len(frame)} trials")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    fig.savefig(path)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def record(frame: pd.DataFrame, loaded: LoadedSpec, image: np.ndarray, path: Path) -> None:
    """Write ``campaign.rrd``: the plot, its series, the table, and every trial's headline value."""
    rec = rr.RecordingStream("conductor_campaign")
    rec.save(str(path))
    rec.log("headline", rr.Image(image), static=True)
    rec.log("table", rr.TextDocument(f"```\n{text_table(frame, loaded)}\n```", media_type=rr.MediaType.MARKDOWN),
            static=True)
    agg = headline(frame, loaded)
    x = x_axis(loaded)
    ranks = {v: i for i, v in enumerate(sorted(agg[f"param.{x}"].unique(), key=_order))} if x else {}
    lines = loaded.spec.plot.lines
    for _, row in agg.iterrows():
        if not math.isnan(row["value"]):
            rec.set_time("x_rank", sequence=ranks.get(row[f"param.{x}"], 0) if x else 0)
            rec.log(f"headline/{_entity(line_label(row, lines))}", rr.Scalars(float(row["value"])))
    y = loaded.spec.plot.y
    for _, row in frame.iterrows():
        value = float(row["success"]) if y == SUCCESS else pd.to_numeric(row.get(y), errors="coerce")
        if value is not None and not math.isnan(value):
            rec.set_time("trial", sequence=int(row["index"]))
            rec.log(f"trials/{_entity(y)}", rr.Scalars(float(value)))
    rec.flush()


def _order(value: object) -> tuple:
    return (0, value, "") if isinstance(value, (int, float)) and not isinstance(value, bool) else (1, 0, str(value))


def _entity(text: str) -> str:
    return "".join(c if c.isalnum() or c in "._-=" else "_" for c in text)
