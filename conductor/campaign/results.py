"""The results table: one row per finished trial, and the headline figure per swept value.

Columns of ``results.parquet``: ``trial`` (id), ``index``, ``draw``, ``replicate``,
``seed``, one ``param.<path>`` per swept path, ``outcome``, ``reason``,
``exit_code``, ``success``, ``trial_wall_s`` (the trial's wall time seen by its
worker, start-up included [s]), ``host``, then every figure of the run's
``summary.json`` flattened to dotted keys (``script.zmp_inside_pct``,
``loop.lateness_ms.p99``, ``real_time_factor``...). Lists become JSON text.

A trial succeeds when its outcome is ``completed`` and it meets every
``success`` requirement of the spec; a requirement on a figure the trial lacks fails.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pandas as pd

from conductor.campaign.spec import LoadedSpec, Requirement

#: Summary keys that are not figures (the reason column carries the message's first line).
NOT_FIGURES = ("message", "script.path")
#: The ``plot.y`` that means the success rate.
SUCCESS = "success"
#: Outcomes of trials that did not run through (the others ran, and succeeded or failed).
ERRORS = ("error", "crashed", "timeout", "bad_input")


def flatten(summary: dict[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """``{"loop": {"ticks": 60}}`` → ``{"loop.ticks": 60}``; lists as JSON text."""
    out: dict[str, Any] = {}
    for key, value in (summary or {}).items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        elif isinstance(value, (list, tuple)):
            out[name] = json.dumps(value)
        elif name not in NOT_FIGURES:
            out[name] = value
    return out


def meets(figures: dict[str, Any], requirement: Requirement) -> bool:
    """True when the figure exists and satisfies the requirement."""
    value = figures.get(requirement.figure)
    if value is None:
        return False
    if requirement.equals is not None and value != requirement.equals:
        return False
    if requirement.min is not None or requirement.max is not None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            return False
        if requirement.min is not None and value < requirement.min:
            return False
        if requirement.max is not None and value > requirement.max:
            return False
    return True


def succeeded(result: dict[str, Any], requirements: list[Requirement]) -> bool:
    """The spec's success: outcome ``completed`` and every requirement met."""
    if result["outcome"] != "completed":
        return False
    figures = flatten(result.get("summary"))
    return all(meets(figures, r) for r in requirements)


def category(result: dict[str, Any], requirements: list[Requirement]) -> str:
    """``ok`` (succeeded), ``fail`` (ran, did not succeed: fell, faulted, missed a requirement) or ``error``."""
    if succeeded(result, requirements):
        return "ok"
    return "error" if result["outcome"] in ERRORS else "fail"


def table(results: list[dict[str, Any]], loaded: LoadedSpec) -> pd.DataFrame:
    """The results table of ``results`` (``result.json`` mappings), ordered by trial index."""
    rows = []
    for r in sorted(results, key=lambda r: r["index"]):
        row = {"trial": r["id"], "index": r["index"], "draw": r["draw"], "replicate": r["replicate"],
               "seed": r["seed"]}
        row.update({f"param.{k}": r["params"].get(k) for k in loaded.swept})
        row.update({"outcome": r["outcome"], "reason": r["reason"], "exit_code": r["exit_code"],
                    "success": succeeded(r, loaded.spec.success), "trial_wall_s": r["trial_wall_s"],
                    "host": r["host"]})
        row.update({k: v for k, v in flatten(r.get("summary")).items() if k not in row})
        rows.append(row)
    return _parquet_safe(pd.DataFrame(rows))


def x_axis(loaded: LoadedSpec) -> str:
    """The swept path on the plot's x axis: ``plot.x``, else the first swept path ('' when nothing is swept)."""
    return loaded.spec.plot.x or next(iter(loaded.swept), "")


def headline(frame: pd.DataFrame, loaded: LoadedSpec) -> pd.DataFrame:
    """Per line (``plot.lines`` values) and x value: trials, successes, and the headline ``value``.

    ``value`` is the success rate [%] for ``plot.y: success``, else the mean of the figure.
    """
    keys = [f"param.{k}" for k in loaded.spec.plot.lines]
    x = x_axis(loaded)
    if x and f"param.{x}" not in keys:
        keys.append(f"param.{x}")
    y = loaded.spec.plot.y
    if frame.empty:
        return pd.DataFrame(columns=[*keys, "trials", "successes", "value"])
    grouped = frame.groupby(keys, dropna=False, sort=True) if keys else [((), frame)]
    rows = []
    for values, group in grouped:
        values = values if isinstance(values, tuple) else (values,)
        value = 100.0 * group["success"].mean() if y == SUCCESS else _mean(group, y)
        rows.append({**dict(zip(keys, values)), "trials": len(group), "successes": int(group["success"].sum()),
                     "value": value})
    return pd.DataFrame(rows)


def text_table(frame: pd.DataFrame, loaded: LoadedSpec) -> str:
    """The console table: the headline per line and x value, then the outcome counts."""
    agg = headline(frame, loaded)
    y = loaded.spec.plot.y
    label = "success %" if y == SUCCESS else f"mean {y}"
    header = [c.removeprefix("param.") for c in agg.columns if c.startswith("param.")] + ["trials", "ok", label]
    body = [[_fmt(row[c]) for c in agg.columns if c.startswith("param.")]
            + [str(int(row["trials"])), str(int(row["successes"])), _fmt(row["value"])] for _, row in agg.iterrows()]
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths)) for r in body]
    counts = frame["outcome"].value_counts().to_dict() if not frame.empty else {}
    lines.append("outcomes: " + (", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "none"))
    return "\n".join(lines)


def _mean(group: pd.DataFrame, column: str) -> float:
    if column not in group:
        return math.nan
    return float(pd.to_numeric(group[column], errors="coerce").mean())


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def _parquet_safe(frame: pd.DataFrame) -> pd.DataFrame:
    """Columns holding more than one kind of value (a figure that is a number here, text there) become text."""
    for column in frame.columns:
        kinds = {type(v) for v in frame[column] if v is not None and not (isinstance(v, float) and math.isnan(v))}
        if len(kinds) > 1 and not kinds <= {int, float}:
            frame[column] = [None if v is None else str(v) for v in frame[column]]
    return frame
