"""Cascade Robust Posture Control (thesis §6.5–6.6): measurements, phase sequence, controller signs, and the
three surfaces of Fig. 6.11 in simulation, reached from a disturbed start within the thesis's tolerances."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from conductor.config import load_config
from conductor.model import RobotModel
from conductor.runtime import load_platform, run
from conductor.state import Schema, State
from conductor.world import World
from conductor_algorithms.crpc import COM, LEG, OTHER_LEG, ROBUST, SETTLE, CascadeRobustPosture, CrpcParams
from conductor_algorithms.crpc_controllers import MassDistributor, UpperBodyOrientation, ZmpController, ZmpDifference
from conductor_algorithms.crpc_stack import robust_figures
from conductor_algorithms.ik import LEG_JOINTS
from conductor_algorithms.robust_posture import Tolerances, measure
from conductor_algorithms.stance_ik import StanceIk
from conductor_algorithms.surfaces import plate_thickness, surface_overrides, surface_terrain
from conductor_drivers.sim.mujoco_world import MujocoWorld
from conductor_drivers.sim.spawn import highest_ground_under_soles

ROOT = Path(__file__).resolve().parents[1]
HUBO2 = load_platform("hubo2")


def wrench(fz: float, mx: float = 0.0, my: float = 0.0) -> np.ndarray:
    return np.array([0.0, 0.0, fz, mx, my, 0.0])


def test_measure_follows_eq_6_11_and_6_14():
    m = measure(HUBO2, np.array([wrench(200.0, mx=2.0, my=-4.0), wrench(220.0, mx=-1.1, my=2.2)]),
                np.radians([0.5, -1.0]), np.zeros(2))
    assert m.force_difference == pytest.approx(-20.0)
    assert m.foot_zmp[0] == pytest.approx([0.02, 0.01])  # (-My/Fz, Mx/Fz)
    assert m.foot_zmp[1] == pytest.approx([-0.01, -0.005])
    y = HUBO2.legs.hip_y
    expected = (200.0 * np.array([0.02, y + 0.01]) + 220.0 * np.array([-0.01, -y - 0.005])) / 420.0
    assert m.zmp == pytest.approx(expected)
    assert np.degrees(m.tilt_error) == pytest.approx([-0.5, 1.0])
    met = m.met(Tolerances())
    assert not met["force"] and not met["moment"] and not met["orientation"]


def cascade_state(platform, algorithms):
    schema = Schema.for_platform(platform, [v for a in algorithms for v in a.outputs()])
    for a in algorithms:
        a.bind(schema)
    state = State(schema)
    state.assign("imu.pelvis.q[wxyz]", [1.0, 0.0, 0.0, 0.0])
    return state


def test_cascade_runs_the_phases_of_fig_6_10_in_order():
    params = CrpcParams(start_time=0.1, settle=0.05, filter=0.0)
    crpc = CascadeRobustPosture(HUBO2, params, rate=200.0)
    state = cascade_state(HUBO2, [crpc])
    half = HUBO2.mass * 9.81 / 2

    def tick(k, left, right):
        state["time"] = k * 0.005
        state.assign("ft.lfoot.*", left)
        state.assign("ft.rfoot.*", right)
        crpc.step(state)
        return int(state["crpc.phase"])

    assert tick(0, wrench(half - 30), wrench(half + 30)) == SETTLE
    assert tick(20, wrench(half - 30), wrench(half + 30)) == LEG
    assert crpc.leg == -1  # the right foot carries more
    for k in range(21, 80):  # unequal forces: phase 1 is not done
        assert tick(k, wrench(half - 30), wrench(half + 30)) == LEG
    phases = [tick(k, wrench(half, my=-1.0), wrench(half, my=1.0)) for k in range(80, 120)]
    assert OTHER_LEG in phases and COM not in phases  # the feet's ZMPs differ: phase 2 holds
    phases = [tick(k, wrench(half, my=-1.0), wrench(half, my=-1.0)) for k in range(120, 160)]
    assert phases[-1] == COM  # equal ZMPs, but the total ZMP is off the center
    phases = [tick(k, wrench(half), wrench(half)) for k in range(160, 200)]
    assert phases[-1] == ROBUST and state["crpc.converged"] == 1.0
    assert sorted(crpc.reached) == [LEG, OTHER_LEG, COM, ROBUST]


def test_controllers_integrate_against_their_errors_in_their_phases():
    algorithms = [UpperBodyOrientation(HUBO2, rate=200.0), ZmpDifference(HUBO2, rate=200.0),
                  MassDistributor(HUBO2, rate=200.0), ZmpController(HUBO2, rate=200.0)]
    state = cascade_state(HUBO2, [CascadeRobustPosture(HUBO2), *algorithms])
    state["crpc.leg"] = 1.0  # left selected: the right foot is the "other leg"
    state["crpc.err.roll"], state["crpc.err.pitch"] = 0.01, -0.02
    state["crpc.dzmp.x"], state["crpc.dzmp.y"] = 0.004, -0.002  # left minus right
    state["crpc.df"] = 30.0  # left heavier
    state["crpc.zmp.x"], state["crpc.zmp.y"] = 0.01, -0.005
    state["crpc.phase"] = SETTLE
    for a in algorithms:
        a.step(state)
    assert all(state[f"crpc.cmd.{n}"] == 0.0 for n in ("roll", "pitch", "dx", "dy", "lfoot.dz", "rfoot.pitch"))
    for phase in (LEG, OTHER_LEG, COM):
        state["crpc.phase"] = phase
        for a in algorithms:
            a.step(state)
    assert state["crpc.cmd.roll"] > 0.0 > state["crpc.cmd.pitch"]  # toward the reference
    # the right foot's ZMP is behind and to the left of the left foot's: toe down, left edge up
    assert state["crpc.cmd.rfoot.pitch"] > 0.0 and state["crpc.cmd.rfoot.roll"] > 0.0
    assert state["crpc.cmd.lfoot.pitch"] == 0.0  # the selected foot keeps its joints
    assert state["crpc.cmd.lfoot.dz"] > 0.0  # the heavier selected leg shortens (phases 1 and 3) ...
    assert state["crpc.cmd.rfoot.dz"] < 0.0  # ... the lighter one lengthens in phase 2
    assert state["crpc.cmd.dx"] < 0.0 < state["crpc.cmd.dy"]  # the CoM moves toward the support center


def test_stance_ik_puts_pelvis_and_soles_where_the_offsets_say():
    ik = StanceIk(HUBO2, bias={"dx": 0.02, "pitch": 0.05, "rfoot.dz": 0.01, "lfoot.roll": 0.03})
    model = RobotModel(HUBO2)
    q = np.array(HUBO2.home_pose())
    q[[HUBO2.joint_names.index(j) for j in LEG_JOINTS]] = ik.solve(ik.bias)
    pelvis, pelvis_rot, *_ = ik.pelvis_and_soles(ik.bias)
    quat = np.roll(pin.Quaternion(pelvis_rot).coeffs(), 1)  # (w, x, y, z)
    lrot, lpos = model.foot_pose("left", q, pelvis, quat)
    rrot, rpos = model.foot_pose("right", q, pelvis, quat)
    assert lpos == pytest.approx([0.0, HUBO2.legs.hip_y, 0.0], abs=1e-9)
    assert rpos == pytest.approx([0.0, -HUBO2.legs.hip_y, 0.01], abs=1e-9)
    assert np.arcsin(lrot[2, 1]) == pytest.approx(0.03)
    assert rrot == pytest.approx(np.eye(3), abs=1e-9)
    home = StanceIk(HUBO2).solve(np.zeros(12))  # the soles right below the hips: the home pose, within
    assert home == pytest.approx([HUBO2.home.get(j, 0.0) for j in LEG_JOINTS], abs=1e-4)  # thigh != shin
    with pytest.raises(ValueError, match="unknown bias components"):
        StanceIk(HUBO2, bias={"lean": 0.1})


def test_robot_spawns_on_the_plate_not_inside_it():
    terrain = surface_terrain("rough", HUBO2)
    assert highest_ground_under_soles(terrain, HUBO2) == pytest.approx(plate_thickness(HUBO2))
    assert highest_ground_under_soles(surface_terrain("flat", HUBO2), HUBO2) == 0.0
    world = MujocoWorld(HUBO2, World(terrain=terrain))
    try:
        assert world.truth().foot_positions[:, 2] == pytest.approx([0.0127, 0.0127], abs=1e-9)
    finally:
        world.close()


@pytest.mark.slow
@pytest.mark.parametrize("surface", ["rough", "incline", "uneven"])
@pytest.mark.parametrize("platform", ["hubo2", "drc_hubo"])
def test_crpc_reaches_the_thesis_tolerances_on_the_surfaces_of_fig_6_11(platform, surface, tmp_path):
    p = load_platform(platform)
    overrides = ["record.rerun=false", "script.duration=32", "script.start_shift=0.02", "script.start_pitch=1",
                 *surface_overrides(surface, p)]
    result = run(load_config(ROOT / "configs" / f"{platform}_mujoco.yaml", overrides), ROOT / "scripts" /
                 "crpc_stand.py", tmp_path)
    assert result.ok, result.message
    figures = result.summary["script"]
    assert figures["robust"], figures  # ±2 N, ±0.2 N·m, ±2 mm, ±0.1° over the whole last second
    assert figures["final_phase"] == ROBUST and figures["time_to_robust_s"] < 30.0
    log = pd.read_parquet(tmp_path / "log")
    start = log[log["crpc.phase"] >= LEG].iloc[0]  # the disturbed start the cascade began from
    before = robust_figures(log[log["time"] <= start["time"]], Tolerances(), window=0.2)
    assert not before["robust"] and before["moment_Nm_max"] > 1.0, before
    assert result.summary["algorithms"]["stance_ik"]["unreachable_ticks"] == 0
