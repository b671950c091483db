"""``docs/figures/make.py`` runs a tiny walk and writes PNGs that are not blank."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "docs" / "figures" / "make.py"
TINY_WALK = ["--set", "script.steps=1", "--set", "script.stand_before=1.2", "--set", "script.stand_after=0.4"]
#: The figures of the walk run (``vision_field`` is made from an obstacle run: tests/test_obstacle_avoidance.py).
WALK_FIGURES = ["walk_top", "walk_xy"]


def make(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=timeout)


def assert_not_blank(png: Path) -> None:
    assert png.stat().st_size > 20_000, png.name
    pixels = matplotlib.image.imread(png)[..., :3]
    drawn = np.mean(np.any(pixels < 0.9, axis=-1))  # share of pixels that are not (near) white
    colored = np.mean(np.ptp(pixels, axis=-1) > 0.2)  # share in color: the plotted series, not only text
    assert drawn > 0.03 and colored > 0.01, (png.name, drawn, colored)


@pytest.fixture(scope="module")
def tiny_walk(tmp_path_factory) -> Path:
    """The script's own run of a one-step walk, with every figure made from it."""
    tmp = tmp_path_factory.mktemp("figures")
    result = make("--out", str(tmp / "png"), "--runs", str(tmp / "runs"), "--only", *WALK_FIGURES, *TINY_WALK)
    assert result.returncode == 0, result.stderr
    return tmp


def test_the_walk_figures_from_a_tiny_walk(tiny_walk):
    pngs = sorted((tiny_walk / "png").glob("*.png"))
    assert [p.name for p in pngs] == ["walk_top.png", "walk_xy.png"]
    for png in pngs:
        assert_not_blank(png)


def test_a_given_run_is_read_not_run_again(tiny_walk, tmp_path):
    result = make("--log", f"walk={tiny_walk / 'runs' / 'walk'}", "--only", "walk_xy", "--out", str(tmp_path),
                  timeout=120)
    assert result.returncode == 0, result.stderr
    assert [p.name for p in tmp_path.glob("*.png")] == ["walk_xy.png"]
    assert_not_blank(tmp_path / "walk_xy.png")
    result = make("--log", "stairs=/nowhere", "--out", str(tmp_path), timeout=120)
    assert result.returncode == 2 and "unknown run 'stairs'" in result.stderr
