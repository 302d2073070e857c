"""Shared pieces of the seed 003 experiments (used by the ``lfdkit bench dmp-*`` plug-ins)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet

__all__ = ["fit_reaching_cldmp", "add_selection_arguments", "path_errors"]


def add_selection_arguments(parser) -> None:
    """Algorithm 2 options shared by the reaching benchmarks (reduced grid by default for speed)."""
    parser.add_argument("--hidden", default="5,10,15", help="hidden sizes (seed: 5-15; default 5,10,15)")
    parser.add_argument("--restarts", type=int, default=2, help="restarts per size (seed: 5; default 2)")
    parser.add_argument("--max-iter", type=int, default=100, help="LM iterations (default 100)")
    parser.add_argument("--train-subsample", type=int, default=3, help="train on every n-th sample (default 3)")
    parser.add_argument("--jobs", type=int, default=-1, help="parallel jobs (default all cores)")
    parser.add_argument("--seed", type=int, default=0)


def _sizes(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",") if s]


def fit_reaching_cldmp(train: DemoSet, args: Any, K: float | None = None, progress: bool = True):
    """Algorithm 2 on a reaching training set (goal offsets from ``train.meta['objects']``)."""
    from .selection import select_network

    sel = select_network(
        train, hidden_sizes=_sizes(args.hidden), n_restarts=args.restarts, objects=train.meta["objects"], K=K,
        n_jobs=args.jobs, rng=args.seed, progress=progress, max_iter=args.max_iter, subsample=args.train_subsample,
    )
    return sel


def path_errors(model, test: DemoSet, goal: np.ndarray) -> np.ndarray:
    """Mean distance between generated and test trajectories (Table 5.1), from each test start at rest."""
    from ._rollout import mean_path_error

    T = max(d.n_samples for d in test)
    starts = np.stack([d.x[0] for d in test])
    res = model.rollout(x0=starts, goal=goal, dt=float(test.dt), n_steps=T - 1)
    return np.array([mean_path_error(res.x[i], d.x) for i, d in enumerate(test)])
