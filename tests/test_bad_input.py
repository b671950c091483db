"""Bad input exits 2 with a message naming the file and field, before anything is touched or written.

``conductor check`` and ``conductor run`` share one validation (``runtime.assemble``):
what one rejects, the other rejects with the same message.
"""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass, field

import pytest

from conductor.cli import main
from conductor.errors import ConfigError
from conductor.typed import from_data

CONFIG = "mini_hubo_mujoco"


def conductor(capsys, *args: str) -> tuple[int, str]:
    """Exit status and the ``conductor: error:`` line of ``conductor ARGS`` (in this process)."""
    status = main(list(args))
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("conductor: error:")]
    return status, errors[0] if errors else ""


def write(tmp_path, name: str, data: str | bytes):
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


@pytest.mark.parametrize("text, message", [
    (b"platform: mini_hubo\ndriver:\n  name: mujoco \xff\n", r"robot.yaml: not UTF-8 text \(byte 0xff at offset 43\)"),
    ("platform: mini_hubo\nloop:\n  rate: 100\n  rate: 200\n",
     r"robot.yaml: line 4: duplicate key 'rate' \(first given at line 3\)"),
    ("platform: mini_hubo\nplatform: hubo2\n", r"robot.yaml: line 2: duplicate key 'platform'"),
    ("# nothing but a comment\n", r"robot.yaml: the config is empty"),
    ("platform: robocop\n", r"robot.yaml: platform: unknown platform 'robocop' \(known: .*mini_hubo"),
    ("driver:\n  name: warp_drive\n", r"robot.yaml: driver.name: unknown driver 'warp_drive' \(known: .*mujoco"),
    ("platform: hubo2\ndriver:\n  name: dynamixel\n",
     r"robot.yaml: driver.name 'dynamixel' with platform 'hubo2': .*no Dynamixel servo table"),
    ("platform: mini_hubo\ndriver:\n  name: hubo_can\n",
     r"robot.yaml: driver.name 'hubo_can' with platform 'mini_hubo': .*no Hubo CAN board table"),
], ids=["not-utf8", "duplicate-nested", "duplicate-top", "empty", "platform", "driver", "mismatch-dxl", "mismatch-can"])
def test_bad_config_files(tmp_path, capsys, text, message):
    config = write(tmp_path, "robot.yaml", text)
    status, error = conductor(capsys, "check", str(config))
    assert status == 2
    assert re.search(message, error), error


def test_a_config_that_is_a_directory(tmp_path, capsys):
    status, error = conductor(capsys, "check", str(tmp_path))
    assert status == 2 and error == f"conductor: error: {tmp_path}: is a directory, not a config file"


def test_a_missing_config_lists_the_shipped_ones(tmp_path, capsys):
    status, error = conductor(capsys, "check", "mini_hubo_mujocco")
    assert status == 2 and "mini_hubo_mujocco: no such config file, and no shipped config of that name" in error
    assert "mini_hubo_mujoco," in error


SCRIPTS = {
    "syntax": ("def build(ctx)\n    pass\n", r"{path}:1: syntax error: expected ':'"),
    "raises": ("def build(ctx):\n    raise RuntimeError('no gait for this robot')\n",
               r"{path}: build\(\) raised RuntimeError: no gait for this robot \(at {path}:2\)"),
    "exit-in-build": ("def build(ctx):\n    raise SystemExit(0)\n",
                      r"{path}: build\(\) called SystemExit\(0\); a script must raise an error"),
    "exit-on-import": ("import sys\nsys.exit(3)\n", r"{path}: loading the script called SystemExit\(3\)"),
    "import-error": ("import no_such_module_here\n",
                     r"{path}: loading the script raised ModuleNotFoundError: No module named 'no_such_module_here'"),
    "no-build": ("x = 1\n", r"{path}: a script must define build\(ctx\)"),
}


@pytest.mark.parametrize("case", SCRIPTS)
@pytest.mark.parametrize("command", ["check", "run"])
def test_broken_scripts_are_bad_input_and_nothing_is_written(tmp_path, capsys, case, command):
    body, message = SCRIPTS[case]
    script = write(tmp_path, "broken.py", body)
    extra = ["--out", str(tmp_path / "out")] if command == "run" else []
    status, error = conductor(capsys, command, CONFIG, str(script), *extra)
    assert status == 2
    assert re.search(message.format(path=re.escape(str(script))), error), error
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("overrides, message", [
    (["script.stride=.nan"], "script.stride: expected a finite number, got nan"),
    (["stream.enabled=true", "stream.listen=[tcp/0.0.0.0:7447]"],
     "stream.listen[0]: 'tcp/0.0.0.0:7447' is not a loopback endpoint"),
    (["stream.listen=[tcp/192.168.1.2:7447]"], "stream.listen[0]: 'tcp/192.168.1.2:7447' is not a loopback endpoint"),
    (["stream.enabled=true", "stream.include=[nothing.*]"], "stream.include[0]: no state variable of mini_hubo"),
], ids=["nan-parameter", "public-listen", "public-listen-while-off", "include"])
def test_check_and_run_reject_the_same_input_identically(tmp_path, capsys, overrides, message):
    sets = [arg for item in overrides for arg in ("--set", item)]
    checked = conductor(capsys, "check", CONFIG, "walk", *sets)
    ran = conductor(capsys, "run", CONFIG, "walk", *sets, "--out", str(tmp_path / "out"))
    assert checked == ran and checked[0] == 2
    assert message in checked[1]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("item", ["loop.rate=.nan", "safety.ramp_time=.inf", "loop.max_duration=-.inf",
                                  "driver.options.physics_rate=.nan", "record.flush_period=1.0e+400"])
def test_nan_and_inf_are_rejected_in_every_numeric_field(capsys, item):
    status, error = conductor(capsys, "check", CONFIG, "--set", item)
    assert status == 2 and f"{item.split('=')[0]}: expected a finite number" in error


def test_typed_rejects_nonfinite_inside_lists_and_mappings_unless_allowed():
    @dataclass
    class Options:
        gains: list[float] = field(default_factory=list)
        offsets: dict[str, float] = field(default_factory=dict)
        timeout: float = field(default=1.0, metadata={"allow_nonfinite": True})

    with pytest.raises(ConfigError, match=r"opts.gains\[1\]: expected a finite number, got nan"):
        from_data(Options, {"gains": [1.0, float("nan")]}, "opts")
    with pytest.raises(ConfigError, match=r"opts.offsets.LHP: expected a finite number, got inf"):
        from_data(Options, {"offsets": {"LHP": float("inf")}}, "opts")
    assert from_data(Options, {"timeout": float("inf")}).timeout == float("inf")
    with pytest.raises(ConfigError, match=r"opts.gains\[0\]: expected a finite number, got 1000"):
        from_data(Options, {"gains": [10**400]}, "opts")


def test_an_unwritable_out_dir_is_bad_input(tmp_path, capsys):
    target = tmp_path / "ro"
    target.mkdir()
    if os.geteuid() == 0:  # root writes through permissions: use a read-only file system
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(target)], capture_output=True)
        if done.returncode != 0:
            pytest.skip("root without mount: cannot make an unwritable directory")
    else:
        target.chmod(0o500)
    try:
        status, error = conductor(capsys, "run", CONFIG, "stand", "--out", str(target / "run"))
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", str(target)], check=True)
    assert status == 2
    assert f"--out {target / 'run'}: cannot write there:" in error
    assert "Read-only file system (EROFS)" in error or "Permission denied (EACCES)" in error
