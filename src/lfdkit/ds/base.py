"""The policy interface shared by every learned motion model.

A *first-order* dynamical-system policy maps positions to velocities,
``velocity(X) -> Xdot`` with ``X`` of shape (n, D) in the data's frame
(GMR-DS, SEDS, LPV-DS).  Second-order and phase-driven policies (DMPs) follow
the conventions of :mod:`lfdkit.core.rollout`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.estimator import Estimator
from lfdkit.core.validation import check_array, check_is_fitted

__all__ = ["FirstOrderDS"]


class FirstOrderDS(Estimator):
    """Base class of first-order dynamical systems ``xdot = f(x)``.

    An :class:`~lfdkit.core.estimator.Estimator`: subclasses take keyword-only
    hyper-parameters, set ``n_dims_`` and ``attractor_`` in ``fit`` and implement
    :meth:`_velocity` on clean arrays of shape (n, D).
    """

    n_dims_: int | None = None
    attractor_: np.ndarray | None = None

    def velocity(self, X: Any) -> np.ndarray:
        """Velocity at each state.

        Parameters
        ----------
        X : array_like, shape (n, D) or (D,)

        Returns
        -------
        Xdot : ndarray, shape (n, D) (or (D,) for a single state)
        """
        check_is_fitted(self, "n_dims_")
        X = np.asarray(X, dtype=np.float64)
        single = X.ndim == 1
        X = check_array(X[None, :] if single else X, "X", shape=(None, self.n_dims_))
        V = self._velocity(X)
        return V[0] if single else V

    def _velocity(self, X: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def rollout(self, x0: Any, dt: float = 0.01, n_steps: int = 3000, **kwargs: Any):
        """Integrate the system from ``x0`` (shape (D,) or (n_starts, D)).

        Keyword arguments are those of :func:`lfdkit.core.rollout.rollout`
        (``method``, ``stop``, ``perturbations``...); ``goal`` defaults to the
        model's attractor, so a ``MoveGoal`` perturbation translates the
        attractor of the learned system.  Returns its
        :class:`~lfdkit.core.rollout.RolloutResult`.
        """
        from lfdkit.core.rollout import rollout

        check_is_fitted(self, "n_dims_")
        kwargs.setdefault("goal", self.attractor_)
        return rollout(lambda x, t: self._velocity(x), x0, dt=dt, n_steps=n_steps, order=1, **kwargs)
