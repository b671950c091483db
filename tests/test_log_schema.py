"""Units and descriptions of every Parquet column, read back from a real run's log with pyarrow."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from conductor.config import load_config
from conductor.dashboard import run_schema
from conductor.errors import StateError
from conductor.log_schema import SCHEMA_VERSION, arrow_schema
from conductor.runtime import load_platform, run
from conductor.script import ScriptContext, load_script
from conductor.state import Schema, Variable

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"


@pytest.fixture(scope="module")
def stand_run(tmp_path_factory) -> tuple[Path, dict]:
    """0.4 s of ``scripts/stand.py`` on Mini-Hubo in MuJoCo, flushed in four parts."""
    out = tmp_path_factory.mktemp("stand")
    config = load_config(CONFIG, ["script.duration=0.4", "record.flush_period=0.1", "record.rerun=false"])
    result = run(config, ROOT / "scripts" / "stand.py", out)
    assert result.ok, result.message
    return out, result.summary


def test_every_column_of_every_part_has_its_unit_and_description(stand_run):
    out, summary = stand_run
    config = load_config(CONFIG, ["script.duration=0.4"])
    ctx = ScriptContext(platform=load_platform("mini_hubo"), config=config, period=0.005)
    load_script(ROOT / "scripts" / "stand.py").build(ctx)
    variables = {v.name: v for v in run_schema(ctx).variables}
    parts = sorted((out / "log").glob("part-*.parquet"))
    assert len(parts) == 4 and sum(pq.read_metadata(p).num_rows for p in parts) == summary["ticks"] == 80
    for part in parts:
        schema = pq.read_schema(part)
        assert schema.names == ["tick", *variables], part.name
        assert schema.metadata[b"platform"] == b"mini_hubo"
        assert schema.metadata[b"schema_version"] == SCHEMA_VERSION.encode()
        assert schema.field("tick").metadata[b"unit"] == b"1"
        for name, var in variables.items():
            meta = schema.field(name).metadata
            assert meta[b"unit"].decode() == var.unit and meta[b"description"].decode() == var.description, name
            assert var.unit and var.description, name
    lfoot = pq.read_schema(parts[0]).field("ft.lfoot.mx").metadata
    assert lfoot == {b"unit": b"N*m", b"description": b"ground-reaction moment about x at the origin of sensor lfoot, "
                                                        b"foot frame"}


def test_the_documented_example_reads_them(stand_run):
    out, _ = stand_run
    text = (ROOT / "docs" / "state-variables.md").read_text()
    block = re.search(r"## Units and descriptions in the log.*?```python\n(.*?)```", text, re.S).group(1)
    assert len(block.strip().splitlines()) == 3
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(block.replace('"runs/stand/log"', repr(str(out / "log"))), {})
    assert printed.getvalue().strip() == "b'mini_hubo' b'm' b'ZMP from ankle F/T, world frame'"


def test_every_variable_of_a_walk_has_unit_and_description():
    config = load_config(CONFIG, ["script.steps=1"])
    ctx = ScriptContext(platform=load_platform("mini_hubo"), config=config, period=0.005)
    load_script(ROOT / "scripts" / "walk.py").build(ctx)
    schema = arrow_schema(run_schema(ctx))  # raises naming a variable without a description
    names = set(schema.names)
    assert {"plan.zmp.x", "bal.lift", "est.support", "truth.base.yaw", "loop.stage.alg_balance"} <= names
    assert all(f.metadata[b"unit"] and f.metadata[b"description"] for f in schema)


def test_a_variable_without_description_is_refused_naming_it():
    schema = Schema("toy", [Variable("time", "s", "run time"), Variable("toy.angle", "rad")])
    with pytest.raises(StateError, match=r"toy\.angle.*no description"):
        arrow_schema(schema)
