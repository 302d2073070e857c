"""Shared pieces of the execution experiments (seed 000 §5.3, seed 003 §5.8): models, placement, metrics.

* :func:`cshape_seds` -- the SEDS reaching model of seed 000 §5.3 trained on
  ``3D_Cshape_bottom.mat`` (seed pre-processing, attractor at the origin);
* :func:`place_reach` -- the demonstrations' starts expressed around a target in
  the robot's workspace, with IK start configurations (residual reported);
* :func:`ideal_path` -- the policy integrated kinematically (perfect tracking);
* :func:`overshoot` -- how far the executed path leaves the ideal path's extent,
  per axis (the seed's "overshoot of 10 cm along the x and y axes").
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .sim import ArmSetup, inverse_kinematics

__all__ = ["CSHAPE_PATH", "WAM_TARGET", "cshape_seds", "place_reach", "ideal_path", "overshoot", "path_deviation"]

CSHAPE_PATH = "/work/shared/data/dsopt/3D_Cshape_bottom.mat"
WAM_TARGET = np.array([0.5, 0.0, 0.55])
"""Attractor of the WAM reaching experiments in the WAM base frame (m): the C-shape's 35 cm rise and
+-20 cm sideways sweep then stay in a well-conditioned region (smallest singular value of J > 0.2)."""


def cshape_seds(path: str = CSHAPE_PATH, n_components: int = 4, max_iter: int = 300, n_points: int = 100, rng: Any = 0):
    """SEDS on the C-shape demonstrations (seed 000 §5.1.3 pre-processing); returns ``(model, demos)``.

    ``demos`` are the pre-processed demonstrations (ending at the origin).
    """
    import warnings

    from ..datasets import load_dataset
    from ..seds import SEDS, seed_preprocessing

    if not Path(path).exists():
        raise FileNotFoundError(f"C-shape data not found: {path}")
    demos = seed_preprocessing(n_points=n_points)(load_dataset(f"dsopt:{path}"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # max_iter-limited fits warn; the model is still stable by construction
        model = SEDS(n_components=n_components, n_restarts=1, rng=rng, progress=False,
                     solver_options={"max_iter": int(max_iter)}).fit(demos)
    return model, demos


def place_reach(setup: ArmSetup, starts_rel: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Starts ``target + starts_rel`` (k, 3), their IK configurations (k, n) and IK residuals (k,) in metres."""
    task = setup.reduced("position")
    starts = np.asarray(target)[None, :] + np.asarray(starts_rel)
    qs, res = [], []
    for x in starts:
        q, r = inverse_kinematics(task, x, setup.q_home)
        qs.append(q)
        res.append(r)
    return starts, np.array(qs), np.array(res)


def ideal_path(policy_velocity, x0: np.ndarray, target: np.ndarray, dt: float = 1e-3, duration: float = 3.0) -> np.ndarray:
    """RK4 integration of ``xdot = v(x, target)`` from ``x0``: the path of a perfectly tracking arm, (T, 3)."""
    n = int(round(duration / dt))
    out = np.empty((n + 1, x0.shape[0]))
    x = np.asarray(x0, dtype=float).copy()
    out[0] = x
    for k in range(n):
        k1 = policy_velocity(x)
        k2 = policy_velocity(x + 0.5 * dt * k1)
        k3 = policy_velocity(x + 0.5 * dt * k2)
        k4 = policy_velocity(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = x
    return out


def overshoot(x: np.ndarray, ideal: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Per-axis excursion (m) of the executed path ``x (T, 3)`` beyond the box spanned by the ideal path and the target."""
    lo = np.minimum(ideal.min(axis=0), target)
    hi = np.maximum(ideal.max(axis=0), target)
    return np.maximum(0.0, x.max(axis=0) - hi) + np.maximum(0.0, lo - x.min(axis=0))


def path_deviation(x: np.ndarray, ideal: np.ndarray, stride: int = 5) -> float:
    """Largest distance (m) of an executed point to the ideal path."""
    pts = x[::stride]
    d = np.linalg.norm(pts[:, None, :] - ideal[None, ::stride, :], axis=2).min(axis=1)
    return float(d.max())
