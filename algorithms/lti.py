"""Discrete linear time-invariant tools for the planners: a Riccati solver and a vectorized recursion.

Both exist because of cost, not features (see ``docs/performance.md``, planning):

- :func:`solve_dare` solves the discrete algebraic Riccati equation by the
  structure-preserving doubling algorithm (Chu, Fan, Lin 2005) with
  :func:`numpy.linalg.solve` only. ``scipy.linalg.solve_discrete_are`` reaches
  the same solution, but its final triangular solves go through a threaded BLAS
  ``trsm`` that costs 10–30 ms on a loaded 2-core machine even for a 4×4 system.
- :func:`run_recursion` evaluates ``s(k+1) = M s(k) + G u(k)`` over a whole
  sequence without a Python loop: in the complex Schur basis ``M = Q T Qᴴ`` the
  recursion is triangular, so it becomes one first-order filter per state
  (:func:`scipy.signal.lfilter`, compiled), solved from the last state up. The
  Schur basis is unitary, so the rounding stays that of the direct loop; unlike
  an eigendecomposition it needs no distinct eigenvalues.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import schur
from scipy.signal import lfilter

#: Relative change of the Riccati solution at which the doubling stops.
DARE_TOLERANCE = 1e-15
#: Doubling steps before :func:`solve_dare` gives up (each squares the closed loop: 60 covers any stable one).
DARE_ITERATIONS = 60


def solve_dare(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Stabilizing solution ``P`` of ``P = AᵀPA - AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q``.

    Doubling: with ``G₀ = B R⁻¹ Bᵀ``, ``H₀ = Q``, ``A₀ = A`` and ``W = I + G H``,
    ``A' = A W⁻¹ A``, ``G' = G + A W⁻¹ G Aᵀ``, ``H' = H + Aᵀ H W⁻¹ A``; ``H`` converges
    quadratically to ``P`` (each step doubles the horizon).

    Raises:
        ValueError: no convergence (the pair is not stabilizable or the weights are degenerate).
    """
    g = b @ np.linalg.solve(r, b.T)
    h = np.array(q, dtype=float)
    ak = np.array(a, dtype=float)
    eye = np.eye(len(ak))
    for _ in range(DARE_ITERATIONS):
        w = eye + g @ h
        wa, wg = np.linalg.solve(w, ak), np.linalg.solve(w, g)
        h_next = h + ak.T @ h @ wa
        g = g + ak @ wg @ ak.T
        ak = ak @ wa
        if np.max(np.abs(h_next - h)) <= DARE_TOLERANCE * np.max(np.abs(h_next)):
            return (h_next + h_next.T) / 2.0
        h = h_next
    raise ValueError(f"solve_dare: no convergence in {DARE_ITERATIONS} doubling steps")


def run_recursion(m: np.ndarray, gain: np.ndarray, inputs: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """States ``s(0) .. s(n-1)`` of ``s(k+1) = M s(k) + G u(k)``, ``s(0) = initial``, time along the last axis.

    Args:
        m: ``M``, (p, p).
        gain: ``G``, (p, r).
        inputs: ``u(0) .. u(n-2)``, (r, d, n - 1): ``d`` independent sequences (e.g. axes).
        initial: ``s(0)``, (p, d).

    Returns:
        ``s(0) .. s(n-1)``, (p, d, n).
    """
    t, q = schur(np.asarray(m, dtype=complex), output="complex")
    qh = q.conj().T
    gain, w0 = qh @ gain, qh @ initial
    p, (r, d, steps) = len(t), inputs.shape
    w = np.empty((p, d, steps + 1), dtype=complex)
    w[:, :, 0] = w0
    for i in range(p - 1, -1, -1):  # T is upper triangular: the last state first
        drive = gain[i, 0] * inputs[0]
        for k in range(1, r):
            drive += gain[i, k] * inputs[k]
        for j in range(i + 1, p):
            drive += t[i, j] * w[j, :, :-1]
        lam = t[i, i]
        w[i, :, 1:] = lfilter([1.0], [1.0, -lam], drive, axis=-1, zi=(lam * w0[i])[:, None])[0]
    w = w.reshape(p, -1)  # Re(Q W) by a real product: a complex one of this shape goes to a threaded BLAS
    return (np.concatenate([q.real, -q.imag], axis=1) @ np.concatenate([w.real, w.imag])).reshape(p, d, steps + 1)
