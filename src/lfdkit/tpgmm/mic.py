"""Minimal intervention control along a TP-GMM flow tube (Calinon et al. 2014, Sec. II-C, eqs. 4-6).

The minimal intervention principle (Todorov & Jordan 2002): deviations from
the reference are corrected only where the demonstrations agree.  The
reference ``N(x_hat_n, Sigma_hat_n)`` of a reproduction is tracked by the
double-integrator law
``u = K^P_n (x_hat_n - x_n) + K^V_n (xdot_hat_n - xdot_n) + u_ff_n`` (eq. 4
with the reference velocity, see :mod:`lfdkit.control.tracking` for the choice)
with gains from :mod:`lfdkit.control`: finite-horizon LQR with
``Q_n = Sigma_hat_n^-1`` and its exact feed-forward (eq. 5), infinite-horizon
LQR per step (eq. 6), or the constant-gain baseline.  ``reference="position"``
gives eq. (4) read literally (no reference velocity, no feed-forward).  With
moving frames the reproduction is recomputed at every step from the frames as
currently seen (held fixed over the remaining horizon), and so are the
finite-horizon gains and feed-forward.

**Units.**  ``R="auto"`` (default) makes the controllers unit-aware: the
command weight is chosen relative to the flow tube,
``R = (q_max / k^2) I`` with ``q_max`` the largest precision along the
reproduction and ``k`` the baseline stiffness (100 s^-2), so that the LQR is as
stiff as the constant-gain baseline at the tightest covariance and softer
elsewhere, whatever the length unit (mm for LASA, m for the peg task); see
:func:`lfdkit.control.problem.stiffness_matched_R`.  A fixed ``R`` (e.g. the
``R = I`` of Calinon et al. 2014) is still accepted; it is only meaningful in
the units it was tuned for.  The baseline's ``K^P = k I`` is length-free already.

**Result.**  :class:`MICResult` is a :class:`lfdkit.core.rollout.RolloutResult`
(one start: ``x``, ``xdot``, ``xddot`` of shape ``(1, T + 1, d)`` at the
times ``t`` of the ``T + 1`` states) that also carries what the controller
used at each of the ``T`` control steps: the reference, its covariance, the
gains, the feed-forward and the command weight.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.control import (
    check_weight_matrix,
    double_integrator_tracking_lqr,
    precision_from_covariance,
    reference_velocity,
    simulate_tracking,
    stiffness_matched_R,
    tracking_law,
)
from lfdkit.core.rollout import RolloutResult
from lfdkit.core.validation import check_array
from lfdkit.tpgmm.frames import FrameSet

__all__ = ["CONTROLLERS", "MICResult", "minimal_intervention_rollout"]

CONTROLLERS = ("lqr-finite", "lqr-infinite", "pd")


@dataclass(frozen=True, eq=False)
class MICResult(RolloutResult):
    """A tracking run along a flow tube: a :class:`~lfdkit.core.rollout.RolloutResult` of one start.

    Attributes
    ----------
    t : ndarray, shape (T + 1,)
        Times of the states, ``t_ref[0] + k dt``.
    x, xdot : ndarray, shape (1, T + 1, d)
        Positions and velocities at steps 0..T.
    xddot : ndarray, shape (1, T + 1, d)
        Commanded accelerations ``u`` (eq. 4) at steps 0..T-1; the last state,
        after the horizon, has no command (0).
    n_steps_taken, converged, diverged : ndarray, shape (1,)
        ``T``; False (no stop rule); whether the run produced non-finite values.
    u : ndarray, shape (T, d)
        The commands, ``xddot[0, :T]``.
    t_ref : ndarray, shape (T,)
        The reference's time grid.
    x_ref : ndarray, shape (T, d)
    cov : ndarray, shape (T, d, d)
        Reference covariances (as known when each command was computed).
    KP, KV : ndarray, shape (T, d, d)
        Stiffness and damping used at each step.
    controller : str
    xdot_ref : ndarray, shape (T, d)
        Reference velocity tracked (zero with ``reference="position"``).
    u_ff : ndarray, shape (T, d)
        Feed-forward accelerations (finite-horizon LQR only).
    R : ndarray, shape (d, d) or None
        Command weight used by the LQRs (the ``"auto"`` choice when asked).
    """

    u: np.ndarray | None = None
    t_ref: np.ndarray | None = None
    x_ref: np.ndarray | None = None
    cov: np.ndarray | None = None
    KP: np.ndarray | None = None
    KV: np.ndarray | None = None
    controller: str = ""
    xdot_ref: np.ndarray | None = None
    u_ff: np.ndarray | None = None
    R: np.ndarray | None = None


def minimal_intervention_rollout(
    model,
    frames: FrameSet,
    controller: str = "lqr-finite",
    R: Any = "auto",
    t: Any = None,
    x0: Any = None,
    xdot0: Any = None,
    stiffness: float = 100.0,
    damping_ratio: float = 1.0 / np.sqrt(2.0),
    max_condition: float = 1e8,
    reference: str = "velocity",
) -> MICResult:
    """Reproduce with a fitted :class:`~lfdkit.tpgmm.TPGMM` and track the flow tube (also :meth:`TPGMM.rollout`).

    Parameters
    ----------
    model : TPGMM
    frames : FrameSet or sequence of TaskFrame
        Fixed, or moving with one step per query time.
    controller : {"lqr-finite", "lqr-infinite", "pd"}
    R : "auto", array_like or float
        Command weight of eqs. (5)-(6), positive definite.  ``"auto"``
        (default): ``R = (q_max / stiffness^2) I`` from the reproduction's
        tightest precision (with moving frames: of the reproduction for the
        frames at the start), unit-aware, see the module doc.  A number or
        matrix is used as given, in the data's units (``Q = Sigma^-1`` scales
        with 1 / length^2, so ``R = 1`` is stiff in metres, very soft in mm).
    t : array_like, shape (T,), optional
        Time grid (default: the model's training grid); the control period is its step.
    x0, xdot0 : array_like, shape (d,), optional
        Initial state (default: the reference start, at rest).
    stiffness, damping_ratio : float
        Of the constant-gain baseline (``K^P`` in s^-2); ``stiffness`` is also
        the LQR stiffness at the tightest covariance with ``R="auto"``.
    max_condition : float
        Regularisation of singular reference covariances (warned).
    reference : {"velocity", "position"}
        Track ``[x_hat; xdot_hat]`` (with the exact feed-forward of eq. 5 for the
        finite horizon; default), or eq. (4) literally.

    Returns
    -------
    MICResult
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    if reference not in ("velocity", "position"):
        raise ValueError(f"reference must be 'velocity' or 'position', got {reference!r}")
    frames = model.check_frames(frames)
    t = model.t_ref_ if t is None else check_array(t, "t", ndim=1)
    if t is None or t.shape[0] < 2:
        raise ValueError("a time grid of at least 2 steps is needed")
    dt = float(np.median(np.diff(t)))
    T = t.shape[0]
    d = model.n_dims_ - 1
    auto_R = isinstance(R, str)
    if auto_R and R != "auto":
        raise ValueError(f"R must be 'auto', a positive number or a ({d}, {d}) matrix, got {R!r}")
    if not auto_R:
        R = check_weight_matrix(R, d, "R")
    if not frames.is_moving:
        rep = model.reproduce(frames, t)
    elif auto_R:
        rep = model.reproduce(frames.hold(0), t)
    if auto_R:
        with warnings.catch_warnings():  # the tracking law warns about singular covariances itself
            warnings.simplefilter("ignore", RuntimeWarning)
            Q0 = precision_from_covariance(rep.cov, max_condition, "reference covariance")
        R = stiffness_matched_R(Q0, stiffness)
    if not frames.is_moving:
        law = tracking_law(rep.mean, dt, cov=rep.cov, controller=controller, R=R, stiffness=stiffness,
                           damping_ratio=damping_ratio, max_condition=max_condition, reference=reference)
        x_ref, cov = rep.mean, rep.cov
        KP, KV, v_ref, u_ff = law.KP, law.KV, law.xdot_ref, law.u_ff
    else:
        frames = frames.expand(T)
        x_ref = np.empty((T, d))
        v_ref = np.zeros((T, d))
        u_ff = np.zeros((T, d))
        cov = np.empty((T, d, d))
        KP = np.empty((T, d, d))
        KV = np.empty((T, d, d))
        for n in range(T):
            held = frames.hold(n)
            if controller == "lqr-finite":
                rep = model.reproduce(held, t[n:])
                Q = precision_from_covariance(rep.cov, max_condition, "reference covariance")
                if reference == "velocity":
                    kp, kv, k = double_integrator_tracking_lqr(Q, R, dt, x_ref=rep.mean, check=False)
                    v = reference_velocity(rep.mean, dt)[0] if rep.mean.shape[0] > 1 else np.zeros(d)
                    v_ref[n] = v
                    u_ff[n] = k[0] - kp[0] @ rep.mean[0] - kv[0] @ v
                else:
                    kp, kv, _ = double_integrator_tracking_lqr(Q, R, dt, check=False)
                KP[n], KV[n] = kp[0], kv[0]
            else:
                rep = model.reproduce(held, t[n : min(n + 2, T)])
                law = tracking_law(rep.mean, dt, cov=rep.cov if controller != "pd" else None, controller=controller,
                                   R=R, stiffness=stiffness, damping_ratio=damping_ratio,
                                   max_condition=max_condition, reference=reference)
                KP[n], KV[n] = law.KP[0], law.KV[0]
                if reference == "velocity" and rep.mean.shape[0] > 1:
                    v_ref[n] = (rep.mean[1] - rep.mean[0]) / dt
            x_ref[n], cov[n] = rep.mean[0], rep.cov[0]
    sim = simulate_tracking(x_ref, KP, KV, dt, x0, xdot0, v_ref, u_ff)
    acc = np.vstack([sim.u, np.zeros((1, d))])
    finite = bool(np.isfinite(sim.x).all() and np.isfinite(sim.xdot).all())
    return MICResult(
        t=t[0] + dt * np.arange(T + 1), x=sim.x[None], xdot=sim.xdot[None], xddot=acc[None],
        n_steps_taken=np.array([T]), converged=np.zeros(1, dtype=bool), diverged=np.array([not finite]),
        u=sim.u, t_ref=t, x_ref=x_ref, cov=cov, KP=KP, KV=KV, controller=controller, xdot_ref=v_ref, u_ff=u_ff, R=R,
    )
