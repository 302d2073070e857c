"""Tests of lfdkit.eval.metrics on known answers."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.core.dtw import dtw_distance
from lfdkit.eval.metrics import (
    direction_error,
    dsopt_edot,
    dsopt_rmse,
    dtw_error,
    final_point_distance,
    mse,
    resample_uniform,
    swept_area,
)


def _velocities(n=50, d=2, seed=0):
    return np.random.default_rng(seed).normal(size=(n, d))


def test_mse_eq_4_44():
    V = _velocities()
    assert mse(V + np.array([1.0, 2.0]), V) == pytest.approx(5.0)  # |(1, 2)|^2, summed over dims
    assert mse(V, V) == 0.0
    rng = np.random.default_rng(1)
    P = V + rng.normal(size=V.shape)
    manual = sum(float((v - p) @ (v - p)) for v, p in zip(V, P)) / len(V)
    assert mse(P, V) == pytest.approx(manual)


def test_direction_error_eq_4_45():
    V = _velocities()
    assert direction_error(3.0 * V, V) == pytest.approx(0.0, abs=1e-12)  # same direction, any speed
    assert direction_error(-V, V) == pytest.approx(4.0)  # (1 - (-1))^2
    R = np.array([[0.0, -1.0], [1.0, 0.0]])
    assert direction_error(V @ R.T, V) == pytest.approx(1.0)  # orthogonal
    # eps in the denominator: a zero prediction contributes (1 - 0)^2 = 1
    P = V.copy()
    P[:10] = 0.0
    assert direction_error(P, V) == pytest.approx(10 / 50)
    # against the printed formula with an explicit eps
    rng = np.random.default_rng(2)
    P = rng.normal(size=V.shape)
    eps = 0.5
    cos = np.sum(V * P, 1) / (np.linalg.norm(V, axis=1) * np.linalg.norm(P, axis=1) + eps)
    assert direction_error(P, V, eps=eps) == pytest.approx(np.mean((1 - cos) ** 2))
    with pytest.raises(ValueError, match="eps=0 needs non-zero"):
        direction_error(np.zeros_like(V), V, eps=0.0)
    with pytest.raises(ValueError, match="eps must be finite"):
        direction_error(V, V, eps=-1.0)


def test_dsopt_rmse_and_edot():
    V = _velocities(d=2)
    assert dsopt_rmse(V + np.array([3.0, 4.0]), V) == pytest.approx(np.sqrt((9 + 16) / 2))
    # per-sample RMS, then mean over samples (not the RMS over everything)
    E = np.zeros_like(V)
    E[0] = [2.0, 0.0]
    assert dsopt_rmse(V + E, V) == pytest.approx(np.sqrt(2.0) / len(V))
    R = np.array([[0.0, -1.0], [1.0, 0.0]])
    assert dsopt_edot(2.0 * V, V) == pytest.approx(0.0, abs=1e-12)
    assert dsopt_edot(V @ R.T, V) == pytest.approx(1.0)
    assert dsopt_edot(-V, V) == pytest.approx(2.0)
    # undefined cosine (a zero velocity) contributes 0
    P = -V.copy()
    P[:25] = 0.0
    assert dsopt_edot(P, V) == pytest.approx(1.0)


@pytest.mark.parametrize("fn", [mse, direction_error, dsopt_rmse, dsopt_edot])
def test_velocity_metrics_shape_errors(fn):
    with pytest.raises(ValueError, match=r"V_pred must have shape"):
        fn(np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"V_true must have shape"):
        fn(np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match="must be finite"):
        fn(np.full((2, 2), np.nan), np.zeros((2, 2)))


def test_dtw_error_is_the_mean_over_pairs():
    rng = np.random.default_rng(3)
    reps = [rng.normal(size=(n, 2)) for n in (10, 12, 9)]
    demos = [rng.normal(size=(n, 2)) for n in (11, 8, 10)]
    expected = np.mean([dtw_distance(r, d) for r, d in zip(reps, demos)])
    assert dtw_error(reps, demos) == pytest.approx(expected)
    expected_sq = np.mean([dtw_distance(r, d, squared=True) for r, d in zip(reps, demos)])
    assert dtw_error(reps, demos, squared=True) == pytest.approx(expected_sq)
    assert dtw_error(reps[0], demos[0]) == pytest.approx(dtw_distance(reps[0], demos[0]))
    with pytest.raises(ValueError, match="pair up"):
        dtw_error(reps, demos[:2])


def test_resample_uniform():
    x = np.column_stack([np.linspace(0, 1, 7), np.linspace(0, 1, 7) ** 2])
    r = resample_uniform(x, 13)
    assert r.shape == (13, 2)
    assert np.allclose(r[[0, -1]], x[[0, -1]])
    assert np.allclose(r[::2], x)  # every second new point is an old one
    assert np.allclose(r[:, 0], np.linspace(0, 1, 13))  # linear part is exact
    with pytest.raises(ValueError, match="n_points must be an integer >= 2"):
        resample_uniform(x, 1)


def test_swept_area_known_shapes():
    s = np.linspace(0.0, 2.0, 21)
    demo = np.column_stack([s, np.zeros_like(s)])
    # parallel line at height 0.5: a 2 x 0.5 rectangle, whatever the sampling of the reproduction
    repro = np.array([[0.0, 0.5], [2.0, 0.5]])
    assert swept_area(repro, demo) == pytest.approx(1.0)
    assert swept_area(demo, demo) == pytest.approx(0.0, abs=1e-15)
    # a wedge: the reproduction goes from (0, 0) to (2, 1); the area is the triangle, 1.0
    wedge = np.column_stack([s, 0.5 * s])
    assert swept_area(wedge, demo) == pytest.approx(1.0)
    # the same rectangle embedded in 3-D and rotated
    Q, _ = np.linalg.qr(np.random.default_rng(4).normal(size=(3, 3)))
    lift = lambda p: np.column_stack([p, np.zeros(len(p))]) @ Q.T  # noqa: E731
    assert swept_area(lift(repro), lift(demo), n_points=50) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="x_repro must have shape"):
        swept_area(np.zeros((5, 3)), demo)


def test_final_point_distance():
    x = np.array([[5.0, 5.0], [3.0, 4.0]])
    assert final_point_distance(x, [0.0, 0.0]) == pytest.approx(5.0)
    batch = np.stack([x, x + 1.0])
    assert np.allclose(final_point_distance(batch, [3.0, 4.0]), [0.0, np.sqrt(2.0)])
    with pytest.raises(ValueError, match="target must have shape"):
        final_point_distance(x, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"x must have shape \(T, D\)"):
        final_point_distance(np.zeros(3), [0.0])
