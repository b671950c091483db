"""Reference ZMP trajectory from footholds and single/double-support timing, thesis section 3.3.

The ZMP sits at the center of the support foot during single support (SSP) and
moves along the line to the next support foot during double support (DSP)
(Fig. 3.3–3.4). With the phases of :mod:`conductor_algorithms.phases`, it
travels from the middle of the feet onto the support foot in LiDSP and from the
support foot to the middle of the new stance in LaDSP; standing, it rests in the
middle of the feet.
"""

from __future__ import annotations

import numpy as np

from conductor_algorithms.footsteps import StepTable
from conductor_algorithms.phases import Phase, Timeline, smoothstep


def reference_zmp(timeline: Timeline, steps: StepTable, smooth: bool = False) -> np.ndarray:
    """Reference ZMP (x, y) per sample, (N, 2) [m].

    Args:
        timeline: the walk's phase timing.
        steps: the walk's footholds.
        smooth: move the ZMP in double support by third-order interpolation
            instead of a straight ramp (zero ZMP velocity at the phase boundaries).
    """
    mid = steps.midpoints()[:, :2]
    n_samples = len(timeline.t)
    if steps.n == 0:
        return np.repeat(mid[:1], n_samples, axis=0)
    if steps.n != timeline.n_steps:
        raise ValueError(f"reference_zmp: timeline has {timeline.n_steps} steps, footholds {steps.n}")
    k = timeline.step_index
    support = steps.support[:, :2][k]
    s = timeline.progress[:, None]
    s = smoothstep(s) if smooth else s
    ph = timeline.phase[:, None]
    zmp = np.where(ph == Phase.LIDSP, mid[k] + (support - mid[k]) * s,
                   np.where(ph == Phase.LADSP, support + (mid[k + 1] - support) * s, support))
    zmp = np.where(timeline.step[:, None] < 0, mid[0], zmp)
    return np.where(timeline.step[:, None] >= steps.n, mid[-1], zmp)
