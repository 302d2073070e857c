"""Closed-loop (modified) DMP: network Jacobian, LM vs scipy, §5.6 restart property, incremental training."""

import numpy as np
import pytest
import scipy.optimize

import lfdkit
from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.dmp import (
    DMP, ClosedLoopDMP, final_distance, levenberg_marquardt, mean_path_error, mlp_init, mlp_pack, mlp_residuals_jacobian,
    select_network,
)


def _teacher_problem(n=60, seed=0):
    rng = np.random.default_rng(seed)
    U = rng.uniform(-1, 1, size=(n, 2))
    teacher = mlp_init(2, 3, 2, rng)
    Y = np.tanh(U @ teacher.W1.T + teacher.b1) @ teacher.W2.T + teacher.b2 + rng.normal(0, 0.01, (n, 2))
    theta0 = mlp_pack(mlp_init(2, 3, 2, np.random.default_rng(seed + 1)))
    return U, Y, theta0


def test_jacobian_matches_finite_differences():
    U, Y, theta = _teacher_problem()
    r, J = mlp_residuals_jacobian(theta, U, Y, 3)
    eps = 1e-6
    J_fd = np.empty_like(J)
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = eps
        J_fd[:, i] = (mlp_residuals_jacobian(theta + e, U, Y, 3)[0] - mlp_residuals_jacobian(theta - e, U, Y, 3)[0]) / (2 * eps)
    np.testing.assert_allclose(J, J_fd, atol=1e-7)


def test_lm_decreases_the_loss_and_matches_scipy():
    U, Y, theta0 = _teacher_problem()
    res = levenberg_marquardt(lambda th: mlp_residuals_jacobian(th, U, Y, 3), theta0, max_iter=300, rel_tol=1e-12)
    assert np.all(np.diff(res.loss_history) < 0)
    ref = scipy.optimize.least_squares(lambda th: mlp_residuals_jacobian(th, U, Y, 3)[0], theta0,
                                       jac=lambda th: mlp_residuals_jacobian(th, U, Y, 3)[1], method="lm",
                                       xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=5000)
    assert res.loss == pytest.approx(ref.cost, rel=1e-4)
    assert res.loss < 0.5 * 120 * 0.02**2  # reached the noise floor


def _curved_demos(n_demos=6, seed=0):
    """2-D rest-to-rest reaches to the origin that bulge to one side, several starts."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    demos = []
    for _ in range(n_demos):
        x0 = np.array([rng.uniform(0.8, 1.2), rng.uniform(-0.3, 0.3)])
        line = x0[None] * (1 - s[:, None])
        x = line + np.c_[np.zeros_like(s), 0.3 * np.sin(np.pi * s)]
        demos.append(Demonstration(t=t, x=x))
    return DemoSet(tuple(demos), dt=0.01)


@pytest.fixture(scope="module")
def cldmp():
    # the exact-reproduction properties (METU 2010 §5.6) are about the plain LM fit (no ridge)
    return ClosedLoopDMP(n_hidden=8, stiffness=25.0, cutoff_hz=None, max_iter=150, ridge=0.0, rng=0).fit(_curved_demos())


def test_start_from_a_demo_point_follows_the_demo_only_for_the_modified_dmp(cldmp):
    demos = _curved_demos()
    demo = demos[0]
    k = 40
    rest = demo.x[k:]
    vel = np.gradient(demo.x, demo.t, axis=0)[k]
    gen = cldmp.rollout(demo.x[k], np.zeros(2), xdot0=vel, n_steps=len(rest) - 1).x[0]
    classic = DMP(n_basis=20, stiffness=25.0).fit(DemoSet((demo,)))
    gen_c = classic.rollout(x0=demo.x[k], goal=np.zeros(2), xdot0=vel, n_steps=len(rest) - 1).x[0]
    err_cl, err_classic = mean_path_error(gen, rest), mean_path_error(gen_c, rest)
    assert err_cl < 0.02
    assert err_classic > 3 * err_cl


def test_training_reproduction_and_convergence(cldmp):
    demos = _curved_demos()
    assert cldmp.training_error(demos) / len(demos) < 0.02
    assert np.all(np.diff(cldmp.loss_history_) < 0)
    # convergence is not guaranteed (§3.3) with 6 demonstrations; the dead zone (§5.4) restores it
    res = cldmp.rollout(np.array([[1.0, 0.2], [0.9, -0.2]]), np.zeros(2), duration=3.0, dead_zone=0.05)
    assert np.all(final_distance(res) < 1e-2)


def test_dead_zone_switches_the_forcing_off():
    m = ClosedLoopDMP(n_hidden=4, stiffness=25.0, cutoff_hz=None, dead_zone=0.1, max_iter=20, rng=0).fit(_curved_demos(3))
    x = np.array([[0.05, 0.0]])
    v = np.array([[0.2, -0.1]])
    np.testing.assert_allclose(m.acceleration(x, v, np.zeros(2)), 25.0 * (0 - x) - 10.0 * v)
    far = np.array([[0.5, 0.3]])
    assert not np.allclose(m.acceleration(far, v, np.zeros(2)), 25.0 * (0 - far) - 10.0 * v)


def test_incremental_training_learns_new_demonstrations():
    old = _curved_demos(3, seed=0)
    new = DemoSet(tuple(d.replace(x=d.x * np.array([1.0, -1.0])) for d in _curved_demos(3, seed=5)), dt=0.01)
    m = ClosedLoopDMP(n_hidden=8, stiffness=25.0, cutoff_hz=None, max_iter=60, ridge=0.0, rng=0).fit(old)
    before = m.training_error(new)
    n_loss = len(m.loss_history_)
    m.partial_fit(new, max_iter=60)
    assert m.training_error(new) < 0.5 * before
    assert len(m.loss_history_) > n_loss
    assert m.training_error(old) < 3 * 0.02 * len(old)  # the old demonstrations are not forgotten


def test_default_ridge_is_the_benchmark_setting():
    assert ClosedLoopDMP().ridge == 1e-2


def test_save_load_round_trip(cldmp, tmp_path):
    m2 = lfdkit.load(cldmp.save(tmp_path / "cl.npz"))
    assert isinstance(m2, ClosedLoopDMP)
    x0 = np.array([1.0, 0.1])
    np.testing.assert_array_equal(m2.rollout(x0, np.zeros(2), n_steps=50).x, cldmp.rollout(x0, np.zeros(2), n_steps=50).x)


def test_algorithm2_selects_the_best_network():
    demos = _curved_demos(3)
    sel = select_network(demos, hidden_sizes=(2, 4), n_init=2, stiffness=25.0, n_jobs=1, rng=0, progress=False,
                         cutoff_hz=None, max_iter=30)
    assert sel.errors.shape == (2, 2)
    assert sel.model.n_hidden == sel.hidden_sizes[sel.best[0]]
    assert sel.model.training_error(demos) == pytest.approx(sel.errors.min())


def test_bad_input_is_rejected(cldmp):
    demos = _curved_demos(1)
    with pytest.raises(ValueError, match="too few demonstrations"):
        ClosedLoopDMP(n_hidden=200, stiffness=25.0, cutoff_hz=None).fit(demos)
    with pytest.raises(ValueError, match=r"x0 must have shape \(n, 2\)"):
        cldmp.rollout(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="goal must have shape"):
        cldmp.rollout(np.zeros(2), np.zeros(3))
    t = np.r_[np.linspace(0, 0.5, 30), np.linspace(0.6, 1.0, 5)]
    bad = DemoSet((Demonstration(t=t, x=np.c_[t, t**2]),))
    with pytest.raises(ValueError, match="uniformly sampled"):
        ClosedLoopDMP(n_hidden=2, stiffness=25.0).fit(bad)


def test_shaping_removes_the_rest_equilibria_and_matches_the_rollout_kernel():
    from lfdkit.dmp.shaping import shape_forcing

    rng = np.random.default_rng(3)
    E, F = rng.normal(size=(50, 2)), 3.0 * rng.normal(size=(50, 2))
    G = shape_forcing(F, E, np.zeros_like(E), fade_radius=0.5, clamp_alpha=0.9, rest_speed=1.0)
    # at rest the spring term e + f always points toward the goal: the goal is the only equilibrium
    assert np.all(np.sum((E + G) * E, axis=1) >= 0.1 * np.sum(E * E, axis=1) - 1e-12)
    np.testing.assert_allclose(shape_forcing(F, np.zeros((1, 2)) + 0 * F[:1], np.zeros((1, 2)), 0.5, 0.9, 1.0), 0.0)
    m = ClosedLoopDMP(n_hidden=4, stiffness=25.0, cutoff_hz=None, max_iter=20, rng=0).fit(_curved_demos(3))
    res = m.rollout(np.array([0.9, 0.2]), np.zeros(2), xdot0=np.array([0.1, -0.3]), n_steps=40)
    np.testing.assert_allclose(m.acceleration(res.x[0], res.xdot[0], np.zeros(2)), res.xddot[0], atol=1e-9)


def test_lasa_trained_cldmp_reaches_the_goal_from_the_demo_starts():
    from lfdkit.datasets import load_lasa
    from lfdkit.eval.lasa_protocol import dsopt_split

    train, _ = dsopt_split(load_lasa("Angle"))
    train = train.subsample(2)
    kw = dict(n_hidden=10, stiffness=10.0, cutoff_hz=None, subsample=4, max_iter=100, rng=0)
    starts = np.stack([d.x[0] for d in train])
    v0 = np.stack([d.xdot[0] for d in train])
    X = train.stacked("x")
    tol = 0.01 * float((X.max(axis=0) - X.min(axis=0)).max())  # 1 % of the workspace (mm)
    m = ClosedLoopDMP(**kw).fit(train)
    for xdot0 in (v0, None):  # with the demos' start velocities and at rest
        res = m.rollout(starts, np.zeros(2), xdot0=xdot0, dt=0.01, n_steps=3000)
        assert np.all(final_distance(res) < tol)
    assert m.training_error(train) / len(train) < 5.0  # mm, the fit to the demonstrations is kept
    plain = ClosedLoopDMP(goal_fade=None, rest_clamp=None, **kw).fit(train)
    assert final_distance(plain.rollout(starts, np.zeros(2), xdot0=v0, dt=0.01, n_steps=3000)).max() > tol
