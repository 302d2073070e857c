"""Action-subspace embedding: cylindrical coordinates of an eigenpose trajectory (Chalodhorn et al. 2007, 2010).

A periodic eigenpose trajectory ``y = (x, y, z)`` circles the subspace's
origin in its first two coordinates, so in cylindrical coordinates

    phi = atan2(y, x),   r = sqrt(x^2 + y^2),   h = z

the gait becomes a 1-D curve parameterised by the motion phase ``phi``:
``[r, h] = g(phi)``.  For ``n > 3`` dimensions the *hyperdimensional*
embedding uses several cylindrical frames sharing ``phi`` and ``r``:
``(x, y, z_1, ..., z_{n-2}) -> (phi, r, h_1, ..., h_{n-2})`` and
``[r, h_1, ..., h_{n-2}] = g(phi)``.

The phase plane.  By default (``phase_plane="leading"``, as in Chalodhorn et al.) ``(x, y)``
are the first two eigenposes.  Their angle need not advance monotonically: a
walk's higher harmonics (the knee's double bend, the vertical bob) put loops
into that plane, and the balanced walk pattern's phase steps backwards in 9 of
its 38 frames.  ``phase_plane="fundamental"`` (for a periodic cycle sampled
uniformly in time) changes coordinates ``z = y B`` with an invertible ``B``
(:func:`fundamental_plane_basis`): the first two axes span the plane in which
the cycle's *first harmonic* ``y_1(t) = a cos t + b sin t`` dominates the other
harmonics most (the generalised eigenvectors of the first-harmonic scatter
``S_1 = a a^T + b b^T`` against the higher-harmonic scatter ``S_h``), with the
first harmonic's ellipse mapped to a circle, so ``phi`` follows the time phase
``t``; the remaining axes (no first harmonic) are the ``h``'s.

``g`` is a Fourier series in ``phi`` fitted by (ridge-regularised) linear least
squares, so it is exactly 2*pi-periodic.  Phases are kept *unwrapped* (they
grow without bound along a walk); every function here is periodic in them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from lfdkit.core.estimator import Estimator
from lfdkit.core.validation import check_array, check_is_fitted

__all__ = [
    "cylindrical_from_cartesian",
    "cartesian_from_cylindrical",
    "fourier_basis",
    "fit_fourier",
    "fundamental_plane_basis",
    "phase_steps",
    "CylindricalEmbedding",
]

PHASE_PLANES = ("leading", "fundamental")


def cylindrical_from_cartesian(Y: np.ndarray) -> np.ndarray:
    """``(x, y, z_1..z_m) -> (phi, r, h_1..h_m)``, shape (n, d) -> (n, d), phi in (-pi, pi].

    Parameters
    ----------
    Y : ndarray, shape (n, d), d >= 2
    """
    C = np.empty_like(Y, dtype=np.float64)
    C[:, 0] = np.arctan2(Y[:, 1], Y[:, 0])
    C[:, 1] = np.hypot(Y[:, 0], Y[:, 1])
    C[:, 2:] = Y[:, 2:]
    return C


def cartesian_from_cylindrical(C: np.ndarray) -> np.ndarray:
    """``(phi, r, h_1..h_m) -> (r cos phi, r sin phi, h_1..h_m)``, shape (n, d) -> (n, d)."""
    Y = np.empty_like(C, dtype=np.float64)
    Y[:, 0] = C[:, 1] * np.cos(C[:, 0])
    Y[:, 1] = C[:, 1] * np.sin(C[:, 0])
    Y[:, 2:] = C[:, 2:]
    return Y


def fourier_basis(phi: np.ndarray, n_harmonics: int) -> np.ndarray:
    """``[1, cos(k phi), sin(k phi)]_{k=1..K}``, shape (n,) -> (n, 2K + 1)."""
    k = np.arange(1, n_harmonics + 1)
    arg = np.asarray(phi, dtype=np.float64)[:, None] * k[None, :]
    return np.hstack([np.ones((arg.shape[0], 1)), np.cos(arg), np.sin(arg)])


def fit_fourier(phi: np.ndarray, V: np.ndarray, n_harmonics: int, ridge: float = 1e-8) -> np.ndarray:
    """Least-squares Fourier coefficients of ``V(phi)``.

    Solves ``(B^T B + ridge I) A = B^T V`` by Cholesky.

    Parameters
    ----------
    phi : ndarray, shape (n,)
    V : ndarray, shape (n, m)
    n_harmonics : int
    ridge : float

    Returns
    -------
    coef : ndarray, shape (2K + 1, m)
    """
    B = fourier_basis(phi, n_harmonics)
    G = B.T @ B + ridge * np.eye(B.shape[1])
    return scipy.linalg.cho_solve(scipy.linalg.cho_factor(G), B.T @ V)


def fundamental_plane_basis(Y: np.ndarray, ridge: float = 1e-9) -> np.ndarray:
    """Coordinates whose first two axes carry the cycle's first harmonic as a circle.

    With ``Y_k = a_k cos(k t) + b_k sin(k t)`` the Fourier harmonics of one cycle
    ``Y`` (rows uniformly spaced in time, ``t_i = 2 pi i / T``), the first-harmonic
    scatter ``S_1 = a_1 a_1^T + b_1 b_1^T`` and the higher-harmonic scatter
    ``S_h = sum_{k>=2} a_k a_k^T + b_k b_k^T`` define the generalised eigenproblem
    ``S_1 v = lambda (S_h + ridge tr(S_h) I) v``.  Its two leading eigenvectors
    span the projections in which the first harmonic dominates most (``lambda`` is
    the first- to higher-harmonic energy ratio); they are combined so that
    ``a_1 cos t + b_1 sin t`` maps to a circle of radius ``rho`` (the RMS of the
    ellipse's semi-axes, so ``r`` keeps the eigenposes' units), turning in the
    direction of increasing ``t``.  The other eigenvectors (``lambda = 0``: no
    first harmonic), normalised to unit length, give ``h_1, h_2, ...``.

    Parameters
    ----------
    Y : ndarray, shape (T, d), d >= 3
        One period, ``T >= 5`` frames, centred or not (the mean is ignored).
    ridge : float
        Relative regularisation of ``S_h``.

    Returns
    -------
    B : ndarray, shape (d, d)
        Invertible; the new coordinates are ``Z = Y @ B``.
    """
    Y = np.asarray(Y, dtype=np.float64)
    T, d = Y.shape
    F = np.fft.rfft(Y - Y.mean(axis=0), axis=0) * (2.0 / T)  # row k: a_k - i b_k
    if T % 2 == 0:
        F[-1] *= 0.5  # the Nyquist term counts once
    a1, b1 = F[1].real, -F[1].imag
    if not np.linalg.norm(np.column_stack([a1, b1]), 2) > 0:
        raise ValueError("Y has no first harmonic: it does not look like one cycle of a periodic motion")
    S1 = np.outer(a1, a1) + np.outer(b1, b1)
    H = F[2:]
    Sh = H.real.T @ H.real + H.imag.T @ H.imag
    Sh = Sh + ridge * max(float(np.trace(Sh)), np.finfo(float).tiny) * np.eye(d)
    _, V = scipy.linalg.eigh(S1, Sh)
    V = V[:, ::-1]
    P = V[:, :2]
    # first harmonic in the plane: z(t) = M [cos t, sin t]^T with M = [P^T a1, P^T b1]
    M = np.column_stack([P.T @ a1, P.T @ b1])
    rho = float(np.sqrt(np.mean(np.linalg.svd(M, compute_uv=False) ** 2)))
    # z' = rho M^{-1} z turns M [cos, sin] into rho [cos, sin]  (counter-clockwise in t)
    plane = rho * np.linalg.solve(M, P.T).T
    rest = V[:, 2:] / np.linalg.norm(V[:, 2:], axis=0, keepdims=True)
    return np.hstack([plane, rest])


def phase_steps(phi: np.ndarray) -> np.ndarray:
    """Frame-to-frame steps of an unwrapped cycle of phases, closing the loop, shape (T,) -> (T,).

    The last step runs from the last frame to the first one a turn later
    (``+2 pi`` in the cycle's overall direction); a monotone phase has all steps
    of one sign.
    """
    phi = np.asarray(phi, dtype=np.float64)
    turn = 2.0 * np.pi * (1.0 if phi[-1] + (phi[-1] - phi[-2]) >= phi[0] else -1.0)
    return np.diff(np.append(phi, phi[0] + turn))


class CylindricalEmbedding(Estimator):
    """Cylindrical action-subspace embedding with a periodic embedding function ``g``.

    Parameters
    ----------
    n_harmonics : int, default 4
        Number of Fourier harmonics of ``g``.
    ridge : float, default 1e-8
        Ridge penalty of the Fourier least squares (:func:`fit_fourier`).
    phase_plane : {"leading", "fundamental"}, default "leading"
        ``"leading"``: ``(x, y)`` are the first two input coordinates (as in Chalodhorn et al.);
        ``"fundamental"``: the plane of the cycle's first harmonic
        (:func:`fundamental_plane_basis`; ``Y`` must be one period sampled
        uniformly in time).

    Attributes
    ----------
    basis_ : ndarray, shape (d, d) or None
        Coordinate change ``Z = Y @ basis_`` applied before the cylindrical
        coordinates (None = the identity, ``phase_plane="leading"``).
    direction_ : float
        +1 or -1: the sign applied to the second coordinate so that ``phi``
        increases along the training trajectory (its time order).
    coef_ : ndarray, shape (2K + 1, d - 1)
        Fourier coefficients of ``g``.
    n_dims_ : int
    """

    def __init__(self, *, n_harmonics: int = 4, ridge: float = 1e-8, phase_plane: str = "leading"):
        self.n_harmonics = n_harmonics
        self.ridge = ridge
        self.phase_plane = phase_plane

    def fit(self, Y: Any) -> "CylindricalEmbedding":
        """Fit ``g`` to a time-ordered eigenpose trajectory ``Y`` (n, d), d >= 3; returns ``self``."""
        Y = check_array(Y, "Y", ndim=2, min_rows=2 * self.n_harmonics + 2)
        if Y.shape[1] < 3:
            raise ValueError(f"Y must have at least 3 columns (x, y, z), got shape {Y.shape}")
        if not isinstance(self.n_harmonics, (int, np.integer)) or self.n_harmonics < 1:
            raise ValueError(f"n_harmonics must be a positive integer, got {self.n_harmonics!r}")
        if self.phase_plane not in PHASE_PLANES:
            raise ValueError(f"phase_plane must be one of {PHASE_PLANES}, got {self.phase_plane!r}")
        self.n_dims_ = Y.shape[1]
        self._set_basis(fundamental_plane_basis(Y) if self.phase_plane == "fundamental" else None)
        self.direction_ = 1.0
        Z = self._to_plane(Y)
        turn = np.unwrap(np.arctan2(Z[:, 1], Z[:, 0]))
        self.direction_ = 1.0 if turn[-1] >= turn[0] else -1.0
        C = self.to_cylindrical(Y)
        self.coef_ = fit_fourier(C[:, 0], C[:, 1:], self.n_harmonics, self.ridge)
        self.phase_monotonic_ = bool(np.all(np.diff(np.unwrap(C[:, 0])) > 0))
        return self

    def _set_basis(self, basis: np.ndarray | None) -> None:
        self.basis_ = None if basis is None else np.asarray(basis, dtype=np.float64)
        self._basis_inv = None if basis is None else np.linalg.inv(self.basis_)

    def _to_plane(self, Y: np.ndarray) -> np.ndarray:
        B = getattr(self, "basis_", None)
        return Y.copy() if B is None else Y @ B

    def _from_plane(self, Z: np.ndarray) -> np.ndarray:
        Binv = getattr(self, "_basis_inv", None)
        return Z if Binv is None else Z @ Binv

    # -- coordinate changes (the direction flip is part of the embedding) -----------------
    def to_cylindrical(self, Y: Any) -> np.ndarray:
        """Eigenposes (n, d) -> (phi, r, h_1..h_{d-2}) (n, d), phi unwrapped along the rows."""
        Y = check_array(Y, "Y", ndim=2)
        Z = self._to_plane(Y)
        Z[:, 1] *= getattr(self, "direction_", 1.0)
        C = cylindrical_from_cartesian(Z)
        C[:, 0] = np.unwrap(C[:, 0])
        return C

    def from_cylindrical(self, C: Any) -> np.ndarray:
        """(phi, r, h...) (n, d) -> eigenposes (n, d)."""
        C = check_array(C, "C", ndim=2)
        Z = cartesian_from_cylindrical(C)
        Z[:, 1] *= getattr(self, "direction_", 1.0)
        return self._from_plane(Z)

    # -- the embedding function ------------------------------------------------------------
    def g(self, phi: Any) -> np.ndarray:
        """``[r, h_1..h_{d-2}] = g(phi)``, shape (n,) -> (n, d - 1); 2*pi-periodic."""
        check_is_fitted(self, "coef_")
        phi = np.atleast_1d(np.asarray(phi, dtype=np.float64))
        return fourier_basis(phi, self.n_harmonics) @ self.coef_

    def action_on_curve(self, phi: Any, scale: float = 1.0) -> np.ndarray:
        """Actions ``(phi, s r(phi), s h(phi))`` on the scaled embedded curve, shape (n, d)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=np.float64))
        return np.column_stack([phi, scale * self.g(phi)])

    def eigenposes_on_curve(self, phi: Any, scale: float = 1.0) -> np.ndarray:
        """Eigenposes of the scaled embedded curve at phases ``phi``, shape (n, d)."""
        return self.from_cylindrical(self.action_on_curve(phi, scale))

    def with_coefficients(self, coef: np.ndarray) -> "CylindricalEmbedding":
        """A copy of this embedding with another ``g`` (e.g. refitted to optimised actions)."""
        check_is_fitted(self, "coef_")
        new = CylindricalEmbedding(**self.get_params())
        new._set_basis(getattr(self, "basis_", None))
        new.n_dims_ = self.n_dims_
        new.direction_ = self.direction_
        new.phase_monotonic_ = self.phase_monotonic_
        new.coef_ = np.array(coef, dtype=np.float64)
        return new

    def refit(self, actions: Any) -> "CylindricalEmbedding":
        """A copy whose ``g`` is fitted to actions (n, d) = (phi, r, h...) (e.g. an optimised gait)."""
        A = check_array(actions, "actions", shape=(None, self.n_dims_), min_rows=2 * self.n_harmonics + 2)
        return self.with_coefficients(fit_fourier(A[:, 0], A[:, 1:], self.n_harmonics, self.ridge))

    def to_dict(self) -> tuple[dict, dict]:
        check_is_fitted(self, "coef_")
        params = {"n_harmonics": int(self.n_harmonics), "ridge": float(self.ridge), "direction": float(self.direction_), "phase_plane": self.phase_plane}
        arrays = {"coef": self.coef_}
        if getattr(self, "basis_", None) is not None:
            arrays["basis"] = self.basis_
        return params, arrays

    @classmethod
    def from_dict(cls, params: dict, arrays: dict) -> "CylindricalEmbedding":
        """Inverse of :meth:`to_dict` (``arrays["basis"]`` optional: absent = the leading plane)."""
        obj = cls(n_harmonics=int(params["n_harmonics"]), ridge=float(params["ridge"]), phase_plane=str(params.get("phase_plane", "leading")))
        basis = arrays.get("basis")
        obj._set_basis(None if basis is None or np.size(basis) == 0 else basis)
        obj.direction_ = float(params["direction"])
        obj.coef_ = np.asarray(arrays["coef"], dtype=np.float64)
        obj.n_dims_ = obj.coef_.shape[1] + 1
        obj.phase_monotonic_ = True
        return obj
