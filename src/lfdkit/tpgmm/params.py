"""Parameters of a task-parameterized GMM (Calinon et al. 2014, Sec. II-A; Calinon 2016, Sec. 3).

A TP-GMM with ``K`` components observed from ``P`` frames holds the priors
``pi_i`` and, per frame ``j``, the centers ``mu_i^(j)`` and covariances
``Sigma_i^(j)`` of each component in that frame's local coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfdkit.core.validation import check_array

__all__ = ["TPGMMParams"]


@dataclass(frozen=True, eq=False)
class TPGMMParams:
    """Parameters of a task-parameterized GMM.

    Attributes
    ----------
    priors : ndarray, shape (K,)
        Mixing coefficients ``pi_i``.
    means : ndarray, shape (P, K, D)
        ``means[j, i] = mu_i^(j)``, the center of component i seen from frame j.
    covs : ndarray, shape (P, K, D, D)
        ``covs[j, i] = Sigma_i^(j)``.
    """

    priors: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    def __post_init__(self) -> None:
        priors = check_array(self.priors, "priors", ndim=1)
        k = priors.shape[0]
        means = check_array(self.means, "means", shape=(None, k, None))
        p, _, d = means.shape
        covs = check_array(self.covs, "covs", shape=(p, k, d, d))
        if np.any(priors < 0) or not np.isclose(priors.sum(), 1.0, atol=1e-8):
            raise ValueError(f"priors must be non-negative and sum to 1, got sum {priors.sum():.6g}")
        object.__setattr__(self, "priors", priors)
        object.__setattr__(self, "means", means)
        object.__setattr__(self, "covs", covs)

    @property
    def n_components(self) -> int:
        """K."""
        return self.priors.shape[0]

    @property
    def n_frames(self) -> int:
        """P."""
        return self.means.shape[0]

    @property
    def n_dims(self) -> int:
        """D."""
        return self.means.shape[2]

    def frame_gmm(self, j: int):
        """The local GMM of frame ``j`` as :class:`lfdkit.stats.gmm.GMMParams`."""
        from lfdkit.stats.gmm import GMMParams

        return GMMParams(self.priors.copy(), self.means[j].copy(), self.covs[j].copy())
