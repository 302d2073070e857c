"""Cost, gradients and constraints of the SEDS problem against finite differences."""

import numpy as np
import pytest

from lfdkit.ds.seds import gauss_newton as gn
from lfdkit.ds.seds import parametrization as par
from lfdkit.ds.seds import problem, solvers
from lfdkit.ds.seds._kernels import mse_cost_grad, mse_cost_grad_numpy


def _data(rng, N=120, D=2):
    X = rng.uniform(-1, 1, (N, D))
    Y = -X + 0.3 * np.sin(3 * X[:, ::-1])
    return X, Y


def _theta(prob, rng):
    K, D = prob.K, prob.D
    covs = np.array([np.eye(D) * 0.05 + 0.01 * np.diag(rng.uniform(size=D)) for _ in range(K)])
    A = np.array([-np.eye(D) + 0.3 * rng.normal(size=(D, D)) for _ in range(K)])
    th = par.pack_theta(prob, rng.dirichlet(np.ones(K)), rng.uniform(-0.8, 0.8, (K, D)), covs, A,
                        np.array([np.eye(D) * 0.1] * K))
    return th + 1e-2 * rng.normal(size=th.shape)


def _fd_grad(f, x, eps=1e-6):
    g = np.empty_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        g[i] = (f(x + e) - f(x - e)) / (2 * eps)
    return g


def test_kernel_matches_numpy_reference_and_finite_differences():
    rng = np.random.default_rng(0)
    X, Y = _data(rng, 60, 3)
    K, D = 3, 3
    c = rng.normal(size=K)
    Binv = rng.normal(size=(K, D, D))
    Bmu = rng.normal(size=(K, D))
    A = rng.normal(size=(K, D, D))
    got = mse_cost_grad(X, Y, c, Binv, Bmu, A, True)
    ref = mse_cost_grad_numpy(X, Y, c, Binv, Bmu, A)
    for a, b in zip(got, ref):
        assert np.allclose(a, b, rtol=1e-10, atol=1e-13)
    fd = _fd_grad(lambda v: mse_cost_grad(X, Y, c, v.reshape(K, D, D), Bmu, A, False)[0], Binv.ravel())
    assert np.allclose(got[2].ravel(), fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("objective", ["mse", "likelihood"])
def test_cost_gradient_against_finite_differences(objective):
    rng = np.random.default_rng(1)
    X, Y = _data(rng)
    prob = problem.build_problem(3, 2, X.shape[0], objective, (None, None))
    costs = problem.CostFunctions(prob, X, Y)
    th = _theta(prob, rng)
    f, g = costs.cost_grad(th)
    g = np.asarray(g).ravel()
    fd = _fd_grad(lambda t: float(costs.cost(t)), th)
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-7)
    # the compiled MSE kernel and the reference CasADi graph agree
    ref = float(prob.f_fun(th, np.vstack([X.T, Y.T])))
    assert abs(float(f) - ref) < 1e-12 * max(1.0, abs(ref))


def test_constraint_jacobian_against_finite_differences():
    rng = np.random.default_rng(2)
    X, Y = _data(rng)
    prob = problem.build_problem(2, 2, X.shape[0], "mse", (1e-3, 1e-1))
    th = _theta(prob, rng)
    J = np.asarray(prob.jac_g_fun(th))
    assert J.shape == (prob.n_g, prob.n_theta)
    for i in range(prob.n_g):
        fd = _fd_grad(lambda t: float(np.asarray(prob.g_fun(t)).ravel()[i]), th)
        assert np.allclose(J[i], fd, rtol=1e-6, atol=1e-8)


def test_pack_theta_is_feasible_and_stable():
    rng = np.random.default_rng(3)
    prob = problem.build_problem(3, 3, 10, "mse", (1e-2, 1.0))
    covs = np.array([np.diag([1e-4, 0.5, 5.0])] * 3)  # eigenvalues outside the bounds
    A = np.array([np.eye(3)] * 3)  # unstable
    th = par.pack_theta(prob, np.ones(3) / 3, rng.normal(size=(3, 3)), covs, A)
    assert np.max(np.abs(np.asarray(prob.g_fun(th)))) < 1e-10  # slack constraints satisfied
    p = par.unpack_theta(prob, th)
    for k in range(3):
        w = np.linalg.eigvalsh(p["covs"][k])
        assert w.min() >= 1e-2 and w.max() <= 1.0
        assert np.linalg.eigvalsh(p["A"][k] + p["A"][k].T).max() < 0
    assert np.allclose(p["priors"], 1 / 3)


def test_random_theta_always_gives_stable_A():
    prob = problem.build_problem(4, 3, 10, "mse", (None, None))
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = par.unpack_theta(prob, rng.normal(size=prob.n_theta) * 3)
        sym = p["A"] + p["A"].transpose(0, 2, 1)
        assert np.linalg.eigvalsh(sym).max() <= -2 * par.STABILITY_EPS * (1 - 1e-9)


@pytest.mark.parametrize("solver", ["ipopt", "trust-constr"])
def test_solvers_decrease_cost_and_respect_bounds(solver):
    rng = np.random.default_rng(5)
    X, Y = _data(rng, 80)
    prob = problem.build_problem(2, 2, X.shape[0], "mse", (1e-2, 0.5))
    th0 = _theta(prob, rng)
    th0 = par.pack_theta(prob, **{k: v for k, v in par.unpack_theta(prob, th0).items()})
    c0 = float(problem.CostFunctions(prob, X, Y).cost(th0))
    res = solvers.solve(prob, X, Y, th0, solver=solver, max_iter=60)
    assert res.cost < c0
    assert res.constraint_violation < 1e-6
    p = par.unpack_theta(prob, res.theta)
    w = np.linalg.eigvalsh(p["covs"])
    assert w.min() > 1e-2 * (1 - 1e-5) and w.max() < 0.5 * (1 + 1e-5)


def _residuals(prob, X, Y, th):
    c, U, nu, A = par.components_from_theta(prob, th)[:4]
    Z = np.einsum("kij,nj->nki", U, X) - nu
    L = c - 0.5 * np.sum(Z * Z, axis=-1)
    H = np.exp(L - L.max(axis=1, keepdims=True))
    H /= H.sum(axis=1, keepdims=True)
    return (np.einsum("nk,nki->ni", H, np.einsum("kij,nj->nki", A, X)) - Y).ravel()


@pytest.mark.parametrize("ridge", [0.0, 1e-2])
def test_direct_cost_gradient_and_gauss_newton_matrix(ridge):
    rng = np.random.default_rng(6)
    X, Y = _data(rng, 50, 3)
    prob = problem.build_problem(3, 3, X.shape[0], "mse", (None, None), 0.01, ridge)
    th = 0.5 * rng.normal(size=prob.n_theta)
    f_ca, g_ca = problem.CostFunctions(prob, X, Y).cost_grad(th)
    f, g = gn.mse_value_and_grad(prob, X, Y, th)
    assert abs(f - float(f_ca)) < 1e-13 and np.allclose(g, np.asarray(g_ca).ravel(), rtol=1e-10, atol=1e-14)
    f2, g2, H = gn.mse_gauss_newton_theta(prob, X, Y, th)
    assert abs(f2 - f) < 1e-13 and np.allclose(g2, g, rtol=1e-10, atol=1e-14)
    # oracle: (2/N) J^T J of the finite-difference residual Jacobian (+ the ridge's exact Hessian)
    J = np.empty((X.size, th.size))
    for i in range(th.size):
        e = np.zeros_like(th)
        e[i] = 1e-6
        J[:, i] = (_residuals(prob, X, Y, th + e) - _residuals(prob, X, Y, th - e)) / 2e-6
    H_ref = 2.0 / X.shape[0] * J.T @ J
    if ridge:
        Afun = lambda t: par.components_from_theta(prob, t)[3].ravel()  # noqa: E731
        JA = np.stack([(Afun(th + e) - Afun(th - e)) / 2e-6 for e in 1e-6 * np.eye(th.size)], axis=1)
        H_ref += 2.0 * ridge * JA.T @ JA
    assert np.allclose(H, H_ref, rtol=1e-6, atol=1e-8)


def test_levenberg_marquardt_decreases_cost_and_rejects_bounds():
    rng = np.random.default_rng(7)
    X, Y = _data(rng, 150)
    prob = problem.build_problem(3, 2, X.shape[0], "mse", (None, None), 0.01)
    th0 = _theta(prob, rng)
    c0 = gn.mse_value_and_grad(prob, X, Y, th0)[0]
    lm = solvers.solve(prob, X, Y, th0, solver="lm", max_iter=30, solver_options={"ftol": 1e-12})  # runs to the cap
    assert lm.cost < 0.2 * c0 and lm.n_iter == 30 and lm.status == "Maximum_Iterations_Exceeded"
    assert abs(lm.cost - gn.mse_value_and_grad(prob, X, Y, lm.theta)[0]) < 1e-14
    bounded = problem.build_problem(2, 2, X.shape[0], "mse", (1e-2, 0.5))
    with pytest.raises(ValueError, match="ipopt"):
        solvers.solve(bounded, X, Y, np.zeros(bounded.n_theta), solver="lm")


def test_weighted_mse_kernels_match_references():
    rng = np.random.default_rng(8)
    X, Y = _data(rng, 40, 2)
    w = rng.uniform(0.1, 3.0, X.shape[0])
    prob = problem.build_problem(2, 2, X.shape[0], "mse", (None, None), 0.01, 1e-3)
    th = 0.5 * rng.normal(size=prob.n_theta)
    c, U, nu, A = par.components_from_theta(prob, th)[:4]
    got = mse_cost_grad(X, Y, c, U, nu, A, True, w)
    ref = mse_cost_grad_numpy(X, Y, c, U, nu, A, w)
    for a, b in zip(got, ref):
        assert np.allclose(a, b, rtol=1e-10, atol=1e-13)
    # weighted cost = plain cost of the residuals scaled by sqrt(w)
    r = _residuals(prob, X, Y, th).reshape(X.shape)
    ridge = gn.ridge_term(prob, A)[0]
    f, g = gn.mse_value_and_grad(prob, X, Y, th, w)
    assert abs(f - (np.mean(w * np.sum(r * r, axis=1)) + ridge)) < 1e-12
    fd = _fd_grad(lambda t: gn.mse_value_and_grad(prob, X, Y, t, w)[0], th)
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-7)
    f2, g2, H = gn.mse_gauss_newton_theta(prob, X, Y, th, w)
    assert abs(f2 - f) < 1e-12 and np.allclose(g2, g, rtol=1e-10, atol=1e-13)
    J = np.stack([(_residuals(prob, X, Y, th + e) - _residuals(prob, X, Y, th - e)) / 2e-6
                  for e in 1e-6 * np.eye(th.size)], axis=1)
    Wr = np.repeat(w, X.shape[1])[:, None]
    Afun = lambda t: par.components_from_theta(prob, t)[3].ravel()  # noqa: E731
    JA = np.stack([(Afun(th + e) - Afun(th - e)) / 2e-6 for e in 1e-6 * np.eye(th.size)], axis=1)
    H_ref = 2.0 / X.shape[0] * J.T @ (Wr * J) + 2.0 * prob.ridge * JA.T @ JA
    assert np.allclose(H, H_ref, rtol=1e-6, atol=1e-8)
    lm = solvers.solve(prob, X, Y, th, solver="lm", max_iter=20, weights=w)
    assert lm.cost < f and abs(lm.cost - gn.mse_value_and_grad(prob, X, Y, lm.theta, w)[0]) < 1e-13
    with pytest.raises(ValueError, match="weights"):
        solvers.solve(prob, X, Y, th, solver="ipopt", weights=w)
    with pytest.raises(ValueError, match="shape"):
        mse_cost_grad(X, Y, c, U, nu, A, False, w[:-1])


def test_levenberg_marquardt_default_cap_is_not_the_stopping_rule():
    rng = np.random.default_rng(9)
    X, Y = _data(rng, 120)
    prob = problem.build_problem(3, 2, X.shape[0], "mse", (None, None), 0.01, 1e-4)
    res = solvers.solve(prob, X, Y, _theta(prob, rng), solver="lm")
    assert res.success and res.status == "Solve_Succeeded"
    assert res.n_iter < solvers.LM_DEFAULTS["max_iter"] == solvers.DEFAULT_MAX_ITER["lm"]
    with pytest.raises(ValueError, match="max_iter"):
        solvers.solve(prob, X, Y, _theta(prob, rng), solver="lm", solver_options={"max_iter": 5})
