"""LPV-DS for positions: constraints of the returned A_k and P, recovery of a known DS, the polynomial CLF."""

import numpy as np
import pytest

from lfdkit.core.demonstration import DemoSet
from lfdkit.ds.lpvds import LPVDS, SolverError, lyapunov_margins
from lfdkit.ds.lpvds.optimization import monomial_exponents, monomials, polynomial_lyapunov


def _linear_demos(A, x_star, starts, dt=0.01, n=300):
    demos = []
    for x0 in starts:
        xs = [np.asarray(x0, float)]
        for _ in range(n - 1):  # exact discretisation is not needed: velocities are A (x - x*)
            xs.append(xs[-1] + dt * A @ (xs[-1] - x_star))
        X = np.array(xs)
        demos.append((X, (X - x_star) @ A.T))
    return DemoSet.from_arrays([d[0] for d in demos], dt=dt, velocities=[d[1] for d in demos])


def _spiral_set():
    A = np.array([[-1.0, 3.0], [-3.0, -1.0]])
    x_star = np.array([1.0, -2.0])
    return A, x_star, _linear_demos(A, x_star, [[10.0, 5.0], [-8.0, 6.0], [4.0, -12.0]])


@pytest.mark.parametrize("lyapunov", ["qlf", "pqlf"])
def test_returned_matrices_satisfy_the_lyapunov_lmis(lyapunov):
    _, _, ds = _spiral_set()
    m = LPVDS(n_components=4, lyapunov=lyapunov, stability_rate=0.02, rng=0).fit(ds)
    P, A = m.P_, m.A_
    assert np.allclose(P, P.T) and np.linalg.eigvalsh(P)[0] > 0
    if lyapunov == "qlf":
        assert np.allclose(P, np.eye(2))
    # A_k^T P + P A_k <= -r P (up to the solver's tolerance)
    for Ak in A:
        M = Ak.T @ P + P @ Ak + 0.02 * P
        assert np.linalg.eigvalsh(0.5 * (M + M.T))[-1] < 1e-6 * np.linalg.norm(P)
    assert np.all(lyapunov_margins(A, P) < 0)
    assert np.allclose(m.b_, -np.einsum("kde,e->kd", A, m.attractor_))
    # V decreases along the field everywhere we look (any mixing weights)
    X = np.random.default_rng(0).uniform(-30, 30, (5000, 2))
    Xt = X - m.attractor_
    vdot = 2 * np.einsum("ni,ij,nj->n", Xt, P, m.velocity(X))
    assert np.all(vdot < 0)


def test_recovers_a_known_linear_ds():
    A, x_star, ds = _spiral_set()
    m = LPVDS(n_components=3, lyapunov="qlf", stability_rate=2e-3, rng=1).fit(ds)
    assert np.allclose(m.attractor_, ds.attractor())
    X = np.random.default_rng(2).uniform(-10, 10, (200, 2))
    V_true = (X - m.attractor_) @ A.T
    err = np.linalg.norm(m.velocity(X) - V_true, axis=1) / np.linalg.norm(V_true, axis=1)
    assert np.median(err) < 0.02
    for Ak in m.A_:
        assert np.allclose(Ak, A, atol=0.05 * np.abs(A).max())
    assert np.allclose(m.velocity(m.attractor_), 0.0, atol=1e-9)


def test_rollouts_reach_the_attractor_and_round_trip(tmp_path):
    _, _, ds = _spiral_set()
    m = LPVDS(n_components=3, rng=0).fit(ds)
    res = m.rollout(np.array([[20.0, 20.0], [-25.0, 0.0]]), dt=0.01, n_steps=3000)
    assert np.all(np.linalg.norm(res.final() - m.attractor_, axis=1) < 0.05)
    from lfdkit import load

    path = m.save(tmp_path / "lpv.npz")
    m2 = load(path)
    X = np.random.default_rng(3).normal(size=(50, 2)) * 10
    assert np.allclose(m2.velocity(X), m.velocity(X))
    assert np.allclose(m2.P_, m.P_)


def test_polynomial_lyapunov_function_and_projection():
    # a motion that first moves away from the attractor: no quadratic V decreases along it
    t = np.linspace(0, 1, 200)
    demos, vels = [], []
    for off in (0.0, 1.0, -1.0):
        x = np.c_[-10 - 30 * np.sin(np.pi * t) + 10 * t, (8 + off) * np.sin(np.pi * t) ** 2 * (1 - t)]
        x = x - x[-1]
        demos.append(x)
        vels.append(np.gradient(x, 0.01, axis=0))
    ds = DemoSet.from_arrays(demos, dt=0.01, velocities=vels)
    m = LPVDS(n_components=5, lyapunov="poly", poly_degree=2, stability_rate=0.1, rng=0).fit(ds)
    Q, E, scale = m.poly_
    Dg = np.diag(E.sum(axis=1).astype(float))
    assert np.linalg.eigvalsh(Q)[0] > 0 and np.linalg.eigvalsh(Q @ Dg + Dg @ Q)[0] > 0
    X = np.random.default_rng(4).uniform(-60, 40, (5000, 2))
    V, G = polynomial_lyapunov(X, Q, E, scale, m.attractor_)
    # star-shaped: grad V . (x - x*) > 0, and the projected field decreases V at rate rho
    assert np.all(np.einsum("nd,nd->n", G, X - m.attractor_) > 0)
    vdot = np.einsum("nd,nd->n", G, m.velocity(X))
    assert np.all(vdot <= -0.1 * V + 1e-9 * np.abs(V).max())
    assert np.allclose(m.lyapunov_value(X), V)


def test_monomial_jacobian_matches_finite_differences():
    E = monomial_exponents(2, 3)
    assert len(E) == 2 + 3 + 4
    Y = np.random.default_rng(5).normal(size=(10, 2))
    Z, J = monomials(Y, E)
    h = 1e-6
    for j in range(2):
        dY = np.zeros(2)
        dY[j] = h
        fd = (monomials(Y + dY, E)[0] - monomials(Y - dY, E)[0]) / (2 * h)
        assert np.allclose(J[:, :, j], fd, atol=1e-7)


def test_bad_input_and_solver_failure(monkeypatch):
    _, _, ds = _spiral_set()
    with pytest.raises(ValueError, match="velocities"):
        LPVDS().fit(DemoSet.from_arrays([d.x for d in ds], dt=0.01))
    with pytest.raises(ValueError, match="lyapunov"):
        LPVDS(lyapunov="sos").fit(ds)
    with pytest.raises(ValueError, match="n_components"):
        LPVDS(n_components=0).fit(ds)
    import cvxpy

    monkeypatch.setattr(cvxpy, "installed_solvers", lambda: [])
    m = LPVDS(n_components=2)
    with pytest.raises(SolverError, match="no conic solver"):
        m.fit(ds)
    assert getattr(m, "n_dims_", None) is None and not hasattr(m, "A_")


# --------------------------------------------------------------------------- CLF-DM (WSAQF + correction)
def _away_first_demos():
    t = np.linspace(0, 1, 200)
    demos, vels = [], []
    for off in (0.0, 1.0, -1.0):
        x = np.c_[-10 - 30 * np.sin(np.pi * t) + 10 * t, (8 + off) * np.sin(np.pi * t) ** 2 * (1 - t)]
        x = x - x[-1]
        demos.append(x)
        vels.append(np.gradient(x, 0.01, axis=0))
    return DemoSet.from_arrays(demos, dt=0.01, velocities=vels)


def test_wsaqf_objective_gradient_matches_finite_differences():
    from lfdkit.ds.clfdm import wsaqf_objective

    rng = np.random.default_rng(0)
    Y = rng.normal(size=(40, 2))
    U = rng.normal(size=(40, 2))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    th = rng.normal(size=3 + 3 * 5)
    for lam in (0.0, 0.3):  # without and with the shape penalty
        J, g = wsaqf_objective(th, Y, U, 3, shape_penalty=lam)
        h = 1e-6
        fd = np.array([(wsaqf_objective(th + e, Y, U, 3, shape_penalty=lam)[0]
                        - wsaqf_objective(th - e, Y, U, 3, shape_penalty=lam)[0]) / (2 * h)
                       for e in h * np.eye(len(th))])
        assert np.allclose(g, fd, atol=1e-7)
    # the penalty is lam (tr(P0) tr(P0^-1) + sum_l (tr(P_l)^2 + |P_l mu_l|^2) / tr(P0))
    from lfdkit.ds.clfdm import _params_from_theta

    p = _params_from_theta(th, 2, 3, 1.0)
    P0 = p.P0
    pen = np.trace(P0) * np.trace(np.linalg.inv(P0)) + sum(
        np.trace(P) ** 2 + np.sum((P @ m) ** 2) for P, m in zip(p.P, p.mu)) / np.trace(P0)
    assert np.isclose(wsaqf_objective(th, Y, U, 3, shape_penalty=0.3)[0] - wsaqf_objective(th, Y, U, 3)[0], 0.3 * pen)


def test_clfdm_lyapunov_function_and_corrected_field(tmp_path):
    from lfdkit import load
    from lfdkit.ds.clfdm import CLFDM, wsaqf

    ds = _away_first_demos()
    # the light curvature bound and absolute rate of the selection's candidate (the defaults' stronger
    # bound flattens the asymmetric terms on these demonstrations)
    light = {"shape_penalty": 1e-4, "stability_rate": 0.05}
    m = CLFDM(n_components=4, n_terms=3, rng=0, **light).fit(ds)
    rng = np.random.default_rng(1)
    X = rng.uniform(-80, 60, (100_000, 2))
    V, G = wsaqf(X, m.lyapunov_, m.attractor_)
    Xt = X - m.attractor_
    # positive definite, radially increasing: the only minimum / critical point is the attractor
    assert np.all(V > 0) and np.allclose(wsaqf(m.attractor_[None], m.lyapunov_, m.attractor_)[0], 0.0)
    assert np.all(np.einsum("nd,nd->n", G, Xt) > 0)
    # gradient matches finite differences
    h = 1e-5
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (wsaqf(X[:200] + e, m.lyapunov_, m.attractor_)[0] - wsaqf(X[:200] - e, m.lyapunov_, m.attractor_)[0]) / (2 * h)
        assert np.allclose(G[:200, j], fd, rtol=1e-5, atol=1e-6 * np.abs(G).max())
    # the corrected DS decreases V everywhere, at the prescribed minimum rate
    vdot = np.einsum("nd,nd->n", G, m.velocity(X))
    assert np.all(vdot <= -m._rate(X) * V + 1e-9 * np.abs(V).max())
    # the asymmetric terms fit the demonstrations better than the quadratic part alone
    quad = CLFDM(n_components=4, n_terms=0, rng=0, **light).fit(ds)
    assert m.lyapunov_objective_ < 0.95 * quad.lyapunov_objective_
    # ... by far without the curvature penalty (which trades some fit for well-shaped level sets).  One
    # L-BFGS run from a random start ends in one of several local minima: over seeds 0-7 and the OpenBLAS
    # kernels Prescott and Haswell the ratio of 5-restart fits spread over 0.43-0.76 (seed 0: 0.45 vs
    # 0.73 between the kernels), that of 10-restart fits over 0.42-0.64 (seed 0: 0.43 / 0.42), so the
    # best of 10 restarts is compared, with the threshold 0.7 above that spread
    from lfdkit.ds.clfdm import fit_wsaqf

    Xs, Vs = ds.stacked("x")[::2], ds.stacked("xdot")[::2]
    _, j_free = fit_wsaqf(Xs, Vs, m.attractor_, n_terms=3, n_init=10, rng=0, shape_penalty=0.0)
    _, j_quad = fit_wsaqf(Xs, Vs, m.attractor_, n_terms=0, n_init=1, rng=0, shape_penalty=0.0)
    assert j_free < 0.7 * j_quad
    # explicit Euler from far starts: with min_cos = 0 this fit's rollout from (-50, 20) chatters across a
    # narrow valley of V beyond the attractor (stuck 1.8 / 2.95 away with the Prescott / Haswell kernels); a
    # correction that keeps 30 % of the base speed across the level sets reaches the attractor with both
    crossing = CLFDM(n_components=4, n_terms=3, min_cos=0.3, rng=0, **light).fit(ds)
    res = crossing.rollout(np.array([[-50.0, 20.0], [30.0, -40.0]]), dt=0.01, n_steps=4000)
    assert np.all(np.linalg.norm(res.final() - crossing.attractor_, axis=1) < 0.05)
    m2 = load(m.save(tmp_path / "clf.npz"))
    assert np.allclose(m2.velocity(X[:500]), m.velocity(X[:500]))
    # away from the attractor blend the uncorrected field is plain GMR of the fitted mixture
    from lfdkit.stats.gmr import gmr_mean

    far = X[np.linalg.norm(X - m.attractor_, axis=1) > 20 * m.blend_radius * m.lyapunov_.scale][:500]
    np.testing.assert_allclose(m.base_velocity(far), gmr_mean(m.gmm_, far, [0, 1], [2, 3]), rtol=1e-8, atol=1e-9)


def test_clfdm_bad_input():
    from lfdkit.ds.clfdm import CLFDM

    ds = _away_first_demos()
    with pytest.raises(ValueError, match="velocities"):
        CLFDM().fit(DemoSet.from_arrays([d.x for d in ds], dt=0.01))
    with pytest.raises(ValueError, match="n_terms"):
        CLFDM(n_terms=-1).fit(ds)
    with pytest.raises(ValueError, match="stability_rate"):
        CLFDM(stability_rate=0.0).fit(ds)


def test_clfdm_converges_from_random_starts_on_a_lasa_shape():
    # JShape_2: without the shape penalty the WSAQF gets creased level sets near the attractor and
    # the Euler-integrated corrected field chatters there (about a quarter of the starts stall)
    from lfdkit.datasets import load_lasa
    from lfdkit.eval.lasa_protocol import converged_fraction, dsopt_split
    from lfdkit.ds.clfdm import CLFDM

    train, _ = dsopt_split(load_lasa("JShape_2"))
    m = CLFDM(rng=0).fit(train)  # with shape_penalty=0 this fit reaches the attractor from 74 % of the starts
    assert converged_fraction(m, train, n_starts=300, rng=0, progress=False) == 1.0
