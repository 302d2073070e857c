"""Minimal intervention control along a TP-GMM flow tube (seed 002 §II-C, eqs. 4-6).

The reference ``N(x_hat_n, Sigma_hat_n)`` of a reproduction is tracked by the
double-integrator law ``u = K^P_n (x_hat_n - x_n) - K^V_n xdot_n`` (eq. 4) with
gains from :mod:`lfdkit.control.lqr`: finite-horizon LQR with
``Q_n = Sigma_hat_n^-1`` (eq. 5), infinite-horizon LQR per step (eq. 6), or the
constant-gain baseline.  With moving frames the reproduction is recomputed at
every step from the frames as currently seen (held fixed over the remaining
horizon), and so are the finite-horizon gains.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.lqr import (
    check_weight_matrix,
    double_integrator,
    finite_horizon_lqr,
    position_cost,
    precision_from_covariance,
    tracking_gains,
)
from ..core.validation import check_array
from .frames import FrameSet

__all__ = ["CONTROLLERS", "MICResult", "minimal_intervention_rollout"]

CONTROLLERS = ("lqr-finite", "lqr-infinite", "pd")


@dataclass(frozen=True, eq=False)
class MICResult:
    """A tracking run along a flow tube.

    Attributes
    ----------
    t : ndarray, shape (T,)
    x, xdot : ndarray, shape (T + 1, d)
    u : ndarray, shape (T, d)
        Accelerations commanded by eq. (4).
    x_ref : ndarray, shape (T, d)
    cov : ndarray, shape (T, d, d)
        Reference covariances (as known when each command was computed).
    KP, KV : ndarray, shape (T, d, d)
        Stiffness and damping used at each step.
    controller : str
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    u: np.ndarray
    x_ref: np.ndarray
    cov: np.ndarray
    KP: np.ndarray
    KV: np.ndarray
    controller: str


def minimal_intervention_rollout(
    model,
    frames: FrameSet,
    controller: str = "lqr-finite",
    R: Any = 1.0,
    t: Any = None,
    x0: Any = None,
    xdot0: Any = None,
    stiffness: float = 100.0,
    damping_ratio: float = 1.0 / np.sqrt(2.0),
    max_condition: float = 1e8,
) -> MICResult:
    """Reproduce with a fitted :class:`~lfdkit.tpgmm.TPGMM` and track the flow tube.

    Parameters
    ----------
    model : TPGMM
    frames : FrameSet or sequence of TaskFrame
        Fixed, or moving with one step per query time.
    controller : {"lqr-finite", "lqr-infinite", "pd"}
    R : array_like or float
        Command weight of eqs. (5)-(6), positive definite.
    t : array_like, shape (T,), optional
        Time grid (default: the model's training grid); the control period is its step.
    x0, xdot0 : array_like, shape (d,), optional
        Initial state (default: the reference start, at rest).
    stiffness, damping_ratio : float
        Of the constant-gain baseline.
    max_condition : float
        Regularisation of singular reference covariances (warned).

    Returns
    -------
    MICResult
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    frames = model.check_frames(frames)
    t = model.t_ref_ if t is None else check_array(t, "t", ndim=1)
    if t is None or t.shape[0] < 2:
        raise ValueError("a time grid of at least 2 steps is needed")
    dt = float(np.median(np.diff(t)))
    T = t.shape[0]
    d = model.n_dims_ - 1
    R = check_weight_matrix(R, d, "R")
    if not frames.is_moving:
        rep = model.reproduce(frames, t)
        KP, KV = tracking_gains(rep.cov, dt, controller, R, stiffness, damping_ratio, max_condition)
        x_ref, cov = rep.mean, rep.cov
    else:
        frames = frames.expand(T)
        x_ref = np.empty((T, d))
        cov = np.empty((T, d, d))
        KP = np.empty((T, d, d))
        KV = np.empty((T, d, d))
        A, B = double_integrator(d, dt)
        for n in range(T):
            held = frames.hold(n)
            if controller == "lqr-finite":
                rep = model.reproduce(held, t[n:])
                Q = precision_from_covariance(rep.cov, max_condition, "reference covariance")
                K = finite_horizon_lqr(A, B, position_cost(Q), R, check=False).K[0]
                KP[n], KV[n] = K[:, :d], K[:, d:]
            else:
                rep = model.reproduce(held, t[n : n + 1])
                kp, kv = tracking_gains(rep.cov, dt, controller, R, stiffness, damping_ratio, max_condition)
                KP[n], KV[n] = kp[0], kv[0]
            x_ref[n], cov[n] = rep.mean[0], rep.cov[0]
    from ..control.lqr import simulate_tracking

    sim = simulate_tracking(x_ref, KP, KV, dt, x0, xdot0)
    return MICResult(t, sim.x, sim.xdot, sim.u, x_ref, cov, KP, KV, controller)
