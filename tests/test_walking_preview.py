"""3D-LIPM (Eq. 3.14–3.18) and optimal ZMP preview control (Eq. 3.19–3.28)."""

from __future__ import annotations

import numpy as np
import pytest

from conductor_algorithms.lipm import GRAVITY, cart_table, free_motion, natural_frequency, pivot_torque, zmp_from_com
from conductor_algorithms.preview import OnlinePreview, PreviewParams, preview_gains, preview_plan


def test_cart_table_zmp_of_free_pendulum_is_the_pivot():
    """Eq. 3.15 solved in closed form with the ZMP at p: Eq. 3.16 gives p back, Eq. 3.18 zero torque."""
    dt, zc = 0.001, 0.3
    t = np.arange(0.0, 0.6, dt)
    x = free_motion(0.02, -0.1, 0.005, t, zc)
    zmp = zmp_from_com(x, dt, zc)
    assert np.max(np.abs(zmp[1:-1] - 0.005)) < 1e-6
    tc = np.sqrt(zc / GRAVITY)
    acc = (x - 0.005) / tc**2
    assert np.max(np.abs(pivot_torque(x, acc, 0.005, 3.0, zc))) < 1e-9
    assert natural_frequency(zc) == pytest.approx(np.sqrt(GRAVITY / zc) / (2 * np.pi))


def _batch_lq(dt: float, zc: float, params: PreviewParams, horizon: int):
    """First incremental input of the finite-horizon problem Eq. 3.23 as a linear map (a known case).

    Returns the coefficients of Δu(0) on the augmented state (-K) and on the reference increments
    d(j) = p_ref(j + 1) - p_ref(j) (-G_p(j + 1)), solved by least squares without any Riccati equation.
    """
    a, b, c = cart_table(dt, zc)
    at = np.eye(4)
    at[0, 1:], at[1:, 1:] = c @ a, a
    bt = np.concatenate([[c @ b], b])
    e = np.array([-1.0, 0.0, 0.0, 0.0])
    phi = np.empty((horizon, 4, 4))
    gam_u = np.zeros((horizon, 4, horizon))
    gam_d = np.zeros((horizon, 4, horizon))
    power = np.eye(4)
    powers = [power]
    for i in range(horizon):
        power = at @ power
        powers.append(power)
        phi[i] = power
        for j in range(i + 1):
            gam_u[i, :, j] = powers[i - j] @ bt
            gam_d[i, :, j] = powers[i - j] @ e
    w = np.sqrt(np.array([params.qe, params.qx, params.qx, params.qx]))
    rows_u = (gam_u * w[None, :, None]).reshape(4 * horizon, horizon)
    lhs = np.vstack([rows_u, np.sqrt(params.r) * np.eye(horizon)])
    rhs = np.vstack([(phi * w[None, :, None]).reshape(4 * horizon, 4), np.zeros((horizon, 4))])
    rhs_d = np.vstack([(gam_d * w[None, :, None]).reshape(4 * horizon, horizon), np.zeros((horizon, horizon))])
    sol_x = np.linalg.lstsq(lhs, -rhs, rcond=None)[0]
    sol_d = np.linalg.lstsq(lhs, -rhs_d, rcond=None)[0]
    return sol_x[0], sol_d[0]


def test_gains_match_finite_horizon_lq_solution():
    """DARE gains (Eq. 3.28) equal the long-horizon limit of the batch least-squares LQ problem."""
    dt, zc = 0.02, 0.25
    params = PreviewParams(qe=1.0, qx=1e-4, r=1e-5, horizon=1.0)
    gains = preview_gains(dt, zc, params)
    coef_x, coef_d = _batch_lq(dt, zc, params, horizon=gains.n_preview + 250)
    k = np.concatenate([[gains.gi], gains.gx])
    np.testing.assert_allclose(-coef_x, k, rtol=1e-6)
    np.testing.assert_allclose(-coef_d[: gains.n_preview], gains.gp, rtol=1e-5, atol=1e-6 * abs(gains.gp[0]))
    assert gains.gp[0] == pytest.approx(-gains.gi)


def _walk_reference(dt: float, n: int = 6) -> np.ndarray:
    t = np.arange(0.0, 2.0 + n + 2.0, dt)
    step = np.clip(np.floor(t - 2.0), -1, n)
    x = np.where(step < 0, 0.0, 0.05 * np.minimum(step + 1, n))
    y = np.where((step >= 0) & (step < n), np.where(step % 2 == 0, -0.04, 0.04), 0.0)
    return np.column_stack([x, y])


def test_offline_plan_tracks_reference_and_online_mode_matches():
    dt, zc = 0.005, 0.25
    ref = _walk_reference(dt)
    gains = preview_gains(dt, zc)
    plan = preview_plan(ref, gains)
    zmp = zmp_from_com(plan[:, 0], dt, zc)
    # The reference jumps between feet here, so compare away from the jumps (0.1 s margin).
    t = np.arange(len(ref)) * dt
    calm = np.abs(((t - 2.0) + 0.5) % 1.0 - 0.5) > 0.1
    assert np.sqrt(np.mean((zmp - ref)[calm] ** 2)) < 0.005
    np.testing.assert_allclose(plan[:, 0] - zc / GRAVITY * plan[:, 2], zmp, atol=2e-3)
    online = OnlinePreview(gains, ref[0])
    ahead = gains.n_preview
    states = np.array([online.step(ref[min(k + ahead, len(ref) - 1)]) for k in range(len(ref))])
    np.testing.assert_allclose(states, plan, atol=1e-9)


def test_weights_and_horizon_change_tracking():
    """A heavier jerk weight R or a shorter preview tracks worse: the parameters take effect."""
    dt, zc = 0.01, 0.25
    ref = _walk_reference(dt)[:, 1]

    def error(**kw):
        gains = preview_gains(dt, zc, PreviewParams(**kw))
        com = preview_plan(ref, gains)
        return np.sqrt(np.mean((com[:, 0] - zc / GRAVITY * com[:, 2] - ref) ** 2))

    base = error()
    assert error(r=1e-2) > 1.5 * base
    assert error(horizon=0.1) > 1.5 * base
    assert error(qe=10.0) < base * 1.01


def test_preview_params_reject_bad_values():
    with pytest.raises(ValueError, match="r: "):
        PreviewParams(r=0.0)
    with pytest.raises(ValueError, match="horizon"):
        PreviewParams(horizon=-1.0)
