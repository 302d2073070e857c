"""Model selection of seed 003: K and D by Algorithm 1 (§5.2), the network by Algorithm 2 (§5.3)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.validation import check_rng

from lfdkit.dmp.forcing import average_forcing_work, kinematics_of

__all__ = ["StiffnessSelection", "select_stiffness", "NetworkSelection", "select_network"]

DEFAULT_K_VALUES = tuple(range(2, 61, 2))


@dataclass(frozen=True, eq=False)
class StiffnessSelection:
    """Result of Algorithm 1.

    Attributes
    ----------
    K, D : chosen stiffness and damping ``D = 2 sqrt(K)``.
    K_values : (m,) tested stiffnesses; work : (m,) TotalWork for each (the curve of Fig. 5.3),
        the sum over demonstrations of the mean ``|K f|`` per sample.
    """

    K: float
    D: float
    K_values: np.ndarray
    work: np.ndarray


def select_stiffness(
    demos: DemoSet,
    K_values: Sequence[float] = DEFAULT_K_VALUES,
    cutoff_hz: float | None = 10.0,
    goals: Any = None,
) -> StiffnessSelection:
    """Algorithm 1: the K (with D = 2 sqrt K) that minimises the forcing term's average work.

    Parameters
    ----------
    demos : DemoSet
        The training set.
    K_values : sequence of float, default 2, 4, ..., 60
    cutoff_hz : float or None
        Low-pass cut-off applied before eq. 2.16 (§5.1).
    goals : array_like (n_demos, D), optional

    Returns
    -------
    StiffnessSelection
    """
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    Ks = np.asarray(list(K_values), dtype=float)
    if Ks.ndim != 1 or Ks.size == 0 or np.any(~np.isfinite(Ks)) or np.any(Ks <= 0):
        raise ValueError(f"K_values must be a non-empty list of finite values > 0, got {list(K_values)!r}")
    kins = kinematics_of(demos, cutoff_hz, goals)
    work = np.array([sum(average_forcing_work(k, K, 2.0 * np.sqrt(K)) for k in kins) for K in Ks])
    i = int(np.argmin(work))
    return StiffnessSelection(K=float(Ks[i]), D=float(2.0 * np.sqrt(Ks[i])), K_values=Ks, work=work)


@dataclass(frozen=True, eq=False)
class NetworkSelection:
    """Result of Algorithm 2.

    Attributes
    ----------
    model : the selected :class:`~lfdkit.dmp.ClosedLoopDMP`.
    hidden_sizes : (m,) tried sizes; errors : (m, n_restarts) training-set rollout errors
        (sum over demonstrations of the mean path distance); best : (size index, restart index).
    """

    model: Any
    hidden_sizes: np.ndarray
    errors: np.ndarray
    best: tuple[int, int]


def _train_and_score(job, demos, goals, objects, kwargs):
    hidden, seed = job
    from lfdkit.dmp.closed_loop import ClosedLoopDMP

    model = ClosedLoopDMP(n_hidden=hidden, rng=seed, **kwargs).fit(demos, goals=goals, objects=objects)
    with np.errstate(all="ignore"):
        err = model.training_error(demos, goals)
    return (err if np.isfinite(err) else np.inf), model


def select_network(
    demos: DemoSet,
    hidden_sizes: Sequence[int] = tuple(range(5, 16)),
    n_restarts: int = 5,
    goals: Any = None,
    objects: Any = None,
    K: float | None = None,
    n_jobs: int = -1,
    rng: Any = None,
    progress: bool = True,
    **model_kwargs: Any,
) -> NetworkSelection:
    """Algorithm 2: train ``n_restarts`` networks per hidden size, keep the best training-set rollout.

    K is chosen once by Algorithm 1 (unless given) and shared by every candidate.
    Jobs run in parallel through :func:`lfdkit.core.parallel.sweep`.

    Parameters
    ----------
    demos : DemoSet
    hidden_sizes : sequence of int, default 5..15
    n_restarts : int, default 5
    goals, objects : array_like (n_demos, D), optional
    K : float, optional
    n_jobs : int, default -1
    rng : int or Generator
        Seeds of the restarts are drawn from it.
    progress : bool
        Progress bar.
    **model_kwargs
        Other :class:`~lfdkit.dmp.ClosedLoopDMP` parameters (dead_zone, max_iter, subsample, cutoff_hz).

    Returns
    -------
    NetworkSelection
    """
    from lfdkit.core.parallel import sweep

    sizes = [int(h) for h in hidden_sizes]
    if not sizes or any(h < 1 for h in sizes):
        raise ValueError(f"hidden_sizes must be a non-empty list of integers >= 1, got {list(hidden_sizes)!r}")
    if int(n_restarts) != n_restarts or n_restarts < 1:
        raise ValueError(f"n_restarts must be an integer >= 1, got {n_restarts!r}")
    if K is None:
        K = select_stiffness(demos, cutoff_hz=model_kwargs.get("cutoff_hz", 10.0), goals=goals).K
    rng = check_rng(rng)
    seeds = rng.integers(0, 2**31 - 1, size=(len(sizes), int(n_restarts)))
    jobs = [(h, int(seeds[i, j])) for i, h in enumerate(sizes) for j in range(int(n_restarts))]
    fn = partial(_train_and_score, demos=demos, goals=goals, objects=objects, kwargs={"K": K, **model_kwargs})
    results = sweep(fn, jobs, n_jobs=n_jobs, desc="Algorithm 2 (networks)", progress=progress)
    errors = np.array([r[0] for r in results]).reshape(len(sizes), int(n_restarts))
    flat = int(np.argmin(errors))
    best = (flat // int(n_restarts), flat % int(n_restarts))
    return NetworkSelection(model=results[flat][1], hidden_sizes=np.array(sizes), errors=errors, best=best)
