"""The closed-loop DMP section of ``make demo`` (LASA, fast)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

__all__ = ["demo_cldmp_lasa"]


def demo_cldmp_lasa(out_dir: str | Path, shape: str = "Angle") -> dict:
    """Fit a closed-loop DMP on LASA ``shape`` (demos 1-4), roll it out from all 7 starts, plot.

    The network is trained on the one-step targets and then refined on the rollout error
    (:class:`~lfdkit.dmp.RolloutRefinement` defaults).

    Returns
    -------
    dict with ``fit_s``, ``figure`` (PNG path), ``model`` (file), ``mean_path_error_train`` and
    ``mean_path_error_test`` (mm, mean distance to the demonstration at equal times),
    ``max_final_distance`` (mm).
    """
    from lfdkit.datasets import load_lasa

    from lfdkit.dmp import ClosedLoopDMP, RolloutRefinement, final_distance, mean_path_error

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    demos = load_lasa(shape)
    train, test = demos.select(range(4)), demos.select(range(4, len(demos)))
    t0 = time.perf_counter()
    model = ClosedLoopDMP(n_hidden=10, stiffness=None, cutoff_hz=None, subsample=8, max_iter=150, refine=RolloutRefinement(),
                          rng=0).fit(train)
    fit_s = time.perf_counter() - t0
    goal = np.zeros(demos.n_dims)
    starts = np.stack([d.x[0] for d in demos])
    T = max(d.n_samples for d in demos)
    res = model.rollout(starts, goal, xdot0=np.stack([d.xdot[0] for d in demos]), dt=float(demos.dt), n_steps=int(1.5 * T))
    errs = [mean_path_error(res.x[i], d.x) for i, d in enumerate(demos)]
    from lfdkit.viz import plot_rollouts, save_figure

    fig = plot_rollouts(res.trajectories(), demos)
    fig.suptitle(f"closed-loop DMP on LASA {shape}: trained on demos 1-4, rollouts from all 7 starts")
    fig_path = save_figure(fig, out / "closed-loop-dmp.png")
    model_path = model.save(out / "cldmp-model.npz")
    return {
        "fit_s": fit_s,
        "figure": str(fig_path),
        "model": str(model_path),
        "mean_path_error_train": float(np.mean(errs[:4])),
        "mean_path_error_test": float(np.mean(errs[4:])),
        "max_final_distance": float(final_distance(res).max()),
    }
