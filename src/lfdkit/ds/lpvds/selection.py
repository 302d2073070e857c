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

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.validation import check_rng
from lfdkit.ds.lpvds.model import LPVDS
from lfdkit.ds.lpvds.optimization import SolverError

__all__ = ["LASA_CANDIDATES", "POLY_CANDIDATES", "training_dtw", "perturbed_dtw", "fit_select_by_training_dtw"]

LASA_CANDIDATES: tuple[dict, ...] = (
    {"model": "clfdm", "n_components": 10, "n_terms": 4},
    {"lyapunov": "pqlf", "n_components": 12},
    {"lyapunov": "poly", "poly_degree": 2, "poly_grid": 0},
)
"""Configurations tried by :func:`fit_select_by_training_dtw` for the LASA benchmark
(``model="clfdm"`` selects :class:`~lfdkit.ds.clfdm.CLFDM`, otherwise :class:`LPVDS`)."""

POLY_CANDIDATES: tuple[dict, ...] = (
    {"lyapunov": "pqlf", "n_components": 12},
    {"lyapunov": "pqlf", "n_components": 20},
    {"lyapunov": "poly", "poly_degree": 2, "poly_grid": 20},
    {"lyapunov": "poly", "poly_degree": 2, "poly_grid": 0},
    {"lyapunov": "poly", "poly_degree": 3, "poly_grid": 0},
    {"lyapunov": "poly", "poly_degree": 4, "poly_grid": 0},
)
"""The earlier LASA candidate set (LPV-DS only: P-QLF and polynomial V)."""


def perturbed_dtw(model: Any, train: DemoSet, factor: float = 1.0) -> float:
    """Mean DTWD from starts pushed *outside* the training starts' spread.

    Start ``i`` is ``x_i + factor (x_i - mean_j x_j)`` (``x_i`` the dsopt start
    sample of training demo ``i``), compared with demo ``i``: a cheap stand-in
    for unseen demonstrations, whose starts typically lie beyond the training ones.
    """
    from lfdkit.core.rollout import StopRule, rollout
    from lfdkit.core.dtw import dtw_distance
    from lfdkit.eval.lasa_protocol import DSOPT_DT, DSOPT_MAX_STEPS, DSOPT_PATIENCE, DSOPT_START_SAMPLE, DSOPT_VELOCITY_TOL

    x0 = np.stack([d.x[DSOPT_START_SAMPLE - 1] for d in train])
    x0 = x0 + float(factor) * (x0 - x0.mean(axis=0))
    stop = StopRule(velocity_tol=DSOPT_VELOCITY_TOL, patience=DSOPT_PATIENCE, all_together=True)
    res = rollout(lambda x, t: model.velocity(x), x0, dt=DSOPT_DT, n_steps=DSOPT_MAX_STEPS, method="euler", stop=stop)
    return float(np.mean([dtw_distance(r, d.x) for r, d in zip(res.trajectories("x"), train)]))


def training_dtw(model: Any, train: DemoSet) -> tuple[float, bool]:
    """Mean dsopt DTWD of the model's rollouts from the training starts, and whether they all came to rest."""
    from lfdkit.core.dtw import dtw_distance
    from lfdkit.eval.lasa_protocol import dsopt_rollouts

    res = dsopt_rollouts(model, train)
    d = [dtw_distance(r, demo.x) for r, demo in zip(res.trajectories("x"), train)]
    return float(np.mean(d)), bool(res.converged.all())


def fit_select_by_training_dtw(
    train: DemoSet, candidates: tuple[dict, ...] = LASA_CANDIDATES, rng: Any = None, time_budget_s: float = 6.0,
    perturbed: bool = True,
    check_starts: int = 100,
) -> Any:
    """Fit every candidate configuration and keep the one with the smallest (training, perturbed) DTWD.

    Parameters
    ----------
    train : DemoSet
        Training demonstrations with velocities (at least 20 samples each).
    candidates : tuple of dict
        Keyword arguments of :class:`LPVDS` (the first one is always tried).
    rng : None, int or Generator
    time_budget_s : float, default 6
        Later candidates are skipped once this much time has passed.
    perturbed : bool, default True
        Score by the mean of the training DTWD and :func:`perturbed_dtw` (else the training DTWD alone).
    check_starts : int, default 100
        Random starts of a quick convergence test (0 = none); candidates that
        miss the attractor from any of them are used only if no candidate passes.

    Returns
    -------
    LPVDS or CLFDM
        The selected model, with ``selection_`` (a list of ``(config, train_dtwd, stopped)``)
        and ``selected_config_``.
    """
    from lfdkit.ds.clfdm import CLFDM

    rng = check_rng(rng)
    seed = int(rng.integers(2**31))
    t0 = time.perf_counter()
    scored = []
    for i, cfg in enumerate(candidates):
        if i > 0 and time.perf_counter() - t0 > time_budget_s:
            break
        try:
            kw = {k: v for k, v in cfg.items() if k != "model"}
            cls = CLFDM if cfg.get("model") == "clfdm" else LPVDS
            model = cls(rng=seed, **kw).fit(train)
        except SolverError:
            continue
        dtw, stopped = training_dtw(model, train)
        if perturbed:
            dtw = 0.5 * (dtw + perturbed_dtw(model, train))
        if check_starts:
            from lfdkit.eval.lasa_protocol import converged_fraction

            stopped = stopped and converged_fraction(model, train, n_starts=check_starts, rng=seed,
                                                     progress=False) == 1.0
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
