"""Props in the simulators: the held peg of :class:`conductor.props.HeldPeg` (MuJoCo).

:func:`add_peg` adds the peg to the hand body of a MuJoCo model before it is
compiled: a capsule (a cylinder with a rounded tip, which guides it into a
hole) from the peg's upper end to its tip, colliding with the terrain only,
like every robot geom, and a site at the tip. :func:`peg_tip` reads that
site; the simulator drivers report it as :data:`PEG_TRUTH`. PyBullet has no
peg (:func:`reject_peg`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from conductor.props import HeldPeg
from conductor.state import Variable
from conductor.world import World

if TYPE_CHECKING:  # mujoco is imported by mujoco_world, which sets MUJOCO_GL first
    import mujoco

#: Ground truth of the peg, filled by the simulator drivers when ``world.peg`` is set.
PEG_TRUTH = tuple(Variable(f"truth.peg.tip.{a}", "m", "held peg's tip, world frame") for a in "xyz")
#: Name of the tip site.
TIP_SITE = "peg_tip"


def peg_variables(world: World | None) -> list[Variable]:
    """:data:`PEG_TRUTH` when ``world`` has a peg, else nothing."""
    return list(PEG_TRUTH) if world is not None and world.peg is not None else []


def add_peg(spec: mujoco.MjSpec, peg: HeldPeg) -> None:
    """Put ``peg`` in the ``<hand>_hand`` body of ``spec`` (a capsule whose rounded end is the tip)."""
    import mujoco  # here, not at the top: see the TYPE_CHECKING import

    body = spec.body(f"{peg.hand}_hand")
    if body is None:
        raise ValueError(f"world.peg.hand: the model has no link {peg.hand}_hand")
    axis = peg.tip() - peg.top()
    inner = peg.tip() - axis / np.linalg.norm(axis) * peg.radius  # the capsule's end cap reaches the tip
    body.add_geom(name="peg", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[peg.radius, 0.0, 0.0],
                  fromto=np.concatenate([peg.top(), inner]), contype=1, conaffinity=0,
                  rgba=[0.85, 0.75, 0.2, 1.0])
    body.add_site(name=TIP_SITE, pos=peg.tip())


def peg_tip(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The peg's tip in the world [m]."""
    return data.site_xpos[model.site(TIP_SITE).id].copy()


def reject_peg(world: World, simulator: str) -> None:
    """Raise ``ValueError`` naming ``world.peg`` when a simulator without props is asked for one."""
    if world.peg is not None:
        raise ValueError(f"world.peg: {simulator} has no held peg; run the peg task on mujoco")
