"""Distances between an observed motion and the motions a model imagines, for online recognition.

The pieces of the rules of :class:`lfdkit.recognition.OnlineRecognizer` (the closed-loop DMP
thesis, METU 2010, §5.7): distances to imagined paths (:func:`path_distances`), the causal
state estimate from which continuations are launched (:func:`causal_state_estimate`), the
squared distances to those continuations (:func:`continuation_distances`) and to the rollout
from the first observed state (:func:`first_state_distances`), and the shrinkage of per-action
noise scales (:func:`shrink_variances`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["path_distances", "causal_state_estimate", "continuation_distances", "first_state_distances",
           "shrink_variances"]


def path_distances(observed: np.ndarray, paths: np.ndarray, metric: str = "time") -> np.ndarray:
    """Per-sample distance of an observation to each imagined path.

    Parameters
    ----------
    observed : (N, D); paths : (P, T, D) with T >= N; metric : "time" (same sample) or
        "path" (nearest point of the whole imagined path).

    Returns
    -------
    ndarray (N, P)
    """
    n = observed.shape[0]
    if metric == "time":
        return np.linalg.norm(paths[:, :n] - observed[None], axis=2).T
    out = np.empty((n, paths.shape[0]))
    for p in range(paths.shape[0]):
        d2 = (np.sum(observed**2, axis=1)[:, None] + np.sum(paths[p] ** 2, axis=1)[None, :]
              - 2.0 * observed @ paths[p].T)
        out[:, p] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def causal_state_estimate(observed: np.ndarray, dt: float, window: int = 7, degree: int = 2,
                          xdot0: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at every sample from the samples seen so far (no look-ahead).

    A polynomial of ``degree`` is fitted by least squares to the last ``window`` samples
    (fewer at the start) and evaluated with its derivative at the newest one (the end-point
    Savitzky-Golay filter); it averages out measurement noise that a finite difference
    would amplify by ``1/dt``.

    Parameters
    ----------
    observed : (N, D); dt : float; window : int >= 2; degree : int >= 1.
    xdot0 : (D,), optional
        Velocity at the first sample (default 0: a motion observed from rest).

    Returns
    -------
    X, V : ndarray (N, D) each.
    """
    n = observed.shape[0]
    X = np.array(observed, dtype=float)
    V = np.zeros_like(X)
    if xdot0 is not None:
        V[0] = np.asarray(xdot0, dtype=float).reshape(-1)
    coeffs = {}
    for k in range(1, n):
        w = min(int(window), k + 1)
        if w not in coeffs:
            tt = np.arange(-w + 1, 1, dtype=float)
            pinv = np.linalg.pinv(np.vander(tt, min(int(degree), w - 1) + 1, increasing=True))
            coeffs[w] = (pinv[0], pinv[1] / dt)
        cp, cv = coeffs[w]
        if w == int(window):  # the rest has the full window: one vectorised pass
            win = np.lib.stride_tricks.sliding_window_view(observed[k - w + 1:], w, axis=0)  # (n-k, D, w)
            X[k:] = win @ cp
            V[k:] = win @ cv
            break
        seg = observed[k - w + 1 : k + 1]
        X[k], V[k] = cp @ seg, cv @ seg
    return X, V


def continuation_distances(model: Any, goal: np.ndarray, observed: np.ndarray, X: np.ndarray, V: np.ndarray,
                           dt: float, horizon: int, launch_every: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Squared distances of the observations to continuations imagined from the observed states.

    From every ``launch_every``-th sample s the model is rolled out from the estimated state
    ``(X[s], V[s])`` (the first observed point itself at s = 0) towards ``goal`` for
    ``1.5 horizon`` samples; observation i in (s, s + horizon] is compared with the
    nearest point of that continuation (integration steps no longer than the model's
    training period, ``model.dt_``).

    Returns
    -------
    sq : (N,) sum over the continuations covering sample i of the squared distance;
    cov : (N,) how many continuations cover sample i.
    """
    n = observed.shape[0]
    S = np.arange(0, n - 1, int(launch_every))
    x0, v0 = X[S].copy(), V[S].copy()
    x0[0] = observed[0]
    sub = max(1, int(np.ceil(dt / float(getattr(model, "dt_", dt)) - 1e-9)))
    n_img = int(np.ceil(1.5 * horizon))
    paths = model.rollout(x0=x0, goal=np.broadcast_to(goal, x0.shape), xdot0=v0, dt=dt / sub, n_steps=n_img * sub).x[:, ::sub]
    sq, cov = np.zeros(n), np.zeros(n)
    for li, s in enumerate(S):
        hi = min(n, s + int(horizon) + 1)
        seg = observed[s + 1 : hi]
        d2 = (np.sum(seg**2, axis=1)[:, None] + np.sum(paths[li] ** 2, axis=1)[None, :] - 2.0 * seg @ paths[li].T)
        sq[s + 1 : hi] += np.maximum(d2.min(axis=1), 0.0)
        cov[s + 1 : hi] += 1.0
    return sq, cov


def first_state_distances(model: Any, goal: np.ndarray, observed: np.ndarray, dt: float, xdot0: Any = None) -> np.ndarray:
    """Time-aligned distances of the observations to the model's rollout from the first observed state.

    The imagined trajectory of METU 2010 §5.7: ``model`` is rolled out from ``observed[0]`` with
    velocity ``xdot0`` (default 0) towards ``goal`` for ``N - 1`` samples of ``dt``
    (integration steps no longer than the model's training period ``model.dt_``).

    Parameters
    ----------
    model : fitted model with ``rollout``; goal : (D,); observed : (N, D); dt : float;
    xdot0 : (D,), optional.

    Returns
    -------
    ndarray (N,), ``|x_obs(t_i) - x_imagined(t_i)|`` (0 at i = 0).
    """
    n = observed.shape[0]
    sub = max(1, int(np.ceil(dt / float(getattr(model, "dt_", dt)) - 1e-9)))
    path = model.rollout(x0=observed[0], goal=goal, xdot0=xdot0, dt=dt / sub, n_steps=max(1, (n - 1) * sub)).x[0, ::sub]
    return np.linalg.norm(path[:n] - observed, axis=1)


def shrink_variances(own: Any, pooled: float, shrinkage: float) -> np.ndarray:
    """Shrink per-class variances towards a pooled one in log space.

    ``log v_a = (1 - lam) log own_a + lam log pooled``: a geometric interpolation, so a class
    calibrated on a few demonstrations cannot get an arbitrarily small or large scale.

    Parameters
    ----------
    own : array_like (n_classes,), positive; pooled : float > 0; shrinkage : float in [0, 1].

    Returns
    -------
    ndarray (n_classes,)
    """
    own = np.asarray(own, dtype=float)
    if np.any(own <= 0) or not pooled > 0:
        raise ValueError(f"variances must be positive, got own min {own.min() if own.size else None!r}, pooled {pooled!r}")
    if not 0.0 <= float(shrinkage) <= 1.0:
        raise ValueError(f"shrinkage must be in [0, 1], got {shrinkage!r}")
    return np.exp((1.0 - shrinkage) * np.log(own) + shrinkage * np.log(float(pooled)))
