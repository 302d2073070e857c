"""Validation of user input at the package boundary.

Every ``check_*`` function returns a clean ``float64`` array (a copy when the
input had to be converted) or raises :class:`ValueError` naming what was
expected and what arrived.  They are the only place where lfdkit inspects
user input; the maths below them assumes clean arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "check_array",
    "check_finite",
    "check_time",
    "check_quaternions",
    "check_positive",
    "check_rng",
    "check_indices",
    "NotFittedError",
    "check_is_fitted",
    "ConvergenceWarning",
]

QUATERNION_TOLERANCE = 1e-6
"""Largest accepted deviation of a quaternion's norm from 1."""


class NotFittedError(RuntimeError):
    """Raised when a model is used before ``fit`` was called."""


def check_array(
    x: Any,
    name: str,
    ndim: int | None = None,
    shape: tuple[int | None, ...] | None = None,
    min_rows: int | None = None,
    allow_nonfinite: bool = False,
) -> np.ndarray:
    """Convert ``x`` to a float64 array and check its shape and values.

    Parameters
    ----------
    x : array_like
        The user's input.
    name : str
        Name used in error messages.
    ndim : int, optional
        Required number of dimensions.
    shape : tuple of int or None, optional
        Required shape; ``None`` entries match any size.  Implies ``ndim``.
    min_rows : int, optional
        Minimum size of the first axis.
    allow_nonfinite : bool, default False
        Accept NaN and inf.

    Returns
    -------
    array : ndarray of float64
    """
    try:
        is_complex = np.iscomplexobj(x)
    except (TypeError, ValueError):
        is_complex = False
    if is_complex:  # np.asarray(..., float64) would silently drop the imaginary part
        raise ValueError(f"{name} must be real, got complex values")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}: {exc}") from None
    if shape is not None:
        ndim = len(shape)
    if ndim is not None and arr.ndim != ndim:
        want = _shape_str(shape if shape is not None else (None,) * ndim)
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if shape is not None:
        for axis, (want, got) in enumerate(zip(shape, arr.shape)):
            if want is not None and want != got:
                raise ValueError(
                    f"{name} must have shape {_shape_str(shape)}, got shape {arr.shape} "
                    f"(axis {axis} has size {got}, expected {want})"
                )
    if min_rows is not None and (arr.ndim == 0 or arr.shape[0] < min_rows):
        got = 0 if arr.ndim == 0 else arr.shape[0]
        raise ValueError(f"{name} needs at least {min_rows} samples, got {got}")
    if not allow_nonfinite:
        check_finite(arr, name)
    return arr


def check_finite(arr: np.ndarray, name: str) -> np.ndarray:
    """Raise ``ValueError`` if ``arr`` holds NaN or inf, saying where."""
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        n_nan = int(np.isnan(arr).sum())
        n_inf = int(bad.sum()) - n_nan
        raise ValueError(
            f"{name} must be finite, got {n_nan} NaN and {n_inf} inf values (first at index {first})"
        )
    return arr


def check_time(t: Any, name: str = "t", n_samples: int | None = None) -> np.ndarray:
    """Check a vector of time stamps: 1-D, finite, strictly increasing."""
    t = check_array(t, name, ndim=1)
    if n_samples is not None and t.shape[0] != n_samples:
        raise ValueError(f"{name} must have {n_samples} time stamps (one per sample), got {t.shape[0]}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ValueError(
            f"{name} must be strictly increasing, got {name}[{i}]={float(t[i])!r} followed by "
            f"{name}[{i + 1}]={float(t[i + 1])!r}"
        )
    return t


def check_quaternions(q: Any, name: str = "q", tol: float = QUATERNION_TOLERANCE) -> np.ndarray:
    """Check unit quaternions of shape (n, 4), scalar first (w, x, y, z)."""
    q = check_array(q, name, shape=(None, 4))
    norms = np.linalg.norm(q, axis=1)
    bad = np.abs(norms - 1.0) > tol
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{name} must hold unit quaternions (|q| = 1 within {tol:g}), got |{name}[{i}]| = {norms[i]:.9g}"
            f" ({int(bad.sum())} of {len(q)} rows are not unit)"
        )
    return q


def check_positive(value: Any, name: str, strict: bool = True) -> float:
    """Check a scalar is finite and positive (or non-negative with ``strict=False``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or (v <= 0 if strict else v < 0):
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"{name} must be finite and {rel}, got {value!r}")
    return v


def check_rng(rng: Any) -> np.random.Generator:
    """Turn ``None``, an int seed or a Generator into a Generator."""
    return np.random.default_rng(rng)


def check_indices(idx: Any, n_dims: int, name: str) -> np.ndarray:
    """Validate a sequence of distinct dimension indices in ``0..n_dims - 1``.

    Parameters
    ----------
    idx : sequence of int or ndarray of integers
    n_dims : int
        Number of dimensions D indexed into.
    name : str
        Name used in the error message.

    Returns
    -------
    indices : ndarray of intp, shape (m,)
    """
    try:
        arr = np.asarray(list(idx) if not isinstance(idx, np.ndarray) else idx)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of dimension indices, got {idx!r}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be a non-empty 1-D sequence of integers, got {idx!r}")
    if np.any(arr < 0) or np.any(arr >= n_dims):
        raise ValueError(f"{name} must hold indices in 0..{n_dims - 1}, got {arr.tolist()}")
    if np.unique(arr).size != arr.size:
        raise ValueError(f"{name} must not repeat an index, got {arr.tolist()}")
    return arr.astype(np.intp)


def check_is_fitted(model: Any, attribute: str) -> None:
    """Raise :class:`NotFittedError` when ``model`` lacks the fitted ``attribute``."""
    if getattr(model, attribute, None) is None:
        raise NotFittedError(
            f"this {type(model).__name__} is not fitted yet: call fit(...) before using it"
        )


def _shape_str(shape: tuple[int | None, ...] | None) -> str:
    if shape is None:
        return "?"
    names = iter("nmkpqr")
    parts = [str(s) if s is not None else next(names) for s in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


class ConvergenceWarning(UserWarning):
    """An iterative fit (EM, an optimizer) stopped at its iteration limit before converging."""
