"""The SEDS estimator (Khansari-Zadeh & Billard, T-RO 2011; seed 000 §4.1-4.4).

:class:`SEDS` learns ``xi_dot = sum_k h_k(xi) A_k xi`` in the frame of the
attractor ``xi = x - x*`` by constrained optimisation (see
:mod:`lfdkit.ds.seds.optimization` for the parameterisation that makes every
iterate globally asymptotically stable), and answers queries in the data's
frame.  Higher reference signals (acceleration, jerk, snap) come from
:mod:`lfdkit.ds.seds.model`.
"""

from __future__ import annotations

import time
import warnings
from functools import partial
from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.ds.base import FirstOrderDS
from lfdkit.core.serialization import register_model
from lfdkit.core.validation import (
    ConvergenceWarning,
    check_array,
    check_is_fitted,
    check_positive,
    check_rng,
)
from lfdkit.ds.seds import model as _m

__all__ = ["SEDS", "ATTRACTOR_TOLERANCE"]

ATTRACTOR_TOLERANCE = 1e-2
"""Largest accepted spread of the demonstrations' end points, relative to the data's extent."""

DEFAULT_REGULARIZATION = 0.0
"""Default weight of the ridge term on the ``A_k`` (normalised units)."""

AUTO_MARGINS = (1e-3, 1e-2, 0.02, 0.05, 0.1, 0.2)
"""Stability margins tried in turn by ``stability_margin="auto"`` (normalised units)."""

SPEED_WEIGHT_FLOOR = 0.1
"""``speed_weighting``: speeds below this fraction of the mean speed count as that speed."""

AUTO_HORIZON = 10.0
"""``stability_margin="auto"``: every test start must reach the attractor within this many
times the longest demonstration's duration (explicit Euler at the data's time step)."""

AUTO_CHECK_STARTS = 1000
"""Random starts (plus the box's corners) of the ``stability_margin="auto"`` reach test."""


def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_eig_bounds(bounds: Any) -> tuple[float | None, float | None] | None:
    """Validate ``(lower, upper)`` eigenvalue bounds (either may be None); returns floats."""
    if bounds is None:
        return None
    try:
        lower, upper = bounds
    except (TypeError, ValueError):
        raise ValueError(f"eig_bounds must be (lower, upper) or None, got {bounds!r}") from None
    lower = None if lower is None else check_positive(lower, "eig_bounds lower")
    upper = None if upper is None else check_positive(upper, "eig_bounds upper")
    if lower is not None and upper is not None and not lower < upper:
        raise ValueError(f"eig_bounds needs lower < upper, got lower={lower!r} >= upper={upper!r}")
    if lower is None and upper is None:
        return None
    return (lower, upper)


def _resolve_solver(solver: str, objective: str, bounds: tuple) -> str:
    """``"auto"``: Levenberg-Marquardt for the unconstrained MSE problem, IPOPT otherwise."""
    if solver != "auto":
        return solver
    return "lm" if objective == "mse" and bounds == (None, None) else "ipopt"


def speed_weights(Y: np.ndarray, strength: float, floor: float = SPEED_WEIGHT_FLOOR) -> np.ndarray:
    """Per-sample weights of the speed-normalised MSE (``speed_weighting``), shape (N,).

    ``w_n = (1 - strength) + strength s_n`` with ``s_n = (vbar / max(|xi_dot_n|, floor vbar))^2``
    normalised to mean 1 (``vbar`` the mean speed): at ``strength = 1`` the cost is
    ``mean_n |f_n - xi_dot_n|^2 / |xi_dot_n|^2`` (up to a constant), i.e. the squared error of
    ``f_n / |xi_dot_n|`` against the unit direction ``xi_dot_n / |xi_dot_n|``, so slow parts
    of a demonstration weigh as much as fast ones in the direction.

    Parameters
    ----------
    Y : ndarray, shape (N, D)
        Velocities.
    strength : float in [0, 1]
    floor : float
        Speeds below ``floor`` times the mean speed are treated as that speed.
    """
    speed = np.linalg.norm(Y, axis=1)
    vbar = float(np.mean(speed)) or 1.0
    s = (vbar / np.maximum(speed, floor * vbar)) ** 2
    s /= np.mean(s)
    return (1.0 - strength) + strength * s


def _fit_one(job: tuple, X: np.ndarray, Y: np.ndarray, K: int, objective: str, bounds: tuple, solver: str,
             solver_options: dict | None, eps: float, init: dict | None = None, reg: float = 0.0,
             weights: np.ndarray | None = None):
    """One restart: GMM initialisation, projection onto the feasible set, optimisation.

    Runs with single-threaded BLAS: the matrices are small, and threaded BLAS on a
    loaded machine spends more time synchronising than computing.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
        return _fit_one_impl(job, X, Y, K, objective, bounds, solver, solver_options, eps, init, reg, weights)
    with threadpool_limits(1):
        return _fit_one_impl(job, X, Y, K, objective, bounds, solver, solver_options, eps, init, reg, weights)


def _fit_one_impl(job: tuple, X: np.ndarray, Y: np.ndarray, K: int, objective: str, bounds: tuple, solver: str,
                  solver_options: dict | None, eps: float, init: dict | None, reg: float,
                  weights: np.ndarray | None = None):
    from lfdkit.stats.gmm import GMM
    from lfdkit.ds.seds import optimization as opt

    solver = _resolve_solver(solver, objective, bounds)
    index, seed = job
    D = X.shape[1]
    if init is not None:  # warm start from a previous solution (normalised units)
        priors, means, Sxx, A0 = init["priors"], init["means"], init["covs"], init["A"]
        cond = init.get("cond_covs", np.stack([np.eye(D)] * K))
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            gmm = GMM(n_components=K, reg_covar=1e-6, max_iter=100, rng=seed).fit(np.hstack([X, Y]))
        p = gmm.params_
        priors = np.maximum(p.priors, 1e-8)
        priors /= priors.sum()
        means = p.means[:, :D]
        Sxx = p.covs[:, :D, :D]
        A0 = _wls_linear_systems(X, Y, priors, means, Sxx)
        cond = p.covs[:, D:, D:] - np.einsum("kij,kjl,kml->kim", A0, Sxx, A0)
        cond = 0.5 * (cond + cond.transpose(0, 2, 1)) + 1e-6 * np.eye(D)
        cond = np.stack([_spd(C) for C in cond])
    prob = opt.build_problem(K, D, X.shape[0], objective, bounds, eps, reg if objective == "mse" else 0.0)
    theta0 = opt.pack_theta(prob, priors, means, Sxx, A0, cond)
    if objective == "mse":
        cost0 = opt.mse_value_and_grad(prob, X, Y, theta0, weights)[0]
    else:
        cost0 = float(opt.CostFunctions(prob, X, Y).cost(theta0))
    try:
        res = opt.solve(prob, X, Y, theta0, solver=solver, solver_options=solver_options, weights=weights)
    except RuntimeError as exc:  # IPOPT missing or failed: fall back to trust-constr
        if solver != "ipopt":
            raise
        warnings.warn(f"IPOPT failed ({exc}); falling back to scipy trust-constr", ConvergenceWarning, stacklevel=2)
        res = opt.solve(prob, X, Y, theta0, solver="trust-constr")
    if not (np.isfinite(res.cost) and np.all(np.isfinite(res.theta))) or res.cost > cost0:
        res = opt.SolverResult(theta0, cost0, False, f"{res.status} (worse than its start; start kept)", res.n_iter, res.solver, 0.0)
    return res, opt.unpack_theta(prob, res.theta)


def _wls_linear_systems(X, Y, priors, means, covs) -> np.ndarray:
    """Initial ``A_k``: least squares of ``xi_dot ~ A_k xi`` weighted by the activations ``h_k``.

    A regression through the origin (``b_k = 0``), unlike the GMM's own
    ``Sigma^{xi_dot xi} (Sigma^{xi xi})^-1`` whose offset the stability
    conditions would remove; projected onto the stable set by ``pack_theta``.
    """
    K, D = means.shape
    terms = _m.precompute(_m.SEDSParams(priors, means, covs, np.zeros((K, D, D)), np.zeros((K, D))))
    H = _m.activations(X, terms)
    A = np.empty((K, D, D))
    for k in range(K):
        w = H[:, k]
        Sxx = (X * w[:, None]).T @ X + 1e-6 * np.eye(D)
        Syx = (Y * w[:, None]).T @ X
        A[k] = np.linalg.solve(Sxx.T, Syx.T).T
    return A


def _spd(C: np.ndarray, floor: float = 1e-6) -> np.ndarray:
    w, V = np.linalg.eigh(C)
    return (V * np.maximum(w, floor * max(1.0, w.max()))) @ V.T


def _reaches(terms: _m.SEDSTerms, X: np.ndarray, dt: float, n_steps: int, tol: float) -> np.ndarray:
    """Which of the shifted starts ``X`` (n, D) come within ``tol`` of the origin in ``n_steps`` Euler steps."""
    X = np.array(X, dtype=np.float64)
    done = np.linalg.norm(X, axis=1) < tol
    idx = np.flatnonzero(~done)
    x = X[idx]
    buf = np.empty_like(x)
    for _ in range(n_steps):
        if not idx.size:
            break
        x += dt * _m.velocity_fast(x, terms, buf[: len(x)])
        hit = np.einsum("nd,nd->n", x, x) < tol * tol
        if hit.any():
            done[idx[hit]] = True
            idx, x = idx[~hit], x[~hit]
    return done


def _clip_eigs(S: np.ndarray, lower: float | None, upper: float | None) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    w = np.clip(w, lower if lower is not None else -np.inf, upper if upper is not None else np.inf)
    return (V * w) @ V.T


@register_model("SEDS")
class SEDS(FirstOrderDS):
    """Stable Estimator of Dynamical Systems.

    Parameters
    ----------
    n_components : int, default 5
        Number of Gaussians K.
    objective : {"mse", "likelihood"}, default "mse"
        Mean squared velocity error or negative log-likelihood of the joint GMM.
    eig_bounds : (lower, upper) or None
        Bounds on the eigenvalues of every ``Sigma_k^{xi xi}`` (data units
        squared; seed 000 eq. 4.33-4.34).  Either side may be None.
    n_restarts : int, default 4
        Random GMM initialisations; the best optimised model is kept (§4.6.1).
    solver : {"auto", "lm", "ipopt", "trust-constr"}, default "auto"
        ``"auto"``: Levenberg-Marquardt (``"lm"``, Gauss-Newton matrix of the
        velocity residuals) when the problem is unconstrained (MSE objective, no
        eigenvalue bounds: stability holds by construction), IPOPT otherwise.
    solver_options : dict, optional
        Overrides of :data:`lfdkit.ds.seds.optimization.LM_DEFAULTS` or
        :data:`~lfdkit.ds.seds.optimization.IPOPT_DEFAULTS` (or scipy options for
        trust-constr), e.g. ``{"max_iter": 300}``.
    stability_margin : float, default :data:`~lfdkit.ds.seds.optimization.STABILITY_EPS`
        ``eps`` of ``A_k + A_k^T <= -2 eps I`` in normalised units (positions
        divided by their largest magnitude, velocities likewise): a guaranteed
        contraction rate of ``|x - x*|^2``.  ``"auto"``: the smallest of
        :data:`AUTO_MARGINS` whose model brings every test start of the enlarged
        workspace to the attractor within :data:`AUTO_HORIZON` times the longest
        demonstration's duration (each larger margin warm-started from the last).
    regularization : float, default :data:`DEFAULT_REGULARIZATION`
        Weight of the ridge term ``sum_k |A_k|_F^2`` (normalised units) added to the
        MSE cost; keeps Gaussians that collapse across nearly degenerate data from
        carrying unbounded gains.  0 disables it.
    speed_weighting : float in [0, 1], default 0
        Blend of the plain MSE (0) and the speed-normalised MSE (1) that weighs every
        sample by ``1 / |xi_dot_n|^2`` (:func:`speed_weights`): a direction-sensitive cost
        for demonstrations with slow segments.  Needs the Levenberg-Marquardt solver.
    n_jobs : int, default 1
        Parallel restarts through :func:`lfdkit.core.parallel.sweep`.
    attractor_tol : float, default 1e-2
        Largest spread of the demos' end points relative to the data's extent.
    rng : None, int or Generator
    progress : bool, default True
        Progress bar over the restarts.

    Attributes
    ----------
    params_ : SEDSParams
        Parameters in the data's units, in the frame of the attractor.
    attractor_ : ndarray, shape (D,)
    n_dims_ : int
    cost_ : float
        Final cost in normalised units.
    converged_ : bool
    solver_status_ : str
    n_iter_ : int
    fit_time_ : float
        Seconds spent in :meth:`fit`.
    bbox_ : ndarray, shape (2, D)
        Bounding box of the training positions (data frame).
    """

    def __init__(
        self,
        n_components: int = 5,
        objective: str = "mse",
        eig_bounds: tuple[float | None, float | None] | None = None,
        n_restarts: int = 4,
        solver: str = "auto",
        solver_options: dict | None = None,
        n_jobs: int = 1,
        attractor_tol: float = ATTRACTOR_TOLERANCE,
        rng: Any = None,
        progress: bool = True,
        stability_margin: float | str | None = None,
        regularization: float | None = None,
        speed_weighting: float = 0.0,
    ) -> None:
        self.n_components = n_components
        self.objective = objective
        self.eig_bounds = eig_bounds
        self.n_restarts = n_restarts
        self.solver = solver
        self.solver_options = solver_options
        self.n_jobs = n_jobs
        self.attractor_tol = attractor_tol
        self.rng = rng
        self.progress = progress
        self.stability_margin = stability_margin
        self.regularization = regularization
        self.speed_weighting = speed_weighting
        self.params_: _m.SEDSParams | None = None

    # ------------------------------------------------------------------ fitting
    def _check_hyperparameters(self):
        K = _check_int(self.n_components, "n_components", 1)
        if self.objective not in ("mse", "likelihood"):
            raise ValueError(f"objective must be 'mse' or 'likelihood', got {self.objective!r}")
        bounds = check_eig_bounds(self.eig_bounds)
        n_restarts = _check_int(self.n_restarts, "n_restarts", 1)
        if self.solver not in ("auto", "lm", "ipopt", "trust-constr"):
            raise ValueError(f"solver must be 'auto', 'lm', 'ipopt' or 'trust-constr', got {self.solver!r}")
        if self.solver_options is not None and not isinstance(self.solver_options, dict):
            raise ValueError(f"solver_options must be a dict or None, got {type(self.solver_options).__name__}")
        tol = check_positive(self.attractor_tol, "attractor_tol")
        reg = DEFAULT_REGULARIZATION if self.regularization is None else check_positive(
            self.regularization, "regularization", strict=False)
        sw = self.speed_weighting
        if isinstance(sw, bool) or not isinstance(sw, (int, float, np.floating, np.integer)) or not 0.0 <= sw <= 1.0:
            raise ValueError(f"speed_weighting must be a number in [0, 1], got {sw!r}")
        if sw > 0 and _resolve_solver(self.solver, self.objective, bounds or (None, None)) != "lm":
            raise ValueError(
                "speed_weighting > 0 needs the Levenberg-Marquardt solver (objective 'mse', no eig_bounds, "
                f"solver 'auto' or 'lm'), got objective={self.objective!r}, eig_bounds={self.eig_bounds}, "
                f"solver={self.solver!r}")
        return K, bounds, n_restarts, tol, self._margin(), reg

    def _margin(self) -> float | str:
        from lfdkit.ds.seds.optimization import STABILITY_EPS

        if self.stability_margin is None:
            return STABILITY_EPS
        if isinstance(self.stability_margin, str):
            if self.stability_margin != "auto":
                raise ValueError(f"stability_margin must be a positive float or 'auto', got {self.stability_margin!r}")
            return "auto"
        return check_positive(self.stability_margin, "stability_margin")

    def _reach_fraction(self, demos: DemoSet, rng: np.random.Generator) -> float:
        """Fraction of test starts reaching the attractor in time (``stability_margin="auto"``).

        Starts: :data:`AUTO_CHECK_STARTS` uniform in :meth:`workspace` plus its
        ``2^D`` corners (up to D = 10); explicit Euler at the data's time step for
        :data:`AUTO_HORIZON` times the longest demonstration's duration; reached
        when within 1 % of the training positions' largest extent of the attractor.
        """
        box = self.workspace()
        starts = rng.uniform(box[0], box[1], size=(AUTO_CHECK_STARTS, self.n_dims_))
        if self.n_dims_ <= 10:
            corners = np.array(np.meshgrid(*box.T, indexing="ij")).reshape(self.n_dims_, -1).T
            starts = np.vstack([starts, corners])
        dt = float(demos.dt) if demos.dt else float(np.median(np.diff(demos[0].t)))
        n_steps = int(np.ceil(AUTO_HORIZON * max(d.duration for d in demos) / dt))
        tol = 0.01 * float(np.max(self.bbox_[1] - self.bbox_[0]))
        return float(np.mean(_reaches(self._terms, starts - self.attractor_, dt, n_steps, tol)))

    def fit(self, demos: DemoSet, attractor: Any = None) -> "SEDS":
        """Learn the model from demonstrations with velocities that end at one attractor.

        Parameters
        ----------
        demos : DemoSet
            Every demonstration needs ``xdot`` (see
            :func:`lfdkit.core.preprocessing.differentiate`) and all must end at
            a common point (see :func:`lfdkit.core.preprocessing.shift_to_origin`).
        attractor : array_like, shape (D,), optional
            The attractor when not every demonstration ends at it (default
            ``demos.meta["attractor"]`` if a pre-processing step set it, else
            the mean end point, which all demonstrations must be close to).

        Returns
        -------
        self
        """
        from lfdkit.core.parallel import sweep

        t_start = time.perf_counter()
        K, bounds, n_restarts, tol, eps, reg = self._check_hyperparameters()
        if not isinstance(demos, DemoSet):
            raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
        if not demos.has_velocities:
            raise ValueError(
                "SEDS needs velocities: every demonstration must have xdot "
                "(derive them with lfdkit.core.preprocessing.differentiate)"
            )
        Xd = demos.stacked("x")
        Yd = demos.stacked("xdot")
        N, D = Xd.shape
        extent = float(np.max(np.ptp(Xd, axis=0))) or 1.0
        if attractor is None and demos.meta.get("attractor") is not None:
            attractor = demos.meta["attractor"]
        ends = np.array([d.x[-1] for d in demos])
        if attractor is None:
            attractor = demos.attractor()
            spread = float(np.max(np.linalg.norm(ends - attractor, axis=1)))
            what = "their end points are up to"
        else:
            # explicit attractor (e.g. after drop_near_attractor cut some demos
            # short): at least one demonstration must reach it
            attractor = check_array(attractor, "attractor", shape=(D,))
            spread = float(np.min(np.linalg.norm(ends - attractor, axis=1)))
            what = "no end point is closer than"
        if spread > tol * extent:
            raise ValueError(
                f"the demonstrations must end at a common attractor: {what} {spread:.4g} from "
                f"{np.array2string(np.asarray(attractor), precision=4)} (tolerance {tol:g} x extent "
                f"{extent:.4g} = {tol * extent:.4g}); shift them with lfdkit.core.preprocessing.shift_to_origin"
            )
        if K > N:
            raise ValueError(f"n_components={K} must be <= the number of samples, got {N} samples")
        attractor = np.asarray(attractor, dtype=np.float64)
        X = Xd - attractor
        sx = float(np.max(np.abs(X))) or 1.0
        sv = float(np.max(np.abs(Yd))) or 1.0
        Xn, Yn = X / sx, Yd / sv
        weights = speed_weights(Yn, float(self.speed_weighting)) if self.speed_weighting > 0 else None
        nbounds = (
            None if bounds is None or bounds[0] is None else bounds[0] / sx**2,
            None if bounds is None or bounds[1] is None else bounds[1] / sx**2,
        )
        rng = check_rng(self.rng)
        seeds = rng.spawn(n_restarts)
        margins = AUTO_MARGINS if eps == "auto" else (eps,)
        self.attractor_ = attractor
        self.n_dims_ = D
        self.bbox_ = np.stack([Xd.min(axis=0), Xd.max(axis=0)])
        self.margin_trials_ = []
        init = None
        for trial, margin in enumerate(margins):
            fn = partial(
                _fit_one, X=Xn, Y=Yn, K=K, objective=self.objective, bounds=nbounds,
                solver=self.solver, solver_options=self.solver_options, eps=margin, init=init, reg=reg,
                weights=weights,
            )
            jobs = list(enumerate(seeds)) if init is None else [(0, seeds[0])]
            results = sweep(
                fn, jobs, n_jobs=self.n_jobs, desc=f"SEDS K={K} restarts",
                progress=self.progress and len(jobs) > 1,
            )
            costs = [r[0].cost for r in results]
            best = int(np.argmin(costs))
            res, p = results[best]
            # eigenvalue floor 1e-12 (normalised): a Gaussian collapsed to the box's limit
            # must still have a numerically positive definite covariance
            lower = 1e-12 if nbounds[0] is None else nbounds[0]
            covs = np.stack([_clip_eigs(S, lower, nbounds[1]) for S in p["covs"]])
            self.params_ = _m.SEDSParams(
                priors=p["priors"] / p["priors"].sum(),
                means=p["means"] * sx,
                covs=covs * sx**2,
                A=p["A"] * (sv / sx),
                b=np.zeros((K, D)),
            )
            self._terms = _m.precompute(self.params_)
            self.stability_margin_ = float(margin)
            if len(margins) == 1:
                break
            reached = self._reach_fraction(demos, rng.spawn(1)[0])
            self.margin_trials_.append({"margin": float(margin), "cost": float(res.cost), "reached": reached})
            if reached == 1.0:
                break
            init = p  # warm start of the next, larger margin (projected onto its stable set)
        self.cost_ = float(res.cost)
        self.restart_costs_ = [float(c) for c in costs]
        self.converged_ = bool(res.success)
        self.solver_status_ = res.status
        self.n_iter_ = int(res.n_iter)
        self.fit_time_ = time.perf_counter() - t_start
        if not res.success:
            warnings.warn(
                f"SEDS optimisation did not converge: {res.solver} reported {res.status!r} after "
                f"{res.n_iter} iterations; keeping the best feasible model (cost {res.cost:.4g})",
                ConvergenceWarning,
                stacklevel=2,
            )
        return self

    # ------------------------------------------------------------------ queries
    def _shifted(self, X: Any) -> tuple[np.ndarray, bool]:
        check_is_fitted(self, "params_")
        X = np.asarray(X, dtype=np.float64)
        single = X.ndim == 1
        X = check_array(X[None, :] if single else X, "X", shape=(None, self.n_dims_))
        return X - self.attractor_, single

    def velocity(self, X: Any) -> np.ndarray:
        """Velocity ``x_dot = f(x - x*)`` (eq. 4.4) at one state (D,) or many (n, D)."""
        if type(X) is np.ndarray and X.ndim == 1 and X.dtype == np.float64 and self.params_ is not None:
            if X.shape[0] != self.n_dims_:
                raise ValueError(f"X must have shape ({self.n_dims_},) or (n, {self.n_dims_}), got shape {X.shape}")
            if not np.isfinite(X).all():
                raise ValueError("X must be finite, got NaN or inf values")
            return _m.velocity_fast((X - self.attractor_)[None, :], self._terms)[0]
        return super().velocity(X)

    def _velocity(self, X: np.ndarray) -> np.ndarray:
        return _m.velocity_fast(X - self.attractor_, self._terms)

    def derivatives(self, X: Any, order: int = 3) -> list[np.ndarray]:
        """Velocity and its time derivatives along the flow at ``X`` (eq. 4.4, 4.21, 4.25, 4.32).

        Parameters
        ----------
        X : array_like, shape (n, D) or (D,)
        order : int, 1..4

        Returns
        -------
        list of ndarray, each shape (n, D) (or (D,))
            ``[velocity, acceleration, jerk, snap][:order]``.
        """
        if isinstance(order, bool) or order not in (1, 2, 3, 4):
            raise ValueError(f"order must be 1, 2, 3 or 4, got {order!r}")
        Xs, single = self._shifted(X)
        out = _m.flow_derivatives_fast(Xs, self._terms, order)
        return [o[0] for o in out] if single else out

    def acceleration(self, X: Any) -> np.ndarray:
        """Acceleration along the flow, eq. (4.21); shape like ``X``."""
        return self.derivatives(X, 2)[1]

    def jerk(self, X: Any) -> np.ndarray:
        """Jerk along the flow, eq. (4.25); shape like ``X``."""
        return self.derivatives(X, 3)[2]

    def snap(self, X: Any) -> np.ndarray:
        """Snap along the flow, eq. (4.32) with the exact third derivative of ``h_k``."""
        return self.derivatives(X, 4)[3]

    def activations(self, X: Any) -> np.ndarray:
        """``h_k(x - x*)`` of eq. (4.5), shape (n, K)."""
        Xs, single = self._shifted(X)
        h = _m.activations(Xs, self._terms)
        return h[0] if single else h

    # ------------------------------------------------------------------ verification
    def workspace(self, enlarge: float = 0.5) -> np.ndarray:
        """The training positions' bounding box enlarged by ``enlarge`` of its size on each axis, (2, D)."""
        check_is_fitted(self, "params_")
        lo, hi = self.bbox_
        pad = 0.5 * enlarge * (hi - lo)
        return np.stack([lo - pad, hi + pad])

    def check_stability(self, n_samples: int = 100_000, box: Any = None, rng: Any = 0) -> dict:
        """Evaluate the Lyapunov derivative of ``V = |x - x*|^2`` (eq. 4.7) on random states.

        Parameters
        ----------
        n_samples : int
            Number of uniform samples in ``box`` (default: :meth:`workspace`).
        box : array_like, shape (2, D), optional
        rng : seed of the samples.

        Returns
        -------
        dict
            ``worst``: the largest ``dV/dt / |xi|^2`` (negative when stable);
            ``n_violations``: states with ``dV/dt >= 0`` (``xi != 0``);
            ``max_sym_eig``: the largest eigenvalue of any ``A_k + A_k^T``
            (negative for a SEDS model; sufficient for global stability).
        """
        check_is_fitted(self, "params_")
        n = _check_int(n_samples, "n_samples", 1)
        box = self.workspace() if box is None else check_array(box, "box", shape=(2, self.n_dims_))
        X = check_rng(rng).uniform(box[0], box[1], size=(n, self.n_dims_))
        Xs = X - self.attractor_
        dV = _m.lyapunov_derivative(Xs, self._terms)
        r2 = np.einsum("nd,nd->n", Xs, Xs)
        nz = r2 > 0
        ratio = dV[nz] / r2[nz]
        A = self.params_.A
        sym_eigs = np.linalg.eigvalsh(A + A.transpose(0, 2, 1))
        return {
            "n_samples": n,
            "worst": float(ratio.max()) if ratio.size else float("nan"),
            "n_violations": int(np.sum(dV[nz] >= 0.0)),
            "max_sym_eig": float(sym_eigs.max()),
        }

    def convergence_test(
        self,
        n_starts: int = 1000,
        rng: Any = 0,
        enlarge: float = 0.5,
        tol: float | None = None,
        dt: float | None = None,
        max_steps: int = 20_000,
    ) -> float:
        """Fraction of random starts in the enlarged workspace that reach the attractor.

        Starts are uniform in :meth:`workspace` (``enlarge=0.5``: the bounding
        box grown by 50 %), integrated together by RK4 until each is within
        ``tol`` of the attractor (default 1 % of the box's largest side) or
        ``max_steps`` steps have passed.  Only the current states are kept, so
        many starts cost little memory.
        """
        check_is_fitted(self, "params_")
        box = self.workspace(check_positive(enlarge, "enlarge", strict=False))
        size = float(np.max(box[1] - box[0])) or 1.0
        tol = 0.01 * size if tol is None else check_positive(tol, "tol")
        n = _check_int(n_starts, "n_starts", 1)
        max_steps = _check_int(max_steps, "max_steps", 1)
        X = check_rng(rng).uniform(box[0], box[1], size=(n, self.n_dims_)) - self.attractor_
        if dt is None:
            # well below the fastest local time constant 1 / |A_k|
            rate = max(float(np.max(np.linalg.norm(self.params_.A, ord=2, axis=(1, 2)))), 1e-12)
            dt = 0.25 / rate
        dt = check_positive(dt, "dt")
        t = self._terms
        done = np.linalg.norm(X, axis=1) < tol
        for _ in range(max_steps):
            act = ~done
            if not act.any():
                break
            x = X[act]
            k1 = _m.velocity_fast(x, t)
            k2 = _m.velocity_fast(x + 0.5 * dt * k1, t)
            k3 = _m.velocity_fast(x + 0.5 * dt * k2, t)
            k4 = _m.velocity_fast(x + dt * k3, t)
            X[act] = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            done[act] = np.linalg.norm(X[act], axis=1) < tol
        return float(np.mean(done))

    # ------------------------------------------------------------------ transformations
    def scaled(self, factor: float) -> "SEDS":
        """A copy whose velocities are ``factor`` times larger (seed 000 §5.3.1).

        Multiplying every ``A_k`` by ``factor > 0`` keeps ``A_k + A_k^T`` negative
        definite, hence global asymptotic stability.
        """
        check_is_fitted(self, "params_")
        c = check_positive(factor, "factor")
        p = self.params_
        new = self._copy_with(_m.SEDSParams(p.priors, p.means, p.covs, p.A * c, p.b * c))
        return new

    def _copy_with(self, params: _m.SEDSParams) -> "SEDS":
        new = SEDS(self.n_components, self.objective, self.eig_bounds, self.n_restarts, self.solver,
                   self.solver_options, self.n_jobs, self.attractor_tol, None, self.progress,
                   self.stability_margin, self.regularization, self.speed_weighting)
        for k, v in self.__dict__.items():
            if k.endswith("_") and not k.startswith("_"):
                setattr(new, k, v)
        new.params_ = params
        new._terms = _m.precompute(params)
        return new

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> tuple[dict, dict[str, np.ndarray]]:
        check_is_fitted(self, "params_")
        params = {
            "n_components": int(self.n_components),
            "objective": self.objective,
            "eig_bounds": None if self.eig_bounds is None else [None if b is None else float(b) for b in self.eig_bounds],
            "n_restarts": int(self.n_restarts),
            "solver": self.solver,
            "stability_margin": self.stability_margin if self.stability_margin in (None, "auto") else float(self.stability_margin),
            "regularization": None if self.regularization is None else float(self.regularization),
            "speed_weighting": float(self.speed_weighting),
            "cost": float(self.cost_),
            "converged": bool(self.converged_),
            "solver_status": str(self.solver_status_),
            "n_iter": int(self.n_iter_),
            "fit_time": float(self.fit_time_),
            "training_data": getattr(self, "training_data_", None),
        }
        p = self.params_
        arrays = {"priors": p.priors, "means": p.means, "covs": p.covs, "A": p.A, "b": p.b,
                  "attractor": self.attractor_, "bbox": self.bbox_}
        return params, arrays

    @classmethod
    def from_dict(cls, params: dict, arrays: dict[str, np.ndarray]) -> "SEDS":
        eb = params.get("eig_bounds")
        model = cls(int(params["n_components"]), params["objective"], None if eb is None else tuple(eb),
                    int(params["n_restarts"]), params["solver"], stability_margin=params.get("stability_margin"),
                    regularization=params.get("regularization"),
                    speed_weighting=float(params.get("speed_weighting", 0.0)))
        p = _m.SEDSParams(*(np.asarray(arrays[k], dtype=np.float64) for k in ("priors", "means", "covs", "A", "b")))
        K, D = p.means.shape
        if p.priors.shape != (K,) or p.covs.shape != (K, D, D) or p.A.shape != (K, D, D) or p.b.shape != (K, D):
            raise ValueError("inconsistent SEDS array shapes")
        model.params_ = p
        model._terms = _m.precompute(p)
        model.attractor_ = np.asarray(arrays["attractor"], dtype=np.float64)
        model.bbox_ = np.asarray(arrays["bbox"], dtype=np.float64)
        model.n_dims_ = D
        model.cost_ = float(params["cost"])
        model.converged_ = bool(params["converged"])
        model.solver_status_ = params["solver_status"]
        model.n_iter_ = int(params["n_iter"])
        model.fit_time_ = float(params["fit_time"])
        if params.get("training_data") is not None:
            model.training_data_ = params["training_data"]
        return model

    def __repr__(self) -> str:
        fitted = "" if self.params_ is None else f", fitted D={self.n_dims_}"
        return f"SEDS(n_components={self.n_components}, objective={self.objective!r}, eig_bounds={self.eig_bounds}{fitted})"


def bic_n_components(demos: DemoSet, max_components: int = 15, rng: Any = None, progress: bool = False) -> int:
    """K chosen by the BIC of a GMM over ``[x, x_dot]`` (the LASA dsopt protocol: "K by BIC up to 15").

    Parameters
    ----------
    demos : DemoSet
        With velocities.
    max_components : int
        Candidates ``1..max_components`` (capped by the number of samples).
    """
    from lfdkit.stats.gmm import GMM

    kmax = _check_int(max_components, "max_components", 1)
    if not demos.has_velocities:
        raise ValueError("bic_n_components needs velocities (lfdkit.core.preprocessing.differentiate)")
    Z = np.hstack([demos.stacked("x"), demos.stacked("xdot")])
    gmm = GMM(n_components="bic", max_components=min(kmax, Z.shape[0]), rng=rng, progress=progress).fit(Z)
    return gmm.n_components_
