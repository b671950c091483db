"""LQI balance (§5.1): the model's step response against the thesis, and DRC-Hubo standing in MuJoCo."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from conductor.cli import main
from conductor.config import load_config
from conductor.runtime import load_platform
from conductor_algorithms.lqi import LqiParams, lqi_gains, step_figures, step_response
from conductor_algorithms.step_response import step_response_figures

ROOT = Path(__file__).resolve().parents[1]
#: The thesis's simulated response (§5.1, Fig. 5.1): settling time [s] and undershoot [%] of a 10 mm step.
THESIS_MODEL = {"settling_s": 2.67, "undershoot_pct": 11.0}
#: How close our discrete model must come: the thesis gives both figures as "approximately".
TOLERANCE = {"settling_s": 0.1, "undershoot_pct": 1.0}


def test_the_model_reproduces_the_thesis_step_response():
    """z_c 0.66 m, Q_e 1, R 1e-6, W = [1e4, 10, 100], 200 Hz: settling and undershoot as Fig. 5.1."""
    params = LqiParams()
    gains = lqi_gains(0.005, 0.66, params.forward, params.qe, params.r)
    t, zmp = step_response(gains, 0.01, 6.0)
    figures = step_figures(t, zmp, 0.01)
    for name, value in THESIS_MODEL.items():
        assert abs(figures[name] - value) <= TOLERANCE[name], (name, figures)
    assert figures["overshoot_pct"] < 1.0
    assert abs(zmp[-1] - 0.01) < 1e-5


def test_the_lateral_weights_settle_faster_with_a_small_overshoot():
    """W₁ = 100 sideways weighs the CoM position less: the ZMP reaches the step sooner and overshoots it."""
    params = LqiParams()
    forward, lateral = (step_figures(*step_response(lqi_gains(0.005, 0.66, w), 0.01, 6.0), 0.01)
                        for w in (params.forward, params.lateral))
    assert lateral["settling_s"] < forward["settling_s"]
    assert 0.5 < lateral["overshoot_pct"] < 10.0


@pytest.mark.slow
def test_drc_hubo_standing_follows_a_zmp_step(tmp_path):
    """The LQI alone on the standing robot (``configs/drc_hubo_lqi_step.yaml``): the measured ZMP, the true
    contact CoP and the true multibody ZMP reach the 10 mm step, undershoot first and settle within 5 s."""
    config = ROOT / "configs" / "drc_hubo_lqi_step.yaml"
    code = main(["run", str(config), str(ROOT / "scripts" / "walk.py"), "--out", str(tmp_path), "--quiet"])
    assert code == 0
    assert json.loads((tmp_path / "summary.json").read_text())["script"]["survived"]
    lqi = load_config(config).script["controllers"]["lqi"]
    figures = step_response_figures(pd.read_parquet(tmp_path / "log"), load_platform("drc_hubo"), lqi["step_time"],
                                    lqi["step"][0])
    for name, f in figures.items():
        assert abs(f["final_m"] - 0.01) < 0.0003, (name, f)
        assert 5.0 < f["undershoot_pct"] < 30.0, (name, f)
        assert f["settling_s"] < 5.0, (name, f)
        assert f["overshoot_pct"] < 2.0, (name, f)
