"""Every command block of the README runs as written, in a copy of the checkout (issue 13).

The copy holds the tracked and untracked-but-not-ignored files (what a fresh clone
plus the work in progress has) and borrows this checkout's ``.venv``, so ``make``
does not reinstall. Each command must exit 0; ``make test`` is not run from inside
the suite (it would recurse): the test checks that it is the pytest command that
collects this very file.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TIMEOUT = 600  # [s] per command, generous for a loaded 2-core machine


def readme_commands(text: str) -> list[str]:
    """The command lines of the README's ```bash blocks, comments stripped, in order."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            command = line.split(" #", 1)[0].strip()
            if command and not command.startswith("#"):
                commands.append(command)
    return commands


@pytest.fixture(scope="module")
def checkout(tmp_path_factory) -> Path:
    """A copy of the checkout's files with this checkout's ``.venv`` (make sees that install as current)."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    copy = tmp_path_factory.mktemp("readme") / "conductor"
    for name in filter(None, listed):
        source = ROOT / name
        if source.is_file():
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, copy / name)
    (copy / ".venv").symlink_to(Path(sys.prefix))
    stamp = (copy / ".venv" / ".installed").stat().st_mtime if (copy / ".venv" / ".installed").exists() else None
    for recipe in ("setup.cfg", "pyproject.toml"):  # the borrowed venv is this checkout's install: make must
        if stamp is not None and (copy / recipe).stat().st_mtime > stamp:  # not rebuild it from the copy
            os.utime(copy / recipe, (stamp - 1, stamp - 1))
    return copy


def test_the_readme_has_the_two_entry_points_first():
    """The first block is `make walk` then `make test` (the brief's two commands)."""
    assert readme_commands(README.read_text())[:2] == ["make walk", "make test"]


def test_make_test_is_the_suite_that_holds_this_file(checkout):
    """`make test` runs pytest over the tests/ folder, which collects this test."""
    plan = subprocess.run(["make", "-n", "test"], cwd=checkout, capture_output=True, text=True, check=True).stdout
    assert re.search(r"python -m pytest\b", plan), plan
    collect = [sys.executable, "-m", "pytest", "--collect-only", "-q", "tests/test_readme_commands.py"]
    collected = subprocess.run(collect, cwd=checkout, capture_output=True, text=True, timeout=TIMEOUT)
    assert "test_every_readme_command_runs" in collected.stdout, collected.stdout + collected.stderr


@pytest.mark.slow
@pytest.mark.parametrize("command", [c for c in readme_commands(README.read_text()) if c != "make test"])
def test_every_readme_command_runs(checkout, command):
    """The command exits 0 in the copy; `make walk` also leaves a completed summary."""
    env = {**os.environ, "PATH": f"{checkout / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(command, shell=True, cwd=checkout, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    if command == "make walk":
        summary = json.loads((checkout / "runs" / "walk" / "summary.json").read_text())
        assert summary["outcome"] == "completed", summary["message"]
