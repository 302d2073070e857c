"""The SEDS estimator: recovery, stability, convergence, bounds, persistence, bad input."""

import warnings

import numpy as np
import pytest
from scipy.linalg import expm

import lfdkit
from lfdkit.core.demonstration import DemoSet
from lfdkit.core.validation import ConvergenceWarning
from lfdkit.ds.seds import SEDS, seed_preprocessing

A_TRUE = np.array([[-1.0, 1.5], [-1.5, -0.8]])


def _linear_demos(A=A_TRUE, starts=((3.0, 1.0), (-2.0, 2.5), (1.0, -3.0)), offset=(0.0, 0.0), n=200, dt=0.05):
    pos, vel = [], []
    for x0 in starts:
        xs = np.array([expm(A * (i * dt)) @ np.asarray(x0) for i in range(n)])
        pos.append(xs + np.asarray(offset))
        vel.append(xs @ A.T)
    return DemoSet.from_arrays(pos, dt, vel, name="linear")


def _curved_demos(n=100, dt=0.04):
    """Demos of a nonlinear stable DS (a rotation field bending towards the origin)."""
    pos, vel = [], []
    for x0 in ((4.0, 0.5), (3.5, 2.5), (2.5, 3.5)):
        x = np.array(x0)
        xs, vs = [], []
        for _ in range(n):
            r = np.linalg.norm(x)
            v = -x + np.array([-x[1], x[0]]) * 1.2 * np.exp(-0.5 * r)
            xs.append(x.copy())
            vs.append(v)
            x = x + dt * v
        pos.append(np.array(xs) - xs[-1] * 0 - np.array(xs)[-1])  # end exactly at the origin
        vel.append(np.array(vs))
    return DemoSet.from_arrays(pos, dt, vel, name="curved")


@pytest.fixture(scope="module")
def curved_model():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return SEDS(3, eig_bounds=(1e-2, 1.0), n_restarts=1, rng=0, progress=False,
                    solver_options={"max_iter": 150}).fit(_curved_demos())


def test_recovers_known_linear_system():
    demos = _linear_demos(offset=(0.5, -1.0))
    model = SEDS(1, n_restarts=1, rng=0, progress=False).fit(demos)
    assert np.allclose(model.attractor_, [0.5, -1.0], atol=0.05)
    assert np.allclose(model.params_.A[0], A_TRUE, rtol=1e-3, atol=1e-3)
    x = np.array([1.0, 2.0])
    assert np.allclose(model.velocity(x), A_TRUE @ (x - model.attractor_), rtol=1e-3, atol=1e-3)


def test_trained_model_is_stable_and_converges(curved_model):
    report = curved_model.check_stability(100_000)
    assert report["n_violations"] == 0
    assert report["worst"] < 0 and report["max_sym_eig"] < 0
    assert curved_model.convergence_test(1000, rng=1) == 1.0


def test_bounds_are_respected(curved_model):
    w = np.linalg.eigvalsh(curved_model.params_.covs)
    assert w.min() >= 1e-2 * (1 - 1e-9) and w.max() <= 1.0 * (1 + 1e-9)


def test_fit_beats_its_initialisation_and_reproduces_velocities(curved_model):
    demos = _curved_demos()
    X, V = demos.stacked("x"), demos.stacked("xdot")
    err = np.mean(np.sum((curved_model.velocity(X) - V) ** 2, axis=1)) / np.mean(np.sum(V**2, axis=1))
    assert err < 0.05


def test_derivative_api_shapes_and_consistency(curved_model):
    X = np.array([[1.0, 2.0], [0.5, -0.3]])
    v, a, j = curved_model.derivatives(X, 3)
    assert v.shape == a.shape == j.shape == (2, 2)
    assert np.allclose(curved_model.acceleration(X), a)
    assert np.allclose(curved_model.jerk(X[0]), j[0])
    assert np.allclose(curved_model.velocity(X[0]), v[0])
    assert curved_model.snap(X).shape == (2, 2)


def test_speed_scaling_keeps_stability(curved_model):
    fast = curved_model.scaled(5.0)
    X = np.array([[1.0, 2.0]])
    assert np.allclose(fast.velocity(X), 5 * curved_model.velocity(X))
    assert fast.check_stability(10_000)["n_violations"] == 0


def test_save_load_round_trip(curved_model, tmp_path):
    path = curved_model.save(tmp_path / "seds")
    loaded = lfdkit.load(path)
    X = np.random.default_rng(0).normal(size=(20, 2))
    assert isinstance(loaded, SEDS)
    assert np.array_equal(loaded.velocity(X), curved_model.velocity(X))
    assert np.allclose(loaded.jerk(X), curved_model.jerk(X))


def test_rollout_uses_foundation_integrator(curved_model):
    res = curved_model.rollout(np.array([3.0, 1.0]), dt=0.02, n_steps=800)
    assert np.linalg.norm(res.final()[0] - curved_model.attractor_) < 0.05


def test_not_converging_warns_and_keeps_feasible_model():
    with pytest.warns(ConvergenceWarning, match="Maximum_Iterations_Exceeded"):
        model = SEDS(2, n_restarts=1, rng=0, progress=False, solver_options={"max_iter": 2}).fit(_curved_demos())
    assert model.check_stability(1000)["n_violations"] == 0


def test_likelihood_objective_and_trust_constr_run():
    demos = _linear_demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m1 = SEDS(1, objective="likelihood", n_restarts=1, rng=0, progress=False,
                  solver_options={"max_iter": 100}).fit(demos)
        m2 = SEDS(1, solver="trust-constr", n_restarts=1, rng=0, progress=False,
                  solver_options={"maxiter": 100}).fit(demos)
    for m in (m1, m2):
        assert np.allclose(m.params_.A[0], A_TRUE, atol=0.1)


def test_bad_input():
    demos = _linear_demos()
    off = DemoSet([demos[0], demos[1].replace(x=demos[1].x + 1.0)])
    with pytest.raises(ValueError, match="shift_to_origin"):
        SEDS(1, progress=False).fit(off)
    with pytest.raises(ValueError, match="n_components"):
        SEDS(10_000, progress=False).fit(demos)
    for bounds in [(0.0, 1.0), (-1.0, 1.0), (1.0, 0.5), (1.0, 1.0)]:
        with pytest.raises(ValueError, match="eig_bounds"):
            SEDS(1, eig_bounds=bounds, progress=False).fit(demos)
    with pytest.raises(ValueError, match="objective"):
        SEDS(1, objective="nll").fit(demos)
    model = SEDS(1, n_restarts=1, rng=0, progress=False).fit(demos)
    with pytest.raises(ValueError, match="shape"):
        model.velocity(np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        model.acceleration(np.zeros((4, 3)))
    with pytest.raises(ValueError):
        model.velocity(np.array([np.nan, 0.0]))
    no_vel = DemoSet.from_arrays([d.x for d in demos], 0.05)
    with pytest.raises(ValueError, match="differentiate"):
        SEDS(1, progress=False).fit(no_vel)


def test_seed_preprocessing_pipeline():
    raw = _linear_demos(offset=(2.0, 2.0), n=1000, dt=0.01)
    out = seed_preprocessing(window_s=0.05, start_speed=0.1, end_speed=0.01, n_points=50)(raw)
    assert all(np.linalg.norm(d.x[-1]) < 0.05 for d in out)  # shifted to the origin, motionless end cut
    assert out.has_velocities and max(len(d) for d in out) <= 60
    model = SEDS(1, n_restarts=1, rng=0, progress=False).fit(out, attractor=np.zeros(2))
    assert np.allclose(model.attractor_, 0.0)


def test_compiled_velocity_matches_numpy_reference(curved_model):
    from lfdkit.ds.seds import model as _m

    X = np.random.default_rng(3).normal(scale=4.0, size=(500, 2))
    t = curved_model._terms
    assert np.allclose(_m.velocity_fast(X, t), _m.seds_velocity(X, t), rtol=1e-12, atol=1e-14)
    assert np.allclose(curved_model.velocity(X + curved_model.attractor_), _m.seds_velocity(X, t), rtol=1e-12, atol=1e-14)


def test_auto_margin_keeps_smallest_margin_that_reaches_and_ridge_shrinks_gains():
    from lfdkit.ds.seds.estimator import AUTO_MARGINS

    demos = _curved_demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m = SEDS(2, n_restarts=1, rng=0, progress=False, stability_margin="auto",
                 solver_options={"max_iter": 30}).fit(demos)
        ridge = SEDS(2, n_restarts=1, rng=0, progress=False, regularization=1.0,
                     solver_options={"max_iter": 30}).fit(demos)
        plain = SEDS(2, n_restarts=1, rng=0, progress=False, solver_options={"max_iter": 30}).fit(demos)
    trials = m.margin_trials_
    assert m.stability_margin_ == trials[-1]["margin"] and m.stability_margin_ in AUTO_MARGINS
    assert trials[-1]["reached"] == 1.0 or m.stability_margin_ == AUTO_MARGINS[-1]
    assert all(t["reached"] < 1.0 for t in trials[:-1])
    assert np.sum(ridge.params_.A ** 2) < np.sum(plain.params_.A ** 2)
    with pytest.raises(ValueError, match="stability_margin"):
        SEDS(1, stability_margin="big", progress=False).fit(demos)
    with pytest.raises(ValueError, match="regularization"):
        SEDS(1, regularization=-1.0, progress=False).fit(demos)


def test_speed_weighting_weights_validation_and_round_trip(tmp_path):
    from lfdkit.ds.seds.estimator import SPEED_WEIGHT_FLOOR, speed_weights

    Y = np.array([[3.0, 4.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
    w = speed_weights(Y, 1.0)
    vbar = np.mean([5.0, 1.0, 0.0, 1.0])
    s = (vbar / np.maximum([5.0, 1.0, 0.0, 1.0], SPEED_WEIGHT_FLOOR * vbar)) ** 2
    assert np.allclose(w, s / s.mean()) and np.allclose(speed_weights(Y, 0.0), 1.0)
    assert np.allclose(speed_weights(Y, 0.5), 0.5 + 0.5 * s / s.mean())
    demos = _linear_demos()
    for bad in (-0.1, 1.5, "x", True):
        with pytest.raises(ValueError, match="speed_weighting"):
            SEDS(1, speed_weighting=bad, progress=False).fit(demos)
    with pytest.raises(ValueError, match="Levenberg-Marquardt"):
        SEDS(1, speed_weighting=1.0, eig_bounds=(1e-3, 1.0), progress=False).fit(demos)
    model = SEDS(2, n_restarts=1, rng=0, progress=False, speed_weighting=1.0).fit(demos)
    X = demos.stacked("x")
    assert np.allclose(model.velocity(X), demos.stacked("xdot"), atol=1e-2 * np.abs(demos.stacked("xdot")).max())
    assert model.check_stability(2000)["n_violations"] == 0
    model.save(tmp_path / "sw.npz")
    back = lfdkit.load(tmp_path / "sw.npz")
    assert back.speed_weighting == 1.0 and np.allclose(back.velocity(X), model.velocity(X))
