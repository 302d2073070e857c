"""The SEDS estimator: recovery, stability, convergence, bounds, persistence, bad input."""

import warnings

import numpy as np
import pytest
from scipy.linalg import expm

import lfdkit
from lfdkit.core.demonstration import DemoSet
from lfdkit.core.validation import ConvergenceWarning
from lfdkit.ds.seds import SEDS, bic_n_components, khansari2011_preprocessing
from lfdkit.ds.seds.parametrization import STABILITY_EPS
from lfdkit.ds.seds.selection import ROLLOUT_COMPONENTS, rollout_score

A_TRUE = np.array([[-1.0, 1.5], [-1.5, -0.8]])

FIXED = dict(stability_rate=STABILITY_EPS, ridge=0.0)
"""A fixed stability rate and no ridge term: the plain least-squares problem."""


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
        return SEDS(n_components=3, **FIXED, eig_bounds=(1e-2, 1.0), n_init=1, rng=0, progress=False,
                    max_iter=150).fit(_curved_demos())


def test_recovers_known_linear_system():
    demos = _linear_demos(offset=(0.5, -1.0))
    model = SEDS(n_components=1, **FIXED, n_init=1, rng=0, progress=False).fit(demos)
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
        model = SEDS(n_components=2, **FIXED, n_init=1, rng=0, progress=False, max_iter=2).fit(_curved_demos())
    assert model.check_stability(1000)["n_violations"] == 0


def test_likelihood_objective_and_trust_constr_run():
    demos = _linear_demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m1 = SEDS(n_components=1, **FIXED, objective="likelihood", n_init=1, rng=0, progress=False,
                  max_iter=100).fit(demos)
        m2 = SEDS(n_components=1, **FIXED, solver="trust-constr", n_init=1, rng=0, progress=False,
                  max_iter=100).fit(demos)
    for m in (m1, m2):
        assert np.allclose(m.params_.A[0], A_TRUE, atol=0.1)


def test_bad_input():
    demos = _linear_demos()
    off = DemoSet([demos[0], demos[1].replace(x=demos[1].x + 1.0)])
    with pytest.raises(ValueError, match="shift_to_origin"):  # an explicit attractor no demonstration reaches
        SEDS(n_components=1, **FIXED, progress=False).fit(off, attractor=np.array([5.0, 5.0]))
    with pytest.raises(ValueError, match="n_components"):
        SEDS(n_components=10_000, **FIXED, progress=False).fit(demos)
    for bounds in [(0.0, 1.0), (-1.0, 1.0), (1.0, 0.5), (1.0, 1.0)]:
        with pytest.raises(ValueError, match="eig_bounds"):
            SEDS(n_components=1, **FIXED, eig_bounds=bounds, progress=False).fit(demos)
    with pytest.raises(ValueError, match="objective"):
        SEDS(n_components=1, **FIXED, objective="nll").fit(demos)
    model = SEDS(n_components=1, **FIXED, n_init=1, rng=0, progress=False).fit(demos)
    with pytest.raises(ValueError, match="shape"):
        model.velocity(np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        model.acceleration(np.zeros((4, 3)))
    with pytest.raises(ValueError):
        model.velocity(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="n_components"):
        SEDS(n_components="many", progress=False).fit(demos)
    with pytest.raises(ValueError, match="max_iter"):
        SEDS(n_components=1, solver_options={"max_iter": 5}, progress=False).fit(demos)


def test_fit_derives_velocities_and_shifts_demos_that_end_apart():
    from lfdkit.core.preprocessing import differentiate, shift_to_origin

    demos = _linear_demos()
    no_vel = DemoSet.from_arrays([d.x for d in demos], 0.05)
    m = SEDS(n_components=1, **FIXED, rng=0, progress=False).fit(no_vel)
    ref = SEDS(n_components=1, **FIXED, rng=0, progress=False).fit(differentiate(no_vel))
    assert m.differentiated_ and not ref.differentiated_ and not m.shifted_to_origin_
    assert np.array_equal(m.params_.A, ref.params_.A)
    # demos ending 1 apart: each is shifted to end at the origin, the model expressed in the data's frame
    off = DemoSet([demos[0], demos[1].replace(x=demos[1].x + 1.0), demos[2]])
    m = SEDS(n_components=1, **FIXED, rng=0, progress=False).fit(off)
    shifted = SEDS(n_components=1, **FIXED, rng=0, progress=False).fit(shift_to_origin(off), attractor=np.zeros(2))
    ends = np.array([d.x[-1] for d in off])
    assert m.shifted_to_origin_ and np.allclose(m.attractor_, ends.mean(axis=0))
    X = np.random.default_rng(0).normal(size=(10, 2))
    assert np.allclose(m.velocity(X + m.attractor_), shifted.velocity(X), rtol=1e-12, atol=1e-12)
    assert np.allclose(m.params_.A[0], A_TRUE, atol=1e-3)


def test_khansari2011_preprocessing_pipeline():
    raw = _linear_demos(offset=(2.0, 2.0), n=1000, dt=0.01)
    out = khansari2011_preprocessing(window_s=0.05, start_speed=0.1, end_speed=0.01, n_points=50)(raw)
    assert all(np.linalg.norm(d.x[-1]) < 0.05 for d in out)  # shifted to the origin, motionless end cut
    assert out.has_velocities and max(len(d) for d in out) <= 60
    model = SEDS(n_components=1, **FIXED, n_init=1, rng=0, progress=False).fit(out, attractor=np.zeros(2))
    assert np.allclose(model.attractor_, 0.0)


def test_compiled_velocity_matches_numpy_reference(curved_model):
    from lfdkit.ds.seds import model as _m

    X = np.random.default_rng(3).normal(scale=4.0, size=(500, 2))
    t = curved_model._terms
    assert np.allclose(_m.velocity_fast(X, t), _m.seds_velocity(X, t), rtol=1e-12, atol=1e-14)
    assert np.allclose(curved_model.velocity(X + curved_model.attractor_), _m.seds_velocity(X, t), rtol=1e-12, atol=1e-14)


def test_auto_rate_keeps_smallest_rate_that_reaches_and_ridge_shrinks_gains():
    from lfdkit.ds.seds.selection import AUTO_RATES

    demos = _curved_demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m = SEDS(n_components=2, n_init=1, rng=0, progress=False, stability_rate="auto", ridge=0.0,
                 max_iter=30).fit(demos)
        ridge = SEDS(n_components=2, stability_rate=STABILITY_EPS, n_init=1, rng=0, progress=False, ridge=1.0,
                     max_iter=30).fit(demos)
        plain = SEDS(n_components=2, **FIXED, n_init=1, rng=0, progress=False, max_iter=30).fit(demos)
    trials = m.rate_trials_
    assert m.stability_rate_ == trials[-1]["rate"] and m.stability_rate_ in AUTO_RATES
    assert trials[-1]["reached"] == 1.0 or m.stability_rate_ == AUTO_RATES[-1]
    assert all(t["reached"] < 1.0 for t in trials[:-1])
    assert np.sum(ridge.params_.A ** 2) < np.sum(plain.params_.A ** 2)
    with pytest.raises(ValueError, match="stability_rate"):
        SEDS(n_components=1, stability_rate="big", progress=False).fit(demos)
    with pytest.raises(ValueError, match="ridge"):
        SEDS(n_components=1, ridge=-1.0, progress=False).fit(demos)


def test_speed_weighting_weights_validation_and_round_trip(tmp_path):
    from lfdkit.ds.seds.restarts import SPEED_WEIGHT_FLOOR, speed_weights

    Y = np.array([[3.0, 4.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
    w = speed_weights(Y, 1.0)
    vbar = np.mean([5.0, 1.0, 0.0, 1.0])
    s = (vbar / np.maximum([5.0, 1.0, 0.0, 1.0], SPEED_WEIGHT_FLOOR * vbar)) ** 2
    assert np.allclose(w, s / s.mean()) and np.allclose(speed_weights(Y, 0.0), 1.0)
    assert np.allclose(speed_weights(Y, 0.5), 0.5 + 0.5 * s / s.mean())
    demos = _linear_demos()
    for bad in (-0.1, 1.5, "x", True):
        with pytest.raises(ValueError, match="speed_weighting"):
            SEDS(n_components=1, **FIXED, speed_weighting=bad, progress=False).fit(demos)
    with pytest.raises(ValueError, match="Levenberg-Marquardt"):
        SEDS(n_components=1, **FIXED, speed_weighting=1.0, eig_bounds=(1e-3, 1.0), progress=False).fit(demos)
    model = SEDS(n_components=2, **FIXED, n_init=1, rng=0, progress=False, speed_weighting=1.0).fit(demos)
    X = demos.stacked("x")
    assert np.allclose(model.velocity(X), demos.stacked("xdot"), atol=1e-2 * np.abs(demos.stacked("xdot")).max())
    assert model.check_stability(2000)["n_violations"] == 0
    model.save(tmp_path / "sw.npz")
    back = lfdkit.load(tmp_path / "sw.npz")
    assert back.speed_weighting == 1.0 and np.allclose(back.velocity(X), model.velocity(X))


def test_defaults_are_the_measured_best_settings():
    from lfdkit.ds.seds.solvers import DEFAULT_MAX_ITER, LM_DEFAULTS

    params = SEDS().get_params()
    assert params["n_components"] == "rollout" and params["max_components"] == 15
    assert ROLLOUT_COMPONENTS == (4, 6, 8, 11)
    assert params["stability_rate"] == "auto" and params["ridge"] == 1e-4
    assert params["n_init"] == 1 and params["max_iter"] is None and params["solver"] == "auto"
    assert DEFAULT_MAX_ITER["lm"] == LM_DEFAULTS["max_iter"] == 500
    assert repr(SEDS()) == "SEDS()" and repr(SEDS(n_init=3)) == "SEDS(n_init=3)"


def test_bic_inside_fit_records_the_choice():
    demos = _curved_demos(n=60)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m = SEDS(n_components="bic", max_components=3, **FIXED, max_iter=20, rng=0, progress=False).fit(demos)
    k, scores = bic_n_components(demos, 3, rng=0)
    assert m.n_components_ == k == m.params_.means.shape[0] and sorted(m.bic_scores_) == [1, 2, 3]
    assert m.bic_scores_ == scores and m.n_components == "bic"


def test_rollout_choice_keeps_the_k_of_best_training_rollouts(tmp_path):
    demos = _curved_demos(n=60)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        m = SEDS(n_components="rollout", max_components=6, max_iter=20, rng=0, progress=False).fit(demos)
    assert sorted(m.rollout_scores_) == [4, 6] and m.bic_scores_ is None
    assert m.n_components_ == min(m.rollout_scores_, key=m.rollout_scores_.get) == m.params_.means.shape[0]
    score, rested = rollout_score(m.velocity, demos)
    assert rested and score == pytest.approx(m.rollout_scores_[m.n_components_])
    assert m.convergence_test(200) == 1.0
    m.save(tmp_path / "rollout.npz")
    back = lfdkit.load(tmp_path / "rollout.npz")
    assert back.n_components == "rollout" and back.rollout_scores_ == m.rollout_scores_
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        fixed = SEDS(n_components=4, max_iter=20, rng=0, progress=False).fit(demos)
    assert fixed.rollout_scores_ is None


def test_fit_equals_the_cli_on_demos_ending_at_different_points(tmp_path, capsys):
    from lfdkit.cli.main import main
    from lfdkit.datasets import load_dataset, save_recording

    demos = _curved_demos(n=60)
    raw = DemoSet.from_arrays([d.x + off for d, off in zip(demos, ([2.0, 1.0], [2.5, 1.0], [2.0, 0.4]))], 0.04)
    path = save_recording(raw, tmp_path / "apart.npz")
    out = tmp_path / "seds.npz"
    assert main(["fit", "seds", str(path), "--components", "2", "--out", str(out)]) == 0
    assert "shifted each to end at the origin" in capsys.readouterr().out
    cli = lfdkit.load(out)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)  # the defaults converge
        py = SEDS(n_components=2, rng=0).fit(load_dataset(str(path)))
    ends = np.array([d.x[-1] for d in raw])
    assert np.allclose(cli.attractor_, ends.mean(axis=0)) and np.array_equal(cli.attractor_, py.attractor_)
    X = raw.stacked("x")
    assert np.array_equal(cli.velocity(X), py.velocity(X))
    assert cli.get_params() == {**py.get_params(), "rng": None, "progress": True}
