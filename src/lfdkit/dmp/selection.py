"""Network selection of the closed-loop DMP by Algorithm 2 of the closed-loop DMP thesis (METU 2010, §5.3).

For every hidden-layer size ``n_init`` networks are trained from different random
initialisations; each is scored by its rollout error on the training set, the sum over
demonstrations of the mean distance ``|x_demo(t) - x_gen(t)|`` between the demonstration and the
trajectory generated from its first state (:meth:`ClosedLoopDMP.training_error`), and the best
network is kept.  The stiffness is chosen once by Algorithm 1 (:func:`select_stiffness`) and
shared by every candidate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.parallel import sweep
from lfdkit.core.validation import check_rng

from lfdkit.dmp.closed_loop import ClosedLoopDMP
from lfdkit.dmp.stiffness import select_stiffness

__all__ = ["NetworkSelection", "select_network"]


@dataclass(frozen=True, eq=False)
class NetworkSelection:
    """Result of Algorithm 2.

    Attributes
    ----------
    model : ClosedLoopDMP
        The selected, fitted model.
    hidden_sizes : ndarray of int, shape (m,)
        The tried sizes.
    errors : ndarray, shape (m, n_init)
        Training-set rollout errors (sum over demonstrations of the mean path distance).
    best : tuple of int
        (size index, initialisation index) of the selected model.
    """

    model: ClosedLoopDMP
    hidden_sizes: np.ndarray
    errors: np.ndarray
    best: tuple[int, int]


def _train_and_score(job, demos, goals, objects, kwargs):
    hidden, seed = job
    model = ClosedLoopDMP(n_hidden=hidden, rng=seed, **kwargs).fit(demos, goals=goals, objects=objects)
    with np.errstate(all="ignore"):
        err = model.training_error(demos, goals)
    return (err if np.isfinite(err) else np.inf), model


def select_network(
    demos: DemoSet,
    hidden_sizes: Sequence[int] = tuple(range(5, 16)),
    n_init: int = 5,
    goals: Any = None,
    objects: Any = None,
    stiffness: float | None = None,
    n_jobs: int = -1,
    rng: Any = None,
    progress: bool = True,
    **model_params: Any,
) -> NetworkSelection:
    """Algorithm 2: train ``n_init`` networks per hidden size, keep the best training-set rollout.

    Jobs run in parallel through :func:`lfdkit.core.parallel.sweep`.

    Parameters
    ----------
    demos : DemoSet
    hidden_sizes : sequence of int, default 5..15
    n_init : int, default 5
        Random initialisations per hidden size.
    goals, objects : array_like, shape (n_demos, D), optional
        As in :meth:`ClosedLoopDMP.fit`.
    stiffness : float, optional
        K of every candidate; default chosen once by Algorithm 1.
    n_jobs : int, default -1
        Parallel jobs (-1: all cores).
    rng : int or Generator, optional
        The initialisations' seeds are drawn from it.
    progress : bool, default True
        Progress bar.
    **model_params
        Other :class:`ClosedLoopDMP` parameters (``dead_zone``, ``max_iter``, ``subsample``,
        ``cutoff_hz``, ``ridge``, ``refine``, ...).

    Returns
    -------
    NetworkSelection
    """
    sizes = [int(h) for h in hidden_sizes]
    if not sizes or any(h < 1 for h in sizes):
        raise ValueError(f"hidden_sizes must be a non-empty list of integers >= 1, got {list(hidden_sizes)!r}")
    if isinstance(n_init, bool) or int(n_init) != n_init or n_init < 1:
        raise ValueError(f"n_init must be an integer >= 1, got {n_init!r}")
    n_init = int(n_init)
    if stiffness is None:
        stiffness = select_stiffness(demos, cutoff_hz=model_params.get("cutoff_hz", 10.0), goals=goals).stiffness
    rng = check_rng(rng)
    seeds = rng.integers(0, 2**31 - 1, size=(len(sizes), n_init))
    jobs = [(h, int(seeds[i, j])) for i, h in enumerate(sizes) for j in range(n_init)]
    fn = partial(_train_and_score, demos=demos, goals=goals, objects=objects,
                 kwargs={"stiffness": stiffness, **model_params})
    results = sweep(fn, jobs, n_jobs=n_jobs, desc="Algorithm 2 (networks)", progress=progress)
    errors = np.array([r[0] for r in results]).reshape(len(sizes), n_init)
    flat = int(np.argmin(errors))
    best = (flat // n_init, flat % n_init)
    return NetworkSelection(model=results[flat][1], hidden_sizes=np.array(sizes), errors=errors, best=best)
