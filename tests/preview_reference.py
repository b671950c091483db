"""The preview controller as first written: scipy's DARE and Eq. 3.28 one sample at a time
(only the augmented system of Eq. 3.24–3.27 is shared with the library).

Slow and plainly correct, kept here (not in the library) as the reference the vectorized
planner must reproduce (``test_walking_plan_speed.py``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are

from conductor_algorithms.lipm import GRAVITY, cart_table
from conductor_algorithms.preview import PreviewGains, PreviewParams, augmented_system


def reference_gains(dt: float, com_height: float, params: PreviewParams | None = None,
                    gravity: float = GRAVITY) -> PreviewGains:
    """Gains of Eq. 3.28 from scipy's DARE, the preview gains by their recursion one at a time."""
    params = params or PreviewParams()
    a, b, c = cart_table(dt, com_height, gravity)
    at, bt, q, r = augmented_system(a, b, c, params)
    p = solve_discrete_are(at, bt, q, r)
    inv = 1.0 / float(params.r + (bt.T @ p @ bt)[0, 0])
    k = inv * (bt.T @ p @ at).ravel()
    ac = at - bt @ k[None, :]
    gp = np.empty(int(round(params.horizon / dt)))
    x = -ac.T @ p[:, 0]
    for j in range(len(gp)):
        gp[j] = -k[0] if j == 0 else inv * float(bt[:, 0] @ x)
        if j > 0:
            x = ac.T @ x
    return PreviewGains(dt, com_height, a, b, c, float(k[0]), k[1:].copy(), gp)


def reference_plan(zmp_ref: np.ndarray, gains: PreviewGains, initial: np.ndarray | None = None) -> np.ndarray:
    """Eq. 3.28 sample by sample; same arguments and result as ``preview.preview_plan``."""
    ref = np.asarray(zmp_ref, dtype=float)
    flat = ref.ndim == 1
    ref = ref[:, None] if flat else ref
    n_l = gains.n_preview
    padded = np.concatenate([ref, np.repeat(ref[-1:], n_l + 1, axis=0)])
    if initial is None:
        x = np.zeros((3, ref.shape[1]))
        x[0] = ref[0]
    else:
        x = np.asarray(initial, dtype=float).reshape(3, -1).copy()
    closed = gains.a - np.outer(gains.b, gains.gx)
    out = np.empty((len(ref), 3, ref.shape[1]))
    err = np.zeros(ref.shape[1])
    for k in range(len(ref)):
        out[k] = x
        err += gains.c @ x - ref[k]
        preview = gains.gp @ padded[k + 1 : k + 1 + n_l]  # Σ G_p(j) p_ref(k + j)
        x = closed @ x - gains.b[:, None] * (gains.gi * err + preview)
    return out[..., 0] if flat else out
