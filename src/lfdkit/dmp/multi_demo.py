"""Multi-demonstration baselines for the classic DMP (seed 003 §5.5).

* **optimization**: a DMP is trained on each demonstration and used to generate
  every training trajectory (from its start, to its goal); the one with the
  smallest overall error is kept;
* **averaging**: a DMP is trained on each demonstration and the final weights
  (and duration) are the mean over demonstrations.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet

from lfdkit.dmp._rollout import mean_path_error
from lfdkit.dmp.dmp import DMP
from lfdkit.dmp.forcing import kinematics_of

__all__ = ["fit_dmp_per_demo", "fit_dmp_averaging", "fit_dmp_optimization", "dmp_set_errors"]


def fit_dmp_per_demo(demos: DemoSet, goals: Any = None, **dmp_kwargs: Any) -> list[DMP]:
    """One :class:`DMP` per demonstration (same basis and gains)."""
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    kins = kinematics_of(demos, dmp_kwargs.get("cutoff_hz"), goals)
    return [DMP(**dmp_kwargs)._fit_kinematics(k) for k in kins]


def dmp_set_errors(dmp: DMP, demos: DemoSet, goals: Any = None) -> np.ndarray:
    """Mean path error of ``dmp`` from each demonstration's start (zero velocity) to its goal, (n_demos,)."""
    kins = kinematics_of(demos, None, goals)
    T = max(len(k.t) for k in kins)
    res = dmp.rollout(x0=np.stack([k.x[0] for k in kins]), goal=np.stack([k.goal for k in kins]),
                      dt=float(demos.dt), n_steps=T - 1)
    return np.array([mean_path_error(res.x[i], k.x) for i, k in enumerate(kins)])


def fit_dmp_optimization(demos: DemoSet, goals: Any = None, **dmp_kwargs: Any) -> tuple[DMP, np.ndarray]:
    """The single-demonstration DMP that best reproduces the whole training set (§5.5, "optimization").

    Returns
    -------
    dmp : DMP
    errors : ndarray (n_demos,)
        Summed mean path error over the training set of the DMP learned from each demonstration.
    """
    dmps = fit_dmp_per_demo(demos, goals, **dmp_kwargs)
    errors = np.array([float(np.sum(dmp_set_errors(m, demos, goals))) for m in dmps])
    errors[~np.isfinite(errors)] = np.inf
    return dmps[int(np.argmin(errors))], errors


def fit_dmp_averaging(demos: DemoSet, goals: Any = None, **dmp_kwargs: Any) -> DMP:
    """A DMP whose weights, duration, start and goal are the means over per-demonstration DMPs (§5.5)."""
    dmps = fit_dmp_per_demo(demos, goals, **dmp_kwargs)
    avg = dmps[0]
    avg.weights_ = np.mean([m.weights_ for m in dmps], axis=0)
    avg.tau_ = float(np.mean([m.tau_ for m in dmps]))
    avg.x0_ = np.mean([m.x0_ for m in dmps], axis=0)
    avg.goal_ = np.mean([m.goal_ for m in dmps], axis=0)
    return avg
