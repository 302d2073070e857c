"""LQR for minimal intervention control: Riccati recursion vs scipy's ARE, value function vs simulated cost."""

import numpy as np
import pytest
import scipy.linalg
from fd_reference import SAFETY, derivative_reference

from lfdkit.control import (
    damped_pinv,
    double_integrator,
    double_integrator_care_gain,
    double_integrator_dare_gain,
    finite_horizon_lqr,
    infinite_horizon_gain,
    pan_tilt_jacobian,
    pd_gains,
    position_cost,
    precision_from_covariance,
    pullback_precision,
    quadratic_cost,
    simulate_tracking,
    tracking_gains,
)


def _spd(rng, d, scale=1.0):
    M = rng.normal(size=(d, d))
    return scale * (M @ M.T + 0.1 * np.eye(d))


def test_finite_horizon_gains_match_dare_far_from_the_end():
    rng = np.random.default_rng(0)
    d, dt, T = 3, 0.02, 800
    A, B = double_integrator(d, dt)
    Qp = _spd(rng, d, 50.0)
    R = _spd(rng, d)
    sol = finite_horizon_lqr(A, B, np.repeat(position_cost(Qp)[None], T, axis=0), R)
    K_inf, P_inf = infinite_horizon_gain(A, B, position_cost(Qp), R)
    assert np.allclose(sol.K[0], K_inf, rtol=1e-6, atol=1e-8)
    assert np.allclose(sol.P[0], P_inf, rtol=1e-6, atol=1e-8)
    assert np.allclose(sol.K[-1], 0.0)  # zero final feedback (P_T = 0)
    assert not np.allclose(sol.K[-5], K_inf, rtol=1e-2)  # near the end the gains differ


def test_closed_loop_cost_equals_value_function():
    rng = np.random.default_rng(1)
    d, dt, T = 2, 0.05, 60
    A, B = double_integrator(d, dt)
    Q = np.stack([position_cost(_spd(rng, d, 10.0), _spd(rng, d, 0.1)) for _ in range(T)])
    R = _spd(rng, d, 0.5)
    for P_final in (None, _spd(rng, 2 * d, 3.0)):
        sol = finite_horizon_lqr(A, B, Q, R, P_final=P_final)
        s = np.empty((T + 1, 2 * d))
        u = np.empty((T, d))
        s[0] = rng.normal(size=2 * d)
        for n in range(T):
            u[n] = -sol.K[n] @ s[n]
            s[n + 1] = A @ s[n] + B @ u[n]
        cost = quadratic_cost(s, u, Q, R, P_final)
        assert cost == pytest.approx(float(s[0] @ sol.P[0] @ s[0]), rel=1e-10)
        # any other gain sequence costs more
        u2 = u + 0.05 * rng.normal(size=u.shape)
        s2 = s.copy()
        for n in range(T):
            s2[n + 1] = A @ s2[n] + B @ u2[n]
        assert quadratic_cost(s2, u2, Q, R, P_final) > cost


def test_fast_dare_and_care_match_scipy():
    rng = np.random.default_rng(2)
    for d in (1, 3, 7):
        dt = 0.01
        Qp, R = _spd(rng, d, 20.0), _spd(rng, d)
        A, B = double_integrator(d, dt)
        K, _ = infinite_horizon_gain(A, B, position_cost(Qp), R)
        kp, kv = double_integrator_dare_gain(Qp, R, dt)
        assert np.allclose(kp, K[:, :d], rtol=1e-8, atol=1e-10)
        assert np.allclose(kv, K[:, d:], rtol=1e-8, atol=1e-10)
        Ac = np.block([[np.zeros((d, d)), np.eye(d)], [np.zeros((d, d)), np.zeros((d, d))]])
        Bc = np.vstack([np.zeros((d, d)), np.eye(d)])
        Kc, _ = infinite_horizon_gain(Ac, Bc, position_cost(Qp), R, discrete=False)
        kp_c, kv_c = double_integrator_care_gain(Qp, R)
        assert np.allclose(kp_c, Kc[:, :d], rtol=1e-8, atol=1e-10)
        assert np.allclose(kv_c, Kc[:, d:], rtol=1e-8, atol=1e-10)
    # a rank-deficient Q (redundant directions) gets zero gain there
    kp, kv = double_integrator_dare_gain(np.diag([4.0, 0.0]), np.eye(2), 0.01)
    assert abs(kp[1, 1]) < 1e-12 and kp[0, 0] > 0


def test_pd_baseline_damping_ratio():
    kp, kv = pd_gains(3)
    assert np.allclose(kp, 100 * np.eye(3))
    # continuous closed loop xddot = -kp x - kv xdot has damping ratio 1/sqrt(2)
    lam = np.roots([1.0, kv[0, 0], kp[0, 0]])
    zeta = -lam.real[0] / abs(lam[0])
    assert zeta == pytest.approx(1 / np.sqrt(2))


def test_simulate_tracking_follows_a_constant_reference_and_matches_the_model():
    dt, T = 0.01, 600
    ref = np.tile([1.0, -2.0], (T, 1))
    kp, kv = pd_gains(2, 50.0, 1.0)
    res = simulate_tracking(ref, kp, kv, dt, x0=np.zeros(2))
    assert np.allclose(res.x[-1], ref[-1], atol=1e-3)
    A, B = double_integrator(2, dt)
    s = np.concatenate([res.x[10], res.xdot[10]])
    assert np.allclose(A @ s + B @ res.u[10], np.concatenate([res.x[11], res.xdot[11]]))


def test_tracking_gains_bad_input_and_regularisation():
    cov = np.tile(np.eye(2) * 0.01, (5, 1, 1))
    with pytest.raises(ValueError, match="positive definite"):
        tracking_gains(cov, 0.01, "lqr-finite", R=np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="controller"):
        tracking_gains(cov, 0.01, "magic")
    sing = cov.copy()
    sing[:, 1, 1] = 0.0
    with pytest.warns(RuntimeWarning, match="singular"):
        Q = precision_from_covariance(sing, max_condition=1e6)
    assert np.all(np.isfinite(Q))
    # more precision -> stiffer LQR gains
    kp_lo, _ = tracking_gains(cov, 0.01, "lqr-infinite")
    kp_hi, _ = tracking_gains(cov / 100, 0.01, "lqr-infinite")
    assert np.all(np.linalg.eigvalsh(kp_hi[0] - kp_lo[0]) > 0)


def test_kinematic_helpers():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(3, 7))
    assert np.allclose(damped_pinv(J, 0.0), np.linalg.pinv(J), atol=1e-10)
    Qx = _spd(rng, 3)
    Qq = pullback_precision(J, Qx, 1e-3)
    e = rng.normal(size=7)
    assert e @ Qq @ e == pytest.approx((J @ e) @ Qx @ (J @ e) + 1e-3 * e @ e)
    from lfdkit.tpgmm.frames import pan_tilt_from_direction

    u = np.array([0.2, -0.3, 0.9])
    u /= np.linalg.norm(u)
    G = pan_tilt_jacobian(u)
    # Richardson-extrapolated central differences with their error bound (fd_reference)
    cols = [derivative_reference(lambda s, ei=ei: pan_tilt_from_direction(u + s * ei), 0.0) for ei in np.eye(3)]
    fd = np.column_stack([c[0] for c in cols])
    err = max(c[1] for c in cols)
    assert SAFETY * err < 1e-7
    assert np.allclose(G, fd, rtol=0, atol=SAFETY * err)
    assert np.allclose(G, fd, atol=1e-7)


def test_scipy_riccati_consistency_small():
    # sanity: scipy's DARE solution satisfies the Riccati equation our recursion iterates
    A, B = double_integrator(1, 0.1)
    Q, R = position_cost(np.eye(1) * 5), np.eye(1)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    sol = finite_horizon_lqr(A, B, Q[None], R, P_final=P)
    assert np.allclose(sol.P[0], P, atol=1e-10)


# --------------------------------------------------------------------------- tracking a moving reference
def _batch_tracking_optimum(A, B, Q, R, s_ref, s0):
    """Oracle: minimise eq. (5) by least squares over the stacked commands (states are affine in u)."""
    T = Q.shape[0]
    n, m = B.shape
    # s_t = A^t s0 + sum_{k<t} A^{t-1-k} B u_k  for t = 0..T-1
    G = np.zeros((T, n, T * m))
    c = np.zeros((T, n))
    powers = [np.eye(n)]
    for _ in range(T):
        powers.append(A @ powers[-1])
    for t in range(T):
        c[t] = powers[t] @ s0
        for k in range(t):
            G[t, :, k * m:(k + 1) * m] = powers[t - 1 - k] @ B
    Lq = np.linalg.cholesky(Q + 1e-12 * np.eye(n))
    Lr = np.linalg.cholesky(R)
    rows = [Lq[t].T @ G[t] for t in range(T)]
    rhs = [Lq[t].T @ (s_ref[t] - c[t]) for t in range(T)]
    M = np.vstack(rows + [np.kron(np.eye(T), Lr.T)])
    y = np.concatenate(rhs + [np.zeros(T * m)])
    u = np.linalg.lstsq(M, y, rcond=None)[0]
    return u.reshape(T, m)


def test_tracking_lqr_is_the_exact_optimum_of_eq5_for_a_moving_reference():
    from lfdkit.control import double_integrator_tracking_lqr, finite_horizon_tracking_lqr

    rng = np.random.default_rng(10)
    d, dt, T = 2, 0.05, 40
    A, B = double_integrator(d, dt)
    Qp = np.stack([_spd(rng, d, 30.0) for _ in range(T)])
    Q = position_cost(Qp)
    R = _spd(rng, d, 0.2)
    x_ref = np.column_stack([np.sin(np.linspace(0, 3, T)), np.linspace(0, 1, T) ** 2])
    s_ref = np.hstack([x_ref, np.zeros_like(x_ref)])
    s0 = np.array([0.1, -0.2, 0.0, 0.3])
    sol = finite_horizon_tracking_lqr(A, B, Q, R, s_ref)
    s = s0.copy()
    u = np.empty((T, d))
    for n in range(T):
        u[n] = -sol.K[n] @ s + sol.k[n]
        s = A @ s + B @ u[n]
    u_opt = _batch_tracking_optimum(A, B, Q, R, s_ref, s0)
    assert np.allclose(u, u_opt, atol=1e-8)
    # the compiled double-integrator recursion gives the same gains and feed-forward
    KP, KV, k = double_integrator_tracking_lqr(Qp, R, dt, x_ref=x_ref)
    assert np.allclose(KP, sol.K[:, :, :d], atol=1e-10)
    assert np.allclose(KV, sol.K[:, :, d:], atol=1e-10)
    assert np.allclose(k, sol.k, atol=1e-10)
    # with the gains only it is the plain Riccati recursion
    KP0, KV0, k0 = double_integrator_tracking_lqr(Qp, R, dt)
    ref = finite_horizon_lqr(A, B, Q, R)
    assert np.allclose(KP0, ref.K[:, :, :d], atol=1e-10) and np.allclose(KV0, ref.K[:, :, d:], atol=1e-10)
    assert np.all(k0 == 0)


def test_closed_form_dare_gains_over_a_wide_range_of_precisions():
    dt = 0.025
    A, B = double_integrator(1, dt)
    # q * dt^4 / 4 spans both branches of the closed form (c < 16 complex poles, c >= 16 real poles)
    for q in (1e-8, 1e-3, 1.0, 1e3, 1e6, 1e9, 2e12):
        K, _ = infinite_horizon_gain(A, B, position_cost(np.eye(1) * q), np.eye(1))
        kp, kv = double_integrator_dare_gain(np.eye(1) * q, np.eye(1), dt)
        assert np.allclose([kp[0, 0], kv[0, 0]], K[0], rtol=1e-7), q


def test_feedforward_tracks_a_moving_reference_without_lag():
    from lfdkit.control import cumulated_acceleration_jerk, simulate_law, tracking_law

    dt, T = 0.01, 400
    t = np.arange(T) * dt
    x_ref = np.column_stack([0.2 * np.sin(2 * t), 0.1 * np.cos(3 * t)])
    cov = np.tile(np.eye(2) * 1e-6, (T, 1, 1))  # (1 mm)^2
    x0 = x_ref[0]
    xdot0 = np.array([0.4, 0.0])  # start on the reference state
    errs = {}
    for c in ("lqr-finite", "lqr-infinite", "pd"):
        for ref in ("velocity", "position"):
            law = tracking_law(x_ref, dt, cov=None if c == "pd" else cov, controller=c, R=1.0, reference=ref)
            sim = simulate_law(law, dt, x0=x0, xdot0=xdot0)
            errs[c, ref] = np.linalg.norm(sim.x[:-1] - x_ref, axis=1)[: T - 20].max()
    # the exact feed-forward of eq. (5) follows the moving reference (no lag), eq. (4) literally lags
    assert errs["lqr-finite", "velocity"] < 1e-4
    assert errs["lqr-finite", "position"] > 10 * errs["lqr-finite", "velocity"]
    # reference velocity removes most of the lag of the constant-gain law too (error ~ xddot / K^P)
    assert errs["pd", "velocity"] < 0.25 * errs["pd", "position"]
    xddot = np.gradient(np.gradient(x_ref, dt, axis=0), dt, axis=0)
    assert errs["pd", "velocity"] < 1.1 * np.linalg.norm(xddot, axis=1).max() / 100.0
    acc, jerk = cumulated_acceleration_jerk(np.array([[3.0, 4.0], [0.0, 0.0], [0.0, 1.0]]), 0.5)
    assert acc == pytest.approx((5.0 + 0.0 + 1.0) * 0.5)
    assert jerk == pytest.approx((5.0 + 1.0))


def test_tracking_law_bad_input():
    from lfdkit.control import tracking_law

    x = np.zeros((5, 2))
    cov = np.tile(np.eye(2), (5, 1, 1))
    with pytest.raises(ValueError, match="exactly one of cov"):
        tracking_law(x, 0.01, controller="lqr-finite")
    with pytest.raises(ValueError, match="exactly one of cov"):
        tracking_law(x, 0.01, cov=cov, Q=cov, controller="lqr-infinite")
    with pytest.raises(ValueError, match="reference"):
        tracking_law(x, 0.01, cov=cov, reference="accel")
    with pytest.raises(ValueError, match="controller"):
        tracking_law(x, 0.01, cov=cov, controller="mpc")
    with pytest.raises(ValueError, match="cov"):
        tracking_law(x, 0.01, cov=cov[:3])


def test_infinite_horizon_preview_reduces_to_eq6_and_is_stationary_for_constant_problems():
    from lfdkit.control import infinite_horizon_gains, infinite_horizon_preview

    rng = np.random.default_rng(3)
    T, d, dt = 12, 2, 0.02
    M = rng.normal(size=(T, d, d))
    Q = M @ np.swapaxes(M, 1, 2) + 0.5 * np.eye(d)
    x = rng.normal(size=(T, d))
    v = rng.normal(size=(T, d))
    KP0, KV0 = infinite_horizon_gains(Q, np.eye(d), dt)
    KP, KV, _ = infinite_horizon_preview(Q, 1.0, dt, x, v, preview=0)
    np.testing.assert_allclose(KP, KP0, atol=1e-8)
    np.testing.assert_allclose(KV, KV0, atol=1e-8)
    # constant Q, static reference: the window closed by the ARE value is the stationary problem itself
    Qc = np.broadcast_to(Q[0], (T, d, d)).copy()
    xs = np.broadcast_to(x[0], (T, d)).copy()
    KP, KV, uff = infinite_horizon_preview(Qc, 1.0, dt, xs, np.zeros((T, d)), preview=5)
    np.testing.assert_allclose(KP, np.broadcast_to(KP0[0], (T, d, d)), atol=1e-6)
    np.testing.assert_allclose(KV, np.broadcast_to(KV0[0], (T, d, d)), atol=1e-6)
    np.testing.assert_allclose(uff, 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="preview"):
        infinite_horizon_preview(Q, 1.0, dt, x, v, preview=-1)


def test_finite_horizon_tracking_error_shrinks_with_the_command_weight():
    """Eq. (5): lowering r in R = r I trades commands for tracking precision (bench tpgmm-mic's r = 0.1 rule).

    The finite-horizon law with its exact feed-forward is the optimum of eq. (5)
    from the start state, so the tracking term can only shrink and the command
    term only grow as r decreases; a sharp corner (as the turn into cone 2) is
    cut less with a smaller r.
    """
    from lfdkit.control import simulate_law, tracking_law

    dt, T = 0.025, 120
    s = np.linspace(0.0, 1.0, T)
    x_ref = np.stack([np.minimum(s, 0.5), np.maximum(s - 0.5, 0.0)], axis=1)  # an L-shaped corner, metres
    cov = np.broadcast_to(np.diag([1e-4, 4e-4]), (T, 2, 2))
    Q = np.linalg.inv(cov)
    errs, cmds, corner = [], [], []
    for r in (1.0, 0.1, 0.01):
        law = tracking_law(x_ref, dt, cov=cov, controller="lqr-finite", R=r)
        sim = simulate_law(law, dt)
        e = sim.x[:-1] - x_ref  # the states x_n the commands u_n act on, n = 0..T-1 (eq. 5)
        errs.append(float(np.einsum("ti,tij,tj->", e, Q, e)))
        cmds.append(float(np.sum(sim.u**2)))
        corner.append(float(np.linalg.norm(sim.x[:-1] - [0.5, 0.0], axis=1).min()))
    assert errs[0] > errs[1] > errs[2]
    assert cmds[0] < cmds[1] < cmds[2]
    assert corner[0] > corner[1] > corner[2]
