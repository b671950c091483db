"""Shared fixtures: the example third-party plugin, installed for the test session."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

# Headless rendering for every test, whichever test imports mujoco first (the
# renderer backend is fixed at import; without a screen only EGL works here).
os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
PLUGIN_SRC = Path(__file__).parent / "plugin_example"

#: Fixture modules shared by the wire-tier and teleop tests, registered once for every test module.
pytest_plugins = ["dynamixel_fixtures", "hubo_can_fixtures", "teleop_fixtures"]


@pytest.fixture(autouse=True, scope="session")
def private_run_registry(tmp_path_factory):
    """Runs started by the tests register in a registry of their own, so that a plain
    ``conductor estop`` (every run of this user) in a test never reaches a run outside the suite."""
    saved = os.environ.get("XDG_RUNTIME_DIR")
    os.environ["XDG_RUNTIME_DIR"] = str(tmp_path_factory.mktemp("xdg_runtime"))
    yield
    if saved is None:
        os.environ.pop("XDG_RUNTIME_DIR", None)
    else:
        os.environ["XDG_RUNTIME_DIR"] = saved


@pytest.fixture(scope="session")
def toy_plugin(tmp_path_factory) -> Path:
    """Install ``tests/plugin_example`` with pip into a private directory on ``sys.path``.

    This is a real pip install of a separate distribution; Conductor finds it only
    through its entry points.
    """
    target = tmp_path_factory.mktemp("plugin_site")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(PLUGIN_SRC)],
        check=True, capture_output=True, text=True,
        env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"},
    )
    sys.path.insert(0, str(target))
    importlib.invalidate_caches()
    yield target
    sys.path.remove(str(target))
