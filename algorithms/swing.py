"""Cycloid swing-foot trajectories, thesis section 3.6 (Eq. 3.38–3.41) and section 4.3.

Over the single support of a step the swing foot moves horizontally along a
cycloid, ``S (φ - sin φ) / 2π`` with ``φ = 2π t / t_SSP`` (Eq. 3.38–3.39; the
argument spans one cycloid arch over the SSP), so it leaves and lands with zero
velocity. Vertically it rises by a cycloid in USSP and descends by the mirrored
cycloid in DSSP (Eq. 3.40–3.41), decelerating before touchdown to soften the
landing impact. On uneven terrain (section 4.3) the apex is the lift height
``H`` above the highest of the lift-off foothold, the landing foothold and the
obstacle under the swing path (``Obs_H``). Timing matters most there: when the
terrain under the swing path is higher than the lower foothold (a step or an
obstacle), the foot holds still for :data:`OBSTACLE_DELAY` of the SSP before it moves
when that terrain is higher than its lift-off foothold (it rises before it moves over
a riser or a bar), and stops :data:`OBSTACLE_DELAY` before touchdown when that terrain
is higher than its landing foothold (it stops moving before it descends). Stepping
down from a tread, the foot moves at once: the edge it passes is at its own height,
and holding it lifted behind the body would fold the trailing leg.
"""

from __future__ import annotations

import math

import numpy as np

from conductor_algorithms.footsteps import StepTable, wrap_angle
from conductor_algorithms.phases import Timeline

#: Fraction of the SSP without horizontal swing motion before passing higher terrain and after it.
OBSTACLE_DELAY = 0.2


def cycloid_progress(s: np.ndarray) -> np.ndarray:
    """Horizontal progress ``(φ - sin φ) / 2π``, ``φ = 2π s``, of Eq. 3.38–3.39 on [0, 1]."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return s - np.sin(2.0 * math.pi * s) / (2.0 * math.pi)


def swing_height(s: np.ndarray, z_lift: np.ndarray, z_land: np.ndarray, apex: np.ndarray) -> np.ndarray:
    """Sole height over the SSP progress ``s`` in [0, 1], Eq. 3.40–3.41 with an obstacle (section 4.3).

    Rising half (USSP, Eq. 3.40): ``z_lift + (apex - z_lift) c(2s)``; falling half (DSSP,
    Eq. 3.41): ``z_land + (apex - z_land) (1 - c(2s - 1))``, with ``c`` the cycloid progress.
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    rising = s < 0.5
    c = cycloid_progress(np.where(rising, 2.0 * s, 2.0 * s - 1.0))  # one cycloid per sample, of its half
    return np.where(rising, z_lift + (apex - z_lift) * c, z_land + (apex - z_land) * (1.0 - c))


def foot_trajectories(timeline: Timeline, steps: StepTable, lift: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Left and right sole poses (x, y, z, yaw) per sample and the swing heights.

    Args:
        timeline: phase timing of the walk.
        steps: footholds of the walk.
        lift: foot lift ``H`` above the highest of lift-off, landing and obstacle [m].

    Returns:
        (left (N, 4), right (N, 4), swing (N, 2)): the swing height of each foot above the
        straight line between its footholds, 0 in stance [m].
    """
    n_samples = len(timeline.t)
    if steps.n == 0:
        left = np.repeat(steps.left[:1], n_samples, axis=0)
        right = np.repeat(steps.right[:1], n_samples, axis=0)
        return left, right, np.zeros((n_samples, 2))
    k = timeline.step_index
    s = timeline.swing
    rise_first = np.where(steps.clearance > steps.lift[:, 2] + 1e-9, OBSTACLE_DELAY, 0.0)[k]
    stop_first = np.where(steps.clearance > steps.land[:, 2] + 1e-9, OBSTACLE_DELAY, 0.0)[k]
    progress = cycloid_progress((s - rise_first) / (1.0 - rise_first - stop_first))
    apex = np.maximum(np.maximum(steps.lift[:, 2], steps.land[:, 2]), steps.clearance) + lift
    out = []
    heights = np.zeros((n_samples, 2))
    for i, (poses, swings) in enumerate(((steps.left, steps.left_swings), (steps.right, ~steps.left_swings))):
        start, end = poses[k], poses[k + 1]
        pose = start.copy()
        pose[:, :2] += (end[:, :2] - start[:, :2]) * progress[:, None]
        pose[:, 3] = wrap_angle(start[:, 3] + wrap_angle(end[:, 3] - start[:, 3]) * progress)
        moving = swings[k] & (s > 0.0) & (s < 1.0)
        z = swing_height(s, start[:, 2], end[:, 2], apex[k])
        pose[:, 2] = np.where(moving, z, np.where(s >= 1.0, end[:, 2], start[:, 2]))
        heights[:, i] = np.where(moving, z - (start[:, 2] + (end[:, 2] - start[:, 2]) * s), 0.0)
        out.append(pose)
    return out[0], out[1], heights
