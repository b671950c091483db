"""ZMP displacement control by reference adjustment (thesis §5.2, Eq. 5.3–5.6), finished by a dynamics filter.

The cart-table model that plans the CoM (Eq. 3.16–3.17) places the whole mass at the
planned CoM; the real robot's legs carry mass of their own. When the rear foot lifts,
its weight, half its stride behind the support foot (the leg's CoM at half its length,
Eq. 5.3 at rest), moves the ZMP by (Eq. 5.4)::

    ΔZMP = 0.5 x_r m_r / m_t

(``x_r`` the lifted foot from the support foot, ``m_r`` one leg's mass, ``m_t`` the
robot's; sideways the same with the foot spacing). The thesis subtracts it from the
reference the ZMP controller tracks, faded in over the double support before lift-off
(Eq. 5.5, ``sin(π s / 2)``, ``s`` its progress) and held through the single support
(Eq. 5.6). :func:`first_order_offset` is that model; here the displacement also follows
the swing foot through the single support (Eq. 5.4 at the current stride: it shrinks as
the foot passes the support foot and changes sign ahead of it, which Eq. 5.6 approximates
by dropping it once positive) and fades out over the landing double support (the thesis
lets it jump back at touchdown).

The first-order model leaves millimetres (the leg is not a point mass at half its length,
the swing accelerates, the pelvis is placed by the home pose's CoM offset). The dynamics
filter (Kajita-style) closes the rest on the plan itself: the multibody ZMP of the planned
joints (:func:`~conductor_algorithms.multibody_zmp.planned_multibody_zmp`, pinocchio's
model) against the reference gives the error ``e``; the preview controller turns ``−e``
into a CoM correction (the CoM motion whose cart-table ZMP is ``−e``); the plan is solved
again with it; ``iterations`` times. Both stages add to one CoM correction
(:attr:`WalkPlan.com_correction`), so every CoM planner gets them (``static``,
``cycloid`` and ``combined`` as well as ``preview``). Cost and figures: ``docs/balance.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.world import Terrain
from conductor_algorithms import footsteps, phases, preview
from conductor_algorithms.ik import LEG_SUFFIXES
from conductor_algorithms.multibody_zmp import MovingBodies, plan_bodies, planned_multibody_zmp
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_plan import WalkPlan, plan_walk


@dataclass
class ZmpAdjustParams:
    """The §5.2 adjustment of the plan.

    Attributes:
        first_order: apply the thesis's model, Eq. 5.4–5.6 (:func:`first_order_offset`).
        iterations: dynamics-filter passes on the plan's multibody ZMP (0: the first-order model alone).
        edge: time at each end of the plan over which the multibody ZMP error is held at its value
            inside [s]: the rates there are one-sided differences, and the robot stands still.
    """

    first_order: bool = True
    iterations: int = field(default=1, metadata={"min": 0, "max": 10})
    edge: float = field(default=0.1, metadata={"min": 0.0, "max": 10.0})

    def __post_init__(self) -> None:
        check_ranges(self)


def leg_mass_share(platform: Platform) -> float:
    """``m_r / m_t`` of Eq. 5.4: the mass that moves with one leg's joints over the robot's."""
    bodies = MovingBodies(RobotModel(platform), tuple(f"L{s}" for s in LEG_SUFFIXES))
    masses = [b.mass for b in bodies.inertias]
    return float(sum(masses[1:]) / sum(masses))


def first_order_offset(timeline: phases.Timeline, table: footsteps.StepTable, lfoot: np.ndarray,
                       rfoot: np.ndarray, share: float) -> np.ndarray:
    """Offset of the reference ZMP that cancels the lifted leg's weight, ``−ΔZMP`` per sample, (N, 2) [m].

    ``ΔZMP = 0.5 share (r_swing − r_support)`` (Eq. 5.4) with the swing foot where it is
    (lifted-off position in the double support before lift-off); faded in over LiDSP by
    ``sin(π s / 2)`` (Eq. 5.5) and out over LaDSP by ``cos(π s / 2)``; zero standing.
    """
    n_samples = len(timeline.t)
    if table.n == 0:
        return np.zeros((n_samples, 2))
    k = timeline.step_index
    swing = np.where(table.left_swings[k, None], lfoot[:, :2], rfoot[:, :2])
    delta = 0.5 * share * (swing - table.support[k, :2])
    ph, s = timeline.phase, timeline.progress
    weight = np.select([ph == phases.Phase.LIDSP, ph == phases.Phase.LADSP,
                        (ph == phases.Phase.USSP) | (ph == phases.Phase.DSSP)],
                       [np.sin(0.5 * math.pi * s), np.cos(0.5 * math.pi * s), 1.0], default=0.0)
    return -delta * weight[:, None]


def held_ends(error: np.ndarray, samples: int) -> np.ndarray:
    """``error`` with its first and last ``samples`` rows replaced by the nearest row inside."""
    out = np.array(error, dtype=float)
    if samples > 0 and len(out) > 2 * samples:
        out[:samples] = out[samples]
        out[-samples:] = out[-samples - 1]
    return out


def adjusted_plan(plan: WalkPlan, robot: WalkingRobot, platform: Platform, terrain: Terrain | None = None,
                  params: ZmpAdjustParams | None = None, history: list[float] | None = None) -> WalkPlan:
    """``plan`` solved again with the §5.2 CoM correction (see the module docstring), with its
    whole-body CoM (:attr:`WalkPlan.body_com`).

    Args:
        plan: the walk as :func:`~conductor_algorithms.walk_plan.plan_walk` made it from ``robot``
            and ``terrain``.
        robot: its robot facts.
        platform: the platform whose model gives the leg mass and the multibody ZMP.
        terrain: its terrain.
        params: which stages run.
        history: if given, receives the largest multibody ZMP error of each plan solved here [m]
            (before each pass; the final plan's is not computed).

    Raises:
        ConfigError: a corrected plan the legs cannot reach (as :func:`plan_walk`).
    """
    params = params or ZmpAdjustParams()
    walk = plan.params
    gains = preview.preview_gains(plan.dt, plan.com_height, walk.preview)
    correction = np.zeros((len(plan), 2))
    if params.first_order:
        timeline = phases.make_timeline(plan.n_steps, walk.ssp, walk.dsp, plan.dt, walk.stand_before,
                                        walk.stand_after)
        table = footsteps.step_table(*plan.footholds[:2], plan.footholds[2:])
        offset = first_order_offset(timeline, table, plan.lfoot, plan.rfoot, leg_mass_share(platform))
        correction += preview.preview_plan(offset, gains)[:, 0]
        plan = plan_walk(walk, robot, terrain, com_correction=correction)
    edge = int(round(params.edge / plan.dt))
    for _ in range(params.iterations):
        error = planned_multibody_zmp(plan, platform) - plan.zmp_ref
        if history is not None:
            history.append(float(np.nanmax(np.linalg.norm(error, axis=1))))
        correction = correction + preview.preview_plan(-held_ends(error, edge), gains)[:, 0]
        plan = plan_walk(walk, robot, terrain, com_correction=correction)
    return replace(plan, body_com=plan_bodies(plan, platform).com)
