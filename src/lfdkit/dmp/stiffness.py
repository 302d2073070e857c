"""Stiffness and damping of a DMP by Algorithm 1 of the closed-loop DMP thesis (METU 2010, §5.2).

For every candidate stiffness ``K`` (with critical damping ``D = 2 sqrt(K)``) the forcing term
that reproduces each demonstration is computed from eq. 2.16, ``K f = xddot - K (g - x) + D xdot``,
and its average work, the mean over samples of ``|K f|``, is summed over the demonstrations
(the curve of Fig. 5.3).  The chosen ``K`` minimises it: the spring-damper explains as much of
the motion as it can and the learned forcing term only the rest.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet

from lfdkit.dmp.forcing import average_forcing_work, kinematics_of

__all__ = ["StiffnessSelection", "select_stiffness", "DEFAULT_STIFFNESS_VALUES"]

DEFAULT_STIFFNESS_VALUES = tuple(float(k) for k in range(2, 61, 2))
"""Candidates of Algorithm 1: K = 2, 4, ..., 60 (1/s^2)."""


@dataclass(frozen=True, eq=False)
class StiffnessSelection:
    """Result of Algorithm 1.

    Attributes
    ----------
    stiffness : float
        The chosen ``K``.
    damping : float
        ``D = 2 sqrt(K)``.
    stiffness_values : ndarray, shape (m,)
        The candidates.
    work : ndarray, shape (m,)
        Total average work of the forcing term for each candidate (Fig. 5.3): the sum over
        demonstrations of the mean ``|K f|`` per sample.
    """

    stiffness: float
    damping: float
    stiffness_values: np.ndarray
    work: np.ndarray


def select_stiffness(
    demos: DemoSet,
    stiffness_values: Sequence[float] = DEFAULT_STIFFNESS_VALUES,
    cutoff_hz: float | None = 10.0,
    goals: Any = None,
) -> StiffnessSelection:
    """Algorithm 1: the stiffness K (with D = 2 sqrt K) that minimises the forcing term's average work.

    Parameters
    ----------
    demos : DemoSet
        The training set.
    stiffness_values : sequence of float, default 2, 4, ..., 60
    cutoff_hz : float or None, default 10
        Low-pass cut-off of the velocities before eq. 2.16 (§5.1); None uses the data as given.
    goals : array_like, shape (n_demos, D), optional
        Goal of each demonstration; default its last position.

    Returns
    -------
    StiffnessSelection
    """
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    Ks = np.asarray(list(stiffness_values), dtype=float)
    if Ks.ndim != 1 or Ks.size == 0 or np.any(~np.isfinite(Ks)) or np.any(Ks <= 0):
        raise ValueError(
            f"stiffness_values must be a non-empty list of finite values > 0, got {list(stiffness_values)!r}"
        )
    kins = kinematics_of(demos, cutoff_hz, goals)
    work = np.array([sum(average_forcing_work(k, K, 2.0 * np.sqrt(K)) for k in kins) for K in Ks])
    i = int(np.argmin(work))
    return StiffnessSelection(stiffness=float(Ks[i]), damping=float(2.0 * np.sqrt(Ks[i])), stiffness_values=Ks,
                              work=work)
