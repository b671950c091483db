"""Observer-based damping control (thesis §5.6): identification, the true sway model, the design,
and the step response on simulator truth."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from conductor.cli import main
from conductor.disturbances import Actuators
from conductor_algorithms.damping import Compensator, DampingParams, pendulum_matrices, place, specification
from conductor_algorithms.identification import identify, identify_step
from conductor_algorithms.sway_model import StandingRobot, sway_mode
from conductor_drivers.sim.actuators import actuator_gains
from conductor_platforms import mini_hubo

ROOT = Path(__file__).resolve().parents[1]


def test_identify_recovers_a_second_order_impulse_response():
    """Eq. 5.19–5.21 on a sampled damped sine (200 Hz), with noise: ω_n and ζ within 1 %."""
    omega, zeta = 17.0, 0.17
    t = np.arange(0.0, 1.5, 0.005)
    wd = omega * math.sqrt(1 - zeta**2)
    y = 0.003 + 0.002 * np.exp(-zeta * omega * t) * np.sin(wd * t) + np.random.default_rng(0).normal(0, 1e-7, t.size)
    fit = identify(t, y, rest=0.003)
    assert fit.omega_n == pytest.approx(omega, rel=0.01)
    assert fit.zeta == pytest.approx(zeta, rel=0.01)
    with pytest.raises(ValueError, match="identify"):
        identify(t[:20], y[:20], rest=0.003)


def test_identify_step_gives_the_dc_gain():
    omega, zeta, gain = 12.0, 0.2, 1.1
    t = np.arange(0.0, 4.0, 0.005)
    wd, phase = omega * math.sqrt(1 - zeta**2), math.acos(zeta)
    after = t >= 1.0
    y = np.where(after, gain * 0.005 * (1 - np.exp(-zeta * omega * (t - 1)) * np.sin(wd * (t - 1) + phase)
                                        / math.sqrt(1 - zeta**2)), 0.0)
    fit, dc = identify_step(t, y, 1.0, 0.005)
    assert dc == pytest.approx(gain, rel=1e-3)
    assert fit.omega_n == pytest.approx(omega, rel=0.01) and fit.zeta == pytest.approx(zeta, rel=0.02)


def test_the_design_places_the_poles_of_the_specification():
    """Eq. 5.28–5.29: 2 % and 0.6 s give ζ = 0.78, ω = 8.4 rad/s; the regulator has those poles, the
    observer's are ``observer_factor`` times faster, and the CoM follows the reference without error."""
    zeta, omega = specification(0.02, 0.6)
    assert zeta == pytest.approx(0.780, abs=1e-3) and omega == pytest.approx(8.37, abs=0.01)
    a, b, c, d = pendulum_matrices(17.0, 0.17, 1.1, 0.2, 0.24)
    k = place(a, b, zeta, omega)
    poles = np.linalg.eigvals(a - b @ k)
    assert np.allclose(np.abs(poles), omega) and np.allclose(-poles.real / np.abs(poles), zeta)
    comp = Compensator(17.0, 0.17, 1.1, 0.2, 0.24, DampingParams(), 0.005)
    observer = np.linalg.eigvals(a - comp.observer @ c)
    assert np.allclose(np.abs(observer), 5.0 * omega)
    closed = a - b @ comp.gain
    assert -0.2 * comp.reference_gain * np.linalg.solve(closed, b)[0, 0] == pytest.approx(1.0)


def test_the_sway_model_of_mini_hubo():
    """The true pendulum from the model and the servo gains (docs/balance.md): the ideal servos sway at
    about 3 Hz in the sagittal plane, the RX-28's at about half of that, lightly damped."""
    robot = StandingRobot(mini_hubo.PLATFORM)
    modes = {}
    for model in ("ideal", "realistic"):
        gains = actuator_gains(mini_hubo.PLATFORM, Actuators(model=model))
        kd = gains.kd + (gains.motor_damping if gains.realistic else 0.0)
        modes[model] = sway_mode(robot, "sagittal", gains.kp, kd, gains.armature)
    assert 2.5 < modes["ideal"].omega_n / (2 * math.pi) < 3.5
    assert 0.4 < modes["realistic"].omega_n / modes["ideal"].omega_n < 0.65
    assert all(0.05 < m.zeta < 0.3 for m in modes.values())
    assert modes["ideal"].length == pytest.approx(0.203, abs=0.005)


def sway(tmp_path: Path, overrides: list[str]) -> dict:
    args = ["run", str(ROOT / "configs" / "mini_hubo_mujoco.yaml"), str(ROOT / "scripts" / "sway.py"),
            "--out", str(tmp_path), "--quiet", "--set", "record.rerun=false", "--set", "script.duration=3.5"]
    for item in overrides:
        args += ["--set", item]
    assert main(args) == 0
    return json.loads((tmp_path / "summary.json").read_text())["script"]


@pytest.mark.slow
def test_the_impulse_response_identifies_the_true_sway(tmp_path):
    """A 0.05 m/s push standing: ω_n and ζ from the true CoM's impulse response within 20 % of the sway
    model's (the simulator's soft contact makes it softer: ≈ −15 % on ω_n, docs/balance.md)."""
    figures = sway(tmp_path, ["world.pushes=[{time: 1.5, body: pelvis, velocity_change: [0.05, 0, 0], "
                              "duration: 0.01}]"])
    gains = actuator_gains(mini_hubo.PLATFORM, Actuators())
    mode = sway_mode(StandingRobot(mini_hubo.PLATFORM), "sagittal", gains.kp, gains.kd, gains.armature)
    assert figures["ident_x_truth_omega_n"] == pytest.approx(mode.omega_n, rel=0.2)
    assert figures["ident_x_truth_zeta"] == pytest.approx(mode.zeta, rel=0.2)
    assert figures["ident_x_zmp_omega_n"] == pytest.approx(figures["ident_x_truth_omega_n"], rel=0.03)


@pytest.mark.slow
def test_the_damping_compensator_meets_the_peak_time_and_removes_the_oscillation(tmp_path):
    """Fig. 5.14: a 5 mm CoM reference step. Undamped (identified from it): %OS above 40 %. With the
    compensator designed from that identification for 2 % and 0.6 s: peak time within 0.05 s of 0.6 s,
    %OS below 6 % (the thesis: below 2 %; docs/balance.md says why not here), final CoM within 6 %."""
    step = ["script.damping.enabled=true", "script.damping.step=[0.005,0]"]
    undamped = sway(tmp_path / "open", [*step, "script.damping.feedback=false"])
    assert undamped["step_x_overshoot_pct"] > 40.0
    omega, zeta, gain = (undamped[f"step_x_{k}"] for k in ("omega_n", "zeta", "dc_gain"))
    damped = sway(tmp_path / "closed", [*step, f"script.damping.omega_n=[{omega},24]",
                                        f"script.damping.zeta=[{zeta},0.25]", f"script.damping.dc_gain=[{gain},1.1]"])
    assert damped["step_x_peak_time_s"] == pytest.approx(0.6, abs=0.05)
    assert damped["step_x_overshoot_pct"] < 6.0
    assert abs(damped["step_x_steady_error_pct"]) < 6.0
