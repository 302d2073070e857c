"""Eigenposes: a low-dimensional posture space learned from joint-angle data (Chalodhorn et al. 2007, 2010).

Linear PCA ("eigenposes", 3-D by default) maps a posture ``q`` (J,) to
``y = W^T (q - mu)`` and back with ``q = mu + W y``.  The reducer is
pluggable: ``"pca"``, scikit-learn's ``"isomap"`` and ``"lle"`` (Chalodhorn
et al. also name non-linear PCA and GPLVM), or any object with
``fit_transform(X)`` and ``transform(X)``.  A reducer without an inverse gets
one fitted: a radial-basis interpolator (:class:`scipy.interpolate.RBFInterpolator`,
thin-plate spline) from the embedding back to the joint angles, with the ridge
penalty ``ridge`` (its ``smoothing``: the interpolant minimises
``sum_i |s(y_i) - q_i|^2 + ridge * (bending energy of s)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.estimator import Estimator
from lfdkit.core.validation import check_array, check_is_fitted

__all__ = ["pca_fit", "Eigenposes"]


def pca_fit(X: np.ndarray, n_components: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PCA by the thin SVD of the centred data.

    Parameters
    ----------
    X : ndarray, shape (n, J)
    n_components : int

    Returns
    -------
    mean : ndarray, shape (J,)
    components : ndarray, shape (n_components, J)
        Orthonormal rows (the eigenposes), sign fixed so the largest entry is positive.
    explained_variance_ratio : ndarray, shape (n_components,)
    """
    mean = X.mean(axis=0)
    U, S, Vt = np.linalg.svd(X - mean, full_matrices=False)
    comps = Vt[:n_components].copy()
    signs = np.sign(comps[np.arange(comps.shape[0]), np.argmax(np.abs(comps), axis=1)])
    comps *= signs[:, None]
    var = S**2
    ratio = var[:n_components] / max(var.sum(), np.finfo(float).tiny)
    return mean, comps, ratio


class Eigenposes(Estimator):
    """Posture subspace with forward and inverse maps.

    Parameters
    ----------
    n_components : int, default 3
    reducer : {"pca", "isomap", "lle"} or object, default "pca"
        A custom object needs ``fit_transform(X)`` and ``transform(X)``; its
        ``inverse_transform`` is used when present, otherwise one is fitted.
    n_neighbors : int, default 10
        For Isomap / LLE.
    ridge : float, default 1e-6
        Ridge penalty (smoothing) of the fitted RBF inverse map (non-linear reducers only).

    Attributes
    ----------
    mean_ : ndarray, shape (J,)
    components_ : ndarray, shape (n_components, J)   (PCA only)
    explained_variance_ratio_ : ndarray, shape (n_components,)   (PCA only)
    n_joints_ : int
    """

    def __init__(self, *, n_components: int = 3, reducer: str | Any = "pca", n_neighbors: int = 10, ridge: float = 1e-6):
        self.n_components = n_components
        self.reducer = reducer
        self.n_neighbors = n_neighbors
        self.ridge = ridge

    def fit(self, X: Any) -> "Eigenposes":
        """Learn the subspace from postures ``X`` (n, J); returns ``self``."""
        if not isinstance(self.n_components, (int, np.integer)) or self.n_components < 1:
            raise ValueError(f"n_components must be a positive integer, got {self.n_components!r}")
        X = check_array(X, "X", ndim=2, min_rows=self.n_components + 1)
        if self.n_components > X.shape[1]:
            raise ValueError(f"n_components must be <= the number of joints {X.shape[1]}, got {self.n_components}")
        self.n_joints_ = X.shape[1]
        self.mean_ = X.mean(axis=0)
        self.components_ = None
        self.explained_variance_ratio_ = None
        self._inverse = None
        if isinstance(self.reducer, str) and self.reducer == "pca":
            self.mean_, self.components_, self.explained_variance_ratio_ = pca_fit(X, self.n_components)
            self._model = None
        else:
            self._model = self._make_reducer()
            Y = np.asarray(self._model.fit_transform(X), dtype=np.float64)
            if not hasattr(self._model, "inverse_transform"):
                from scipy.interpolate import RBFInterpolator

                self._inverse = RBFInterpolator(Y, X, kernel="thin_plate_spline", smoothing=self.ridge)
        return self

    def _make_reducer(self):
        if isinstance(self.reducer, str):
            from sklearn.manifold import Isomap, LocallyLinearEmbedding

            if self.reducer == "isomap":
                return Isomap(n_components=self.n_components, n_neighbors=self.n_neighbors)
            if self.reducer == "lle":
                return LocallyLinearEmbedding(n_components=self.n_components, n_neighbors=self.n_neighbors, random_state=0)
            raise ValueError(f"reducer must be 'pca', 'isomap', 'lle' or an object with fit_transform/transform, got {self.reducer!r}")
        if not (hasattr(self.reducer, "fit_transform") and hasattr(self.reducer, "transform")):
            raise ValueError(f"a custom reducer needs fit_transform and transform methods, got {type(self.reducer).__name__}")
        return self.reducer

    def transform(self, X: Any) -> np.ndarray:
        """Postures (n, J) -> eigenpose coordinates (n, n_components)."""
        check_is_fitted(self, "mean_")
        X = check_array(X, "X", shape=(None, self.n_joints_))
        if self.components_ is not None:
            return (X - self.mean_) @ self.components_.T
        return np.asarray(self._model.transform(X), dtype=np.float64)

    def inverse_transform(self, Y: Any) -> np.ndarray:
        """Eigenpose coordinates (n, n_components) -> postures (n, J)."""
        check_is_fitted(self, "mean_")
        Y = check_array(Y, "Y", shape=(None, self.n_components))
        if self.components_ is not None:
            return self.mean_ + Y @ self.components_
        if self._inverse is not None:
            return np.asarray(self._inverse(Y), dtype=np.float64)
        return np.asarray(self._model.inverse_transform(Y), dtype=np.float64)

    def reconstruction_rmse(self, X: Any) -> float:
        """RMS joint-angle error (radians) of the round trip ``inverse_transform(transform(X))``."""
        X = check_array(X, "X", ndim=2)
        return float(np.sqrt(np.mean((self.inverse_transform(self.transform(X)) - X) ** 2)))

    def to_dict(self) -> tuple[dict, dict]:
        """PCA only: the parameters as plain arrays."""
        check_is_fitted(self, "mean_")
        if self.components_ is None:
            raise ValueError(f"only a PCA Eigenposes can be saved, got reducer {self.reducer!r}")
        return {"n_components": int(self.n_components)}, {
            "mean": self.mean_,
            "components": self.components_,
            "explained_variance_ratio": self.explained_variance_ratio_,
        }

    @classmethod
    def from_dict(cls, params: dict, arrays: dict) -> "Eigenposes":
        obj = cls(n_components=int(params["n_components"]))
        obj.mean_ = np.asarray(arrays["mean"], dtype=np.float64)
        obj.components_ = np.asarray(arrays["components"], dtype=np.float64)
        obj.explained_variance_ratio_ = np.asarray(arrays["explained_variance_ratio"], dtype=np.float64)
        obj.n_joints_ = obj.mean_.shape[0]
        obj._inverse = None
        obj._model = None
        return obj
