"""Tests of the LASA dsopt protocol (lfdkit.eval.lasa_protocol)."""

import numpy as np
import pytest
from scipy.interpolate import NearestNDInterpolator

from lfdkit.core import DemoSet
from lfdkit.datasets import load_lasa
from lfdkit.core.dtw import dtw_distance
from lfdkit.eval.lasa_protocol import converged_fraction, dsopt_rollouts, dsopt_split, evaluate_dsopt


def linear_ds(X):
    return -1.5 * X


def dsopt_simulation(f, X0, dt=0.01, i_max=3000, tol=0.1):
    """Transcription of the ds-opt Simulation loop, all starts together.

    xd_i = f(x_i) for every start; stop once the last 4 velocities of every
    start are below tol in every component; else x_{i+1} = x_i + dt xd_i.
    Returns the states at which the velocity was evaluated, (n_starts, n, D).
    """
    xs, xds = [np.asarray(X0, float)], []
    for _ in range(i_max + 1):
        xds.append(f(xs[-1]))
        if len(xds) >= 4 and np.all(np.abs(np.array(xds[-4:])) < tol):
            break
        if len(xs) == i_max + 1:
            break
        xs.append(xs[-1] + dt * xds[-1])
    return np.stack(xs, axis=1)


@pytest.fixture(scope="module")
def angle_split():
    return dsopt_split(load_lasa("Angle"))


def test_split_keeps_demos_1_to_4_and_5_to_7_every_second_sample(angle_split):
    train, test = angle_split
    ds = load_lasa("Angle")
    assert len(train) == 4 and len(test) == 3
    assert all(d.n_samples == 500 for d in (*train, *test))
    np.testing.assert_array_equal(train[3].x, ds[3].x[::2])
    np.testing.assert_array_equal(test[0].xdot, ds[4].xdot[::2])
    assert train.dt == pytest.approx(2 * ds.dt)


def test_oracle_velocities_give_zero_rmse_and_edot(angle_split):
    train, test = angle_split
    X = np.vstack([train.stacked("x"), test.stacked("x")])
    V = np.vstack([train.stacked("xdot"), test.stacked("xdot")])
    oracle = NearestNDInterpolator(X, V)
    out = evaluate_dsopt(lambda x: oracle(x), train, test)
    for key in ("rmse_train", "rmse_test", "edot_train", "edot_test"):
        assert out[key] == pytest.approx(0.0, abs=1e-12), key
    assert np.isfinite(out["dtwd_test"]) and np.isfinite(out["dtwd_train"])


def test_linear_ds_scores_match_independent_computation(angle_split):
    train, test = angle_split
    out = evaluate_dsopt(linear_ds, train, test)
    assert set(out) >= {"rmse_test", "edot_test", "dtwd_test", "rmse_train", "edot_train", "dtwd_train"}
    for label, demos in (("train", train), ("test", test)):
        X, V = demos.stacked("x"), demos.stacked("xdot")
        P = linear_ds(X)
        rmse = np.mean(np.sqrt(np.mean((P - V) ** 2, axis=1)))
        cos = np.sum(P * V, axis=1) / np.maximum(np.linalg.norm(P, axis=1) * np.linalg.norm(V, axis=1), 1e-300)
        cos[np.linalg.norm(V, axis=1) == 0] = 1.0
        assert out[f"rmse_{label}"] == pytest.approx(rmse, rel=1e-12)
        assert out[f"edot_{label}"] == pytest.approx(np.mean(np.abs(1 - cos)), rel=1e-9)

        # DTWD: rollouts started at the 20th sample, stopped together, against the whole demo
        sims = dsopt_simulation(linear_ds, np.stack([d.x[19] for d in demos]))
        expected = [dtw_distance(sim, d.x) for sim, d in zip(sims, demos)]
        np.testing.assert_allclose(out[f"dtwd_{label}_per_demo"], expected, rtol=1e-10)
        assert out[f"dtwd_{label}"] == pytest.approx(np.mean(expected), rel=1e-12)
        assert out[f"rollouts_stopped_{label}"]
        assert out[f"rollout_steps_{label}"] == sims.shape[1] - 1 < 3000


def test_rollouts_start_at_the_20th_sample(angle_split):
    _, test = angle_split
    res = dsopt_rollouts(linear_ds, test)
    np.testing.assert_array_equal(res.x[:, 0], np.stack([d.x[19] for d in test]))
    assert np.all(res.n_steps_taken == res.n_steps_taken[0])
    last4 = res.xdot[:, res.n_steps_taken[0] - 3 : res.n_steps_taken[0] + 1]
    assert np.all(np.abs(last4) < 0.1)


def test_protocol_input_errors(angle_split):
    train, test = angle_split
    no_vel = train.map(lambda d: d.replace(xdot=None))
    with pytest.raises(ValueError, match="train set has no velocities"):
        evaluate_dsopt(linear_ds, no_vel, test)
    with pytest.raises(ValueError, match="needs 7 demonstrations"):
        dsopt_split(load_lasa("Angle").select(range(5)))
    with pytest.raises(ValueError, match="velocity_fn must return shape"):
        evaluate_dsopt(lambda x: x[:, :1], train, test)
    with pytest.raises(ValueError, match="velocity_fn must be callable"):
        evaluate_dsopt(3.0, train, test)


def _square_demos():
    """Two straight demos to the origin spanning the box [-1, 1]^2, dt = 0.1, 2 s each."""
    s = np.linspace(1.0, 0.0, 21)[:, None]
    return DemoSet.from_arrays([s * [-1.0, 1.0], s * [1.0, -1.0]], dt=0.1, name="square")


def test_converged_fraction_matches_the_basin_area():
    demos = _square_demos()

    def half_plane(X):  # converges to 0 where x1 < 0.75, stalls elsewhere
        V = -X
        V[X[:, 0] >= 0.75] = 0.0
        return V

    n = 400
    sigma = np.sqrt(0.25 * 0.75 / n)
    # box enlarged by 50 %: x1 in [-1.5, 1.5] -> basin fraction 2.25 / 3 = 0.75
    frac = converged_fraction(half_plane, demos, n_starts=n, rng=0, progress=False)
    assert abs(frac - 0.75) < 4 * sigma
    # no enlargement: x1 in [-1, 1] -> 1.75 / 2 = 0.875
    frac0 = converged_fraction(half_plane, demos, n_starts=n, rng=0, enlarge=0.0, progress=False)
    assert abs(frac0 - 0.875) < 4 * sigma
    assert converged_fraction(lambda X: -X, demos, n_starts=100, rng=1, progress=False) == 1.0
    assert converged_fraction(lambda X: X, demos, n_starts=100, rng=1, progress=False) == 0.0


def test_rollout_only_protocol_matches_the_velocity_protocol_on_a_first_order_system():
    """Driving the rollout-only variant with Euler steps of a velocity field reproduces the DTWD exactly."""
    from lfdkit.datasets import load_lasa
    from lfdkit.eval.lasa_protocol import dsopt_split, evaluate_dsopt, evaluate_dsopt_rollouts

    train, test = dsopt_split(load_lasa("Sine"))

    def field(X):
        return -1.5 * X

    def euler(x0, v0, dt, n_steps):
        X = np.empty((len(x0), n_steps + 1, x0.shape[1]))
        X[:, 0] = x0
        for i in range(n_steps):
            X[:, i + 1] = X[:, i] + dt * field(X[:, i])
        return X

    a = evaluate_dsopt_rollouts(euler, train, test)
    b = evaluate_dsopt(field, train, test)
    for key in ("dtwd_test", "dtwd_train", "rollout_steps_test"):
        assert a[key] == pytest.approx(b[key], rel=1e-12)
    assert np.isnan(a["rmse_test"]) and np.isnan(a["edot_train"])
    with pytest.raises(ValueError, match="must return shape"):
        evaluate_dsopt_rollouts(lambda x0, v0, dt, n: x0, train, test)
