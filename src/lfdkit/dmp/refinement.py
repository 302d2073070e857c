"""Rollout refinement of a closed-loop DMP's network (multiple shooting; not part of METU 2010).

The network of eq. 3.1 of the closed-loop DMP thesis (METU 2010) is trained on one-step
targets (the forcing values of eq. 2.16 at the demonstrated states).  A small error of ``f``
moves a rollout off the demonstrated states, where ``f`` was never trained, and the errors
compound.  Refinement continues Levenberg-Marquardt on what Algorithm 2 scores, the
*rollout* error, by multiple shooting: every demonstration is cut into segments that start at
its recorded state ``(x, xdot)`` every ``stride`` samples and last ``horizon`` samples; each
segment is integrated with the model (Euler, the rollout kernel) and compared with the
demonstration, and the residuals ``(x_rollout - x_demo) / extent`` of all segments are
minimised over the network weights.  Short segments keep the problem well conditioned (no
long chaotic rollouts) while still penalising the drift one-step training cannot see.

The Jacobian is taken by forward differences: ``P + 1`` vectorised rollouts of every segment
per iteration (P ~ 100 weights for Algorithm 2's 5-15 hidden units).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.dmp.forcing import Kinematics
from lfdkit.dmp.lm import levenberg_marquardt
from lfdkit.dmp.network import mlp_pack, mlp_unpack

__all__ = ["RolloutRefinement", "ShootingSegments", "shooting_segments", "refine_network"]


@dataclass(frozen=True)
class RolloutRefinement:
    """Settings of the rollout refinement (module docstring).

    Attributes
    ----------
    max_iter : int, default 15
        Levenberg-Marquardt iterations.
    horizon : int, default 100
        Samples per shooting segment (of the series subsampled by ``subsample``).
    stride : int, default 25
        A segment starts every ``stride`` samples of each demonstration.
    subsample : int, default 4
        Every n-th demonstration sample; the segments are integrated with ``subsample`` times
        the training period.
    ridge : float, default 1e-4
        Ridge penalty (weight decay) per segment sample: LM minimises
        ``1/2 |r|^2 + 1/2 lambda m |W|^2`` with ``m = n_segments x horizon`` (residuals in units
        of the motion's extent).

    The defaults are the best of a leave-one-out on LASA demos 1-4 (train on three, roll out from
    the fourth's start; all 30 shapes): horizons 25, 50, 100, 200; ridge 1e-3, 1e-4, 1e-5;
    15 or 30 iterations.
    """

    max_iter: int = 15
    horizon: int = 100
    stride: int = 25
    subsample: int = 4
    ridge: float = 1e-4

    def __post_init__(self) -> None:
        for name in ("max_iter", "horizon", "stride", "subsample"):
            val = getattr(self, name)
            if isinstance(val, bool) or int(val) != val or val < 1:
                raise ValueError(f"RolloutRefinement.{name} must be an integer >= 1, got {val!r}")
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ValueError(f"RolloutRefinement.ridge must be finite and >= 0, got {self.ridge!r}")

    def to_dict(self) -> dict:
        return {"max_iter": int(self.max_iter), "horizon": int(self.horizon), "stride": int(self.stride),
                "subsample": int(self.subsample), "ridge": float(self.ridge)}


@dataclass(frozen=True, eq=False)
class ShootingSegments:
    """Segments of demonstrations for :func:`refine_network`.

    Attributes
    ----------
    x0, xdot0, goal : (S, D) start state and goal of every segment;
    target : (S, horizon + 1, D) demonstrated positions (padded with the last sample past the end);
    dt : float, integration period (training period x subsample).
    """

    x0: np.ndarray
    xdot0: np.ndarray
    goal: np.ndarray
    target: np.ndarray
    dt: float

    def concat(self, other: ShootingSegments) -> ShootingSegments:
        if other.target.shape[1:] != self.target.shape[1:] or other.dt != self.dt:
            raise ValueError("segments to join must have the same horizon, dimension and period")
        return ShootingSegments(np.vstack([self.x0, other.x0]), np.vstack([self.xdot0, other.xdot0]),
                                np.vstack([self.goal, other.goal]), np.concatenate([self.target, other.target]),
                                self.dt)


def shooting_segments(kins: Sequence[Kinematics], dt: float, settings: RolloutRefinement) -> ShootingSegments:
    """Cut demonstrations into shooting segments (module docstring).

    Parameters
    ----------
    kins : kinematics of the demonstrations (unfiltered ``x``, ``xdot``; their goals).
    dt : float, their sampling period.
    settings : RolloutRefinement

    Returns
    -------
    ShootingSegments
    """
    sub, H, stride = int(settings.subsample), int(settings.horizon), int(settings.stride)
    x0, v0, g, T = [], [], [], []
    for k in kins:
        x, v = k.x[::sub], k.xdot[::sub]
        for s in range(0, max(1, len(x) - 1), stride):
            seg = x[s : s + H + 1]
            if len(seg) < H + 1:
                seg = np.vstack([seg, np.repeat(seg[-1:], H + 1 - len(seg), axis=0)])
            x0.append(x[s])
            v0.append(v[s])
            g.append(k.goal)
            T.append(seg)
    return ShootingSegments(np.array(x0), np.array(v0), np.array(g), np.array(T), float(dt) * sub)


def refine_network(model: Any, segments: ShootingSegments, settings: RolloutRefinement) -> tuple[Any, np.ndarray]:
    """Levenberg-Marquardt on the multiple-shooting rollout residuals of ``model`` (module docstring).

    Parameters
    ----------
    model : fitted :class:`~lfdkit.dmp.ClosedLoopDMP`; its ``net_`` is replaced by the result.
    segments : ShootingSegments
    settings : RolloutRefinement

    Returns
    -------
    net : the refined MLPParams (also set on ``model``); loss_history : (n,) LM losses.
    """
    n_in, n_hidden, n_out = model.net_.shape
    scale = float(model.extent_) if getattr(model, "extent_", None) else 1.0
    H = segments.target.shape[1] - 1
    goals = np.ascontiguousarray(np.broadcast_to(segments.goal, (H + 1, *segments.goal.shape)))
    no_hold = np.zeros(H + 1, dtype=np.bool_)
    x0, v0 = np.ascontiguousarray(segments.x0), np.ascontiguousarray(segments.xdot0)

    def residuals(theta: np.ndarray) -> np.ndarray:
        model.net_ = mlp_unpack(theta, n_in, n_hidden, n_out)
        with np.errstate(all="ignore"):
            x = model._integrate(x0, v0, goals, no_hold, segments.dt)[0]
        r = ((x - segments.target) / scale).ravel()
        return np.nan_to_num(r, nan=1e3, posinf=1e3, neginf=-1e3)  # a diverging trial step is rejected

    def residuals_jacobian(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r0 = residuals(theta)
        J = np.empty((r0.size, theta.size))
        for k in range(theta.size):
            h = 1e-6 * max(1.0, abs(float(theta[k])))
            t = theta.copy()
            t[k] += h
            J[:, k] = (residuals(t) - r0) / h
        return r0, J

    theta0 = mlp_pack(model.net_)
    m = segments.target.shape[0] * H
    res = levenberg_marquardt(residuals_jacobian, theta0, max_iter=int(settings.max_iter), residuals=residuals,
                              ridge=float(settings.ridge) * m)
    model.net_ = mlp_unpack(res.theta, n_in, n_hidden, n_out)
    return model.net_, res.loss_history
