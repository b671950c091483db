"""Dashboards: a short MuJoCo stand recorded to ``run.rrd`` and read back with ``rerun.chunk.RrdReader``."""

from __future__ import annotations

import textwrap
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from rerun.chunk import RrdReader
from scipy.spatial.transform import Rotation

from conductor.config import load_config
from conductor.dashboard import double_support_strips, footprint_strips, recorded_names, series_style
from conductor.model import RobotModel
from conductor.recording import Recorder, entity_path
from conductor.robot_view import BlockKinematics, RobotView, geometry_archetypes, urdf_visuals
from conductor.runtime import load_platform, run
from conductor.script import ScriptContext, load_script
from conductor.state import Schema, State, Variable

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
    assert set(rec.views) == {"Robot (3D)", "ZMP x [m]", "ZMP y [m]", "CoM x [m]", "CoM y [m]",
                              "Loop period, lateness [s]", "Loop stages [s]"}
    assert rec.views["ZMP x [m]"]["query"] == ["+ /state/zmp/x", "+ /state/truth/zmp/x"]
    for view in rec.views.values():
        if view["class"] == "3D":
            continue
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


# -- the 3D robot ------------------------------------------------------------------------------------


def transforms(rec: Recording, entity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sim_time [ns], translations (n, 3), quaternions (n, 4) x, y, z, w) of a link entity."""
    rows = rec.rows(entity)
    return (rows["sim_time"].astype("int64").to_numpy(), np.array([t[0] for t in rows["Transform3D:translation"]]),
            np.array([q[0] for q in rows["Transform3D:quaternion"]]))


def test_robot_posed_every_tick_by_forward_kinematics(tmp_path):
    script = tmp_path / "walk_view.py"
    script.write_text(textwrap.dedent(WALK_VIEW_SCRIPT))
    rec, log, summary = run_recorded(tmp_path, script)
    platform = load_platform("mini_hubo")
    model = RobotModel(platform)
    links = [f.name for f in model.model.frames if f.type == pin.FrameType.BODY]
    assert len(links) == 28 and f"/world/robot/{platform.base_link}" in rec.temporal

    # every URDF link is an entity with one transform per tick on sim_time, and its boxes statically
    expected_ns = np.round(log["time"].to_numpy() * 1e9).astype(np.int64)
    for link in links:
        times, translation, quaternion = transforms(rec, f"/world/robot/{link}")
        np.testing.assert_array_equal(times, expected_ns, err_msg=link)
        assert np.allclose(np.linalg.norm(quaternion, axis=1), 1.0, atol=1e-6), link
        assert len(rec.static[f"/world/robot/{link}/geometry"]["Boxes3D:half_sizes"]) >= 1, link

    # a link's recorded pose is forward kinematics of the logged joints on the simulator's base pose
    q = log[[f"joint.{j}.pos" for j in platform.joint_names]].to_numpy()
    base = log[["truth.base.x", "truth.base.y", "truth.base.z"]].to_numpy()
    rpy = log[["truth.base.roll", "truth.base.pitch", "truth.base.yaw"]].to_numpy()
    _, translation, quaternion = transforms(rec, "/world/robot/left_foot")
    for k in (0, 57, 199):
        xyzw = Rotation.from_euler("xyz", rpy[k]).as_quat()
        rot, pos = model.frame_pose("left_foot", q[k], base[k], np.r_[xyzw[3], xyzw[:3]])
        np.testing.assert_allclose(translation[k], pos, atol=2e-6)  # float32 on disk
        assert np.allclose(Rotation.from_quat(quaternion[k]).as_matrix(), rot, atol=1e-5)
    assert translation[:, 2].max() < 0.01  # the sole stays on the ground while standing

    # CoM and ZMP as 3D points, the ZMP in the plane of the soles
    com = np.array([p[0] for p in rec.rows("/world/com")["Points3D:positions"]])
    np.testing.assert_allclose(com, log[["com.x", "com.y", "com.z"]].to_numpy(), rtol=1e-6, atol=1e-7)
    zmp_rows = rec.rows("/world/zmp")
    zmp = np.array([p[0] for p in zmp_rows["Points3D:positions"]])
    shown = log["zmp.x"].notna().to_numpy()
    assert len(zmp) == shown.sum() >= TICKS - 5
    np.testing.assert_allclose(zmp[:, :2], log.loc[shown, ["zmp.x", "zmp.y"]].to_numpy(), rtol=1e-6, atol=1e-7)
    assert np.abs(zmp[:, 2]).max() < 0.01

    # force arrows at the feet: the F/T force in the world, scaled; standing, they hold the weight
    weight = model.total_mass * 9.81
    vectors = {s: np.array([v[0] for v in rec.rows(f"/world/grf/{s}")["Arrows3D:vectors"]])
               for s in ("lfoot", "rfoot")}
    assert all(len(v) == TICKS for v in vectors.values())
    scale = (platform.legs.thigh + platform.legs.shin) / weight
    total = (vectors["lfoot"][-50:, 2] + vectors["rfoot"][-50:, 2]) / scale
    assert total == pytest.approx(np.full(50, weight), rel=0.05)

    # support polygon: both soles, one closed strip per tick, around the ZMP
    strips = rec.rows("/world/support")["LineStrips3D:strips"]
    assert len(strips) == TICKS
    last = np.vstack(strips.iloc[-1][0])
    assert np.allclose(last[0], last[-1])
    foot = platform.foot("left")
    assert np.ptp(last[:, 0]) == pytest.approx(foot.length, abs=2e-3)
    assert np.ptp(last[:, 1]) > 2 * foot.width

    # planned footprints on the ground, and the blueprint opens on the 3D view
    assert len(rec.static["/world/footprints"]["LineStrips3D:strips"]) == 2
    robot = rec.views["Robot (3D)"]
    assert robot["class"] == "3D" and robot["origin"] == "/world"


def test_robot_off_in_record_config(tmp_path):
    result = run(load_config(CONFIG, [*OVERRIDES, "record.robot=false"]), STAND, tmp_path / "out")
    assert result.ok, result.message
    rec = read_recording(tmp_path / "out" / "run.rrd")
    assert not [e for e in [*rec.temporal, *rec.static] if e.startswith("/world")]
    assert "Robot (3D)" not in rec.views and "ZMP x [m]" in rec.views


def test_urdf_shapes_and_meshes(tmp_path):
    urdf = tmp_path / "toy.urdf"
    urdf.write_text("""<robot name="toy"><link name="a">
      <visual><origin xyz="0 0 0.1" rpy="0 0 1.5707963267948966"/>
        <geometry><box size="0.2 0.1 0.4"/></geometry></visual>
      <visual><geometry><cylinder radius="0.05" length="0.3"/></geometry></visual>
      <visual><geometry><sphere radius="0.02"/></geometry></visual>
      <visual><geometry><mesh filename="a.stl"/></geometry></visual></link></robot>""")
    visuals = urdf_visuals(urdf)
    box, cylinder, sphere = visuals.links["a"]
    assert (box.shape, box.half_sizes, box.center) == ("box", (0.1, 0.05, 0.2), (0.0, 0.0, 0.1))
    assert np.allclose(Rotation.from_quat(box.quaternion).apply([1, 0, 0]), [0, 1, 0])  # yawed 90°
    assert (cylinder.shape, cylinder.half_sizes) == ("cylinder", (0.05, 0.05, 0.15))
    assert (sphere.shape, sphere.half_sizes) == ("sphere", (0.02, 0.02, 0.02))
    assert visuals.skipped == ["a: mesh"]
    kinds = [type(a).__name__ for a in geometry_archetypes(visuals.links["a"])]
    assert kinds == ["Boxes3D", "Cylinders3D", "Ellipsoids3D"]


def test_without_simulator_the_estimator_and_imu_pose_the_base():
    platform = load_platform("mini_hubo")
    extra = [Variable(f"est.base.{a}", "m", "pelvis position") for a in "xyz"]
    schema = Schema.for_platform(platform, extra)
    view = RobotView(platform, schema)
    assert view.base_source == "est"
    state = State(schema)
    state.assign("joint.*.pos", platform.home_pose())
    state.assign("est.base.[xyz]", [0.1, -0.2, platform.home_base_height])
    state["time"] = 0.0
    rows = []
    for yaw in (np.radians(30), np.radians(40)):  # the start heading is removed, as the estimator does
        state.assign("imu.pelvis.q[wxyz]", [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        rows.append(state.values.copy())
    ok, poses = view.poses(np.array(rows))
    foot = view.links.index("left_foot")
    model = RobotModel(platform)
    for k, yaw in enumerate((0.0, np.radians(10))):
        rot, pos = model.frame_pose("left_foot", platform.home_pose(), [0.1, -0.2, platform.home_base_height],
                                    [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        np.testing.assert_allclose(poses[k, foot, :3, 3], pos, atol=1e-12)
        np.testing.assert_allclose(poses[k, foot, :3, :3], rot, atol=1e-12)
    assert ok.all()
    state["joint.LKN.pos"] = np.nan  # a row without a measured joint is not posed
    assert not view.poses(state.values[None, :])[0].any()


@pytest.mark.parametrize("name", ["mini_hubo", "hubo2", "drc_hubo"])
def test_block_kinematics_is_pinocchio_forward_kinematics(name):
    platform = load_platform(name)
    model = RobotModel(platform)
    frames = [i for i, f in enumerate(model.model.frames) if f.type == pin.FrameType.BODY]
    rng = np.random.default_rng(3)
    lower = np.array([j.lower for j in platform.joints])
    upper = np.array([j.upper for j in platform.joints])
    q = rng.uniform(lower, upper, (5, len(lower)))
    position = rng.normal(size=(5, 3))
    quat = rng.normal(size=(5, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    poses = BlockKinematics(model, frames).poses(q, position, quat)
    for k in range(5):
        for j, f in enumerate(frames):
            rot, pos = model.frame_pose(model.model.frames[f].name, q[k], position[k], quat[k])
            np.testing.assert_allclose(poses[k, j, :3, 3], pos, atol=1e-12)
            np.testing.assert_allclose(poses[k, j, :3, :3], rot, atol=1e-12)


def test_a_failing_robot_view_keeps_the_recording(tmp_path, monkeypatch):
    def broken(self, rows):
        raise FloatingPointError("injected")

    monkeypatch.setattr(RobotView, "poses", broken)
    with pytest.warns(RuntimeWarning, match=r"3D robot stops at t = 0\.000 s: FloatingPointError: injected"):
        result = run(load_config(CONFIG, OVERRIDES), STAND, tmp_path / "out")
    assert result.ok, result.message
    rec = read_recording(tmp_path / "out" / "run.rrd")
    assert len(rec.rows("/state/zmp/x")) == TICKS and "/world/robot/pelvis" not in rec.temporal
    assert len(pd.read_parquet(tmp_path / "out" / "log")) == TICKS
