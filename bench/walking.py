"""Walking benchmark: planning against Drake's ZmpPlanner, the online tick, IK throughput, section 4.1.

    python bench/walking.py [--platform mini_hubo] [--repeat 9]

Every ratio is two figures measured in this run, interleaved, with the same
repetitions and the same statistic (the median of ``--repeat`` runs), and every
figure is printed with the machine's load average (``os.getloadavg``): on a
loaded machine the absolute times are inflated, the lead reruns on a quiet one.

1. Planning the walking script's default walk (20 steps, as ``scripts/walk.py``'s ``build()``
   resolves it with ``conductor_algorithms.walk_setup.plan_for``, 200 Hz, flat
   ground): ``plan_walk`` and each of its stages (``plan_walk(timings=...)``), and
   the script's whole ``build()`` (which plans up to 18 times in ``fit_com_height``).
2. The CoM planner against Drake's ``pydrake.planning.ZmpPlanner`` on the same ZMP
   reference (first-order hold through the plan's samples), same dt: ours is
   ``preview_gains`` + ``preview_plan`` (Riccati solution and the CoM at every
   sample), Drake's ``Plan()`` + the CoM at every sample (``vector_values``, its
   fastest sampling). The two solve the LIPM tracking problem differently (discrete
   jerk preview, Eq. 3.28, vs the continuous closed form of Tedrake et al. 2015), so
   their CoMs differ: the largest difference is printed, not asserted. Skipped,
   with the reason, when ``pydrake`` is missing (``pip install -e '.[peers]'``).
3. The online tick: every ``Walking(online=True).step()`` of the whole walk timed,
   median and p99, for the preview and the combined planner, against the period.
4. IK throughput of the analytic vector IK (Eq. 3.42–3.50, vectorized) against a
   damped-least-squares IK on pinocchio over the same 621 samples of the walk
   (thesis section 3.7: 0.042 s vs 0.095 s), with the largest joint difference.
5. Section 4.1: peak forward linear momentum of the cycloid CoM (Eq. 3.35) and the
   preview-control CoM (Eq. 3.28), stride one third of the leg (thesis: ratio 2/3).
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from conductor.config import load_config
from conductor.model import RobotModel
from conductor.runtime import load_platform
from conductor.script import ScriptContext, load_script
from conductor.state import Schema, State
from conductor.world import Terrain
from conductor_algorithms import preview
from conductor_algorithms.ik import LEG_JOINTS, rot_z, rpy, solve_legs
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walk_setup import WalkSettings, plan_for
from conductor_algorithms.walking import Walking

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "walk.py"
SAMPLES = 621
#: Damped least squares: damping λ², convergence tolerance on the foot pose error, iteration cap.
DLS_DAMPING = 1e-6
DLS_TOLERANCE = 1e-9
DLS_ITERATIONS = 50


def load() -> str:
    """The 1-minute load average, for every printed figure."""
    return f"load {os.getloadavg()[0]:.2f}"


def interleaved(fns: dict, repeat: int) -> dict[str, tuple[float, float]]:
    """Median (wall, thread CPU) time [s] of ``repeat`` calls of each function, the calls taken in turn.

    The CPU time of the calling thread leaves out the time it waited for a core: on a loaded
    machine it is the closer estimate of a quiet machine's wall time.
    """
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            wall, cpu = time.perf_counter(), time.thread_time()
            fn()
            times[name].append((time.perf_counter() - wall, time.thread_time() - cpu))
    return {name: tuple(np.median(np.array(t), axis=0)) for name, t in times.items()}


def ms(figure: tuple[float, float]) -> str:
    """A (wall, CPU) median as text."""
    return f"{figure[0] * 1e3:8.2f} ms wall, {figure[1] * 1e3:7.2f} ms CPU"


def ratio(slow: tuple[float, float], fast: tuple[float, float]) -> str:
    """Both ratios of two (wall, CPU) medians."""
    return f"{slow[0] / fast[0]:6.1f}x wall, {slow[1] / fast[1]:6.1f}x CPU"


def script_walk(platform_name: str):
    """The walking script's default 20-step walk: (its config, WalkParams, WalkingRobot, CoM offset)."""
    config = load_config(ROOT / "configs" / f"{platform_name}_mujoco.yaml", ["script.steps=20"])
    platform = load_platform(platform_name)
    walk, offset = plan_for(WalkSettings(steps=20), platform, config.world.terrain, config.loop.rate,
                            config.safety.ramp_time)
    return config, walk, WalkingRobot.from_platform(platform, offset, config.loop.rate), offset


def planning(platform_name: str, repeat: int) -> None:
    """Sections 1 and 2 of the module docstring."""
    config, walk, robot, _ = script_walk(platform_name)
    terrain = config.world.terrain
    stages: list[dict[str, float]] = []

    def plan():
        stages.append({})
        return plan_walk(walk, robot, terrain, timings=stages[-1])

    def build():
        platform = load_platform(platform_name)
        ctx = ScriptContext(platform=platform, config=config, period=1.0 / config.loop.rate)
        load_script(SCRIPT).build(ctx)

    result = plan()
    n = len(result)
    ref = result.zmp_ref

    def ours():
        return preview.preview_plan(ref, preview.preview_gains(robot.dt, result.com_height, walk.preview))

    fns = {"plan_walk": plan, "build": build, "ours": ours}
    peer = drake_peer(result)
    if isinstance(peer, str):
        print(f"\nDrake ZmpPlanner skipped: {peer}")
    else:
        fns["drake"] = peer
    median = interleaved(fns, repeat)
    print(f"\nplanning the script's 20-step walk at {1.0 / robot.dt:g} Hz ({n} samples, {walk.planner} planner, "
          f"com_height {result.com_height:.4f} m), {platform_name}, median of {repeat}, {load()}:")
    print(f"  plan_walk                                  {ms(median['plan_walk'])}  (goal 5 ms)")
    for stage in stages[0]:
        print(f"    {stage:12s} {np.median([s[stage] for s in stages]) * 1e3:7.3f} ms CPU")
    print(f"  script build() (fit_com_height + Walking)  {ms(median['build'])}")
    print(f"  CoM planner: preview_gains + preview_plan  {ms(median['ours'])}")
    if "drake" in median:
        com, drake_com = ours()[:, 0], peer()
        print(f"  Drake ZmpPlanner: Plan() + CoM, {n} samples {ms(median['drake'])}")
        print(f"  Drake / CoM planner   {ratio(median['drake'], median['ours'])}  (goal 5x)  {load()}")
        print(f"  Drake / plan_walk     {ratio(median['drake'], median['plan_walk'])}")
        print(f"  largest CoM difference, ours vs Drake: {np.max(np.abs(com - drake_com)) * 1e3:.2f} mm (different "
              "problems: discrete jerk preview vs Drake's continuous LQR with its defaults Qy = I, R = 0.1 I)")


def drake_peer(plan):
    """A callable running Drake's ZmpPlanner on the plan's ZMP reference, or why it cannot."""
    try:
        from pydrake.planning import ZmpPlanner
        from pydrake.trajectories import PiecewisePolynomial
    except ImportError as exc:
        return f"pydrake is not installed ({exc}); pip install -e '.[peers]'"
    zmp = PiecewisePolynomial.FirstOrderHold(plan.t, plan.zmp_ref.T)
    start = np.concatenate([plan.zmp_ref[0], [0.0, 0.0]])  # at rest over the first reference, as ours
    times = plan.t

    def run() -> np.ndarray:
        planner = ZmpPlanner()
        planner.Plan(zmp, start, plan.com_height)
        return planner.get_nominal_com().vector_values(times).T

    return run


def online(platform_name: str) -> None:
    """Section 3 of the module docstring."""
    config, walk, robot, offset = script_walk(platform_name)
    platform = load_platform(platform_name)
    for planner in ("preview", "combined"):
        walking = Walking(platform, replace(walk, planner=planner), config.world.terrain,
                          online=True, com_offset=offset, rate=1.0 / robot.dt)
        state = State(Schema.for_platform(platform, walking.outputs()))
        walking.bind(state.schema)
        state["time"] = 0.0
        walking.start(state)
        ticks = np.empty((len(walking.plan), 2))
        for k in range(len(ticks)):
            state["time"] = k * robot.dt
            wall, cpu = time.perf_counter(), time.thread_time()
            walking.step(state)
            ticks[k] = time.perf_counter() - wall, time.thread_time() - cpu
        median, p99 = np.median(ticks, axis=0) * 1e6, np.percentile(ticks, 99, axis=0) * 1e6
        print(f"  online tick, {planner:8s}: median {median[0]:5.1f} us wall ({median[1]:5.1f} CPU), p99 "
              f"{p99[0]:6.1f} us wall ({p99[1]:5.1f} CPU) over {len(ticks)} ticks (goal 50 us; period "
              f"{robot.dt * 1e3:g} ms)  {load()}")


def numeric_ik(model: RobotModel, platform, pelvis, pelvis_rot, feet, q0: np.ndarray) -> np.ndarray:
    """Damped-least-squares IK of both soles on pinocchio, warm-started sample to sample, (N, 12)."""
    pm, data = model.model, model.data
    links = [pm.getFrameId(platform.foot(side).link) for side in ("left", "right")]
    legs_v = [pm.joints[pm.getJointId(j)].idx_v for j in LEG_JOINTS]
    legs_q = [pm.joints[pm.getJointId(j)].idx_q for j in LEG_JOINTS]
    q = pin.neutral(pm)
    q[legs_q] = q0
    out = np.empty((len(pelvis), 12))
    for i in range(len(pelvis)):
        quat = pin.Quaternion(pelvis_rot[i])
        q[:3] = pelvis[i]
        q[3:7] = quat.coeffs()
        targets = [pin.SE3(rot, pos) for pos, rot in feet[i]]
        for _ in range(DLS_ITERATIONS):
            pin.forwardKinematics(pm, data, q)
            pin.updateFramePlacements(pm, data)
            errors, jacobians = [], []
            for frame, target in zip(links, targets):
                error = pin.log6(data.oMf[frame].actInv(target)).vector
                errors.append(error)
                jacobians.append(pin.computeFrameJacobian(pm, data, q, frame, pin.ReferenceFrame.LOCAL)[:, legs_v])
            e, jac = np.concatenate(errors), np.vstack(jacobians)
            if e @ e < DLS_TOLERANCE**2:
                break
            step = jac.T @ np.linalg.solve(jac @ jac.T + DLS_DAMPING * np.eye(12), e)
            q[legs_q] += step
        out[i] = q[legs_q]
    return out


def ik_throughput(platform_name: str, repeat: int) -> None:
    """Section 4 of the module docstring."""
    config, walk, robot, _ = script_walk(platform_name)
    platform = load_platform(platform_name)
    model = RobotModel(platform)
    plan = plan_walk(walk, robot, config.world.terrain)
    start = int(np.flatnonzero(plan.step >= 0)[0])
    idx = np.arange(start, start + SAMPLES)
    rot = rpy(*plan.pelvis_rpy[idx].T)
    lrot, rrot = rot_z(plan.lfoot[idx, 3]), rot_z(plan.rfoot[idx, 3])
    args = (platform.legs, plan.pelvis[idx], rot, plan.lfoot[idx, :3], lrot, plan.rfoot[idx, :3], rrot)
    feet = [((plan.lfoot[i, :3], lrot[k]), (plan.rfoot[i, :3], rrot[k])) for k, i in enumerate(idx)]
    fns = {"analytic": lambda: solve_legs(*args),
           "dls": lambda: numeric_ik(model, platform, plan.pelvis[idx], rot, feet, plan.joints[start])}
    median = interleaved(fns, repeat)
    diff = float(np.max(np.abs(fns["dls"]() - fns["analytic"]())))
    print(f"\nleg IK over {SAMPLES} samples of the walk, {platform_name}, median of {repeat} each, {load()} "
          "(thesis section 3.7: 0.042 s vs 0.095 s):")
    for name, label in (("analytic", "analytic vector IK (vectorized)"), ("dls", "pinocchio damped least squares")):
        print(f"  {label:32s} {ms(median[name])}  {SAMPLES / median[name][1]:10.0f} samples/s CPU")
    print(f"  throughput analytic / DLS        {ratio(median['dls'], median['analytic'])}")
    print(f"  largest joint difference          {diff:8.2e} rad")


def momentum(platform_name: str) -> None:
    """Section 5 of the module docstring."""
    platform = load_platform(platform_name)
    model = RobotModel(platform)
    robot = WalkingRobot.from_platform(platform, tuple(model.com(platform.home_pose())), 200.0)
    stride = (platform.legs.thigh + platform.legs.shin) / 3.0
    peaks = {}
    for planner in ("cycloid", "preview"):
        params = WalkParams(planner=planner, steps=20, stride=stride, ssp=0.8, dsp=0.2, stand_before=1.6,
                            stand_after=1.6)
        plan = plan_walk(params, robot, Terrain())
        walking = (plan.step >= 1) & (plan.step < plan.n_steps - 1)  # steady steps: not the first or closing
        velocity = np.gradient(plan.com[:, 0], plan.dt)
        peaks[planner] = model.total_mass * float(np.max(np.abs(velocity[walking])))
    print(f"\npeak forward linear momentum, stride {stride:.3f} m (leg / 3), SSP 0.8 s + DSP 0.2 s, {platform_name}:")
    print(f"  cycloid (W = 1)   {peaks['cycloid']:8.3f} kg m/s")
    print(f"  preview control   {peaks['preview']:8.3f} kg m/s")
    print(f"  ratio             {peaks['cycloid'] / peaks['preview']:8.3f}  (thesis: 2/3)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--platform", default="mini_hubo", help="registered platform (mini_hubo, hubo2, drc_hubo)")
    parser.add_argument("--repeat", type=int, default=9, help="runs per timing, both sides; the median is printed")
    args = parser.parse_args()
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {args.platform}, {load()}")
    planning(args.platform, args.repeat)
    online(args.platform)
    ik_throughput(args.platform, args.repeat)
    momentum(args.platform)


if __name__ == "__main__":
    main()
