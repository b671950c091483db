"""Chapter-6 dashboards: a short CRPC stand recorded and read back (the ZMP difference, forces, moments and
posture targets are in the recording with their legends and views); the push and peg views resolve."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from test_dashboard import read_recording

from conductor.config import load_config
from conductor.dashboard import recorded_names
from conductor.recording import entity_path
from conductor.runtime import load_platform, run
from conductor.script import ScriptContext, load_script
from conductor.world import Terrain
from conductor_algorithms.posture_dashboard import peg_views, push_views
from conductor_algorithms.surfaces import terrain_overrides
from conductor_algorithms.wall_push import default_wall

ROOT = Path(__file__).resolve().parents[1]


def test_crpc_recording_has_the_zmp_difference_forces_and_posture_targets(tmp_path):
    config = load_config(ROOT / "configs" / "mini_hubo_mujoco.yaml",
                         ["script.duration=1.5", "script.crpc.start_time=0.5", "record.flush_period=0.3"])
    result = run(config, ROOT / "scripts" / "crpc_stand.py", tmp_path)
    assert result.ok, result.message
    rec, log = read_recording(tmp_path / "run.rrd"), pd.read_parquet(tmp_path / "log")
    views = {
        "Foot F_z [N]", "F_l - F_r [N] (Eq. 6.15)", "Ankle moments [N·m]",
        "ZMP from the support center [m] (Eq. 6.11)", "ZMP difference of the feet [m] (Eq. 6.14)",
        "Upper-body orientation error [rad] (Eq. 6.13)", "CoM shift [m] (Eq. 6.16)",
        "Pelvis orientation [rad] (Eq. 6.13)", "Leg lift [m] (Eq. 6.15)", "Sole tilts [rad] (Eq. 6.14)",
        "CRPC phase",
    }
    assert views <= set(rec.views)
    for view in rec.views.values():
        for query in view["query"]:
            assert query.removeprefix("+ ") in rec.temporal, (view["name"], query)
    assert list(rec.static["/state/crpc/dzmp/x"]["SeriesLines:names"]) == ["ZMP difference x"]
    dzmp = np.array([v[0] for v in rec.rows("/state/crpc/dzmp/x")["Scalars:scalars"]])
    np.testing.assert_array_equal(dzmp, log["crpc.dzmp.x"].to_numpy())
    assert (log["crpc.phase"] >= 1).any() and log["crpc.cmd.pitch"].abs().max() > 0.0  # the targets moved


def context(config_name: str, script: str, overrides: list[str]) -> ScriptContext:
    config = load_config(ROOT / "configs" / config_name, overrides)
    ctx = ScriptContext(platform=load_platform(config.platform), config=config, period=0.005)
    load_script(ROOT / "scripts" / script).build(ctx)
    return ctx


def test_push_and_peg_views_show_recorded_variables():
    walls = terrain_overrides(Terrain(kind="boxes", boxes=[default_wall(load_platform("hubo2"))]))
    names = recorded_names(context("hubo2_mujoco.yaml", "push_wall.py", [*walls, "world.self_collision=false"]))
    views = push_views(names)
    assert len(views) == 4
    for name in ("push.lhand.fx", "push.lhand.x", "push.rhand.fz", "push.zmp_model", "push.cmd.pitch"):
        assert name in names  # the force vectors and their points, for arrows
    names = recorded_names(context("hubo2_peg.yaml", "peg_in_hole.py", []))
    assert len(peg_views(names)) == 5 and {"mocap.peg.x", "truth.peg.tip.z", "peg.err.x"} <= set(names)
    assert entity_path("peg.err.x") == "state/peg/err/x"
