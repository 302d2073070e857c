"""Errors of generated trajectories: the mean path distance of Algorithm 2 and Table 5.1, the final distance.

Both follow the closed-loop DMP thesis (METU 2010): the error between a demonstration
``x_ref`` and a generated trajectory ``x_gen`` started at its first state is the mean over
samples of ``|x_ref(t) - x_gen(t)|`` at equal times.
"""

from __future__ import annotations

import numpy as np

from lfdkit.core.rollout import RolloutResult

__all__ = ["mean_path_error", "final_distance"]


def mean_path_error(generated: np.ndarray, reference: np.ndarray) -> float:
    """Mean over samples of ``|x_ref(t) - x_gen(t)|`` on the reference's length (Algorithm 2, Table 5.1).

    Parameters
    ----------
    generated : ndarray, shape (T_g, D)
        If shorter than ``reference``, its last point is held.
    reference : ndarray, shape (T_r, D)

    Returns
    -------
    float
    """
    n = reference.shape[0]
    if generated.shape[0] < n:
        pad = np.repeat(generated[-1:], n - generated.shape[0], axis=0)
        generated = np.concatenate([generated, pad], axis=0)
    return float(np.mean(np.linalg.norm(generated[:n] - reference, axis=1)))


def final_distance(result: RolloutResult) -> np.ndarray:
    """Distance of each start's last position to its last goal, shape (n_starts,).

    Parameters
    ----------
    result : RolloutResult
        A DMP rollout (its ``goals`` are set).
    """
    if result.goals is None:
        raise ValueError("final_distance needs a rollout with goals (DMP and ClosedLoopDMP rollouts have them)")
    last = result.n_steps_taken
    idx = np.arange(result.n_starts)
    return np.linalg.norm(result.x[idx, last] - result.goals[idx, last], axis=1)
