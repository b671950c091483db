"""Double inverted pendulum pushing model (thesis §6.1–6.3): the equations, the posture search against the
thesis's reported postures, and the model's parameters from the platform's pinocchio model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conductor.model import RobotModel
from conductor.runtime import load_platform
from conductor_algorithms.dip import DoubleInvertedPendulum

#: Ratios the thesis's postures imply (docs/posture.md): l1 / l2 = 1.527, m2 / (m1 + m2) = 0.362.
THESIS_RATIOS = DoubleInvertedPendulum(m1=0.638, m2=0.362, l1=1.527, l2=1.0)
INITIAL = (math.radians(20.0), 0.0)


def test_zmp_and_force_limit_follow_eq_6_2_to_6_7():
    dip = DoubleInvertedPendulum(m1=25.0, m2=17.0, l1=0.53, l2=0.26, ankle_height=0.1)
    t1, t2 = math.radians(20.0), math.radians(-10.0)
    tau1, tau2 = dip.gravity_torques(t1, t2)
    assert dip.zmp(t1, t2) == pytest.approx(-tau1 / (dip.mass * dip.gravity))  # Eq. 6.3
    assert tau2 == pytest.approx(-17.0 * 0.26 * 9.81 * math.sin(t1 + t2))
    f_max = dip.max_force(t1, t2)
    assert dip.zmp_with_force(t1, t2, f_max) == pytest.approx(0.0, abs=1e-12)  # Eq. 6.7: the ZMP at the ankle
    # Eq. 6.6: linear, slope = contact height / weight
    forces = np.linspace(0.0, f_max, 5)
    assert np.diff(dip.zmp_with_force(t1, t2, forces)) == pytest.approx(-np.diff(forces) * dip.slope(t1, t2))
    assert dip.slope(t1, t2) == pytest.approx(dip.contact_height(t1, t2) / (42.0 * 9.81))
    assert dip.ground_slope(dip.contact_height(t1, t2)) == pytest.approx(
        (0.1 + dip.contact_height(t1, t2)) / (42.0 * 9.81))


def test_posture_search_reproduces_the_thesis_postures_2_and_3():
    height = float(THESIS_RATIOS.contact_height(*INITIAL))
    t1, t2, f_max = THESIS_RATIOS.max_force_posture(height, (math.radians(-40.0), math.radians(20.0)))
    assert math.degrees(t1) == pytest.approx(24.63, abs=0.02)  # thesis posture 2: 24.63°, -15.21°
    assert math.degrees(t2) == pytest.approx(-15.21, abs=0.02)
    assert THESIS_RATIOS.contact_height(t1, t2) == pytest.approx(height)  # Eq. 6.9
    upright = THESIS_RATIOS.upright_posture(height)
    assert math.degrees(upright[0]) == pytest.approx(25.81, abs=0.02)  # thesis posture 3: 25.81°, -25.60°
    sweep = THESIS_RATIOS.posture_sweep(INITIAL, 31)
    assert len(sweep["t1"]) == 31 and sweep["t2"][0] == 0.0
    assert sweep["t1"][-1] + sweep["t2"][-1] == pytest.approx(0.0, abs=1e-9)
    best = int(np.argmax(sweep["max_force"]))
    assert 0 < best < 30 and sweep["max_force"][best] <= f_max + 1e-9  # a unique interior maximum
    assert np.all(np.abs(THESIS_RATIOS.contact_height(sweep["t1"], sweep["t2"]) - height) < 1e-9)


@pytest.mark.parametrize("platform", ["hubo2", "drc_hubo", "mini_hubo"])
def test_model_parameters_come_from_the_pinocchio_model(platform):
    p = load_platform(platform)
    model = RobotModel(p)
    dip = DoubleInvertedPendulum.from_model(p, model=model)
    assert dip.mass == pytest.approx(model.total_mass)
    # the pendulum's CoM in the home pose (both masses above the ankle line) is the model's, up to the
    # legs' mass the model lumps at the hip
    q = p.home_pose()
    com = model.com(q, (0.0, 0.0, p.home_base_height))
    pendulum_com = (dip.m1 * dip.l1 + dip.m2 * (dip.l1 + dip.l2)) / dip.mass + dip.ankle_height
    assert pendulum_com > com[2]  # legs' mass placed at the hip lifts the pendulum's CoM
    assert dip.ankle_height == pytest.approx(p.legs.ankle_z)
    legs, bend = p.legs, -p.home["LHP"]  # home pose: hip pitch -bend, knee 2 bend, ankle pitch -bend
    assert dip.l1 == pytest.approx(math.hypot((legs.thigh - legs.shin) * math.sin(bend),
                                              (legs.thigh + legs.shin) * math.cos(bend)), rel=1e-9)
    height = float(dip.contact_height(*INITIAL))
    t1, t2, _ = dip.max_force_posture(height, (math.radians(-40.0), math.radians(20.0)))
    # the maximum of Eq. 6.10 satisfies the Lagrange condition tan(θ1+θ2) / tan θ1 = m2 / (m1 + m2)
    assert math.tan(t1 + t2) / math.tan(t1) == pytest.approx(dip.m2 / dip.mass, rel=1e-4)
