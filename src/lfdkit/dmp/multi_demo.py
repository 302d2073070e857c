"""Per-demonstration DMPs and their errors on a training set (METU 2010 §5.5).

:meth:`DMP.fit` combines several demonstrations by ``multi="averaging"`` (the mean of the
per-demonstration weights) or ``multi="optimization"`` (the per-demonstration DMP that best
reproduces the whole set); the two functions here expose the pieces: one DMP per
demonstration, and the error of a DMP on a set.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet

from lfdkit.dmp.dmp import DMP, set_errors
from lfdkit.dmp.forcing import kinematics_of

__all__ = ["fit_dmp_per_demo", "dmp_set_errors"]


def fit_dmp_per_demo(demos: DemoSet, goals: Any = None, **dmp_params: Any) -> list[DMP]:
    """One :class:`DMP` per demonstration, all with the same basis and gains.

    Parameters
    ----------
    demos : DemoSet
    goals : array_like, shape (n_demos, D), optional
    **dmp_params
        :class:`DMP` parameters; ``stiffness=None`` chooses one stiffness for all by Algorithm 1.

    Returns
    -------
    list of DMP
    """
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    model = DMP(**dmp_params)
    kins = kinematics_of(demos, model.cutoff_hz, goals)
    K, D = model._gains(demos.n_dims, model._stiffness_for(demos, goals))
    return [DMP(**dmp_params)._fit_kinematics(k, K, D) for k in kins]


def dmp_set_errors(dmp: DMP, demos: DemoSet, goals: Any = None) -> np.ndarray:
    """Mean path error of ``dmp`` from each demonstration's start (at rest) to its goal, shape (n_demos,).

    Parameters
    ----------
    dmp : fitted DMP
    demos : DemoSet
    goals : array_like, shape (n_demos, D), optional
        Default each demonstration's last position.
    """
    return set_errors(dmp, kinematics_of(demos, None, goals), float(demos.dt))
