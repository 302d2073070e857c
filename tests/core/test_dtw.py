"""Tests of lfdkit.core.dtw against a slow pure-Python reference."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from lfdkit.core.dtw import dtw_distance, dtw_path


def _reference(a, b, window=None, squared=False):
    """Textbook DTW on the full matrix (pure Python): (distance, accumulated matrix)."""
    n, m = len(a), len(b)
    w = max(n, m) if window is None else max(window, abs(n - m))
    C = [[math.inf] * (m + 1) for _ in range(n + 1)]
    C[0][0] = 0.0
    for i in range(1, n + 1):
        for j in range(max(1, i - w), min(m, i + w) + 1):
            d2 = sum((p - q) ** 2 for p, q in zip(a[i - 1], b[j - 1]))
            c = d2 if squared else math.sqrt(d2)
            C[i][j] = c + min(C[i - 1][j - 1], C[i - 1][j], C[i][j - 1])
    total = C[n][m]
    return (math.sqrt(total) if squared else total), C


def _path_cost(a, b, path, squared=False):
    d2 = np.sum((a[path[:, 0]] - b[path[:, 1]]) ** 2, axis=1)
    return float(np.sqrt(d2.sum())) if squared else float(np.sqrt(d2).sum())


def _assert_valid_path(path, n, m, window=None):
    assert path.dtype == np.int64 and path.shape[1] == 2
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert np.all((steps >= 0) & (steps <= 1)) and np.all(steps.sum(axis=1) >= 1)
    if window is not None:
        assert np.all(np.abs(path[:, 0] - path[:, 1]) <= max(window, abs(n - m)))


def test_matches_reference_on_random_inputs():
    rng = np.random.default_rng(0)
    for trial in range(60):
        n, m = rng.integers(1, 14, size=2)
        d = int(rng.integers(1, 4))
        a, b = rng.normal(size=(n, d)), rng.normal(size=(m, d))
        window = None if trial % 3 == 0 else int(rng.integers(0, 6))
        for squared in (False, True):
            ref, _ = _reference(a.tolist(), b.tolist(), window, squared)
            got = dtw_distance(a, b, window=window, squared=squared)
            assert got == pytest.approx(ref, rel=1e-12, abs=1e-12), (trial, n, m, window, squared)
            path, dist = dtw_path(a, b, window=window, squared=squared)
            assert dist == pytest.approx(ref, rel=1e-12, abs=1e-12)
            _assert_valid_path(path, n, m, window)
            # the returned path attains the optimal cost
            assert _path_cost(a, b, path, squared) == pytest.approx(ref, rel=1e-10, abs=1e-12)


def test_unconstrained_kernel_odd_and_even_lengths_large():
    rng = np.random.default_rng(1)
    for n, m in [(40, 41), (41, 40), (1, 30), (30, 1), (33, 33)]:
        a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
        ref, _ = _reference(a.tolist(), b.tolist())
        assert dtw_distance(a, b) == pytest.approx(ref, rel=1e-12)
        # the banded kernel with a band covering everything agrees
        assert dtw_distance(a, b, window=max(n, m) - 1) == pytest.approx(ref, rel=1e-12)


def test_known_answers():
    a = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    # a time-warped copy (samples repeated) is at distance 0, the path matches each repeat
    b = a[[0, 0, 1, 2, 2, 2]]
    assert dtw_distance(a, b) == 0.0
    path, dist = dtw_path(a, b)
    assert dist == 0.0
    assert np.array_equal(a[path[:, 0]], b[path[:, 1]])
    # identical sequences: the diagonal path
    path, _ = dtw_path(a, a)
    assert np.array_equal(path, np.column_stack([np.arange(3), np.arange(3)]))
    # window 0 on equal lengths: the sum of point-wise distances (no warping)
    rng = np.random.default_rng(2)
    x, y = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    assert dtw_distance(x, y, window=0) == pytest.approx(np.linalg.norm(x - y, axis=1).sum(), rel=1e-12)
    assert dtw_distance(x, y, window=0, squared=True) == pytest.approx(np.linalg.norm(x - y), rel=1e-12)
    # a constant offset h between constant signals: sum of h over max(n, m) cells
    assert dtw_distance(np.zeros((5, 2)), np.full((8, 2), [3.0, 4.0])) == pytest.approx(8 * 5.0)


def test_one_dimensional_input_and_symmetry():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=15), rng.normal(size=11)
    assert dtw_distance(a, b) == pytest.approx(dtw_distance(a[:, None], b[:, None]))
    assert dtw_distance(a, b) == pytest.approx(dtw_distance(b, a))


def test_window_narrows_the_search():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(30, 2)), rng.normal(size=(30, 2))
    free = dtw_distance(a, b)
    banded = [dtw_distance(a, b, window=w) for w in (0, 2, 5, 29)]
    assert all(x >= y - 1e-12 for x, y in zip(banded, banded[1:]))  # wider band, lower cost
    assert banded[-1] == pytest.approx(free)
    assert banded[0] > free


@pytest.mark.parametrize(
    ("a", "b", "kwargs", "match"),
    [
        (np.zeros((3, 2)), np.zeros((3, 3)), {}, "same number of dimensions"),
        (np.zeros((0, 2)), np.zeros((3, 2)), {}, "at least 1 samples"),
        (np.array([[0.0, np.nan]]), np.zeros((3, 2)), {}, "must be finite"),
        (np.zeros((3, 2)), np.zeros((3, 2)), {"window": -1}, "window must be None or an integer"),
        (np.zeros((3, 2)), np.zeros((3, 2)), {"window": 1.5}, "window must be None or an integer"),
        (np.zeros((2, 2, 2)), np.zeros((3, 2)), {}, "must have shape"),
    ],
)
def test_bad_inputs_raise(a, b, kwargs, match):
    with pytest.raises(ValueError, match=match):
        dtw_distance(a, b, **kwargs)
    with pytest.raises(ValueError, match=match):
        dtw_path(a, b, **kwargs)


def test_bench_plugin_small(capsys):
    from lfdkit.bench import dtw as bench

    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    args = parser.parse_args(["--n-samples", "60", "--repeats", "3"])
    record = bench.run(args)
    assert {"numba_s", "python_s", "ratio"} <= record.keys()
    assert record["numba_s"] > 0 and record["python_s"] > 0
    assert record["ratio"] == pytest.approx(record["python_s"] / record["numba_s"])
    a, b = bench._trajectories(60, np.random.default_rng(0))
    assert record["distance"] == pytest.approx(bench._dtw_python(a.tolist(), b.tolist()), rel=1e-12)
    assert "speed-up" in capsys.readouterr().out
