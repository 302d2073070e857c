"""Riemannian geometry of unit quaternions (the sphere S^3 in R^4).

Conventions
-----------
* Quaternions are scalar first, ``q = (w, x, y, z)``, stored as arrays of shape
  (n, 4) (a single quaternion may be given as shape (4,); the result then has
  the matching single shape).
* Tangent vectors at a base point ``p`` are 4-vectors ``v`` with ``<p, v> = 0``
  (the embedded tangent space ``T_p S^3``).  :func:`tangent_coords` turns them
  into 3-vectors ``u = vec(p* (x) v)`` (an isometry), the coordinates the GMM
  and the orientation dynamical system (:mod:`lfdkit.ds.orientation`) work in.
* ``q`` and ``-q`` are the same rotation.  The maps below are the *sphere's*
  maps; pass ``antipodal=True`` (the default where it matters) to first flip
  ``q`` onto the hemisphere of the base point, so that the logarithm is the
  shortest rotation and never hits the cut locus.  The rotation angle between
  two orientations is ``2 * quat_distance``.

Geodesic distance ``d(p, q) = arccos(p^T q)``; Frechet (Karcher) mean
``mu = argmin_m sum_i w_i d(m, q_i)^2`` by the iterative method (Pennec 2006);
covariances are taken of the tangent coordinates ``u_i = log_mu(q_i)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_quaternions

__all__ = [
    "quat_multiply",
    "quat_conjugate",
    "quat_identity",
    "align_sign",
    "make_continuous",
    "quat_log",
    "quat_exp",
    "quat_distance",
    "rotation_angle",
    "parallel_transport",
    "frechet_mean",
    "tangent_coords",
    "from_tangent_coords",
    "log_coords",
    "exp_coords",
    "quat_from_rotvec",
    "quat_to_rotvec",
    "quat_from_matrix",
    "quat_to_matrix",
    "random_quaternions",
    "slerp",
]

_EPS = 1e-12


# ----------------------------------------------------------------------------- helpers
def _as_quats(q: Any, name: str, check_unit: bool = True) -> tuple[np.ndarray, bool]:
    arr = np.asarray(q, dtype=np.float64)
    single = arr.ndim == 1
    arr = arr[None, :] if single else arr
    arr = check_quaternions(arr, name) if check_unit else check_array(arr, name, shape=(None, 4))
    return arr, single


def _as_vecs(v: Any, name: str, width: int) -> tuple[np.ndarray, bool]:
    arr = np.asarray(v, dtype=np.float64)
    single = arr.ndim == 1
    arr = check_array(arr[None, :] if single else arr, name, shape=(None, width))
    return arr, single


def _broadcast(a: np.ndarray, b: np.ndarray, na: str, nb: str) -> tuple[np.ndarray, np.ndarray]:
    if a.shape[0] == b.shape[0]:
        return a, b
    if a.shape[0] == 1:
        return np.broadcast_to(a, (b.shape[0], a.shape[1])), b
    if b.shape[0] == 1:
        return a, np.broadcast_to(b, (a.shape[0], b.shape[1]))
    raise ValueError(f"{na} and {nb} must have the same number of rows (or one of them one row), "
                     f"got {a.shape[0]} and {b.shape[0]}")


def _out(arr: np.ndarray, single: bool) -> np.ndarray:
    return arr[0] if single else arr


# ----------------------------------------------------------------------------- algebra
def _mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
    w2, x2, y2, z2 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ], axis=1)


def quat_multiply(p: Any, q: Any) -> np.ndarray:
    """Hamilton product ``p (x) q`` (rotation ``q`` first, then ``p``).

    Parameters
    ----------
    p, q : array_like, shape (n, 4) or (4,)
        Quaternions (not required to be unit); rows broadcast when one side has one row.

    Returns
    -------
    ndarray, shape (n, 4)
    """
    P, sp = _as_vecs(p, "p", 4)
    Q, sq = _as_vecs(q, "q", 4)
    P, Q = _broadcast(P, Q, "p", "q")
    return _out(_mul(P, Q), sp and sq)


def quat_conjugate(q: Any) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)`` (the inverse of a unit quaternion)."""
    Q, s = _as_vecs(q, "q", 4)
    return _out(Q * np.array([1.0, -1.0, -1.0, -1.0]), s)


def quat_identity(n: int | None = None) -> np.ndarray:
    """The identity ``(1, 0, 0, 0)``, shape (4,) or (n, 4)."""
    e = np.array([1.0, 0.0, 0.0, 0.0])
    return e if n is None else np.tile(e, (int(n), 1))


def _align(Q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    s = np.where(np.sum(Q * ref, axis=1) < 0.0, -1.0, 1.0)
    return Q * s[:, None]


def align_sign(q: Any, ref: Any) -> np.ndarray:
    """Flip each ``q`` to ``-q`` where ``<q, ref> < 0`` (same rotation, ref's hemisphere).

    Parameters
    ----------
    q : array_like, shape (n, 4) or (4,)
    ref : array_like, shape (n, 4) or (4,)

    Returns
    -------
    ndarray, shape like ``q``
    """
    Q, s = _as_quats(q, "q")
    R, _ = _as_quats(ref, "ref")
    Q, R = _broadcast(Q, R, "q", "ref")
    return _out(_align(Q, R), s)


def make_continuous(q: Any) -> np.ndarray:
    """Remove sign flips along a sequence: ``<q[i], q[i-1]> >= 0`` for every i.

    Parameters
    ----------
    q : array_like, shape (N, 4)

    Returns
    -------
    ndarray, shape (N, 4)
    """
    Q = check_quaternions(q, "q").copy()
    signs = np.ones(len(Q))
    if len(Q) > 1:
        flips = np.sum(Q[1:] * Q[:-1], axis=1) < 0.0
        signs[1:] = np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)
    return Q * signs[:, None]


# ----------------------------------------------------------------------------- Riemannian maps
def _log(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    d = np.clip(np.sum(P * Q, axis=1), -1.0, 1.0)
    u = Q - d[:, None] * P
    nu = np.linalg.norm(u, axis=1)
    theta = np.arctan2(nu, d)
    scale = np.where(nu > _EPS, theta / np.maximum(nu, _EPS), 1.0)
    return u * scale[:, None]


def _exp(P: np.ndarray, V: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(V, axis=1)
    sinc = np.where(n > _EPS, np.sin(n) / np.maximum(n, _EPS), 1.0 - n**2 / 6.0)
    out = np.cos(n)[:, None] * P + sinc[:, None] * V
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def quat_log(base: Any, q: Any, antipodal: bool = True) -> np.ndarray:
    """Logarithmic map ``log_p(q)`` of S^3 at base point ``p``.

    ``log_p(q) = arccos(<p, q>) (q - <p, q> p) / ||q - <p, q> p||``: the tangent
    vector at ``p`` whose geodesic reaches ``q`` at time 1; its norm is the
    geodesic distance ``d(p, q)``.

    Parameters
    ----------
    base : array_like, shape (n, 4) or (4,)
        Unit quaternions ``p``.
    q : array_like, shape (n, 4) or (4,)
        Unit quaternions.
    antipodal : bool, default True
        Flip ``q`` onto ``p``'s hemisphere first (shortest rotation; norm <= pi/2).

    Returns
    -------
    v : ndarray, shape (n, 4)
        Tangent vectors, ``<p, v> = 0``.
    """
    P, sp = _as_quats(base, "base")
    Q, sq = _as_quats(q, "q")
    P, Q = _broadcast(P, Q, "base", "q")
    if antipodal:
        Q = _align(Q, P)
    return _out(_log(P, Q), sp and sq)


def quat_exp(base: Any, v: Any) -> np.ndarray:
    """Exponential map ``exp_p(v) = cos(|v|) p + sin(|v|) v / |v|``.

    Parameters
    ----------
    base : array_like, shape (n, 4) or (4,)
    v : array_like, shape (n, 4) or (4,)
        Tangent vectors at ``base`` (their component along ``base`` is removed).

    Returns
    -------
    q : ndarray, shape (n, 4)
        Unit quaternions.
    """
    P, sp = _as_quats(base, "base")
    V, sv = _as_vecs(v, "v", 4)
    P, V = _broadcast(P, V, "base", "v")
    V = V - np.sum(V * P, axis=1, keepdims=True) * P
    return _out(_exp(P, V), sp and sv)


def quat_distance(p: Any, q: Any, antipodal: bool = True) -> np.ndarray:
    """Geodesic distance on S^3, ``arccos(<p, q>)`` (``arccos|<p, q>|`` with antipodal).

    Returns
    -------
    d : ndarray, shape (n,) (float for single inputs), in [0, pi] ([0, pi/2] with antipodal).
    """
    P, sp = _as_quats(p, "p")
    Q, sq = _as_quats(q, "q")
    P, Q = _broadcast(P, Q, "p", "q")
    if antipodal:
        Q = _align(Q, P)
    # 2 atan2(|q - p|, |q + p|) = arccos(<p, q>), accurate near 0 and pi
    d = 2.0 * np.arctan2(np.linalg.norm(Q - P, axis=1), np.linalg.norm(Q + P, axis=1))
    return float(d[0]) if sp and sq else d


def rotation_angle(p: Any, q: Any) -> np.ndarray:
    """Angle of the rotation between two orientations, ``2 arccos|<p, q>|`` in [0, pi]."""
    return 2.0 * np.asarray(quat_distance(p, q, antipodal=True))


def parallel_transport(p: Any, q: Any, v: Any) -> np.ndarray:
    """Parallel transport ``Gamma_{p -> q}(v)`` along the geodesic from ``p`` to ``q``.

    On the unit sphere ``Gamma_{p->q}(v) = v - <q, v> / (1 + <p, q>) (p + q)``
    (an isometry ``T_p S^3 -> T_q S^3``; undefined for ``q = -p``).  ``q`` is
    used as given: align signs first when ``p`` and ``q`` are orientations.

    Parameters
    ----------
    p, q : array_like, shape (n, 4) or (4,)
        Unit quaternions (rows broadcast).
    v : array_like, shape (n, 4) or (4,)
        Tangent vectors at ``p``.

    Returns
    -------
    ndarray, shape (n, 4)
        Tangent vectors at ``q``.
    """
    P, sp = _as_quats(p, "p")
    Q, sq = _as_quats(q, "q")
    V, sv = _as_vecs(v, "v", 4)
    n = max(len(P), len(Q), len(V))
    P = np.broadcast_to(P, (n, 4)) if len(P) == 1 else P
    Q = np.broadcast_to(Q, (n, 4)) if len(Q) == 1 else Q
    V = np.broadcast_to(V, (n, 4)) if len(V) == 1 else V
    if not (len(P) == len(Q) == len(V)):
        raise ValueError(f"p, q and v must have matching rows, got {len(P)}, {len(Q)}, {len(V)}")
    return _out(_transport(P, Q, V), sp and sq and sv)


def _transport(P: np.ndarray, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
    denom = 1.0 + np.sum(P * Q, axis=1)
    if np.any(denom < 1e-9):
        raise ValueError("parallel transport between antipodal quaternions (p = -q) is undefined")
    return V - (np.sum(Q * V, axis=1) / denom)[:, None] * (P + Q)


def frechet_mean(
    q: Any,
    weights: Any = None,
    init: Any = None,
    tol: float = 1e-12,
    max_iter: int = 100,
    antipodal: bool = True,
) -> np.ndarray:
    """Frechet (Karcher) mean on S^3 by the iterative method.

    ``mu <- exp_mu( sum_i w_i log_mu(q_i) / sum_i w_i )`` until the update's norm is below ``tol``.

    Parameters
    ----------
    q : array_like, shape (n, 4)
        Unit quaternions, n >= 1.
    weights : array_like, shape (n,), optional
        Non-negative weights (default uniform).
    init : array_like, shape (4,), optional
        Start point (default the normalised chordal mean of the sign-aligned samples).
    tol : float, default 1e-12
    max_iter : int, default 100
    antipodal : bool, default True
        Treat ``q`` and ``-q`` as the same point (orientations).

    Returns
    -------
    mu : ndarray, shape (4,)
    """
    Q = check_quaternions(q, "q")
    if len(Q) < 1:
        raise ValueError("frechet_mean needs at least one quaternion, got 0")
    w = np.ones(len(Q)) if weights is None else check_array(weights, "weights", shape=(len(Q),))
    if np.any(w < 0) or w.sum() <= 0:
        raise ValueError("weights must be non-negative with a positive sum")
    w = w / w.sum()
    if init is None:
        A = _align(Q, Q[:1]) if antipodal else Q
        mu = (w[:, None] * A).sum(axis=0)
        mu = Q[0].copy() if np.linalg.norm(mu) < 1e-9 else mu / np.linalg.norm(mu)
    else:
        mu = check_quaternions(np.asarray(init, dtype=float)[None, :], "init")[0]
    for _ in range(int(max_iter)):
        Qa = _align(Q, mu[None, :]) if antipodal else Q
        step = (w[:, None] * _log(np.broadcast_to(mu, Qa.shape), Qa)).sum(axis=0)
        mu = _exp(mu[None, :], step[None, :])[0]
        if np.linalg.norm(step) < tol:
            break
    return mu


# ----------------------------------------------------------------------------- tangent coordinates
def tangent_coords(base: Any, v: Any) -> np.ndarray:
    """3-D coordinates ``u = vec(p* (x) v)`` of tangent vectors ``v`` at ``p`` (isometric).

    Returns
    -------
    u : ndarray, shape (n, 3)
    """
    P, sp = _as_quats(base, "base")
    V, sv = _as_vecs(v, "v", 4)
    P, V = _broadcast(P, V, "base", "v")
    Pc = P * np.array([1.0, -1.0, -1.0, -1.0])
    return _out(_mul(Pc, V)[:, 1:], sp and sv)


def from_tangent_coords(base: Any, u: Any) -> np.ndarray:
    """Inverse of :func:`tangent_coords`: ``v = p (x) (0, u)``, shape (n, 4)."""
    P, sp = _as_quats(base, "base")
    U, su = _as_vecs(u, "u", 3)
    P, U = _broadcast(P, U, "base", "u")
    return _out(_mul(P, np.hstack([np.zeros((len(U), 1)), U])), sp and su)


def log_coords(base: Any, q: Any, antipodal: bool = True) -> np.ndarray:
    """``tangent_coords(p, log_p(q))``: 3-D coordinates (= half the rotation vector of ``p* q``), shape (n, 3)."""
    P, sp = _as_quats(base, "base")
    Q, sq = _as_quats(q, "q")
    P, Q = _broadcast(P, Q, "base", "q")
    if antipodal:
        Q = _align(Q, P)
    V = _log(P, Q)
    Pc = P * np.array([1.0, -1.0, -1.0, -1.0])
    return _out(_mul(Pc, V)[:, 1:], sp and sq)


def exp_coords(base: Any, u: Any) -> np.ndarray:
    """``exp_p(from_tangent_coords(p, u))``, unit quaternions of shape (n, 4)."""
    P, sp = _as_quats(base, "base")
    U, su = _as_vecs(u, "u", 3)
    P, U = _broadcast(P, U, "base", "u")
    V = _mul(P, np.hstack([np.zeros((len(U), 1)), U]))
    return _out(_exp(P, V), sp and su)


# ----------------------------------------------------------------------------- conversions
def quat_from_rotvec(r: Any) -> np.ndarray:
    """Unit quaternions (w, x, y, z) from rotation vectors (axis * angle), shape (n, 4)."""
    from scipy.spatial.transform import Rotation

    R, s = _as_vecs(r, "rotvec", 3)
    return _out(Rotation.from_rotvec(R).as_quat(scalar_first=True), s)


def quat_to_rotvec(q: Any) -> np.ndarray:
    """Rotation vectors (shortest rotation, angle in [0, pi]) of unit quaternions, shape (n, 3)."""
    from scipy.spatial.transform import Rotation

    Q, s = _as_quats(q, "q")
    return _out(Rotation.from_quat(Q, scalar_first=True).as_rotvec(), s)


def quat_from_matrix(m: Any) -> np.ndarray:
    """Unit quaternions (w >= 0) from rotation matrices of shape (n, 3, 3) or (3, 3)."""
    from scipy.spatial.transform import Rotation

    M = check_array(m, "matrix")
    single = M.ndim == 2
    M = M[None] if single else M
    if M.ndim != 3 or M.shape[1:] != (3, 3):
        raise ValueError(f"matrix must have shape (n, 3, 3) or (3, 3), got {np.asarray(m).shape}")
    det = np.linalg.det(M)
    orth = np.abs(np.einsum("nij,nkj->nik", M, M) - np.eye(3)).max(axis=(1, 2))
    if np.any(det < 0) or np.any(orth > 1e-6):
        raise ValueError("matrix must hold rotation matrices (orthonormal, det +1)")
    Q = Rotation.from_matrix(M).as_quat(scalar_first=True, canonical=True)
    return _out(Q, single)


def quat_to_matrix(q: Any) -> np.ndarray:
    """Rotation matrices of unit quaternions, shape (n, 3, 3) (or (3, 3))."""
    from scipy.spatial.transform import Rotation

    Q, s = _as_quats(q, "q")
    return _out(Rotation.from_quat(Q, scalar_first=True).as_matrix(), s)


def random_quaternions(n: int, rng: Any = None) -> np.ndarray:
    """``n`` quaternions drawn uniformly on S^3 (uniform rotations), shape (n, 4)."""
    rng = np.random.default_rng(rng)
    Q = rng.standard_normal((int(n), 4))
    return Q / np.linalg.norm(Q, axis=1, keepdims=True)


def slerp(p: Any, q: Any, s: Any) -> np.ndarray:
    """Geodesic interpolation ``exp_p(s log_p(q))`` for each ``s`` (shortest rotation), shape (len(s), 4)."""
    P, _ = _as_quats(p, "p")
    Q, _ = _as_quats(q, "q")
    s = np.atleast_1d(np.asarray(s, dtype=float))
    v = _log(P[:1], _align(Q[:1], P[:1]))
    return _exp(np.broadcast_to(P[:1], (len(s), 4)), s[:, None] * v)
