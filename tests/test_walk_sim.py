"""The walking script on the virtual tier: every scenario, both simulators, Mini-Hubo and DRC-Hubo.

Each case is one ``conductor run CONFIG scripts/walk.py --set ...`` in lockstep; the
figures are read back from its ``summary.json`` (``docs/walking.md`` tables them).
Scenario sizes come from the platform's geometry (leg, hip and sole dimensions);
only the stair and obstacle heights are the acceptance's per-robot values.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conductor.cli import main
from conductor.runtime import load_platform
from conductor.script import load_script

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "walk.py"
#: Stair rise and obstacle height of the acceptance [m].
HEIGHTS = {"mini_hubo": 0.02, "drc_hubo": 0.10}
#: Free sole length kept on a tread and around an obstacle, as a share of the sole length.
MARGIN = 0.1
#: Stairs and obstacles walk slower: SSP and DSP of the platform defaults times this.
UNEVEN_SLOWDOWN = 1.5
INFEASIBLE = ("the planner rejects it before the robot moves: with soles 63 % of the leg length, a step that "
              "clears a tread or a bar drives the trailing ankle pitch beyond its declared limit at every CoM "
              "height the legs reach (scripts/walk.py check_limits; docs/walking.md)")
#: Known failures: (platform, simulator, scenario) -> reason.
KNOWN = {
    ("mini_hubo", "mujoco", "stairs"): INFEASIBLE,
    ("mini_hubo", "mujoco", "box"): INFEASIBLE,
    ("mini_hubo", "pybullet", "stairs"): INFEASIBLE,
    ("mini_hubo", "pybullet", "box"): INFEASIBLE,
    ("drc_hubo", "pybullet", "stairs"): "PyBullet: the stance foot on a tread loses contact for 30-50 ms during "
                                        "the follower's step-up; the ZMP is inside the polygon for about 96 % "
                                        "of the samples",
}


def scenario(name: str, platform_name: str) -> list[str]:
    """``--set`` overrides of a scenario, sized from the platform."""
    platform = load_platform(platform_name)
    sole = platform.foot("left").length
    height = HEIGHTS[platform_name]
    if name == "forward":
        return ["script.steps=20"]
    if name == "side":
        return ["script.steps=6", f"script.lateral={0.5 * platform.legs.hip_y:.4f}"]
    if name == "turn":
        return ["script.steps=6", "script.turn=15"]
    tread = (1.0 + 2.0 * MARGIN) * sole
    defaults = load_script(SCRIPT).platform_defaults(platform)
    slow = [f"script.{k}={UNEVEN_SLOWDOWN * defaults[k]:.3f}" for k in ("ssp", "dsp")]
    if name == "stairs":  # one step-to pair per tread: 3 up, 3 down
        stride = tread / 2.0
        return [*slow, "script.steps=14", "script.step_to=true", f"script.stride={stride:.4f}", "world.terrain.kind=stairs",
                f"world.terrain.stairs.rise={height}", f"world.terrain.stairs.run={tread:.4f}",
                "world.terrain.stairs.landing=0", f"world.terrain.stairs.start_x={stride:.4f}"]
    if name == "box":  # a bar MARGIN soles long between the start stance and the first foothold
        bar = MARGIN * sole
        stride = (sole + bar + 2.0 * MARGIN * sole) / 2.0
        box = f"{{x: {stride:.4f}, y: 0, length: {bar:.4f}, width: 1.0, height: {height}}}"
        return [*slow, "script.steps=4", "script.step_to=true", f"script.stride={stride:.4f}",
                "world.terrain.kind=boxes", f"world.terrain.boxes=[{box}]"]
    raise ValueError(name)


def walk(tmp_path: Path, config: str, overrides: list[str]) -> dict:
    """Run the walking script through the CLI; return ``summary.json``."""
    args = ["run", str(ROOT / "configs" / config), str(SCRIPT), "--out", str(tmp_path), "--quiet",
            "--set", "record.rerun=false"]
    for item in overrides:
        args += ["--set", item]
    code = main(args)
    assert code in (0, 1), f"conductor run exited {code}"
    return json.loads((tmp_path / "summary.json").read_text())


CASES = [pytest.param(p, s, n, id=f"{p}-{s}-{n}",
                      marks=[pytest.mark.xfail(strict=True, reason=KNOWN[p, s, n])] if (p, s, n) in KNOWN else [])
         for p in HEIGHTS for s in ("mujoco", "pybullet") for n in ("forward", "side", "turn", "stairs", "box")]


@pytest.mark.slow
@pytest.mark.parametrize("platform,simulator,name", CASES)
def test_walks(tmp_path, platform, simulator, name):
    """No fall; ZMP in the support polygon >= 98 %; CoM within 2 cm RMS; distance and turn within 10 %."""
    summary = walk(tmp_path, f"{platform}_{simulator}.yaml", scenario(name, platform))
    figures = summary["script"]
    assert summary["outcome"] == "completed", summary["message"]
    assert not figures["fell"] and figures["completed"]
    assert figures["zmp_inside_pct"] >= 98.0
    assert figures["com_error_rms_m"] <= 0.02
    if "distance_error_pct" in figures:
        assert abs(figures["distance_error_pct"]) <= 10.0
    if name == "turn":
        assert figures["planned_turn_deg"] == pytest.approx(90.0)
        assert figures["turn_deg"] == pytest.approx(figures["planned_turn_deg"], rel=0.1)
    assert figures["steps"] == figures["planned_steps"]


BAD = [
    (["script.stride=0.5"], "script.stride: 0.5 m is beyond the legs' reach"),
    (["script.ssp=0.001"], "script.ssp: 0.001 s is shorter than one control tick"),
    (["script.foot_lift=-0.01"], "script.foot_lift: -0.01 is outside"),
    (["script.planner=fast"], "script.planner: expected one of 'preview', 'cycloid', 'combined', 'static'"),
]


@pytest.mark.parametrize("overrides,message", BAD, ids=["stride", "ssp", "foot_lift", "planner"])
def test_bad_parameters_are_rejected_before_the_robot_moves(tmp_path, overrides, message):
    """``conductor run`` exits 2 naming the parameter, and nothing ran (no summary, no log)."""
    cmd = [sys.executable, "-m", "conductor.cli", "run", str(ROOT / "configs" / "mini_hubo_mujoco.yaml"), str(SCRIPT),
           "--out", str(tmp_path / "run"), "--quiet"]
    for item in overrides:
        cmd += ["--set", item]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr
    assert not (tmp_path / "run").exists()
