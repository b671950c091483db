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

import numpy as np
import pytest

from conductor.cli import main
from conductor.runtime import load_platform
from conductor.world import Stairs, Terrain
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_setup import (
    LEG_EXTENSION,
    WalkSettings,
    check_limits,
    com_offset,
    fit_com_height,
    platform_defaults,
    walk_params,
)

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "walk.py"
#: Stair rise and obstacle height of the acceptance [m].
HEIGHTS = {"mini_hubo": 0.02, "drc_hubo": 0.10}
#: Free sole length kept on a tread and around an obstacle, as a share of the sole length.
MARGIN = 0.1
#: Stairs and obstacles walk slower: SSP and DSP of the platform defaults times this.
UNEVEN_SLOWDOWN = 1.5
OVER_BAR = ("the planner rejects it before the robot moves: the follower lifts straight up over the bar with its "
            "sole 1.3 soles behind the support foot, so the pelvis must dip for reach and the lifted trailing leg "
            "folds its ankle pitch beyond the declared -1.3 rad at every CoM height (walk_setup.check_limits; "
            "docs/walking.md)")
#: Known failures: (platform, simulator, scenario) -> reason.
KNOWN = {
    ("mini_hubo", "mujoco", "bar"): OVER_BAR,
    ("mini_hubo", "pybullet", "bar"): OVER_BAR,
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
    defaults = platform_defaults(platform)
    slow = [f"script.{k}={UNEVEN_SLOWDOWN * defaults[k]:.3f}" for k in ("ssp", "dsp")]
    if name == "stairs":  # one step-to pair per tread: 3 up, 3 down
        stride = tread / 2.0
        return [*slow, "script.steps=14", "script.step_to=true", f"script.stride={stride:.4f}",
                "world.terrain.kind=stairs",
                f"world.terrain.stairs.rise={height}", f"world.terrain.stairs.run={tread:.4f}",
                "world.terrain.stairs.landing=0", f"world.terrain.stairs.start_x={stride:.4f}"]
    if name == "box":  # thesis Fig. 4.8: onto a box one tread long, then down its far side, one step-to pair each
        stride = tread / 2.0
        box = f"{{x: {tread:.4f}, y: 0, length: {tread:.4f}, width: 1.0, height: {height}}}"
        return [*slow, "script.steps=4", "script.step_to=true", f"script.stride={stride:.4f}",
                "world.terrain.kind=boxes", f"world.terrain.boxes=[{box}]"]
    if name == "bar":  # over a bar MARGIN soles long between the start stance and the first foothold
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
         for p in HEIGHTS for s in ("mujoco", "pybullet") for n in ("forward", "side", "turn", "stairs", "box", "bar")]


@pytest.mark.slow
@pytest.mark.parametrize("platform,simulator,name", CASES)
def test_walks(tmp_path, platform, simulator, name):
    """No fall; ZMP in the support polygon >= 98 %; CoM within 2 cm RMS (estimated and true); distance and
    turn within 10 %; touchdowns (F/T and contact truth) equal to the planned steps."""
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
    # On simulator truth too: the true CoM within 2 cm RMS, as many touchdowns on the contacts as planned.
    assert figures["com_error_truth_rms_m"] <= 0.02
    assert figures["truth_touchdowns"] == figures["planned_steps"]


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


def test_reach_following_pelvis_keeps_the_legs_within_their_share():
    """Mini-Hubo's stairs plan: with ``leg_extension`` no hip-ankle distance exceeds that share of the leg,
    the CoM dips below the constant height over the feet but never rises above it, and every leg joint
    stays within its limits."""
    platform = load_platform("mini_hubo")
    sets = dict(item.split("=", 1) for item in scenario("stairs", "mini_hubo"))
    stairs = Stairs(rise=HEIGHTS["mini_hubo"], run=float(sets["world.terrain.stairs.run"]),
                    landing=0.0, start_x=float(sets["world.terrain.stairs.start_x"]))
    terrain = Terrain(kind="stairs", stairs=stairs)
    params = WalkSettings(ssp=float(sets["script.ssp"]), dsp=float(sets["script.dsp"]), steps=14, step_to=True,
                           stride=float(sets["script.stride"]))
    robot = WalkingRobot.from_platform(platform, tuple(com_offset(platform)), platform.control_rate)
    walk = fit_com_height(walk_params(params, platform), robot, platform, terrain)
    assert walk.leg_extension == LEG_EXTENSION  # no constant CoM height fits this walk
    plan = plan_walk(walk, robot, terrain)
    legs = platform.legs
    for foot, sign in ((plan.lfoot, 1.0), (plan.rfoot, -1.0)):
        hip = plan.pelvis + np.array([0.0, sign * legs.hip_y, -legs.hip_z])  # the pelvis is upright, heading +x
        ankle = foot[:, :3] + np.array([0.0, 0.0, legs.ankle_z])
        assert np.linalg.norm(hip - ankle, axis=1).max() <= walk.leg_extension * (legs.thigh + legs.shin) + 1e-6
    above = plan.com[:, 2] - plan.com_height
    assert np.all(above <= np.maximum(plan.lfoot[:, 2], plan.rfoot[:, 2]) + 1e-9)
    assert np.min(above - np.minimum(plan.lfoot[:, 2], plan.rfoot[:, 2])) < -0.01  # it does dip
    check_limits(plan, platform)
