"""The shared checks of lfdkit.core.validation that every model family runs on a loaded file."""

import numpy as np
import pytest

from lfdkit.core.validation import (
    check_finite_output,
    check_param,
    check_positive_array,
    check_simplex,
    check_spd,
    check_work_bytes,
)


def test_check_simplex_accepts_rounding_and_rejects_negative_or_unnormalised_weights():
    p = np.full(7, 1.0 / 7.0)  # sums to 1 only up to rounding
    np.testing.assert_array_equal(check_simplex(p, "priors"), p)
    with pytest.raises(ValueError, match=r"priors must be >= 0.*priors\[1\] = -0.1"):
        check_simplex([0.6, -0.1, 0.5], "priors")
    with pytest.raises(ValueError, match="priors must sum to 1"):
        check_simplex([0.5, 0.4], "priors")
    with pytest.raises(ValueError, match="priors must be finite"):
        check_simplex([np.nan, 1.0], "priors")
    with pytest.raises(ValueError, match="at least 1"):
        check_simplex([], "priors")
    # the default tolerance is relative to eps * K; an explicit one overrides it
    with pytest.raises(ValueError, match="sum to 1"):
        check_simplex([0.5, 0.5 + 1e-9], "priors")
    check_simplex([0.5, 0.5 + 1e-9], "priors", tol=1e-6)


def test_check_spd_names_the_matrix_and_the_condition():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(2, 3, 3, 3))
    covs = A @ A.transpose(0, 1, 3, 2) + 0.1 * np.eye(3)
    assert check_spd(covs, "covs", shape=(2, 3, 3, 3)).shape == (2, 3, 3, 3)
    bad = covs.copy()
    bad[1, 2] = np.diag([1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"covs\[1, 2\] must be symmetric positive definite.*eigenvalue -1"):
        check_spd(bad, "covs")
    asym = covs.copy()
    asym[0, 1, 0, 2] += 1.0
    with pytest.raises(ValueError, match=r"covs\[0, 1\] must be symmetric"):
        check_spd(asym, "covs")
    with pytest.raises(ValueError, match="covs must be finite"):
        check_spd(np.full((2, 2), np.nan), "covs")
    with pytest.raises(ValueError, match="square"):
        check_spd(np.eye(3)[:2], "covs")
    with pytest.raises(ValueError, match=r"^S must be symmetric positive definite"):
        check_spd(np.zeros((2, 2)), "S")  # singular: eigenvalue 0 is not > 0


def test_check_positive_array_and_check_param():
    np.testing.assert_array_equal(check_positive_array([1.0, 2.0], "K", shape=(2,)), [1.0, 2.0])
    with pytest.raises(ValueError, match=r"K must be > 0, got 0.0 at index \(1,\)"):
        check_positive_array([1.0, 0.0], "K")
    check_positive_array([0.0], "D", strict=False)
    with pytest.raises(ValueError, match="D must be >= 0"):
        check_positive_array([-1e-3], "D", strict=False)
    assert check_param({"n": 3}, "n", "int") == 3
    with pytest.raises(ValueError, match="'n' must be an integer, got True"):
        check_param({"n": True}, "n", "int")
    with pytest.raises(ValueError, match="'tau' must be > 0"):
        check_param({"tau": -1.0}, "tau", "positive", "DMP")
    with pytest.raises(ValueError, match="'tau' must be a finite number"):
        check_param({"tau": "1"}, "tau", "positive")
    with pytest.raises(ValueError, match="'tau' is missing"):
        check_param({}, "tau", "positive")
    assert check_param({}, "x", "float_or_none", default=None) is None


def test_check_finite_output_blames_the_input_row():
    X = np.array([[0.0, 1.0], [1e300, 1e300]])
    out = np.array([[1.0], [np.nan]])
    with pytest.raises(ValueError, match=r"velocity is not finite at X\[1\] = \[1.e\+300 1.e\+300\].*1 of 2"):
        check_finite_output(out, X, "X", "velocity")
    assert check_finite_output(out[:1], X[:1]) is not None


def test_check_work_bytes_names_the_figure_and_accepts_an_override():
    check_work_bytes(2**20, 2**30, "a thing")
    with pytest.raises(ValueError, match=r"a thing would take 4 GiB, over the limit of 1 GiB.*; use less"):
        check_work_bytes(4 * 2**30, 2**30, "a thing", "use less")
    check_work_bytes(1e300, float("inf"), "a thing")
    for bad in (0, -1, float("nan"), "1", True):
        with pytest.raises(ValueError, match="max_bytes must be a number > 0"):
            check_work_bytes(1, bad, "a thing")
