"""Model selection for LPV-DS on training data only: the configuration whose rollouts follow the training demos best.

For each candidate configuration, fit on the training set, roll it out with
the dsopt protocol from the 20th sample of every *training* demonstration and
score the DTW distance to those demonstrations
(:func:`lfdkit.eval.lasa_protocol.dsopt_rollouts`); keep the candidate with
the smallest mean (among those whose rollouts came to rest).  Test data are
never looked at.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..core.demonstration import DemoSet
from ..core.validation import check_rng
from .model import LPVDS
from .optimization import SolverError

__all__ = ["LASA_CANDIDATES", "training_dtw", "fit_select_by_training_dtw"]

LASA_CANDIDATES: tuple[dict, ...] = (
    {"lyapunov": "pqlf", "n_components": 12},
    {"lyapunov": "pqlf", "n_components": 20},
    {"lyapunov": "poly", "poly_degree": 2, "poly_grid": 20},
    {"lyapunov": "poly", "poly_degree": 2, "poly_grid": 0},
    {"lyapunov": "poly", "poly_degree": 3, "poly_grid": 0},
    {"lyapunov": "poly", "poly_degree": 4, "poly_grid": 0},
)
"""Configurations tried by :func:`fit_select_by_training_dtw` for the LASA benchmark."""


def training_dtw(model: Any, train: DemoSet) -> tuple[float, bool]:
    """Mean dsopt DTWD of the model's rollouts from the training starts, and whether they all came to rest."""
    from ..eval.dtw import dtw_distance
    from ..eval.lasa_protocol import dsopt_rollouts

    res = dsopt_rollouts(model, train)
    d = [dtw_distance(r, demo.x) for r, demo in zip(res.trajectories("x"), train)]
    return float(np.mean(d)), bool(res.converged.all())


def fit_select_by_training_dtw(
    train: DemoSet, candidates: tuple[dict, ...] = LASA_CANDIDATES, rng: Any = None, time_budget_s: float = 9.0
) -> LPVDS:
    """Fit every candidate configuration and keep the one with the smallest training DTWD.

    Parameters
    ----------
    train : DemoSet
        Training demonstrations with velocities (at least 20 samples each).
    candidates : tuple of dict
        Keyword arguments of :class:`LPVDS` (the first one is always tried).
    rng : None, int or Generator
    time_budget_s : float, default 9
        Candidates are skipped once this much time has passed.

    Returns
    -------
    LPVDS
        The selected model, with ``selection_`` (a list of ``(config, train_dtwd, stopped)``)
        and ``selected_config_``.
    """
    rng = check_rng(rng)
    seed = int(rng.integers(2**31))
    t0 = time.perf_counter()
    scored = []
    for i, cfg in enumerate(candidates):
        if i > 0 and time.perf_counter() - t0 > time_budget_s:
            break
        try:
            model = LPVDS(rng=seed, **cfg).fit(train)
        except SolverError:
            continue
        dtw, stopped = training_dtw(model, train)
        scored.append((cfg, dtw, stopped, model))
    if not scored:
        raise SolverError("no LPV-DS candidate could be fitted (every conic solve failed)")
    pool = [s for s in scored if s[2]] or scored
    best = min(pool, key=lambda s: s[1])
    model = best[3]
    model.selection_ = [(s[0], s[1], s[2]) for s in scored]
    model.selected_config_ = best[0]
    model.fit_time_ = time.perf_counter() - t0
    return model
