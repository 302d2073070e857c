"""The classic DMP (seed 003 eq. 2.10-2.16, Appendix A), in two documented formulations.

Transformation system with temporal scaling ``kappa = tau / tau_demo``::

    kappa^2 xddot = K (g - x) - D kappa xdot + a_f(s) + C(x, xdot)

* ``formulation="seed"`` (eq. 2.10): ``a_f = K f(s)`` -- no amplitude scaling, the
  same forcing acceleration whatever the start and goal;
* ``formulation="ijspeert2013"`` (Ijspeert et al., Neural Computation 2013, eq. 2.1-2.4):
  ``a_f = (g - x0) f(s)`` -- the forcing term is scaled by the start-goal distance of
  each DOF, so the shape scales with the movement (but a DOF with ``g = x0`` cannot
  move: see the warning raised by :meth:`DMP.fit`).

``f(s) = sum_i psi_i(s) w_i / sum_i psi_i(s) * s`` (eq. 2.11-2.12), the phase
``s = exp(-alpha t / tau)`` (eq. 2.15), and ``C`` an optional obstacle-avoidance
coupling term (superposition, §3.1; :mod:`lfdkit.dmp._kernels`).  With ``kappa = 1``
(execution at the demonstrated speed) the equation is exactly eq. 2.10.

Weights are learned by least squares (Appendix A, eq. A.4) from the targets of
eq. 2.16 computed on the (optionally low-pass filtered) demonstration.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.serialization import register_model
from lfdkit.core.validation import check_array, check_is_fitted, check_positive

from lfdkit.dmp import _kernels
from lfdkit.dmp._rollout import DMPRollout, check_obstacles, check_starts, goal_schedule, hold_mask
from lfdkit.dmp.basis import basis_centers_widths, forcing_features
from lfdkit.dmp.canonical import phase, phase_alpha
from lfdkit.dmp.forcing import Kinematics, demo_kinematics, forcing_targets

__all__ = ["DMP", "FORMULATIONS", "fit_forcing_weights", "least_squares_weights"]

FORMULATIONS = ("seed", "ijspeert2013")
FORMAT_VERSION = 1


def least_squares_weights(Phi: np.ndarray, targets: np.ndarray, reg: float = 1e-10) -> np.ndarray:
    """Least-squares basis weights ``w = (Phi^T Phi + lambda I)^-1 Phi^T t`` (eq. A.4).

    ``lambda = reg * mean(diag(Phi^T Phi))`` is a tiny ridge that keeps the solve
    defined when a basis function sees no samples.

    Parameters
    ----------
    Phi : ndarray, shape (N, B)  design matrix (eq. A.3)
    targets : ndarray, shape (N, D)

    Returns
    -------
    W : ndarray, shape (D, B)
    """
    G = Phi.T @ Phi
    lam = reg * max(float(np.mean(np.diag(G))), 1e-300)
    G[np.diag_indices_from(G)] += lam
    return scipy.linalg.solve(G, Phi.T @ targets, assume_a="pos").T


def fit_forcing_weights(
    kin: Kinematics,
    K: np.ndarray,
    D: np.ndarray,
    alpha: float,
    centers: np.ndarray,
    widths: np.ndarray,
    formulation: str,
    reg: float = 1e-10,
) -> np.ndarray:
    """Weights W (D, B) of one demonstration (eq. 2.16 targets, eq. 2.11 features, eq. A.4).

    Under ``"ijspeert2013"`` a DOF whose goal equals its start gets zero weights
    and a :class:`UserWarning` (the forcing term is multiplied by ``g - x0 = 0``).
    """
    tau = float(kin.t[-1])
    s = phase(kin.t, tau, alpha)
    F = forcing_targets(kin.x_f, kin.xdot_f, kin.xddot_f, kin.goal, K, D)  # eq. 2.16
    Phi = forcing_features(s, centers, widths)
    if formulation == "seed":
        return least_squares_weights(Phi, F, reg)
    amp = kin.goal - kin.x_f[0]
    extent = np.ptp(kin.x_f, axis=0)
    degenerate = np.abs(amp) <= 1e-8 * np.maximum(extent, 1e-12) + 1e-12
    moving = extent > 1e-9
    if np.any(degenerate & moving):
        dims = [int(i) for i in np.flatnonzero(degenerate & moving)]
        warnings.warn(
            f"goal equals start in dimension(s) {dims} under formulation 'ijspeert2013': the forcing term is "
            "scaled by g - x0 = 0 there, so the DMP cannot reproduce the motion of those DOFs (they stay on the "
            "spring-damper line; a known limitation, see pydmps issue #5). Use formulation='seed' "
            "(no amplitude scaling) to learn such movements.",
            UserWarning,
            stacklevel=3,
        )
    safe = np.where(degenerate, 1.0, amp)
    W = least_squares_weights(Phi, K * F / safe, reg)
    W[degenerate] = 0.0
    return W


@register_model("DMP")
class DMP:
    """Classic discrete DMP for any number of DOFs (eq. 2.10-2.16).

    Parameters
    ----------
    n_basis : int, default 30
        Number of Gaussian basis functions N of eq. 2.11.
    K : float or array_like (D,), default 100.0
        Stiffness (diagonal of **K**), 1/s^2 at the demonstrated speed.
    D : float or array_like (D,), optional
        Damping; default ``2 sqrt(K)`` (critically damped).
    formulation : {"seed", "ijspeert2013"}, default "seed"
        Forcing acceleration ``K f(s)`` (eq. 2.10) or ``(g - x0) f(s)`` (Ijspeert et al. 2013).
    s_end : float, default 0.01
        Phase value at the end of the demonstration (fixes alpha, eq. 2.15).
    overlap : float, default 0.5
        Value at which neighbouring basis functions cross.
    cutoff_hz : float, optional
        Low-pass the demonstration's velocity at this frequency before computing the
        targets (§5.1); None (default) uses it as given.
    reg : float, default 1e-10
        Relative ridge of the least-squares solve.

    Attributes
    ----------
    weights_ : ndarray (D, B); centers_, widths_ : (B,); alpha_ : float;
    K_, D_ : (D,); x0_, goal_ : (D,) start and goal of the demonstration;
    tau_ : float, demonstration duration (s); dt_ : its sampling period; n_dims_ : int.
    """

    def __init__(
        self,
        n_basis: int = 30,
        K: float | Sequence[float] = 100.0,
        D: float | Sequence[float] | None = None,
        formulation: str = "seed",
        s_end: float = 0.01,
        overlap: float = 0.5,
        cutoff_hz: float | None = None,
        reg: float = 1e-10,
    ) -> None:
        self.n_basis = n_basis
        self.K = K
        self.D = D
        self.formulation = formulation
        self.s_end = s_end
        self.overlap = overlap
        self.cutoff_hz = cutoff_hz
        self.reg = reg

    # ------------------------------------------------------------------ fit
    def _gains(self, n_dims: int) -> tuple[np.ndarray, np.ndarray]:
        K = np.broadcast_to(np.asarray(self.K, dtype=float), (n_dims,)).copy()
        if np.any(~np.isfinite(K)) or np.any(K <= 0):
            raise ValueError(f"K must be finite and > 0, got {self.K!r}")
        D = 2.0 * np.sqrt(K) if self.D is None else np.broadcast_to(np.asarray(self.D, dtype=float), (n_dims,)).copy()
        if np.any(~np.isfinite(D)) or np.any(D < 0):
            raise ValueError(f"D must be finite and >= 0, got {self.D!r}")
        return K, D

    def fit(self, demo: Demonstration | DemoSet, goal: Any = None) -> DMP:
        """Learn the weights from ONE demonstration (a DMP is a single-demonstration model).

        Parameters
        ----------
        demo : Demonstration or DemoSet holding exactly one demonstration
            For several, use :func:`lfdkit.dmp.fit_dmp_averaging` or
            :func:`lfdkit.dmp.fit_dmp_optimization` (§5.5).
        goal : array_like (D,), optional
            Goal of the demonstration; default its last position.
        """
        if isinstance(demo, DemoSet):
            if len(demo) != 1:
                raise ValueError(
                    f"DMP.fit learns from one demonstration, got a DemoSet of {len(demo)}; use "
                    "lfdkit.dmp.fit_dmp_averaging or fit_dmp_optimization for several (seed 003 §5.5)"
                )
            demo = demo[0]
        if not isinstance(demo, Demonstration):
            raise ValueError(f"demo must be a Demonstration or DemoSet, got {type(demo).__name__}")
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")
        if demo.n_samples < 3:
            raise ValueError(f"a DMP needs a demonstration of at least 3 samples, got {demo.n_samples}")
        kin = demo_kinematics(demo, self.cutoff_hz, goal)
        return self._fit_kinematics(kin)

    def _fit_kinematics(self, kin: Kinematics) -> DMP:
        n_dims = kin.x.shape[1]
        K, D = self._gains(n_dims)
        alpha = phase_alpha(self.s_end)
        centers, widths = basis_centers_widths(self.n_basis, alpha, self.overlap)
        self.weights_ = fit_forcing_weights(kin, K, D, alpha, centers, widths, self.formulation, self.reg)
        self.K_, self.D_, self.alpha_ = K, D, alpha
        self.centers_, self.widths_ = centers, widths
        self.x0_ = kin.x_f[0].copy()
        self.goal_ = kin.goal.copy()
        self.tau_ = float(kin.t[-1])
        self.dt_ = float(np.median(np.diff(kin.t)))
        self.n_dims_ = n_dims
        return self

    # ------------------------------------------------------------ evaluation
    def forcing(self, s: Any) -> np.ndarray:
        """Learned ``f(s)`` (eq. 2.11), shape (N, D) for phases ``s`` of shape (N,)."""
        check_is_fitted(self, "weights_")
        s = check_array(s, "s", ndim=1)
        return forcing_features(s, self.centers_, self.widths_) @ self.weights_.T

    def acceleration(self, X: Any, Xdot: Any, t: float, goal: Any = None, x0: Any = None,
                     tau: float | None = None) -> np.ndarray:
        """``xddot`` of the transformation system at time ``t`` (no coupling term), shape (n, D).

        The phase is ``s = exp(-alpha t / tau)``; ``x0`` (the movement's start) matters
        only for the ``"ijspeert2013"`` amplitude ``g - x0``.  This is the second-order
        policy ``f(x, xdot, t)`` that :func:`lfdkit.core.rollout.rollout` integrates the
        same way as :meth:`rollout`.
        """
        check_is_fitted(self, "weights_")
        d = self.n_dims_
        X = check_array(np.atleast_2d(X), "X", shape=(None, d))
        Xdot = check_array(np.atleast_2d(Xdot), "Xdot", shape=X.shape)
        g = self.goal_ if goal is None else np.broadcast_to(check_array(goal, "goal"), X.shape)
        tau = self.tau_ if tau is None else check_positive(tau, "tau")
        kappa = tau / self.tau_
        s = np.exp(-self.alpha_ * float(t) / tau)
        f = (forcing_features(np.array([s]), self.centers_, self.widths_) @ self.weights_.T)[0]
        if self.formulation == "seed":
            scale = self.K_
        else:
            scale = g - (self.x0_ if x0 is None else np.broadcast_to(check_array(x0, "x0"), X.shape))
        return (self.K_ * (g - X) - self.D_ * kappa * Xdot + scale * f) / kappa**2

    def rollout(
        self,
        x0: Any = None,
        goal: Any = None,
        tau: float | None = None,
        dt: float | None = None,
        n_steps: int | None = None,
        xdot0: Any = None,
        goal_changes: Sequence = (),
        hold: Sequence = (),
        obstacles: Any = None,
        obstacle_gain: float = 1000.0,
        obstacle_beta: float = 20.0 / np.pi,
    ) -> DMPRollout:
        """Generate trajectories from one or many starts (vectorised over starts).

        Parameters
        ----------
        x0 : array_like (D,) or (n, D), optional
            Start positions; default the demonstration's start.
        goal : array_like (D,) or (n, D), optional
            Goal; default the demonstration's goal.
        tau : float, optional
            Movement duration in seconds (temporal scaling); default ``tau_``.
        dt : float, optional
            Integration step; default the demonstration's sampling period.
        n_steps : int, optional
            Number of integration steps (T = n_steps + 1 samples); default covers ``tau``.
        xdot0 : array_like (D,) or (n, D), optional
            Start velocities (default 0).
        goal_changes : sequence of (time_s, goal)
            Goal changes during execution.
        hold : sequence of (start_s, duration_s)
            Intervals during which the end-effector is held still (Fig. 3.2); the phase runs on.
        obstacles : array_like (m, D), optional
            Point obstacles for the steering coupling term (D = 2 or 3).
        obstacle_gain, obstacle_beta : float
            gamma and beta of the coupling term.

        Returns
        -------
        DMPRollout
        """
        check_is_fitted(self, "weights_")
        d = self.n_dims_
        x0, v0 = check_starts(self.x0_ if x0 is None else x0, d, xdot0)
        n = x0.shape[0]
        tau = self.tau_ if tau is None else check_positive(tau, "tau")
        dt = self.dt_ if dt is None else check_positive(dt, "dt")
        if n_steps is None:
            n_steps = int(np.ceil(tau / dt - 1e-9))
        if int(n_steps) != n_steps or n_steps < 1:
            raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
        T = int(n_steps) + 1
        goals = goal_schedule(self.goal_ if goal is None else goal, n, d, T, dt, goal_changes)
        mask = hold_mask(T, dt, hold)
        obst = check_obstacles(obstacles, d)
        kappa = tau / self.tau_
        if self.formulation == "seed":
            scale = np.repeat(self.K_[None, :], n, axis=0)
        else:
            scale = goals[0] - x0
        X, V, A = _kernels.integrate_phase_dmp(
            x0, v0, goals, mask, float(dt), float(kappa), self.K_, self.D_, float(self.alpha_ / tau),
            self.centers_, self.widths_, np.ascontiguousarray(self.weights_), np.ascontiguousarray(scale),
            obst, float(obstacle_gain), float(obstacle_beta),
        )
        return DMPRollout(t=np.arange(T) * dt, x=X, xdot=V, xddot=A, goals=goals)

    def reproduce(self, demo: Demonstration, **kwargs: Any) -> np.ndarray:
        """Roll out from a demonstration's start (zero velocity) to its end, on its time grid, (N, D)."""
        res = self.rollout(x0=demo.x[0], goal=kwargs.pop("goal", demo.x[-1]), dt=float(np.median(np.diff(demo.t))),
                           n_steps=demo.n_samples - 1, **kwargs)
        return res.x[0]

    def rollout_demos(self, demos: DemoSet, plot: str | None = None) -> dict:
        """Roll out from every demo start to its goal; summary for ``lfdkit rollout``."""
        from lfdkit.dmp._rollout import mean_path_error

        errs = [mean_path_error(self.reproduce(d), d.x) for d in demos]
        trajs = [self.reproduce(d) for d in demos]
        out = {"model": "DMP", "n_rollouts": len(demos), f"mean_path_error[{demos.units}]": float(np.mean(errs))}
        if plot:
            from lfdkit.viz import plot_rollouts, save_figure

            out["figure"] = str(save_figure(plot_rollouts(trajs, demos), plot))
        return out

    # --------------------------------------------------------- serialization
    def to_dict(self) -> tuple[dict, dict[str, np.ndarray]]:
        check_is_fitted(self, "weights_")
        params = {
            "version": FORMAT_VERSION,
            "n_basis": int(self.n_basis),
            "formulation": self.formulation,
            "s_end": float(self.s_end),
            "overlap": float(self.overlap),
            "cutoff_hz": None if self.cutoff_hz is None else float(self.cutoff_hz),
            "reg": float(self.reg),
            "alpha": float(self.alpha_),
            "tau": float(self.tau_),
            "dt": float(self.dt_),
            "training_data": getattr(self, "training_data_", None),
        }
        arrays = {
            "weights": self.weights_, "centers": self.centers_, "widths": self.widths_,
            "K": self.K_, "D": self.D_, "x0": self.x0_, "goal": self.goal_,
        }
        return params, arrays

    @classmethod
    def from_dict(cls, params: dict, arrays: dict[str, np.ndarray]) -> DMP:
        if params.get("version") != FORMAT_VERSION:
            raise ValueError(f"DMP format version {params.get('version')!r} is not supported")
        m = cls(n_basis=params["n_basis"], K=arrays["K"].tolist(), D=arrays["D"].tolist(),
                formulation=params["formulation"], s_end=params["s_end"], overlap=params["overlap"],
                cutoff_hz=params["cutoff_hz"], reg=params["reg"])
        m.weights_ = np.asarray(arrays["weights"], dtype=float)
        m.centers_, m.widths_ = np.asarray(arrays["centers"], float), np.asarray(arrays["widths"], float)
        m.K_, m.D_ = np.asarray(arrays["K"], float), np.asarray(arrays["D"], float)
        m.x0_, m.goal_ = np.asarray(arrays["x0"], float), np.asarray(arrays["goal"], float)
        m.alpha_, m.tau_, m.dt_ = params["alpha"], params["tau"], params["dt"]
        m.n_dims_ = int(m.weights_.shape[0])
        if params.get("training_data") is not None:
            m.training_data_ = params["training_data"]
        return m
