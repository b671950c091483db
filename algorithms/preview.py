"""Optimal ZMP preview control (Kajita et al.), thesis section 3.4, Eq. 3.19–3.28.

The CoM jerk ``u`` drives the discrete cart-table model (Eq. 3.19–3.22). The
controller minimizes Eq. 3.23 over the augmented incremental state of Eq.
3.24–3.27; the Riccati solution (:func:`~conductor_algorithms.lti.solve_dare`)
gives the integral gain ``G_i``, the state gain ``G_x`` and the preview gains
``G_p(j)`` of the control law Eq. 3.28::

    u(k) = -G_i Σ_{i<=k} e(i) - G_x x(k) - Σ_{j=1..N_L} G_p(j) p_ref(k + j)

Two modes share the gains: :func:`preview_plan` runs a whole reference offline,
:class:`OnlinePreview` advances one tick at a time with a ring buffer of the next
``N_L`` references. Offline, Eq. 3.28 is what it is, a linear time-invariant
filter: the preview sums are a correlation of the reference with ``G_p`` (by FFT),
and the closed loop of the integral error and the CoM state is a 4-state
recursion run by :func:`conductor_algorithms.lti.run_recursion` (compiled
first-order filters in the Schur basis). That reproduces the per-sample loop it
replaced to rounding (``tests/preview_reference.py`` keeps the loop, and
``tests/test_walking_plan_reference.py`` holds the CoM within 1e-9 m of it) in a
fraction of its time (``docs/performance.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import fftconvolve

from conductor_algorithms.lipm import GRAVITY, cart_table
from conductor_algorithms.lti import run_recursion, solve_dare
from conductor_algorithms.ranges import check_ranges


@dataclass
class PreviewParams:
    """Weights and horizon of the preview controller (Eq. 3.23; defaults from section 3.4).

    Attributes:
        qe: weight ``Q_e`` of the ZMP error.
        qx: weight of the incremental state, ``Q_x = qx I₃``.
        r: weight ``R`` of the incremental jerk.
        horizon: preview time ``N_L dt`` [s]; the thesis uses more than 1.5 s.
    """

    qe: float = field(default=1.0, metadata={"min": 1e-12, "max": 1e12})
    qx: float = field(default=0.0, metadata={"min": 0.0, "max": 1e12})
    r: float = field(default=1e-6, metadata={"min": 1e-15, "max": 1e12})
    horizon: float = field(default=1.6, metadata={"min": 0.0, "max": 10.0})

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass(frozen=True)
class PreviewGains:
    """Gains of Eq. 3.28 for one control period and CoM height.

    Attributes:
        dt: control period [s].
        com_height: ``z_c`` [m].
        a: ``A`` of Eq. 3.22, (3, 3).
        b: ``B``, (3,).
        c: ``C``, (3,).
        gi: integral gain ``G_i``.
        gx: state gain ``G_x``, (3,).
        gp: preview gains ``G_p(1..N_L)``, (N_L,).
    """

    dt: float
    com_height: float
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    gi: float
    gx: np.ndarray
    gp: np.ndarray

    @property
    def n_preview(self) -> int:
        """Number of previewed samples ``N_L``."""
        return len(self.gp)


def augmented_system(a: np.ndarray, b: np.ndarray, c: np.ndarray,
                     params: PreviewParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The incremental system and weights of Eq. 3.24–3.27 from the cart table ``A, B, C``.

    Returns:
        ``Ã`` (4, 4), ``B̃`` (4, 1), ``Q = diag(Q_e, Q_x I₃)``, ``R`` (1, 1).
    """
    at = np.zeros((4, 4))
    at[0, 0] = 1.0
    at[0, 1:] = c @ a
    at[1:, 1:] = a
    bt = np.concatenate([[c @ b], b])[:, None]
    return at, bt, np.diag([params.qe, params.qx, params.qx, params.qx]), np.array([[params.r]])


def preview_gains(dt: float, com_height: float, params: PreviewParams | None = None,
                  gravity: float = GRAVITY) -> PreviewGains:
    """Solve the DARE of the augmented system Eq. 3.24–3.27 and return the gains of Eq. 3.28.

    With ``K = (R + B̃ᵀPB̃)⁻¹ B̃ᵀ P Ã = [G_i, G_x]`` and ``Ã_c = Ã - B̃K``, the preview
    gains are ``G_p(1) = -G_i`` and ``G_p(j) = (R + B̃ᵀPB̃)⁻¹ B̃ᵀ X(j-1)`` with
    ``X(1) = -Ã_cᵀ P Ĩ``, ``X(j) = Ã_cᵀ X(j-1)``, ``Ĩ = [1, 0, 0, 0]ᵀ``.
    """
    params = params or PreviewParams()
    if dt <= 0 or com_height <= 0:
        raise ValueError(f"preview_gains: dt {dt} and com_height {com_height} must be positive")
    a, b, c = cart_table(dt, com_height, gravity)
    at, bt, q, r = augmented_system(a, b, c, params)
    p = solve_dare(at, bt, q, r)
    inv = 1.0 / float(params.r + (bt.T @ p @ bt)[0, 0])
    k = inv * (bt.T @ p @ at).ravel()
    ac = at - bt @ k[None, :]
    n_l = int(round(params.horizon / dt))
    gp = np.empty(n_l)
    gp[:1] = -k[0]
    if n_l > 1:  # X(1) .. X(N_L - 1) of X(j) = Ã_cᵀ X(j-1), the columns doubled each step
        x = np.empty((4, n_l - 1))
        x[:, 0] = -ac.T @ p[:, 0]
        filled, power = 1, ac.T
        while filled < n_l - 1:
            take = min(filled, n_l - 1 - filled)
            x[:, filled : filled + take] = power @ x[:, :take]
            filled, power = filled + take, power @ power
        gp[1:] = inv * (bt[:, 0] @ x)
    return PreviewGains(dt, com_height, a, b, c, float(k[0]), k[1:].copy(), gp)


def preview_plan(zmp_ref: np.ndarray, gains: PreviewGains, initial: np.ndarray | None = None) -> np.ndarray:
    """CoM trajectory tracking a reference ZMP, offline (Eq. 3.28 over the whole reference).

    References past the end are held at the last value.

    Args:
        zmp_ref: reference ZMP, (N,) or (N, d) [m].
        gains: from :func:`preview_gains`.
        initial: CoM state (position, velocity, acceleration) at sample 0, (3,) or (3, d);
            by default at rest over ``zmp_ref[0]``.

    Returns:
        CoM states per sample, (N, 3) or (N, 3, d): position, velocity, acceleration.
    """
    ref = np.asarray(zmp_ref, dtype=float)
    flat = ref.ndim == 1
    ref = ref[:, None] if flat else ref
    loop, gain = _closed_loop(gains)
    inputs = np.stack([ref[:-1].T, preview_sums(ref, gains.gp)[:-1].T])
    start = np.vstack([np.zeros((1, ref.shape[1])), _initial_state(initial, ref[0])])
    out = run_recursion(loop, gain, inputs, start)[1:].transpose(2, 0, 1)  # (N, 3, d)
    return out[..., 0] if flat else out


def preview_sums(ref: np.ndarray, gp: np.ndarray) -> np.ndarray:
    """``Σ_{j=1..N_L} G_p(j) p_ref(k + j)`` per sample, references past the end held, (N, d).

    A correlation of the reference with the preview gains, by FFT.
    """
    n, n_l = len(ref), len(gp)
    if n_l == 0:
        return np.zeros_like(ref)
    ahead = np.concatenate([ref[1:], np.repeat(ref[-1:], n_l, axis=0)])
    return fftconvolve(ahead, gp[::-1, None], mode="valid", axes=0)[:n]


class OnlinePreview:
    """Per-tick preview control with a ring buffer of the next ``N_L`` reference ZMPs (Eq. 3.28).

    At every tick the caller supplies the reference ``N_L`` samples ahead; the
    buffer starts filled with ``initial_zmp`` (the robot standing). The buffer holds
    the window twice, side by side, so it is always one contiguous slice, and both
    inputs of the closed loop (``p_ref(k)`` and the preview sum) are one matrix
    ``K`` on that window: a tick is ``s ← L s + K window`` (see :func:`_closed_loop`).
    """

    def __init__(self, gains: PreviewGains, initial_zmp: np.ndarray, initial_state: np.ndarray | None = None):
        zmp = np.atleast_1d(np.asarray(initial_zmp, dtype=float))
        self.gains = gains
        self._n = gains.n_preview + 1
        self._ring = np.repeat(zmp[None, :], 2 * self._n, axis=0)
        self._head = 0
        self._loop, gain = _closed_loop(gains)
        self._window_gain = np.column_stack([gain[:, 0], np.outer(gain[:, 1], gains.gp)])  # (4, N_L + 1)
        self._s = np.vstack([np.zeros((1, len(zmp))), _initial_state(initial_state, zmp)])

    @property
    def state(self) -> np.ndarray:
        """Current CoM state (position, velocity, acceleration), (3, d)."""
        return self._s[1:].copy()

    def step(self, zmp_ahead: np.ndarray) -> np.ndarray:
        """Push the reference ``N_L`` ticks ahead and return this tick's CoM state, (3, d)."""
        n, h, ring = self._n, self._head, self._ring
        ring[h] = ring[h + n] = zmp_ahead
        h = self._head = h + 1 if h + 1 < n else 0
        s = self._s
        self._s = self._loop @ s + self._window_gain @ ring[h : h + n]  # window p_ref(k) .. p_ref(k + N_L)
        return s[1:]  # never modified: the next state is a new array


def _closed_loop(gains: PreviewGains) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3.28 closed around the cart table as ``s(k+1) = L s(k) + G (p_ref(k), Σ_j G_p(j) p_ref(k + j))``.

    ``s(k) = (Σ_{i<k} e(i), x(k))``: the error ``e(k) = C x(k) - p_ref(k)`` is summed, then
    ``x(k+1) = (A - B G_x) x(k) - B (G_i Σ_{i<=k} e(i) + Σ_j G_p(j) p_ref(k + j))``.

    Returns:
        ``L`` (4, 4) and ``G`` (4, 2).
    """
    g = gains
    loop = np.zeros((4, 4))
    loop[0, 0] = 1.0
    loop[0, 1:] = g.c
    loop[1:, 0] = -g.gi * g.b
    loop[1:, 1:] = g.a - np.outer(g.b, g.gx) - g.gi * np.outer(g.b, g.c)
    gain = np.zeros((4, 2))
    gain[0, 0] = -1.0
    gain[1:, 0], gain[1:, 1] = g.gi * g.b, -g.b
    return loop, gain


def _initial_state(initial: np.ndarray | None, zmp: np.ndarray) -> np.ndarray:
    if initial is None:
        x = np.zeros((3, len(zmp)))
        x[0] = zmp
        return x
    x = np.asarray(initial, dtype=float)
    return x.reshape(3, -1).copy()
