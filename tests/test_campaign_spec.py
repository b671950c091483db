"""Campaign specs, paths, trials, seeds and results, without running anything."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conductor.campaign.paths import parse_path, set_path
from conductor.campaign.progress import Progress, clock
from conductor.campaign.results import category, flatten, headline, table, text_table
from conductor.campaign.spec import load_spec
from conductor.campaign.trials import expand
from conductor.cli import main
from conductor.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
STAND = ROOT / "scripts" / "stand.py"


def write_spec(path: Path, **fields) -> Path:
    """A spec file at ``path``: the Mini-Hubo MuJoCo stand, plus ``fields``."""
    path.write_text(yaml.safe_dump({"config": str(CONFIG), "script": str(STAND), **fields}, sort_keys=False))
    return path


def test_paths_take_list_indices_and_append_one_past_the_end():
    assert parse_path("world.pushes[0].force[2]") == ("world", "pushes", 0, "force", 2)
    data = {"world": {"terrain": {"kind": "flat"}}}
    set_path(data, "world.pushes[0].force", [10.0, 0.0, 0.0])
    set_path(data, "world.pushes[0].force[1]", 5.0)
    set_path(data, "world.pushes[1].time", 2.0)
    assert data["world"]["pushes"] == [{"force": [10.0, 5.0, 0.0]}, {"time": 2.0}]
    with pytest.raises(ConfigError, match=r"world.pushes\[5\].time: index 5 is beyond the list's 2 items"):
        set_path(data, "world.pushes[5].time", 1.0)
    with pytest.raises(ConfigError, match="world.terrain.kind.x: x is under something that is not a mapping"):
        set_path(data, "world.terrain.kind.x", 1)
    with pytest.raises(ConfigError, match="'stride!' is not a key"):
        parse_path("script.stride!")


@pytest.mark.parametrize(("fields", "message"), [
    ({"grdi": {}}, "grdi: unknown key"),
    ({"grid": {"script.duration": 0.3}}, "grid.script.duration: expected a non-empty list of values, got 0.3"),
    ({"grid": {"driver.options.kp_scale": [1.0, 20.0]}},
     "trial with driver.options.kp_scale=20.0: driver.options.kp_scale: 20.0 is outside [0.05, 10.0]"),
    ({"grid": {"loop.clock": ["lockstep", "sundial"]}}, "loop.clock: expected one of 'wall', 'lockstep'"),
    ({"grid": {"script.du ration": [1]}}, "grid.script.du ration: script.du ration: 'du ration' is not a key"),
    ({"random": {"script.duration": {"uniform": [1, 2], "normal": [0, 1]}}},
     "random.script.duration: give exactly one of uniform, normal, integers, choice"),
    ({"random": {"script.duration": {"uniform": [2, 1]}}},
     "random.script.duration: uniform: low 2.0 is above high 1.0"),
    ({"draws": 3}, "draws: 3 draws, but nothing is random"),
    ({"timeout_s": 0}, "timeout_s: 0.0 is outside [1.0, 86400.0]"),
    ({"plot": {"x": "script.duration"}}, "plot.x: 'script.duration' is not swept"),
    ({"success": [{"figure": "script.fell"}]}, "success[0]: script.fell: give equals, min or max"),
    ({"set": ["script.duration"]}, "set[0]: --set 'script.duration': expected key=value"),
    ({"script": "missing.py"}, "missing.py not found"),
])
def test_a_bad_spec_exits_2_naming_the_file_and_field(tmp_path, capsys, fields, message):
    spec = write_spec(tmp_path / "bad.yaml", **fields)
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{spec}: " in err
    assert message in err, err
    assert not (tmp_path / "out").exists()  # nothing is written before the spec is valid


def test_trials_cover_grid_draws_and_seeds_with_paired_draws_and_stable_seeds(tmp_path):
    fields = {"set": ["script.duration=0.3"], "grid": {"driver.options.kp_scale": [0.5, 1.0]},
              "random": {"world.gravity": {"uniform": [9.0, 10.0]}}, "draws": 3, "seeds": 2, "seed": 7,
              "seed_paths": ["script.seed_copy"]}
    trials = expand(load_spec(write_spec(tmp_path / "a.yaml", **fields)))
    assert len(trials) == 2 * 3 * 2
    assert len({t.id for t in trials}) == len({t.seed for t in trials}) == 12
    # draw k is the same at every grid point (a paired comparison)
    by_draw = {}
    for t in trials:
        by_draw.setdefault(t.draw, set()).add(t.params["world.gravity"])
    assert all(len(values) == 1 for values in by_draw.values()) and len(by_draw) == 3
    assert all(9.0 <= t.config["world"]["gravity"] <= 10.0 for t in trials)
    assert all(t.config["script"]["seed_copy"] == t.seed and t.config["script"]["duration"] == 0.3 for t in trials)
    assert all(t.config["record"] == {"parquet": True, "rerun": False} for t in trials)
    again = expand(load_spec(write_spec(tmp_path / "b.yaml", **fields)))
    assert [(t.id, t.seed, t.params) for t in again] == [(t.id, t.seed, t.params) for t in trials]
    other = expand(load_spec(write_spec(tmp_path / "c.yaml", **{**fields, "seed": 8})))
    assert {t.params["world.gravity"] for t in other}.isdisjoint({t.params["world.gravity"] for t in trials})


def test_a_trial_id_changes_with_its_config_and_with_the_script_file(tmp_path):
    script = tmp_path / "stand.py"
    script.write_text(STAND.read_text())
    spec = write_spec(tmp_path / "s.yaml", script=str(script), grid={"script.duration": [0.3, 0.4]})
    first = [t.id for t in expand(load_spec(spec))]
    assert first == [t.id for t in expand(load_spec(spec))]
    write_spec(spec, script=str(script), grid={"script.duration": [0.3, 0.5]})
    assert [t.id for t in expand(load_spec(spec))][0] == first[0] != [t.id for t in expand(load_spec(spec))][1]
    script.write_text(STAND.read_text() + "\n# edited\n")
    assert expand(load_spec(spec))[0].id != first[0]


def result(index, outcome, figures, kp):
    return {"id": f"t{index}", "index": index, "draw": 0, "replicate": 0, "seed": index,
            "params": {"driver.options.kp_scale": kp}, "outcome": outcome, "reason": "", "exit_code": 0,
            "trial_wall_s": 1.0, "host": "h", "summary": {"outcome": outcome, "script": figures}}


def test_success_rates_per_swept_value_and_categories(tmp_path):
    loaded = load_spec(write_spec(tmp_path / "s.yaml", grid={"driver.options.kp_scale": [0.5, 1.0]},
                                  success=[{"figure": "script.fell", "equals": False},
                                           {"figure": "script.zmp_inside_pct", "min": 95.0}]))
    results = [result(0, "completed", {"fell": False, "zmp_inside_pct": 99.0}, 0.5),
               result(1, "completed", {"fell": False, "zmp_inside_pct": 90.0}, 0.5),
               result(2, "fell", {"fell": True, "zmp_inside_pct": 99.0}, 1.0),
               result(3, "crashed", {}, 1.0)]
    assert [category(r, loaded.spec.success) for r in results] == ["ok", "fail", "fail", "error"]
    frame = table(results, loaded)
    assert list(frame["success"]) == [True, False, False, False]
    assert frame.loc[0, "script.zmp_inside_pct"] == 99.0 and "param.driver.options.kp_scale" in frame
    agg = headline(frame, loaded)
    assert list(agg["value"]) == [50.0, 0.0] and list(agg["trials"]) == [2, 2]
    text = text_table(frame, loaded)
    assert "driver.options.kp_scale  trials  ok  success %" in text
    assert "outcomes: completed 2, crashed 1, fell 1" in text


def test_flatten_and_progress_line():
    assert flatten({"message": "x", "loop": {"ticks": 3, "p": {"a": 1}}, "l": [1, 2]}) == \
        {"loop.ticks": 3, "loop.p.a": 1, "l": "[1, 2]"}
    progress = Progress(10, {"ok": 2, "fail": 1}, stream=None)
    progress.add("error")
    line = progress.line()
    assert line.startswith("campaign 4/10 [#########...............]  40%  ok 2  fail 1  error 1")
    assert clock(3725) == "1:02:05"


@pytest.mark.parametrize("spec", sorted((ROOT / "configs" / "campaigns").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_campaign_spec_expands_into_valid_trials(spec):
    trials = expand(load_spec(spec))
    assert trials and len({t.id for t in trials}) == len(trials)


def test_an_out_dir_resumes_a_grown_spec_refuses_a_changed_one_and_admits_one_campaign(tmp_path):
    from conductor.campaign.store import Store

    spec = write_spec(tmp_path / "s.yaml", grid={"script.duration": [0.3, 0.4]})
    loaded = load_spec(spec)
    trials = expand(loaded)
    store = Store(tmp_path / "out")
    assert store.open(loaded, trials) == {}
    with pytest.raises(ConfigError, match="a campaign is already running in this directory"):
        Store(tmp_path / "out").open(loaded, trials)
    store.record(trials[0], {"outcome": "completed", "reason": "ran", "exit_code": 0, "trial_wall_s": 1.0,
                             "host": "h", "worker_pid": 1, "summary": None})
    assert store.record(trials[1], {"outcome": "terminated", "reason": "stopped"}) is None  # not final
    store.close()
    grown = load_spec(write_spec(spec, grid={"script.duration": [0.3, 0.4, 0.5]}))
    store = Store(tmp_path / "out")
    assert list(store.open(grown, expand(grown))) == [trials[0].id]
    store.close()
    changed = load_spec(write_spec(spec, grid={"script.duration": [0.35, 0.4]}))
    with pytest.raises(ConfigError, match="holds 1 finished trial.*trial 0 .*script.duration: 0.3 -> 0.35"):
        Store(tmp_path / "out").open(changed, expand(changed))
