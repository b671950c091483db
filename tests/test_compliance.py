"""Lower-body compliance (thesis §5.4–5.5): the stiffness map, the suspension, and landings on truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conductor.cli import main
from conductor.model import RobotModel
from conductor.state import Schema, State
from conductor_algorithms.compliance import DOUBLE, LEFT, Compliance, ComplianceParams, Suspension
from conductor_algorithms.stiffness_map import LegPhase, force_references, normalized_zmp, stiffness
from conductor_algorithms.walking import Walking
from conductor_platforms import mini_hubo

ROOT = Path(__file__).resolve().parents[1]
PLATFORM = mini_hubo.PLATFORM
WEIGHT = PLATFORM.mass * 9.81


def test_normalized_zmp_shares_the_weight_between_the_feet():
    """Eq. 5.12–5.13: the ZMP at the left sole is 0, at the right 100; the references sum to the weight."""
    left, right = np.array([0.0, 0.05]), np.array([0.1, -0.05])
    assert normalized_zmp(left, right, left) == pytest.approx(0.0)
    assert normalized_zmp(left, right, right) == pytest.approx(100.0)
    share = normalized_zmp(left, right, 0.25 * left + 0.75 * right)
    assert share == pytest.approx(75.0)
    assert force_references(share, 100.0) == pytest.approx((25.0, 75.0))


def test_the_stiffness_map_follows_the_phases():
    """Fig. 5.8: k_ssp in support, k(w) = k_ssp F_ref / W_t in the DSP floored at k_land, none in the lift."""
    k = {"weight": 100.0, "k_ssp": 1000.0, "k_dsp": 500.0, "k_land": 50.0}
    assert stiffness(LegPhase.SUPPORT, 100.0, **k) == 1000.0
    assert stiffness(LegPhase.DSP, 30.0, **k) == pytest.approx(300.0)
    assert stiffness(LegPhase.DSP, 1.0, **k) == 50.0
    assert stiffness(LegPhase.DSP, 30.0, **k, variable=False) == 500.0
    assert stiffness(LegPhase.LIFT, 30.0, **k) == 0.0


def test_the_suspension_settles_at_force_over_stiffness():
    """Eq. 5.11 by backward Euler: under a constant force the displacement settles at F / k, critically damped."""
    leg = Suspension(2.0 * np.pi * 4.0, 1.0, np.zeros(()), np.zeros(()))
    peak = 0.0
    for _ in range(400):
        leg.step(10.0, 1000.0, 0.005)
        peak = max(peak, float(leg.x))
    assert float(leg.x) == pytest.approx(0.01, rel=1e-3)
    assert peak <= 0.01 * 1.001  # no overshoot at ζ = 1


def test_the_moment_compliance_must_be_faster():
    with pytest.raises(ValueError, match="moment_frequency"):
        ComplianceParams(frequency=10.0, moment_frequency=5.0)


def _landing(swing_fz: float) -> tuple[Compliance, list[float]]:
    """Play a two-step plan through the compliance on bare states, the support foot carrying the weight
    and the swing foot reading ``swing_fz`` [N] all through the swing and after; returns the
    compliance and the swing foot's ``comp.<foot>.z`` [m] per tick from the first swing on."""
    walking = Walking(PLATFORM, {"steps": 2, "stride": 0.03, "planner": "preview"},
                      com_offset=tuple(RobotModel(PLATFORM).com(PLATFORM.home_pose())))
    comp = Compliance(PLATFORM, walking.params.ssp, walking.params.dsp)
    schema = Schema.for_platform(PLATFORM, walking.outputs() + comp.outputs())
    walking.bind(schema)
    comp.bind(schema)
    state = State(schema)
    state["time"] = 0.0
    walking.start(state)
    raised, swing, landed = [], None, False
    for tick in range(len(walking.plan.joints)):
        state["time"] = tick / PLATFORM.control_rate
        walking.step(state)
        support = int(state["plan.support"])
        if swing is None and support != DOUBLE:
            swing = "rfoot" if support == LEFT else "lfoot"
        landed = landed or (swing is not None and support == DOUBLE)
        if landed and support != DOUBLE:  # the next step: stop before the other foot swings
            break
        for key in ("lfoot", "rfoot"):
            loaded = swing is None or key != swing
            state.assign(f"ft.{key}.*", [0.0, 0.0, WEIGHT if loaded else swing_fz, 0.0, 0.0, 0.0])
        comp.step(state)
        if swing is not None:
            raised.append(state[f"comp.{swing}.z"])
    return comp, raised


def test_a_foot_without_contact_at_the_planned_landing_is_late_and_the_leg_extends():
    """§5.4 late landing: the F/T reads no contact when the plan lands the foot; the leg extends until
    contact (down to ``max_extension``)."""
    comp, raised = _landing(0.0)
    assert comp.late_landings == 1 and comp.early_landings == 0
    assert min(raised) < -0.5 * comp.params.max_extension * comp.leg


def test_a_contact_before_the_planned_landing_is_early_and_the_leg_yields():
    """§5.4 early landing: contact in the second half of the swing; the leg shortens under the force."""
    comp, raised = _landing(0.2 * WEIGHT)
    assert comp.early_landings == 1 and comp.late_landings == 0
    assert max(raised) > 0.0


def walk(tmp_path: Path, config: str, overrides: list[str]) -> dict:
    """Run the walking script; return ``summary.json``."""
    args = ["run", str(ROOT / "configs" / config), str(ROOT / "scripts" / "walk.py"), "--out", str(tmp_path),
            "--quiet", "--set", "record.rerun=false"]
    for item in overrides:
        args += ["--set", item]
    assert main(args) in (0, 1)
    return json.loads((tmp_path / "summary.json").read_text())


#: (platform, share the peak landing force is lowered by at least, share the sustained one is).
LOWERED = [("mini_hubo", 0.12, 0.4), ("drc_hubo", 0.15, 0.4)]


@pytest.mark.slow
@pytest.mark.parametrize("platform,peak_cut,sustained_cut", LOWERED, ids=[p for p, _, _ in LOWERED])
def test_the_landing_compliance_lowers_the_true_landing_force(tmp_path, platform, peak_cut, sustained_cut):
    """Four steps in MuJoCo: on the true contact forces, the landing force's peak and its sustained
    part (25 ms mean) lowered by the stated shares; the walk still lands every step."""
    figures = {}
    for on in (False, True):
        summary = walk(tmp_path / str(on), f"{platform}_mujoco.yaml",
                       ["script.steps=4", f"script.controllers.compliance.landing.enabled={str(on).lower()}"])
        assert summary["outcome"] == "completed", summary["message"]
        figures[on] = summary["script"]
        assert not figures[on]["fell"]
        assert figures[on]["truth_touchdowns"] == figures[on]["planned_steps"]
    for key, cut in (("landing_force_peak_mean_w", peak_cut), ("landing_force_sustained_mean_w", sustained_cut)):
        assert figures[True][key] <= (1.0 - cut) * figures[False][key], key


@pytest.mark.slow
def test_mini_hubo_on_rx28_servos_walks_20_steps_with_the_compliance(tmp_path):
    """Issue 9 item 4: the realistic world (RX-28 servos, self-collision, noisy sensors; random pushes off),
    20 steps: as many touchdowns as steps (F/T and truth) and the distance within 3 % (truth)."""
    summary = walk(tmp_path, "mini_hubo_mujoco_realistic.yaml",
                   ["script.steps=20", "world.random_pushes.count=0",
                    "script.controllers.compliance.landing.enabled=true"])
    figures = summary["script"]
    assert summary["outcome"] == "completed", summary["message"]
    assert not figures["fell"] and figures["completed"]
    assert figures["steps"] == figures["truth_touchdowns"] == figures["planned_steps"]
    assert abs(figures["distance_error_pct"]) <= 3.0


#: (platform, config overrides of a push while walking the robot falls with today's stabilizer alone).
PUSHES = [("mini_hubo", ["world.pushes=[{time: 3.1915, velocity_change: [0.0, 0.3, 0.0], duration: 0.1}]"])]


@pytest.mark.slow
@pytest.mark.parametrize("platform,push", PUSHES, ids=[p for p, _ in PUSHES])
def test_a_push_the_stabilizer_alone_falls_to_is_survived_with_the_compliance(tmp_path, platform, push):
    """Issue 9 item 5: a sideways 0.1 s push in the second step's single support (bench/balance.py's
    walking push time), above the largest the stabilizer alone survives (docs/balance.md)."""
    survived = {}
    for on in (False, True):
        summary = walk(tmp_path / str(on), f"{platform}_mujoco.yaml",
                       ["script.steps=4", *push, f"script.controllers.compliance.landing.enabled={str(on).lower()}"])
        survived[on] = summary["script"]["survived"]
    assert survived == {False: False, True: True}
