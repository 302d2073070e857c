"""Ridge (weight decay) and early stopping in LM, the safety envelope of the closed-loop DMP."""

import numpy as np
import pytest

import lfdkit
from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.dmp import ClosedLoopDMP, levenberg_marquardt
from lfdkit.dmp.shaping import envelope_factor


def _linear_problem(seed=0):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(40, 5))
    b = A @ rng.normal(size=5) + rng.normal(0, 0.3, 40)
    return A, b


def test_ridge_converges_to_the_ridge_solution():
    A, b = _linear_problem()
    lam = 3.0
    res = levenberg_marquardt(lambda th: (A @ th - b, A), np.zeros(5), max_iter=200, ridge=lam, rel_tol=1e-15)
    ridge = np.linalg.solve(A.T @ A + lam * np.eye(5), A.T @ b)
    np.testing.assert_allclose(res.theta, ridge, atol=1e-8)
    r = A @ ridge - b
    assert res.loss == pytest.approx(0.5 * r @ r + 0.5 * lam * ridge @ ridge, rel=1e-10)


def test_early_stopping_returns_the_best_monitored_parameters():
    A, b = _linear_problem()
    target = np.linalg.lstsq(A, b, rcond=None)[0] * 0.3  # the monitor prefers a point on the way
    seen = []

    def monitor(th):
        v = float(np.sum((th - target) ** 2))
        seen.append(v)
        return v

    res = levenberg_marquardt(lambda th: (A @ th - b, A), np.zeros(5), max_iter=200, mu=10.0, monitor=monitor, patience=3)
    assert res.status == "early_stop"
    assert monitor(res.theta) == pytest.approx(min(seen[:-1]))
    with pytest.raises(ValueError, match="ridge"):
        levenberg_marquardt(lambda th: (A @ th - b, A), np.zeros(5), ridge=-1.0)


def test_envelope_factor_is_one_inside_and_gaussian_outside():
    lo, hi = np.array([-1.0, -2.0]), np.array([1.0, 2.0])
    U = np.array([[0.0, 0.0], [1.0, -2.0], [2.0, 0.0], [2.0, 3.0]])
    f = envelope_factor(U, lo, hi, 0.5)
    np.testing.assert_allclose(f, [1.0, 1.0, np.exp(-0.5 * 1 / 0.25), np.exp(-0.5 * 2 / 0.25)])


def _demos(n=5, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    out = []
    for _ in range(n):
        x0 = np.array([rng.uniform(0.8, 1.2), rng.uniform(-0.3, 0.3)])
        out.append(Demonstration(t=t, x=x0[None] * (1 - s[:, None]) + np.c_[np.zeros_like(s), 0.3 * np.sin(np.pi * s)]))
    return DemoSet(tuple(out), dt=0.01)


@pytest.fixture(scope="module")
def enveloped():
    return ClosedLoopDMP(n_hidden=6, stiffness=25.0, cutoff_hz=None, max_iter=60, ridge=1e-3, envelope=0.5,
                         rng=0).fit(_demos())


def test_far_from_the_data_the_enveloped_model_is_the_spring_damper(enveloped):
    m = enveloped
    far, v = np.array([[40.0, -30.0]]), np.array([[5.0, 5.0]])
    np.testing.assert_allclose(m.acceleration(far, v, np.zeros(2)), 25.0 * (0 - far) - 10.0 * v, atol=1e-9)
    near = np.array([[1.0, 0.0]])
    assert not np.allclose(m.acceleration(near, np.zeros((1, 2)), np.zeros(2)), 25.0 * (0 - near))


def test_compiled_rollout_matches_python_euler_with_the_envelope(enveloped):
    m = enveloped
    x, v = np.array([1.5, 0.8]), np.zeros(2)  # starts outside the training box
    res = m.rollout(x, np.zeros(2), dt=0.01, n_steps=80)
    for k in range(80):
        a = m.acceleration(x[None], v[None], np.zeros(2))[0]
        x, v = x + 0.01 * v, v + 0.01 * a
    np.testing.assert_allclose(res.x[0, -1], x, atol=1e-10)


def test_regularised_model_round_trip_and_validation_split(tmp_path):
    m = ClosedLoopDMP(n_hidden=5, stiffness=25.0, cutoff_hz=None, max_iter=40, ridge=1e-2, validation_fraction=0.4,
                      input_noise=0.05, envelope=1.0, rng=1).fit(_demos(5))
    assert m.lm_status_ in ("early_stop", "max_iter", "rel_tol", "grad_tol", "mu_max")
    assert m._F.shape[0] == 3 * 101  # 2 of 5 demonstrations held out for validation
    m2 = lfdkit.load(m.save(tmp_path / "reg.npz"))
    assert m2.envelope == 1.0 and m2.ridge == 1e-2
    x0 = np.array([[1.0, 0.1], [3.0, 2.0]])
    np.testing.assert_array_equal(m2.rollout(x0, np.zeros(2), n_steps=30).x, m.rollout(x0, np.zeros(2), n_steps=30).x)
    with pytest.raises(ValueError, match="validation_fraction"):
        ClosedLoopDMP(validation_fraction=1.0).fit(_demos(2))


def test_shooting_segments_start_at_the_recorded_states_and_pad_with_the_end():
    from lfdkit.dmp import RolloutRefinement, shooting_segments
    from lfdkit.dmp.forcing import kinematics_of

    demos = _demos(2)
    kins = kinematics_of(demos, None, None)
    seg = shooting_segments(kins, 0.01, RolloutRefinement(horizon=10, stride=7, subsample=2))
    n_sub = len(kins[0].x[::2])  # 51 samples after subsampling
    starts = list(range(0, n_sub - 1, 7))
    assert seg.target.shape == (2 * len(starts), 11, 2) and seg.dt == pytest.approx(0.02)
    np.testing.assert_allclose(seg.x0[1], kins[0].x[::2][7])
    np.testing.assert_allclose(seg.xdot0[1], kins[0].xdot[::2][7])
    np.testing.assert_allclose(seg.target[1], kins[0].x[::2][7:18])
    last = seg.target[len(starts) - 1]  # starts at sample 49: two real samples, then the end held
    np.testing.assert_allclose(last[2:], np.repeat(kins[0].x[-1:], 9, axis=0))
    np.testing.assert_allclose(seg.goal, 0.0, atol=1e-12)


def test_rollout_refinement_lowers_the_shooting_error_and_round_trips(tmp_path):
    from lfdkit.dmp import RolloutRefinement, refine_network, shooting_segments
    from lfdkit.dmp.forcing import kinematics_of

    demos = _demos(5)
    kw = dict(n_hidden=6, stiffness=25.0, cutoff_hz=None, max_iter=30, rng=0)
    plain = ClosedLoopDMP(**kw).fit(demos)
    ref = RolloutRefinement(max_iter=10, horizon=30, stride=10, subsample=2)
    refined = ClosedLoopDMP(refine=ref, **kw).fit(demos)
    hist = refined.refine_loss_history_
    assert np.all(np.diff(hist) <= 1e-15) and hist[-1] < 0.7 * hist[0]  # LM only accepts descents
    # the refinement starts from the one-step network: the same segments score the plain model at hist[0]
    seg = shooting_segments(kinematics_of(demos, None, None), 0.01, ref)
    _, again = refine_network(ClosedLoopDMP(**kw).fit(demos), seg, RolloutRefinement(max_iter=1, horizon=30, stride=10,
                                                                                        subsample=2))
    assert again[0] == pytest.approx(hist[0], rel=1e-9)
    assert refined.training_error(demos) < plain.training_error(demos)
    m2 = lfdkit.load(refined.save(tmp_path / "refined.npz"))
    assert m2.refine == ref
    np.testing.assert_array_equal(m2.rollout(demos[0].x[0], np.zeros(2), n_steps=50).x,
                                  refined.rollout(demos[0].x[0], np.zeros(2), n_steps=50).x)
    refined.partial_fit(_demos(2, seed=5), max_iter=5)  # refines on the earlier and the new segments
    assert len(refined.refine_loss_history_) > len(hist)
    with pytest.raises(ValueError, match="RolloutRefinement.horizon"):
        RolloutRefinement(horizon=0)
    with pytest.raises(ValueError, match="refine must be None or a RolloutRefinement"):
        ClosedLoopDMP(refine={"horizon": 10}).fit(demos)
