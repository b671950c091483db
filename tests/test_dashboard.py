"""Dashboards: a short MuJoCo stand recorded to ``run.rrd`` and read back with ``rerun.chunk.RrdReader``."""

from __future__ import annotations

import textwrap
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rerun.chunk import RrdReader

from conductor.config import load_config
from conductor.dashboard import double_support_strips, footprint_strips, recorded_names, series_style
from conductor.recording import Recorder, entity_path
from conductor.runtime import load_platform, run
from conductor.script import ScriptContext, load_script

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
STAND = ROOT / "scripts" / "stand.py"
# 1.0 s at 200 Hz is 200 ticks; flushing every 0.3 s writes 3 x 60 rows in the loop and the
# last 20 only in Recorder.close(), so a lost final flush shows in the counts.
OVERRIDES = ["script.duration=1.0", "record.flush_period=0.3"]
TICKS = 200

WALK_VIEW_SCRIPT = """
from dataclasses import dataclass

from conductor.dashboard import recorded_names, setup_top_view, style_series, walking_blueprint
from conductor.model import RobotModel


@dataclass
class Sole:
    side: str
    x: float
    y: float
    yaw: float


def build(ctx):
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    ctx.duration = 1.0
    model = RobotModel(ctx.platform)
    feet = {s: model.foot_pose(s, ctx.platform.home_pose())[1] for s in ("left", "right")}
    mid = 0.5 * (feet["left"] + feet["right"])
    style_series(ctx)
    setup_top_view(ctx, [Sole(s, *(p - mid)[:2], 0.0) for s, p in feet.items()])


def blueprint(ctx):
    return walking_blueprint(ctx.platform, recorded_names(ctx))
"""


@dataclass
class Recording:
    """What a ``run.rrd`` holds: temporal rows and static components per entity, and the blueprint."""

    temporal: dict[str, list[pd.DataFrame]] = field(default_factory=lambda: defaultdict(list))
    static: dict[str, dict] = field(default_factory=dict)
    views: dict[str, dict] = field(default_factory=dict)

    def rows(self, entity: str) -> pd.DataFrame:
        """All temporal rows of ``entity``, sorted by ``sim_time``."""
        return pd.concat(self.temporal[entity]).sort_values("sim_time", ignore_index=True)


def read_recording(path: Path) -> Recording:
    """Read every chunk of the recording and the blueprint stores of ``path``."""
    reader = RrdReader(path)
    out = Recording()
    for chunk in reader.stream().to_chunks():
        if chunk.entity_path == "/__properties":
            continue
        frame = chunk.to_record_batch().to_pandas()
        if chunk.is_static:
            out.static.setdefault(chunk.entity_path, {}).update(frame.iloc[-1].to_dict())
        else:
            out.temporal[chunk.entity_path].append(frame)
    blueprints = reader.blueprints()
    views: dict[str, dict] = defaultdict(dict)
    for store in blueprints:
        for chunk in reader.stream(store=store).to_chunks():
            row = chunk.to_record_batch().to_pylist()[-1]
            view = chunk.entity_path.removesuffix("/ViewContents")
            if "ViewBlueprint:display_name" in row:
                views[view]["name"] = row["ViewBlueprint:display_name"][0]
                views[view]["class"] = row["ViewBlueprint:class_identifier"][0]
                views[view]["origin"] = row["ViewBlueprint:space_origin"][0]
            if "ViewContents:query" in row:
                views[view]["query"] = row["ViewContents:query"]
    out.views = {v["name"]: v for v in views.values() if "name" in v} if blueprints else {}
    return out


def run_recorded(tmp_path: Path, script: Path) -> tuple[Recording, pd.DataFrame, dict]:
    """Run ``script`` on the MuJoCo Mini-Hubo; return the recording, the Parquet log and the summary."""
    result = run(load_config(CONFIG, OVERRIDES), script, tmp_path / "out", config_name=str(CONFIG))
    assert result.ok, result.message
    return read_recording(tmp_path / "out" / "run.rrd"), pd.read_parquet(tmp_path / "out" / "log"), result.summary


def stand_context() -> ScriptContext:
    """The context ``scripts/stand.py`` builds, as the runtime would make it."""
    config = load_config(CONFIG, OVERRIDES)
    platform = load_platform(config.platform)
    ctx = ScriptContext(platform=platform, config=config, period=1.0 / config.loop.rate, config_name=str(CONFIG))
    load_script(STAND).build(ctx)
    return ctx


def test_stand_recording_has_every_sample_styles_and_blueprint(tmp_path):
    rec, log, summary = run_recorded(tmp_path, STAND)
    ticks = summary["ticks"]
    assert ticks == TICKS and len(log) == TICKS

    # every recorded variable is an entity, and these are the ones the runtime really built
    names = recorded_names(stand_context())
    assert {f"/{entity_path(n)}" for n in names} == {e for e in rec.temporal if e.startswith("/state/")}
    assert set(names) == set(log.columns) - {"tick"}
    for entity in ("/state/zmp/x", "/state/zmp/y", "/state/com/x", "/state/loop/period", "/state/truth/zmp/x"):
        assert entity in rec.temporal

    # one sample per tick on every entity, at t = k * period, values equal to the Parquet log
    expected_ns = np.round(log["time"].to_numpy() * 1e9).astype(np.int64)
    for name in names:
        rows = rec.rows(f"/{entity_path(name)}")
        assert len(rows) == ticks, name
        np.testing.assert_array_equal(rows["sim_time"].astype("int64").to_numpy(), expected_ns, err_msg=name)
    zmp = np.array([v[0] for v in rec.rows("/state/zmp/x")["Scalars:scalars"]])
    np.testing.assert_array_equal(zmp, log["zmp.x"].to_numpy())

    # legends logged once, statically
    assert list(rec.static["/state/zmp/x"]["SeriesLines:names"]) == ["ZMP measured"]
    assert list(rec.static["/state/truth/zmp/y"]["SeriesLines:names"]) == ["ZMP truth (sim)"]
    assert list(rec.static["/state/joint/LKN/ref"]["SeriesLines:names"]) == ["LKN ref"]

    # the blueprint is in the file, and every series it shows exists in the recording
    assert set(rec.views) == {"ZMP x [m]", "ZMP y [m]", "CoM x [m]", "CoM y [m]",
                              "Loop period, lateness [s]", "Loop stages [s]"}
    assert rec.views["ZMP x [m]"]["query"] == ["+ /state/zmp/x", "+ /state/truth/zmp/x"]
    for view in rec.views.values():
        for query in view["query"]:
            assert query.removeprefix("+ ") in rec.temporal, (view["name"], query)


def test_walking_dashboard_top_view(tmp_path):
    script = tmp_path / "walk_view.py"
    script.write_text(textwrap.dedent(WALK_VIEW_SCRIPT))
    rec, log, summary = run_recorded(tmp_path, script)

    # moving points: one per tick, equal to the logged ZMP and CoM
    for entity, (x, y) in {"/top/zmp": ("zmp.x", "zmp.y"), "/top/com": ("com.x", "com.y")}.items():
        rows = rec.rows(entity)
        assert len(rows) == summary["ticks"] == TICKS
        points = np.array([p[0] for p in rows["Points2D:positions"]])
        np.testing.assert_allclose(points, log[[x, y]].to_numpy(), rtol=1e-6, atol=1e-7)  # stored as float32
        assert len(rec.static[entity]["Points2D:colors"]) == 1
    assert "/top/zmp_ref" not in rec.temporal  # no planner in this run: no plan.* point

    # static geometry: two closed sole outlines and the double-support hull around both
    foot = load_platform("mini_hubo").foot("left")
    soles = [np.vstack(s) for s in rec.static["/top/footprints"]["LineStrips2D:strips"]]
    assert len(soles) == 2 and all(np.allclose(s[0], s[-1]) for s in soles)
    assert [np.ptp(s[:, 0]) for s in soles] == pytest.approx([foot.length] * 2, abs=1e-6)  # float32 on disk
    hull = np.vstack(rec.static["/top/support"]["LineStrips2D:strips"][0])
    width = np.ptp(np.vstack(soles)[:, 1])
    assert np.ptp(hull, axis=0) == pytest.approx([foot.length, width], abs=1e-6)

    # blueprint: top view over top/, leg joints ref vs measured, no view for absent plan.* variables
    views = rec.views
    top = views["Top view (x right, y down)"]
    assert top["class"] == "2D" and top["origin"] == "/top"
    legs = [n for n in views if n.endswith(" [rad]")]
    assert sorted(legs) == sorted(f"{s}{j} [rad]" for s in "LR" for j in ("HY", "HR", "HP", "KN", "AP", "AR"))
    assert views["LKN [rad]"]["query"] == ["+ /state/joint/LKN/ref", "+ /state/joint/LKN/pos"]
    assert views["Swing-foot height [m]"]["query"] == ["+ /state/est/lfoot/z", "+ /state/est/rfoot/z"]
    assert not any("plan" in q for v in views.values() for q in v.get("query", []))


def test_lost_final_flush_shows_in_sample_counts(tmp_path, monkeypatch):
    def close_without_flush(self):  # let the writer finish the in-loop flushes, drop the rest
        self._queue.put(None)
        self._writer.join()
        self.rec.disconnect()
        self.rec = None

    monkeypatch.setattr(Recorder, "close", close_without_flush)
    result = run(load_config(CONFIG, OVERRIDES), STAND, tmp_path / "out")
    rec = read_recording(tmp_path / "out" / "run.rrd")
    assert result.summary["ticks"] == TICKS
    assert len(rec.rows("/state/zmp/x")) == 180  # the 20 rows after the last in-loop flush are lost


def test_footprint_geometry():
    strips = footprint_strips([[0.0, 0.0], [1.0, 0.0]], [0.0, np.pi / 2], length=0.2, width=0.1)
    first, turned = (np.array(s) for s in strips.strips.as_arrow_array().to_pylist())
    assert first.shape == (5, 2) and np.allclose(first[0], first[-1])
    assert np.ptp(first, axis=0) == pytest.approx([0.2, 0.1])
    assert np.ptp(turned, axis=0) == pytest.approx([0.1, 0.2])  # yawed 90°: long side along y


def test_double_support_follows_steps():
    @dataclass
    class Hold:
        side: str
        x: float
        y: float
        yaw: float = 0.0

    holds = [Hold("left", 0.0, 0.05), Hold("right", 0.0, -0.05), Hold("left", 0.1, 0.05), Hold("right", 0.2, -0.05)]
    hulls = [np.array(s) for s in double_support_strips(holds, 0.1, 0.04).strips.as_arrow_array().to_pylist()]
    assert len(hulls) == 3  # the start stance, then after each of the two steps
    assert [tuple(np.round(np.ptp(h, axis=0), 6)) for h in hulls] == [(0.1, 0.14), (0.2, 0.14), (0.2, 0.14)]
    assert np.min(hulls[2][:, 0]) == pytest.approx(0.05)  # spans the left foot at 0.1 and the right at 0.2


def test_series_style_names():
    assert series_style("plan.zmp.x")[0] == "ZMP ref"
    assert series_style("joint.RAP.pos")[0] == "RAP measured"
    assert series_style("loop.stage.read")[0] == "read"
    assert series_style("joint.RAP.cmd") is None and series_style("ft.lfoot.fz") is None
