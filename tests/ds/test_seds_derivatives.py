"""Derivatives of the SEDS vector field against finite differences and closed forms."""

import numpy as np
import pytest

from lfdkit.ds.seds import model as m


def _random_params(rng, K=4, D=3, with_b=False):
    priors = rng.dirichlet(np.ones(K))
    means = rng.normal(size=(K, D))
    covs = []
    for _ in range(K):
        Q = rng.normal(size=(D, D))
        covs.append(Q @ Q.T * 0.3 + 0.2 * np.eye(D))
    A = []
    for _ in range(K):
        L = rng.normal(size=(D, D))
        S = rng.normal(size=(D, D))
        A.append(-(L @ L.T + 0.1 * np.eye(D)) + (S - S.T))
    b = rng.normal(size=(K, D)) if with_b else np.zeros((K, D))
    return m.SEDSParams(priors, means, np.array(covs), np.array(A), b)


@pytest.fixture
def terms():
    return m.precompute(_random_params(np.random.default_rng(0), with_b=True))


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12)


def test_activation_tensors_match_finite_differences(terms):
    rng = np.random.default_rng(1)
    X = rng.normal(size=(5, 3))
    h, g, H, T = m.activation_derivatives(X, terms, 3)
    assert np.allclose(h.sum(axis=1), 1.0)
    eps = 1e-5
    for d in range(3):
        e = np.zeros(3)
        e[d] = eps
        hp, gp, Hp = m.activation_derivatives(X + e, terms, 2)
        hm, gm, Hm = m.activation_derivatives(X - e, terms, 2)
        assert _rel(g[..., d], (hp - hm) / (2 * eps)) < 1e-6
        assert _rel(H[..., d], (gp - gm) / (2 * eps)) < 1e-6
        assert _rel(T[..., d], (Hp - Hm) / (2 * eps)) < 1e-5
    # symmetry of the tensors
    assert np.allclose(H, H.transpose(0, 1, 3, 2))
    assert np.allclose(T, T.transpose(0, 1, 3, 2, 4)) and np.allclose(T, T.transpose(0, 1, 4, 3, 2))


def test_flow_derivatives_match_tensor_formulas(terms):
    """Acceleration, jerk and snap written with the explicit gradient/Hessian/third tensors of h_k."""
    rng = np.random.default_rng(2)
    X = rng.normal(size=(6, 3))
    v, a, j, s = m.seds_flow_derivatives(X, terms, 4)
    h, g, H, T = m.activation_derivatives(X, terms, 3)
    K, D = terms.K, terms.D
    A = terms.Astack.reshape(K, D, D)
    G = np.einsum("kij,nj->nki", A, X) + terms.b
    Av = lambda u: np.einsum("kij,nj->nki", A, u)  # noqa: E731
    dh = lambda u: np.einsum("nkd,nd->nk", g, u)  # noqa: E731
    Hq = lambda u, w: np.einsum("nkab,na,nb->nk", H, u, w)  # noqa: E731
    Tq = np.einsum("nkabc,na,nb,nc->nk", T, v, v, v)
    assert np.allclose(v, np.einsum("nk,nki->ni", h, G))
    a_ref = np.einsum("nk,nki->ni", dh(v), G) + np.einsum("nk,nki->ni", h, Av(v))
    assert _rel(a, a_ref) < 1e-12
    j_ref = (
        np.einsum("nk,nki->ni", Hq(v, v) + dh(a), G)
        + 2 * np.einsum("nk,nki->ni", dh(v), Av(v))
        + np.einsum("nk,nki->ni", h, Av(a))
    )
    assert _rel(j, j_ref) < 1e-11
    s_ref = (
        np.einsum("nk,nki->ni", Tq + 3 * Hq(v, a) + dh(j), G)
        + 3 * np.einsum("nk,nki->ni", Hq(v, v) + dh(a), Av(v))
        + 3 * np.einsum("nk,nki->ni", dh(v), Av(a))
        + np.einsum("nk,nki->ni", h, Av(j))
    )
    assert _rel(s, s_ref) < 1e-10


def _rk4_path(x0, terms, dt, n):
    xs = [x0]
    x = x0
    f = lambda z: m.seds_velocity(z, terms)  # noqa: E731
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs.append(x)
    return np.array(xs)


def test_flow_derivatives_match_finite_differences_along_rollouts():
    params = _random_params(np.random.default_rng(3), K=5, D=3)
    terms = m.precompute(params)
    rng = np.random.default_rng(4)
    x0 = rng.normal(size=(4, 3)) * 1.5
    # a rollout with a fine step; central differences in time of the signals
    dt_int, sub = 1e-4, 10  # sample every 1 ms
    path = _rk4_path(x0, terms, dt_int, 3000)  # (T, n, D)
    samples = path[::sub]
    T = samples.shape[0]
    flat = samples.reshape(-1, 3)
    sig = [s.reshape(T, 4, 3) for s in m.seds_flow_derivatives(flat, terms, 4)]
    h = dt_int * sub
    for k in range(3):  # d/dt of signal k is signal k+1
        y = sig[k]  # five-point stencil, error O(h^4)
        fd = (y[:-4] - 8 * y[1:-3] + 8 * y[3:-1] - y[4:]) / (12 * h)
        ref = sig[k + 1][2:-2]
        big = np.linalg.norm(ref, axis=-1) > 1e-3 * np.max(np.linalg.norm(ref, axis=-1))
        err = np.linalg.norm(fd - ref, axis=-1)[big] / np.linalg.norm(ref, axis=-1)[big]
        assert err.max() < 1e-5, (k, err.max())
    # exact directional differences along the flow: d/dt g(x) = J_g(x) f(x)
    X = rng.normal(size=(20, 3))
    v, a, j, s = m.seds_flow_derivatives(X, terms, 4)
    eps = 1e-6
    for k, (lo, hi) in enumerate([(v, a), (a, j), (j, s)]):
        plus = m.seds_flow_derivatives(X + eps * v, terms, k + 1)[k]
        minus = m.seds_flow_derivatives(X - eps * v, terms, k + 1)[k]
        fd = (plus - minus) / (2 * eps)
        nrm = np.linalg.norm(hi, axis=1)
        ok = nrm > 1e-3 * nrm.max()
        rel = np.linalg.norm(fd - hi, axis=1)[ok] / nrm[ok]
        assert rel.max() < 1e-5, (k, rel.max())


def test_single_state_fast_path_matches_batch(terms):
    X = np.random.default_rng(5).normal(size=(10, 3))
    V = m.seds_velocity(X, terms)
    for i in range(10):
        assert np.allclose(m.velocity_single(X[i], terms), V[i], rtol=1e-10, atol=1e-12)


def test_lyapunov_derivative_negative_for_stable_params():
    params = _random_params(np.random.default_rng(6))
    terms = m.precompute(params)
    X = np.random.default_rng(7).normal(size=(1000, 3)) * 5
    assert np.all(m.lyapunov_derivative(X, terms) < 0)


def test_order_out_of_range(terms):
    with pytest.raises(ValueError, match="order"):
        m.seds_flow_derivatives(np.zeros((1, 3)), terms, 5)


def test_compiled_kernel_matches_numpy_reference(terms):
    X = np.random.default_rng(8).normal(size=(30, 3))
    ref = m.seds_flow_derivatives(X, terms, 4)
    got = m.flow_derivatives_fast(X, terms, 4)
    for r, g in zip(ref, got):
        assert np.allclose(g, r, rtol=1e-10, atol=1e-12)
    assert np.allclose(m.flow_derivatives_fast(X, terms, 1)[0], m.seds_velocity(X, terms), rtol=1e-12, atol=1e-14)
