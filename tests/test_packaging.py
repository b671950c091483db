"""Packaging: every package folder is listed in setup.cfg, import names are prefixed, and the wheel runs."""

from __future__ import annotations

import configparser
import json
import os
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"conductor": "conductor", "platforms": "conductor_platforms", "algorithms": "conductor_algorithms",
           "drivers": "conductor_drivers", "configs": "conductor_configs", "scripts": "conductor_scripts"}


def test_every_package_folder_is_listed():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    listed = set(cfg["options"]["packages"].split())
    found = set()
    for folder, name in FOLDERS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            found.add(".".join((name, *rel)))
    assert found == listed, f"setup.cfg [options] packages differs: missing {found - listed}, stale {listed - found}"


def test_package_dir_maps_folders_to_prefixed_names():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    mapping = dict(line.split(" = ") for line in cfg["options"]["package_dir"].strip().splitlines())
    assert mapping == {name: folder for folder, name in FOLDERS.items()}


@pytest.mark.slow
def test_the_wheel_runs_a_shipped_config_and_script_by_name(tmp_path):
    """Build the wheel, install it alone into a fresh venv (dependencies from this one), run from an empty folder."""
    env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1", "PIP_NO_INDEX": "1"}
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--wheel-dir",
                    str(wheels), str(ROOT)], check=True, capture_output=True, text=True, env=env, timeout=600)
    (wheel,) = wheels.glob("conductor_humanoid-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    fresh_site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                                check=True, capture_output=True, text=True).stdout.strip()
    # numpy, mujoco, ... come from this environment (its path first, then its .pth hooks, e.g. pinocchio's
    # cmeel prefix); its editable Conductor does not: that .pth file is left out
    (Path(fresh_site) / "0-dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    for hook in Path(site.getsitepackages()[0]).glob("*.pth"):
        if not hook.name.startswith("__editable__"):
            (Path(fresh_site) / hook.name).write_text(hook.read_text())
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", str(wheel)],
                   check=True, capture_output=True, text=True, env=env, timeout=600)
    work = tmp_path / "empty"
    work.mkdir()
    done = subprocess.run([str(venv / "bin" / "conductor"), "run", "mini_hubo_mujoco", "stand", "--set",
                           "script.duration=0.5", "--quiet"], cwd=work, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": ""}, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((work / "runs" / "mini_hubo_mujoco-stand" / "summary.json").read_text())
    assert summary["outcome"] == "completed" and summary["ticks"] == 100
    assert summary["config"].startswith(fresh_site) and summary["script"]["path"].startswith(fresh_site)
    version = subprocess.run([str(venv / "bin" / "conductor"), "--version"], capture_output=True, text=True)
    assert version.stdout.startswith("conductor ")
