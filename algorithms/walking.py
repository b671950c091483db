"""The walking algorithm: plays a :class:`~conductor_algorithms.walk_plan.WalkPlan` tick by tick.

The plan is made when the algorithm is built, so bad parameters are rejected
before the robot moves. Each tick writes its output groups by name: ``legs``
(the twelve leg joint references, in :data:`~conductor_algorithms.ik.LEG_JOINTS`
order) and the plan's state variables (:data:`PLAN_OUTPUTS`: ``plan.zmp``,
``plan.com``, ``plan.lfoot``, ``plan.rfoot``, ``plan.support``) for recording and
dashboards. In online mode the horizontal CoM comes from
:class:`~conductor_algorithms.preview.OnlinePreview` one tick at a time (fed the
reference ZMP ``N_L`` ticks ahead, Eq. 3.28) and the legs are solved for that tick
only (:class:`~conductor_algorithms.ik.PlannedLegs`); the offline plan supplies the
footholds, the swing feet, the pelvis orientation and the vertical CoM.

With ``zmp_adjust`` the plan carries the §5.2 CoM correction
(:mod:`~conductor_algorithms.zmp_adjust`; added online too), and ``plan.com`` is the
whole body's CoM of the planned joints (:attr:`WalkPlan.body_com`), the CoM a stabilizer
should hold; the pelvis is then not ``plan.com`` minus the home pose's CoM offset, and the
difference is written as ``plan.pelvis_shift.x/y/z`` (:data:`PELVIS_SHIFT`) for the
stabilizer to place the pelvis by.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from conductor.algorithm import Algorithm
from conductor.errors import ConfigError
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor.typed import from_data
from conductor.world import Terrain
from conductor_algorithms import preview
from conductor_algorithms.ik import LEG_JOINTS, PlannedLegs, rot_z, rpy
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_algorithms.walk_plan import WalkPlan, plan_walk
from conductor_algorithms.zmp_adjust import ZmpAdjustParams, adjusted_plan

#: The plan's state variables by output group, in write order.
PLAN_OUTPUTS = {
    "plan.zmp": (Variable("plan.zmp.x", "m", "reference ZMP, world frame"),
                 Variable("plan.zmp.y", "m", "reference ZMP, world frame")),
    "plan.com": tuple(Variable(f"plan.com.{a}", "m", "planned CoM, world frame") for a in "xyz"),
    "plan.lfoot": (*(Variable(f"plan.lfoot.{a}", "m", "planned left sole center") for a in "xyz"),
                   Variable("plan.lfoot.yaw", "rad", "planned left sole heading")),
    "plan.rfoot": (*(Variable(f"plan.rfoot.{a}", "m", "planned right sole center") for a in "xyz"),
                   Variable("plan.rfoot.yaw", "rad", "planned right sole heading")),
    "plan.support": (Variable("plan.support", "1", "0 double support, 1 left foot, 2 right foot"),),
}
PLAN_VARIABLES = tuple(v for group in PLAN_OUTPUTS.values() for v in group)
#: Written by an adjusted plan: where the pelvis is, against ``plan.com`` minus the home pose's CoM offset.
PELVIS_SHIFT = tuple(Variable(f"plan.pelvis_shift.{a}", "m", "pelvis placement beyond plan.com - home CoM offset")
                     for a in "xyz")


class Walking(Algorithm):
    """Walk as planned from :class:`WalkParams` (sections 3.3–4.5 of the thesis).

    Args:
        platform: the robot.
        params: walking parameters (a mapping is validated as :class:`WalkParams`).
        terrain: ground for footholds and obstacles; flat when ``None``.
        online: compute the horizontal CoM by per-tick preview control (planners
            ``preview`` and ``combined`` only).
        com_offset: CoM in the pelvis frame in the home pose [m] (e.g. from ``RobotModel.com``).
        rate: control rate [Hz]; the platform's by default.
        zmp_adjust: adjust the plan for the legs' mass (§5.2); ``None``: the plan as planned.

    Raises:
        ConfigError: a parameter the robot cannot walk with, named in the message.
    """

    name = "walking"
    finite = True
    reads = ("time",)
    writes = {"legs": tuple(f"joint.{j}.ref" for j in LEG_JOINTS),
              **{group: tuple(v.name for v in variables) for group, variables in PLAN_OUTPUTS.items()}}

    def __init__(self, platform: Platform, params: WalkParams | Mapping[str, Any] | None = None,
                 terrain: Terrain | None = None, online: bool = False,
                 com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0), rate: float | None = None,
                 zmp_adjust: ZmpAdjustParams | None = None):
        super().__init__(platform)
        if params is None or isinstance(params, Mapping):
            params = from_data(WalkParams, dict(params or {}), "walking")
        if online and params.planner not in ("preview", "combined"):
            raise ConfigError("online: per-tick planning needs the preview or combined planner, "
                              f"not {params.planner!r}")
        self.params = params
        self.robot = WalkingRobot.from_platform(platform, com_offset, rate)
        started = time.perf_counter()
        self.plan: WalkPlan = plan_walk(params, self.robot, terrain)
        if zmp_adjust is not None:
            self.plan = adjusted_plan(self.plan, self.robot, platform, terrain, zmp_adjust)
            self.writes = {**type(self).writes, "plan.pelvis_shift": tuple(v.name for v in PELVIS_SHIFT)}
        self.plan_seconds = time.perf_counter() - started
        self.online = online
        self._t0: float | None = None
        self._k = 0
        self._preview: preview.OnlinePreview | None = None
        self._legs: PlannedLegs | None = None
        self._forward: tuple[np.ndarray, np.ndarray] | None = None

    def outputs(self) -> list[Variable]:
        """The ``plan.*`` variables (with ``plan.pelvis_shift.*`` when the plan was adjusted)."""
        return list(PLAN_VARIABLES) + (list(PELVIS_SHIFT) if self.plan.body_com is not None else [])

    def start(self, state: State) -> None:
        """Start the walk at the current run time; online, set up the preview and the per-tick IK."""
        self._t0 = state["time"]
        self._k = 0
        if self.online:
            plan = self.plan
            gains = preview.preview_gains(plan.dt, plan.com_height, self.params.preview)
            self._preview = preview.OnlinePreview(gains, plan.zmp_ref[0])
            heading = plan.pelvis_rpy[:, 2]
            self._legs = PlannedLegs(self.robot.legs, self.robot.com_offset, rpy(*plan.pelvis_rpy.T),
                                     ((plan.lfoot[:, :3], rot_z(plan.lfoot[:, 3])),
                                      (plan.rfoot[:, :3], rot_z(plan.rfoot[:, 3]))), label=plan.step, dt=plan.dt)
            if self.params.planner == "combined":  # keep the plan's CoM along the heading (section 4.1)
                along = np.stack([np.cos(heading), np.sin(heading)], axis=1)
                planned = plan.com[:, :2] - (plan.com_correction if plan.com_correction is not None else 0.0)
                forward = np.einsum("ij,ij->i", planned, along)[:, None] * along
                self._forward = (forward, np.stack([-along[:, 1], along[:, 0]], axis=1))

    def step(self, state: State) -> None:
        """Write this tick's leg references and plan variables, each output group by name."""
        plan = self.plan
        if self._t0 is None:
            self.start(state)
        k = min(int(round((state["time"] - self._t0) / plan.dt)), len(plan) - 1)
        self._k = k
        com, joints = plan.com[k], plan.joints[k]
        if self._preview is not None:
            ahead = min(k + self._preview.gains.n_preview, len(plan) - 1)
            com = com.copy()
            com[:2] = self._preview.step(plan.zmp_ref[ahead])[0]
            if self._forward is not None:
                forward, normal = self._forward[0][k], self._forward[1][k]
                com[:2] = forward + (normal @ com[:2]) * normal
            if plan.com_correction is not None:
                com[:2] += plan.com_correction[k]
            joints = self._legs.solve(k, com)
        self.output("legs").write(state, joints)
        self.output("plan.zmp").write(state, plan.zmp_ref[k])
        if plan.body_com is not None:
            shift = plan.com[k] - plan.body_com[k]
            self.output("plan.pelvis_shift").write(state, shift)
            com = com - shift
        self.output("plan.com").write(state, com)
        self.output("plan.lfoot").write(state, plan.lfoot[k])
        self.output("plan.rfoot").write(state, plan.rfoot[k])
        self.output("plan.support").write(state, float(plan.support[k]))

    def done(self) -> bool:
        """True once the last sample of the plan has been written."""
        return self._k >= len(self.plan) - 1

    def expected_duration(self) -> float:
        """The plan's duration [s]."""
        return self.plan.duration

    def metrics(self) -> dict[str, Any]:
        """Planning figures for ``summary.json``."""
        plan = self.plan
        return {
            "planner": self.params.planner,
            "online": self.online,
            "steps": plan.n_steps,
            "samples": len(plan),
            "duration_s": plan.duration,
            "plan_seconds": self.plan_seconds,
            "planned_distance_m": float(np.hypot(*(plan.com[-1, :2] - plan.com[0, :2]))),
        }
