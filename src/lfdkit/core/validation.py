"""Validation of user input and of model files at the package boundary.

Every ``check_*`` function returns a clean ``float64`` array (a copy when the
input had to be converted) or raises :class:`ValueError` naming what was
expected and what arrived.  They are the only place where lfdkit inspects
user input; the maths below them assumes clean arrays.

The checks a model's ``from_dict`` runs on the arrays of a loaded file are here
too, so that every family states a broken file the same way:
:func:`check_array` (shape, finiteness), :func:`check_simplex` (mixing weights),
:func:`check_spd` (covariances), :func:`check_positive_array` (gains, widths,
scales) and :func:`check_param` (a JSON parameter's type).  They raise
``ValueError``; :func:`lfdkit.core.serialization.load_model` turns that into a
``ModelFileError`` naming the file, with the message (the broken condition) kept.
:func:`check_finite_output` blames a non-finite query result on the input row
that produced it, and :func:`check_work_bytes` bounds the memory of a
computation before it starts.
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
    "check_finite_float",
    "check_rng",
    "check_indices",
    "check_simplex",
    "check_spd",
    "check_positive_array",
    "check_param",
    "check_finite_output",
    "check_work_bytes",
    "SIMPLEX_RTOL",
    "SYMMETRY_RTOL",
    "NotFittedError",
    "check_is_fitted",
    "ConvergenceWarning",
]

QUATERNION_TOLERANCE = 1e-6
"""Largest accepted deviation of a quaternion's norm from 1."""

SIMPLEX_RTOL = 1e3
"""Accepted deviation of ``sum(priors)`` from 1 in units of ``eps * K`` (:func:`check_simplex`)."""

SYMMETRY_RTOL = 1e-8
"""Accepted ``max |S - S^T|`` relative to ``max |S|`` of each matrix (:func:`check_spd`)."""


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


def check_finite_float(value: Any, name: str) -> float:
    """Check a scalar is a finite number; returns it as a float."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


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


def check_simplex(p: Any, name: str, tol: float | None = None) -> np.ndarray:
    """Check mixing weights: a non-empty 1-D finite array, ``p_k >= 0``, ``sum_k p_k = 1``.

    Parameters
    ----------
    p : array_like, shape (K,)
    name : str
        Name used in the error message.
    tol : float, optional
        Accepted ``|sum(p) - 1|``; default ``SIMPLEX_RTOL * eps * K`` (rounding of a
        sum of K float64 terms, with a wide margin), at least ``1e-12``.

    Returns
    -------
    p : ndarray of float64, shape (K,)
    """
    p = check_array(p, name, ndim=1, min_rows=1)
    if np.any(p < 0):
        i = int(np.argmax(p < 0))
        raise ValueError(f"{name} must be >= 0 (mixing weights), got {name}[{i}] = {float(p[i])!r}")
    if tol is None:
        tol = max(SIMPLEX_RTOL * np.finfo(np.float64).eps * p.shape[0], 1e-12)
    total = float(p.sum())
    if not abs(total - 1.0) <= tol:
        raise ValueError(f"{name} must sum to 1 (within {tol:.3g}), got sum {total!r}")
    return p


def check_spd(covs: Any, name: str, shape: tuple[int | None, ...] | None = None,
              rtol: float = SYMMETRY_RTOL) -> np.ndarray:
    """Check symmetric positive definite matrices: one (D, D) or a stack (..., D, D).

    Each matrix must be finite, symmetric within ``rtol * max |S|``, have a Cholesky
    factor and eigenvalues > 0.

    Parameters
    ----------
    covs : array_like, shape (..., D, D)
    name : str
        Name used in the error message (which matrix failed is given as ``name[i, j]``).
    shape : tuple of int or None, optional
        Required shape (as in :func:`check_array`), e.g. ``(K, D, D)``.
    rtol : float, default :data:`SYMMETRY_RTOL`

    Returns
    -------
    covs : ndarray of float64
    """
    c = check_array(covs, name, shape=shape)
    if c.ndim < 2 or c.shape[-1] != c.shape[-2] or c.shape[-1] < 1:
        raise ValueError(f"{name} must be square matrices of shape (..., D, D) with D >= 1, got shape {c.shape}")
    lead = c.shape[:-2]
    flat = c.reshape(-1, c.shape[-2], c.shape[-1])
    if flat.shape[0] == 0:
        return c

    def where(i: int) -> str:
        idx = np.unravel_index(i, lead) if lead else ()
        return f"{name}[{', '.join(str(int(j)) for j in idx)}]" if lead else name

    scale = np.abs(flat).max(axis=(1, 2))
    asym = np.abs(flat - flat.transpose(0, 2, 1)).max(axis=(1, 2))
    bad = asym > rtol * scale
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{where(i)} must be symmetric, got max |S - S^T| = {asym[i]:.3g} (relative {asym[i] / scale[i]:.3g})"
        )
    eig = np.linalg.eigvalsh(0.5 * (flat + flat.transpose(0, 2, 1)))
    low = eig[:, 0]
    bad = ~(low > 0)
    if not bad.any():
        try:
            np.linalg.cholesky(flat)
        except np.linalg.LinAlgError:
            bad = np.array([not _has_cholesky(m) for m in flat])
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{where(i)} must be symmetric positive definite, got smallest eigenvalue {low[i]:.3g}"
            f" ({int(bad.sum())} of {flat.shape[0]} matrices fail)"
        )
    return c


def _has_cholesky(m: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(m)
    except np.linalg.LinAlgError:
        return False
    return True


def check_positive_array(x: Any, name: str, shape: tuple[int | None, ...] | None = None,
                         strict: bool = True) -> np.ndarray:
    """Check a finite array of values > 0 (or >= 0 with ``strict=False``), e.g. gains or widths.

    Parameters
    ----------
    x : array_like
    name : str
    shape : tuple of int or None, optional
        Required shape (as in :func:`check_array`).
    strict : bool, default True

    Returns
    -------
    x : ndarray of float64
    """
    a = check_array(x, name, shape=shape)
    bad = a <= 0 if strict else a < 0
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"{name} must be {rel}, got {float(a[first])!r} at index {first}")
    return a


def check_param(params: dict, key: str, kind: str, owner: str = "model", default: Any = ...) -> Any:
    """A JSON parameter of a model file, type-checked.

    Parameters
    ----------
    params : dict
        The file's ``params`` object.
    key : str
    kind : {"int", "float", "positive", "nonnegative", "bool", "str", "float_or_none"}
        ``"int"`` is an integer (not a bool); ``"float"`` a finite number; ``"positive"`` /
        ``"nonnegative"`` a finite number > 0 / >= 0; ``"float_or_none"`` a finite number or null.
    owner : str
        The model class, for the message.
    default : optional
        Value when ``key`` is absent; without it the key is required.

    Returns
    -------
    value : int, float, bool, str or None
    """
    if key not in params:
        if default is ...:
            raise ValueError(f"{owner} parameter {key!r} is missing")
        return default
    v = params[key]
    if kind == "float_or_none" and v is None:
        return None
    if kind == "int":
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{owner} parameter {key!r} must be an integer, got {v!r:.100}")
        return int(v)
    if kind == "bool":
        if not isinstance(v, bool):
            raise ValueError(f"{owner} parameter {key!r} must be true or false, got {v!r:.100}")
        return v
    if kind == "str":
        if not isinstance(v, str):
            raise ValueError(f"{owner} parameter {key!r} must be a string, got {v!r:.100}")
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v):
        raise ValueError(f"{owner} parameter {key!r} must be a finite number, got {v!r:.100}")
    v = float(v)
    if kind == "positive" and not v > 0:
        raise ValueError(f"{owner} parameter {key!r} must be > 0, got {v!r}")
    if kind == "nonnegative" and not v >= 0:
        raise ValueError(f"{owner} parameter {key!r} must be >= 0, got {v!r}")
    return v


def check_finite_output(out: np.ndarray, X: np.ndarray, name: str = "X", what: str = "the result") -> np.ndarray:
    """Raise ``ValueError`` when a query's result is non-finite, naming the input row that caused it.

    For queries whose input is finite but outside the range where the model's arithmetic is
    representable in float64 (e.g. a squared Mahalanobis distance that overflows at |x| ~ 1e155).

    Parameters
    ----------
    out : ndarray, shape (n, ...)
        The result, one row per query.
    X : ndarray, shape (n, ...)
        The queries.
    name : str
        Name of the query argument.
    what : str
        What ``out`` is, for the message.

    Returns
    -------
    out : ndarray
    """
    if np.isfinite(out).all():
        return out
    rows = ~np.isfinite(out.reshape(out.shape[0], -1)).all(axis=1) if out.ndim else np.array([True])
    i = int(np.argmax(rows))
    row = np.asarray(X)[i] if np.ndim(X) else X
    raise ValueError(
        f"{what} is not finite at {name}[{i}] = {np.array2string(np.asarray(row), precision=4, threshold=8)}: "
        f"the query lies outside the range this model can evaluate in float64 ({int(rows.sum())} of "
        f"{len(rows)} queries); scale or clip the queries"
    )


def check_work_bytes(n_bytes: float, max_bytes: Any, what: str, hint: str = "") -> None:
    """Raise ``ValueError`` when a computation would allocate more than ``max_bytes``.

    Parameters
    ----------
    n_bytes : float
        Estimated bytes (a float, so that an estimate beyond int64 is still compared).
    max_bytes : int or float
        The cap (``> 0``; ``inf`` disables the check).
    what : str
        What would be allocated, e.g. ``"rollout outputs (3 arrays of 10001 x 5 x 2 float64)"``.
    hint : str
        What to change, appended to the message.
    """
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, (int, float, np.integer, np.floating)) \
            or not max_bytes > 0:
        raise ValueError(f"max_bytes must be a number > 0 (inf for no limit), got {max_bytes!r}")
    if n_bytes > max_bytes:
        raise ValueError(
            f"{what} would take {n_bytes / 2**30:.3g} GiB, over the limit of {float(max_bytes) / 2**30:.3g} GiB"
            f" (max_bytes){'; ' + hint if hint else ''}"
        )


def _shape_str(shape: tuple[int | None, ...] | None) -> str:
    if shape is None:
        return "?"
    names = iter("nmkpqr")
    parts = [str(s) if s is not None else next(names) for s in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


class ConvergenceWarning(UserWarning):
    """An iterative fit (EM, an optimizer) stopped at its iteration limit before converging."""
