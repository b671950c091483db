"""LQI balance (§5.1): the model's step response against the thesis, and DRC-Hubo standing in MuJoCo."""

from __future__ import annotations

from conductor_algorithms.lqi import LqiParams, lqi_gains, step_figures, step_response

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
