"""Cost, gradients and constraints of the SEDS problem against finite differences."""

import numpy as np
import pytest

from lfdkit.seds import optimization as opt
from lfdkit.seds._kernels import mse_cost_grad, mse_cost_grad_numpy


def _data(rng, N=120, D=2):
    X = rng.uniform(-1, 1, (N, D))
    Y = -X + 0.3 * np.sin(3 * X[:, ::-1])
    return X, Y


def _theta(prob, rng):
    K, D = prob.K, prob.D
    covs = np.array([np.eye(D) * 0.05 + 0.01 * np.diag(rng.uniform(size=D)) for _ in range(K)])
    A = np.array([-np.eye(D) + 0.3 * rng.normal(size=(D, D)) for _ in range(K)])
    th = opt.pack_theta(prob, rng.dirichlet(np.ones(K)), rng.uniform(-0.8, 0.8, (K, D)), covs, A,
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
    prob = opt.build_problem(3, 2, X.shape[0], objective, (None, None))
    costs = opt.CostFunctions(prob, X, Y)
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
    prob = opt.build_problem(2, 2, X.shape[0], "mse", (1e-3, 1e-1))
    th = _theta(prob, rng)
    J = np.asarray(prob.jac_g_fun(th))
    assert J.shape == (prob.n_g, prob.n_theta)
    for i in range(prob.n_g):
        fd = _fd_grad(lambda t: float(np.asarray(prob.g_fun(t)).ravel()[i]), th)
        assert np.allclose(J[i], fd, rtol=1e-6, atol=1e-8)


def test_pack_theta_is_feasible_and_stable():
    rng = np.random.default_rng(3)
    prob = opt.build_problem(3, 3, 10, "mse", (1e-2, 1.0))
    covs = np.array([np.diag([1e-4, 0.5, 5.0])] * 3)  # eigenvalues outside the bounds
    A = np.array([np.eye(3)] * 3)  # unstable
    th = opt.pack_theta(prob, np.ones(3) / 3, rng.normal(size=(3, 3)), covs, A)
    assert np.max(np.abs(np.asarray(prob.g_fun(th)))) < 1e-10  # slack constraints satisfied
    p = opt.unpack_theta(prob, th)
    for k in range(3):
        w = np.linalg.eigvalsh(p["covs"][k])
        assert w.min() >= 1e-2 and w.max() <= 1.0
        assert np.linalg.eigvalsh(p["A"][k] + p["A"][k].T).max() < 0
    assert np.allclose(p["priors"], 1 / 3)


def test_random_theta_always_gives_stable_A():
    prob = opt.build_problem(4, 3, 10, "mse", (None, None))
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = opt.unpack_theta(prob, rng.normal(size=prob.n_theta) * 3)
        sym = p["A"] + p["A"].transpose(0, 2, 1)
        assert np.linalg.eigvalsh(sym).max() <= -2 * opt.STABILITY_EPS * (1 - 1e-9)


@pytest.mark.parametrize("solver", ["ipopt", "trust-constr"])
def test_solvers_decrease_cost_and_respect_bounds(solver):
    rng = np.random.default_rng(5)
    X, Y = _data(rng, 80)
    prob = opt.build_problem(2, 2, X.shape[0], "mse", (1e-2, 0.5))
    th0 = _theta(prob, rng)
    th0 = opt.pack_theta(prob, **{k: v for k, v in opt.unpack_theta(prob, th0).items()})
    c0 = float(opt.CostFunctions(prob, X, Y).cost(th0))
    res = opt.solve(prob, X, Y, th0, solver=solver, solver_options={"max_iter": 60})
    assert res.cost < c0
    assert res.constraint_violation < 1e-6
    p = opt.unpack_theta(prob, res.theta)
    w = np.linalg.eigvalsh(p["covs"])
    assert w.min() > 1e-2 * (1 - 1e-5) and w.max() < 0.5 * (1 + 1e-5)
