"""Config loading and validation: every error names the file and the field."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conductor.config import load_config
from conductor.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path, text: str) -> Path:
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("platform: [unclosed", r"robot.yaml: not valid YAML"),
    ("loop:\n  rate: fast\n", r"robot.yaml: loop.rate: expected a number, got 'fast'"),
    ("loop:\n  rate: -5\n", r"robot.yaml: loop.rate: -5.0 is outside \[1.0, 10000.0\]"),
    ("loop:\n  clock: sundial\n", r"robot.yaml: loop.clock: expected one of 'wall', 'lockstep'"),
    ("loop:\n  rat: 100\n", r"robot.yaml: loop.rat: unknown key"),
    ("safety:\n  safe_mode: panic\n", r"robot.yaml: safety.safe_mode"),
    ("world:\n  terrain:\n    kind: lava\n", r"robot.yaml: world.terrain.kind"),
    ("world:\n  terrain:\n    stairs:\n      steps: 0\n", r"world.terrain.stairs.steps: 0 is outside"),
    ("- a list\n", r"robot.yaml: top level must be a mapping"),
])
def test_bad_config_names_file_and_field(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_config(write(tmp_path, text))


def test_overrides_apply_and_validate(tmp_path):
    path = write(tmp_path, "platform: mini_hubo\nloop:\n  rate: 200\n")
    cfg = load_config(path, ["loop.rate=500", "script.steps=4", "world.terrain.kind=stairs"])
    assert cfg.loop.rate == 500.0 and cfg.script == {"steps": 4} and cfg.world.terrain.kind == "stairs"
    with pytest.raises(ConfigError, match="loop.rate: expected a number"):
        load_config(path, ["loop.rate=abc"])
    with pytest.raises(ConfigError, match="expected key=value"):
        load_config(path, ["loop.rate"])


def test_every_shipped_config_loads():
    configs = sorted((ROOT / "configs").glob("*.yaml"))
    assert configs
    for path in configs:
        load_config(path)


@pytest.mark.parametrize("field, value, message", [
    ("platform", "robocop", "unknown platform 'robocop'"),
    ("driver.name", "warp_drive", "unknown driver 'warp_drive'"),
])
def test_cli_rejects_unknown_plugins(tmp_path, field, value, message):
    path = write(tmp_path, "platform: mini_hubo\ndriver:\n  name: mujoco\n")
    proc = subprocess.run([sys.executable, "-m", "conductor.cli", "check", str(path), "--set", f"{field}={value}"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and message in proc.stderr
