"""Walking benchmark: planning cost, IK throughput, and the thesis comparisons of sections 3.7 and 4.1.

    python bench/walking.py [--platform mini_hubo] [--repeat 3]

1. Planning a 20-step walk at 200 Hz: the offline plan (``plan_walk``: footholds,
   reference ZMP, preview-control CoM, swing feet, analytic IK over every sample)
   next to the online mode (``Walking(online=True)``: preview control and IK one
   tick at a time), summed over the same walk; the online per-tick cost against
   the 5 ms control period.
2. IK throughput (samples/s) of the analytic vector IK (Eq. 3.42–3.50, vectorized)
   next to a damped-least-squares numeric IK on pinocchio, over the same
   621-sample stretch of a walk (thesis section 3.7: 0.042 s vs 0.095 s), with the
   largest joint difference between the two solutions.
3. Section 4.1: peak forward linear momentum of the cycloid CoM (Eq. 3.35) and of
   the preview-control CoM (Eq. 3.28) for the same period and a stride of one third
   of the leg length (the thesis reports a ratio of 2/3).

Times are the best of ``--repeat`` runs (``time.perf_counter``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from conductor.model import RobotModel
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_algorithms.ik import LEG_JOINTS, rot_z, rpy, solve_legs
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_algorithms.walk_plan import plan_walk
from conductor_algorithms.walking import Walking

RATE = 200.0
SAMPLES = 621
#: Damped least squares: damping λ², convergence tolerance on the foot pose error, iteration cap.
DLS_DAMPING = 1e-6
DLS_TOLERANCE = 1e-9
DLS_ITERATIONS = 50


def best(fn, repeat: int) -> tuple[float, object]:
    """Smallest wall time of ``repeat`` calls of ``fn`` and its last result."""
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def walk_params(platform, planner: str = "preview", stride_per_leg: float = 0.25) -> WalkParams:
    """A 20-step forward walk with the stride a fraction of the leg length."""
    leg = platform.legs.thigh + platform.legs.shin
    return WalkParams(planner=planner, steps=20, stride=stride_per_leg * leg, ssp=0.8, dsp=0.2,
                      stand_before=1.6, stand_after=1.6)


def online_walk(platform, params: WalkParams, com_offset) -> float:
    """Wall time of stepping ``Walking(online=True)`` through the whole walk [s]."""
    walking = Walking(platform, params, online=True, com_offset=com_offset, rate=RATE)
    schema = Schema.for_platform(platform, walking.outputs())
    walking.bind(schema)
    state = State(schema)
    state["time"] = 0.0
    walking.start(state)
    n = len(walking.plan)
    start = time.perf_counter()
    for k in range(n):
        state["time"] = k / RATE
        walking.step(state)
    return time.perf_counter() - start


def planning(platform, repeat: int) -> None:
    """Section 1 of the module docstring."""
    model = RobotModel(platform)
    offset = tuple(model.com(platform.home_pose()))
    robot = WalkingRobot.from_platform(platform, offset, RATE)
    params = walk_params(platform)
    offline, plan = best(lambda: plan_walk(params, robot), repeat)
    online, _ = best(lambda: online_walk(platform, params, offset), repeat)
    n = len(plan)
    tick = online / n
    print(f"planning a 20-step walk at {RATE:g} Hz ({n} samples, preview planner), {platform.name}:")
    print(f"  offline plan_walk              {offline * 1e3:9.1f} ms  ({offline / n * 1e6:6.1f} us/sample)")
    print(f"  online, summed over the walk   {online * 1e3:9.1f} ms  ({tick * 1e6:6.1f} us/tick)")
    print(f"  ratio online / offline         {online / offline:9.2f}")
    print(f"  online tick / control period   {tick * RATE:9.4f}  (period {1e3 / RATE:g} ms)")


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


def ik_throughput(platform, repeat: int) -> None:
    """Section 2 of the module docstring."""
    model = RobotModel(platform)
    offset = tuple(model.com(platform.home_pose()))
    plan = plan_walk(walk_params(platform), WalkingRobot.from_platform(platform, offset, RATE))
    start = int(np.flatnonzero(plan.step >= 0)[0])
    idx = np.arange(start, start + SAMPLES)
    rot = rpy(*plan.pelvis_rpy[idx].T)
    lrot, rrot = rot_z(plan.lfoot[idx, 3]), rot_z(plan.rfoot[idx, 3])
    args = (platform.legs, plan.pelvis[idx], rot, plan.lfoot[idx, :3], lrot, plan.rfoot[idx, :3], rrot)
    analytic_time, analytic = best(lambda: solve_legs(*args), repeat)
    feet = [((plan.lfoot[i, :3], lrot[k]), (plan.rfoot[i, :3], rrot[k])) for k, i in enumerate(idx)]
    numeric_time, numeric = best(lambda: numeric_ik(model, platform, plan.pelvis[idx], rot, feet, plan.joints[start]),
                                 max(1, repeat // 2))
    diff = float(np.max(np.abs(numeric - analytic)))
    print(f"\nleg IK over {SAMPLES} samples of the walk, {platform.name} (thesis section 3.7: 0.042 s vs 0.095 s):")
    print(f"  analytic vector IK (vectorized)   {analytic_time:8.4f} s  {SAMPLES / analytic_time:12.0f} samples/s")
    print(f"  pinocchio damped least squares    {numeric_time:8.4f} s  {SAMPLES / numeric_time:12.0f} samples/s")
    print(f"  throughput ratio analytic / DLS   {numeric_time / analytic_time:8.1f}")
    print(f"  largest joint difference          {diff:8.2e} rad")


def momentum(platform) -> None:
    """Section 3 of the module docstring."""
    model = RobotModel(platform)
    offset = tuple(model.com(platform.home_pose()))
    robot = WalkingRobot.from_platform(platform, offset, RATE)
    peaks = {}
    for planner in ("cycloid", "preview"):
        plan = plan_walk(walk_params(platform, planner, stride_per_leg=1.0 / 3.0), robot)
        walking = (plan.step >= 1) & (plan.step < plan.n_steps - 1)  # steady steps: not the first or closing
        velocity = np.gradient(plan.com[:, 0], plan.dt)
        peaks[planner] = model.total_mass * float(np.max(np.abs(velocity[walking])))
    stride = (platform.legs.thigh + platform.legs.shin) / 3.0
    print(f"\npeak forward linear momentum, stride {stride:.3f} m (leg / 3), SSP 0.8 s + DSP 0.2 s, {platform.name}:")
    print(f"  cycloid (W = 1)   {peaks['cycloid']:8.3f} kg m/s")
    print(f"  preview control   {peaks['preview']:8.3f} kg m/s")
    print(f"  ratio             {peaks['cycloid'] / peaks['preview']:8.3f}  (thesis: 2/3)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--platform", default="mini_hubo", help="registered platform (mini_hubo, hubo2, drc_hubo)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per timing; the best is printed")
    args = parser.parse_args()
    platform = load_platform(args.platform)
    planning(platform, args.repeat)
    ik_throughput(platform, args.repeat)
    momentum(platform)


if __name__ == "__main__":
    main()
