"""Walking phases, the sample timeline, and the vertical CoM motion (thesis sections 3.3, 4.3, 4.4).

A step is one swing of one foot. Section 4.3 splits it into four phases::

    LiDSP   lifting double support: the ZMP moves from between the feet onto the support foot
    USSP    upward single support: the swing foot rises; the body rises onto a higher support foot
    DSSP    downward single support: the swing foot descends; the body lowers before a lower landing
    LaDSP   landing double support: the ZMP moves to the middle of the new support polygon

so the double support of the thesis (DSP) is LaDSP of one step followed by
LiDSP of the next, and the single support (SSP) is USSP + DSSP. A plan is a
standing period, ``n`` steps of ``dsp + ssp`` seconds, and a final standing period.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Phase(IntEnum):
    """Phase of the walking cycle (section 4.3); ``STAND`` before the first and after the last step."""

    STAND = 0
    LIDSP = 1
    USSP = 2
    DSSP = 3
    LADSP = 4


def smoothstep(s: np.ndarray) -> np.ndarray:
    """Third-order interpolation ``3s² - 2s³`` on [0, 1], zero slope at both ends (section 4.3)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


@dataclass(frozen=True)
class Timeline:
    """Per-sample timing of a walk at a fixed control rate.

    Attributes:
        dt: control period [s].
        ssp: single-support duration [s].
        dsp: double-support duration [s].
        stand_before: standing time before the first step [s].
        n_steps: number of steps (swings).
        t: sample times ``k dt``, shape (N,) [s].
        step: index of the step in progress, ``-1`` before the first, ``n_steps`` after the last, (N,).
        phase: :class:`Phase` code per sample, (N,).
        progress: progress through the current phase in [0, 1], (N,).
        in_step: progress through the current step in [0, 1] (0 before, 1 after the walk), (N,).
        swing: progress through the current step's SSP in [0, 1]: 0 until lift-off, 1 from landing, (N,).
    """

    dt: float
    ssp: float
    dsp: float
    stand_before: float
    n_steps: int
    t: np.ndarray
    step: np.ndarray
    phase: np.ndarray
    progress: np.ndarray
    in_step: np.ndarray
    swing: np.ndarray

    @property
    def period(self) -> float:
        """Duration of one step ``dsp + ssp`` [s]."""
        return self.ssp + self.dsp

    @property
    def walk_end(self) -> float:
        """Time the last step ends [s]."""
        return self.stand_before + self.n_steps * self.period

    @property
    def step_index(self) -> np.ndarray:
        """``step`` clipped to a valid step index (0 before, ``n_steps - 1`` after), (N,)."""
        return np.clip(self.step, 0, max(self.n_steps - 1, 0))


def make_timeline(n_steps: int, ssp: float, dsp: float, dt: float, stand_before: float,
                  stand_after: float) -> Timeline:
    """Sample the phase sequence LiDSP, USSP, DSSP, LaDSP of ``n_steps`` steps (section 4.3).

    LiDSP and LaDSP last ``dsp / 2`` each, USSP and DSSP ``ssp / 2`` each.
    """
    period = ssp + dsp
    total = stand_before + n_steps * period + stand_after
    t = np.arange(int(round(total / dt)) + 1) * dt
    tau = t - stand_before
    eps = 1e-9 * max(dt, 1.0)
    step = np.floor((tau + eps) / period).astype(np.intp) if period > 0 else np.zeros(len(t), np.intp)
    step = np.where(tau < -eps, -1, np.minimum(step, n_steps))
    within = tau - step * period
    bounds = np.array([0.0, dsp / 2, dsp / 2 + ssp / 2, dsp / 2 + ssp, period])
    k = np.clip(np.searchsorted(bounds, within + eps, side="right") - 1, 0, 3)
    length = np.diff(bounds)[k]
    progress = np.where(length > 0, (within - bounds[k]) / np.where(length > 0, length, 1.0), 1.0)
    walking = (step >= 0) & (step < n_steps)
    phase = np.where(walking, k + 1, Phase.STAND).astype(np.intp)
    swing = np.clip((within - dsp / 2) / ssp, 0.0, 1.0)
    swing = np.where(step < 0, 0.0, np.where(step >= n_steps, 1.0, swing))
    in_step = np.where(step < 0, 0.0, np.where(step >= n_steps, 1.0, np.clip(within / period, 0.0, 1.0)))
    progress = np.where(walking, np.clip(progress, 0.0, 1.0), 0.0)
    return Timeline(dt, ssp, dsp, stand_before, n_steps, t, step, phase, progress, in_step, swing)


def ground_levels(support_z: np.ndarray, landing_z: np.ndarray, initial: float) -> np.ndarray:
    """Body ground level at the start, after USSP and after DSSP of each step (section 4.3).

    The level follows the support foot: it rises (or sinks) onto the support foot's
    height in USSP, and drops to a lower landing foot's height in DSSP, so the legs
    keep their length when climbing up and down.

    Args:
        support_z: support-foot height per step, (n,) [m].
        landing_z: landing height of the swing foot per step, (n,) [m].
        initial: level before the first step [m].

    Returns:
        (n, 3) levels: before the step, after USSP, after DSSP [m].
    """
    out = np.empty((len(support_z), 3))
    level = initial
    for k, (up, land) in enumerate(zip(support_z, landing_z)):
        down = min(up, land)
        out[k] = (level, up, down)
        level = down
    return out


def vertical_com(timeline: Timeline, levels: np.ndarray, com_height: float,
                 leg_drop: np.ndarray | None = None) -> np.ndarray:
    """Vertical CoM ``z(t) = level(t) + z_c + drop(t)`` over the phases (section 4.3, Eq. 4.1).

    The level moves in USSP and DSSP by third-order interpolation
    (:func:`ground_levels`); the pelvis drop of step ``k`` (``<= 0``, from
    :func:`pelvis_height`) is reached during the first half of its USSP (section 4.4).

    Returns:
        CoM height above the world ground plane per sample, (N,) [m].
    """
    n = timeline.n_steps
    if n == 0:
        return np.full(len(timeline.t), com_height + (levels[0, 0] if len(levels) else 0.0))
    k = timeline.step_index
    ph, s = timeline.phase, timeline.progress
    before, up, down = levels[k, 0], levels[k, 1], levels[k, 2]
    level = np.select(
        [ph == Phase.USSP, ph == Phase.DSSP, ph == Phase.LADSP],
        [before + (up - before) * smoothstep(s), up + (down - up) * smoothstep(s), down],
        default=before,
    )
    level = np.where(timeline.step >= n, levels[-1, 2], level)
    z = level + com_height
    if leg_drop is None:
        return z
    previous = np.concatenate([[0.0], leg_drop[:-1]])
    ramp = np.where(ph == Phase.USSP, smoothstep(2.0 * s), np.where(ph > Phase.USSP, 1.0, 0.0))
    drop = previous[k] + (leg_drop[k] - previous[k]) * ramp
    drop = np.where(timeline.step < 0, 0.0, np.where(timeline.step >= n, leg_drop[-1], drop))
    return z + drop


def pelvis_height(stride: float | np.ndarray, leg_length: float, crouch: float, dx: float = 0.0) -> np.ndarray:
    """Hip height that reaches the next foothold, ``h = sqrt((Δx + l)² - s²) + h_crouch``, Eq. 4.1.

    Args:
        stride: next stride ``s`` [m].
        leg_length: kinematic leg length ``l`` (hip to ankle, knee straight) [m].
        crouch: ``h_crouch``, a constant crouch (``<= 0``) [m].
        dx: CoM-to-pelvis horizontal offset ``Δx`` [m].
    """
    reach = (dx + leg_length) ** 2 - np.square(stride)
    if np.any(reach <= 0):
        raise ValueError(f"pelvis_height: stride {np.max(np.abs(stride)):.4f} m exceeds the leg length "
                         f"{leg_length:.4f} m")
    return np.sqrt(reach) + crouch

