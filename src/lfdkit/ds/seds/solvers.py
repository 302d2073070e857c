"""Solvers of the SEDS learning problem: Levenberg-Marquardt, IPOPT and scipy's trust-constr.

* ``"lm"``: Levenberg-Marquardt on the MSE residuals (the MSE objective without eigenvalue
  bounds is unconstrained, since the parameterisation of
  :mod:`lfdkit.ds.seds.parametrization` makes every ``theta`` stable); Gauss-Newton matrix
  and exact gradient from :mod:`lfdkit.ds.seds.gauss_newton`.
* ``"ipopt"``: interior point (CasADi's IPOPT interface, limited-memory Hessian) on the
  graph of :mod:`lfdkit.ds.seds.problem`; needed with eigenvalue bounds or the likelihood
  objective.  Its defaults are the MATLAB ``fmincon`` settings of the reference SEDS code
  mapped to IPOPT options.
* ``"trust-constr"``: scipy's trust-region method with the same exact derivatives, the
  fallback when IPOPT is missing or fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.ds.seds.gauss_newton import mse_gauss_newton_theta, ridge_term
from lfdkit.ds.seds.parametrization import components_from_theta, theta_bounds
from lfdkit.ds.seds.problem import CostFunctions, SEDSProblem

__all__ = ["SolverResult", "IPOPT_DEFAULTS", "LM_DEFAULTS", "TRUST_CONSTR_DEFAULTS", "DEFAULT_MAX_ITER", "solve"]

IPOPT_DEFAULTS: dict[str, Any] = {
    # the fmincon settings of the reference SEDS implementation mapped to IPOPT:
    "max_iter": 2000,  # MaxIter 2000
    "constr_viol_tol": 1e-12,  # TolCon 1e-12
    "acceptable_obj_change_tol": 1e-12,  # FunctionTolerance 1e-12
    "tol": 1e-6,  # fmincon's default OptimalityTolerance
    "acceptable_tol": 1e-4,
    "acceptable_iter": 10,
    "acceptable_constr_viol_tol": 1e-10,
    # StepTolerance 1e-15 has no IPOPT option; IPOPT stops by itself with
    # "Search_Direction_Becomes_Too_Small" when steps vanish.
    "hessian_approximation": "limited-memory",
    "limited_memory_max_history": 20,
    "mu_strategy": "monotone",
    "mu_init": 1e-8,  # the box bounds are wide and the start well inside: no barrier push
}
"""IPOPT options used by default (``max_iter`` through :func:`solve`'s ``max_iter``; any other
with ``solver_options``)."""

LM_DEFAULTS: dict[str, Any] = {
    "max_iter": 500,  # a safety cap: the stopping rule ends the LASA and 3-D fits well before it
    "ftol": 3e-3,  # relative cost decrease below this on 3 accepted steps in a row: converged
    "gtol": 1e-10,  # |dJ/dtheta|_inf
    "lambda0": 1e-3,  # initial Marquardt damping (relative to the scaled diagonal)
}
"""Options of the Levenberg-Marquardt solver (``solver="lm"``).

The stopping rule (``ftol``) ends a fit once three accepted steps in a row each lower the
velocity error by less than 0.3 %: past that point the training error barely moves while
the rollouts from unseen starts get worse (on the LASA shapes, ``ftol=1e-4`` ran up to the
cap and raised the mean test DTW distance)."""

TRUST_CONSTR_DEFAULTS: dict[str, Any] = {"max_iter": 2000, "gtol": 1e-8, "xtol": 1e-15}
"""Options of scipy's ``trust-constr`` (``max_iter`` is passed as scipy's ``maxiter``)."""


@dataclass(frozen=True)
class SolverResult:
    """Outcome of one optimisation run."""

    theta: np.ndarray
    cost: float
    success: bool
    status: str
    n_iter: int
    solver: str
    constraint_violation: float


DEFAULT_MAX_ITER = {"lm": LM_DEFAULTS["max_iter"], "ipopt": IPOPT_DEFAULTS["max_iter"],
                    "trust-constr": TRUST_CONSTR_DEFAULTS["max_iter"]}
"""Iteration cap of each solver when ``max_iter`` is None."""


def solve(
    prob: SEDSProblem,
    X: np.ndarray,
    Y: np.ndarray,
    theta0: np.ndarray,
    solver: str = "ipopt",
    max_iter: int | None = None,
    solver_options: dict | None = None,
    weights: np.ndarray | None = None,
) -> SolverResult:
    """Minimise the SEDS cost from ``theta0``.

    Parameters
    ----------
    prob : SEDSProblem
    X, Y : ndarray, shape (N, D)
        Normalised positions and velocities.
    theta0 : ndarray, shape (n_theta,)
        A feasible start (see :func:`~lfdkit.ds.seds.parametrization.pack_theta`).
    solver : {"lm", "ipopt", "trust-constr"}
        ``"lm"``: Levenberg-Marquardt (MSE objective without eigenvalue bounds only,
        where the problem is unconstrained).
    max_iter : int, optional
        Iteration cap (default :data:`DEFAULT_MAX_ITER` of the solver).
    solver_options : dict, optional
        Other options: IPOPT options (merged over :data:`IPOPT_DEFAULTS`),
        :data:`LM_DEFAULTS` overrides (``ftol``, ``gtol``, ``lambda0``), or scipy
        ``minimize`` options for ``trust-constr``.  Not the iteration cap.
    weights : ndarray, shape (N,), optional
        Per-sample weights of a weighted MSE objective (``solver="lm"`` only).

    Returns
    -------
    SolverResult
    """
    opts = dict(solver_options or {})
    clash = sorted({"max_iter", "maxiter"} & set(opts))
    if clash:
        raise ValueError(f"pass the iteration cap as max_iter, not in solver_options (got {clash})")
    if solver not in DEFAULT_MAX_ITER:
        raise ValueError(f"solver must be 'lm', 'ipopt' or 'trust-constr', got {solver!r}")
    if max_iter is None:
        max_iter = DEFAULT_MAX_ITER[solver]
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1 or None, got {max_iter!r}")
    opts["max_iter"] = int(max_iter)
    if weights is not None and solver != "lm":
        raise ValueError(f"per-sample weights need solver 'lm' (the MSE objective without bounds), got solver={solver!r}")
    if solver == "lm":
        if prob.objective != "mse" or prob.n_g:
            raise ValueError(
                "solver 'lm' solves the unconstrained MSE problem; use 'ipopt' or 'trust-constr' with "
                f"eigenvalue bounds or the likelihood objective (got objective={prob.objective!r}, bounds={prob.bounds})"
            )
        return _solve_lm(prob, X, Y, theta0, opts, weights)
    costs = CostFunctions(prob, X, Y)
    if solver == "ipopt":
        return _solve_ipopt(prob, costs, theta0, opts)
    return _solve_trust_constr(prob, costs, theta0, opts)


def _max_violation(prob: SEDSProblem, theta: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(prob.g_fun(theta))))) if prob.n_g else 0.0


def _solve_ipopt(prob: SEDSProblem, costs: CostFunctions, theta0: np.ndarray, opts: dict) -> SolverResult:
    import casadi as ca

    theta, J = costs.expr
    nlp = ca.nlpsol(
        "seds_ipopt",
        "ipopt",
        {"x": theta, "f": J, "g": prob.g_fun(theta)},
        {"ipopt": {**IPOPT_DEFAULTS, "print_level": 0, "sb": "yes", **opts}, "print_time": False},
    )
    lbx, ubx = theta_bounds(prob)
    kw = {"x0": np.clip(theta0, lbx, ubx), "lbx": lbx, "ubx": ubx}
    if prob.n_g:
        kw.update(lbg=0.0, ubg=0.0)
    sol = nlp(**kw)
    stats = nlp.stats()
    x = np.asarray(sol["x"]).ravel()
    return SolverResult(
        theta=x,
        cost=float(sol["f"]),
        success=bool(stats.get("success", False)),
        status=str(stats.get("return_status", "unknown")),
        n_iter=int(stats.get("iter_count", -1)),
        solver="ipopt",
        constraint_violation=_max_violation(prob, x),
    )


def _solve_trust_constr(prob: SEDSProblem, costs: CostFunctions, theta0: np.ndarray, opts: dict) -> SolverResult:
    from scipy.optimize import BFGS, Bounds, NonlinearConstraint, minimize

    def fun(th):
        f, g = costs.cost_grad(th)
        return float(f), np.asarray(g).ravel()

    constraints = ()
    if prob.n_g:
        constraints = (
            NonlinearConstraint(
                lambda th: np.asarray(prob.g_fun(th)).ravel(),
                0.0,
                0.0,
                jac=lambda th: np.asarray(prob.jac_g_fun(th)),
                hess=BFGS(),
            ),
        )
    opts = {**TRUST_CONSTR_DEFAULTS, **opts}
    options = {"maxiter": opts.pop("max_iter"), "verbose": 0, **opts}
    lbx, ubx = theta_bounds(prob)
    res = minimize(fun, np.clip(theta0, lbx, ubx), jac=True, hess=BFGS(), method="trust-constr", bounds=Bounds(lbx, ubx),
                   constraints=constraints, options=options)
    x = np.asarray(res.x)
    return SolverResult(
        theta=x,
        cost=float(res.fun),
        success=bool(res.status in (1, 2)),
        status=str(res.message),
        n_iter=int(res.nit),
        solver="trust-constr",
        constraint_violation=_max_violation(prob, x),
    )


def _solve_lm(prob: SEDSProblem, X: np.ndarray, Y: np.ndarray, theta0: np.ndarray, opts: dict,
              weights: np.ndarray | None = None) -> SolverResult:
    """Levenberg-Marquardt on the MSE residuals (unconstrained problems: stability is built in).

    Gauss-Newton matrix and exact gradient from
    :func:`~lfdkit.ds.seds.gauss_newton.mse_gauss_newton_theta`; Marquardt's
    scaling by the running maximum of the matrix's diagonal (Moré 1978; on the 3-D
    C-shape data, K = 35, it reaches in 20 iterations a cost the current diagonal needs
    well over 40 for) and Nielsen's damping update.  Stability needs no constraint;
    iterates are clipped into the wide box
    :func:`~lfdkit.ds.seds.parametrization.theta_bounds` only so that a Gaussian
    cannot collapse without limit across degenerate data.  The problem
    is unconstrained (no box: clipping steps at a box stalls Levenberg-Marquardt; the
    damping keeps steps finite and the ridge term bounds the ``A_k``).  Stops when the cost's
    relative decrease stays below ``ftol`` for 3 accepted steps, or ``|grad|_inf < gtol``.
    """
    from scipy.linalg import LinAlgError, cho_factor, cho_solve

    from lfdkit.ds.seds._kernels import mse_cost_grad

    opts = dict(opts)
    max_iter = int(opts.pop("max_iter", LM_DEFAULTS["max_iter"]))
    ftol = float(opts.pop("ftol", LM_DEFAULTS["ftol"]))
    gtol = float(opts.pop("gtol", LM_DEFAULTS["gtol"]))
    lam = float(opts.pop("lambda0", LM_DEFAULTS["lambda0"]))
    for ignored in ("tol", "acceptable_tol", "print_level"):
        opts.pop(ignored, None)
    if opts:
        raise ValueError(f"unknown Levenberg-Marquardt options {sorted(opts)}; known: max_iter, ftol, gtol, lambda0")
    lbx, ubx = theta_bounds(prob)
    X = np.ascontiguousarray(X, dtype=np.float64)
    Y = np.ascontiguousarray(Y, dtype=np.float64)

    def cost_only(th):
        c, U, nu, A = components_from_theta(prob, th)[:4]
        return float(mse_cost_grad(X, Y, c, U, nu, A, False, weights)[0]) + ridge_term(prob, A)[0]

    th = np.clip(np.asarray(theta0, dtype=np.float64), lbx, ubx)
    f, g, H = mse_gauss_newton_theta(prob, X, Y, th, weights)
    scale = np.zeros(prob.n_theta)
    nu_up, n_small, it = 2.0, 0, 0
    status, success = "Maximum_Iterations_Exceeded", False
    while it < max_iter:
        if np.max(np.abs(g)) < gtol:
            status, success = "Solve_Succeeded", True
            break
        it += 1
        scale = np.maximum(scale, np.diag(H))
        damp = np.maximum(scale, 1e-12 * max(float(scale.max()), 1e-300))
        try:
            step = -cho_solve(cho_factor(H + lam * np.diag(damp)), g)
        except LinAlgError:
            lam *= nu_up
            nu_up *= 2.0
            continue
        th_new = np.clip(th + step, lbx, ubx)
        step = th_new - th
        pred = -(g @ step + 0.5 * step @ H @ step)
        f_new = cost_only(th_new)
        rho = (f - f_new) / pred if pred > 0 else -1.0
        if rho > 1e-4 and np.isfinite(f_new):
            rel = (f - f_new) / max(abs(f), 1e-300)
            th = th_new
            f, g, H = mse_gauss_newton_theta(prob, X, Y, th, weights)
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu_up = 2.0
            n_small = n_small + 1 if rel < ftol else 0
            if n_small >= 3:
                status, success = "Solve_Succeeded", True
                break
        else:
            lam *= nu_up
            nu_up *= 2.0
            if lam > 1e16:
                status, success = "Search_Direction_Becomes_Too_Small", True
                break
    return SolverResult(theta=th, cost=float(f), success=success, status=status, n_iter=it, solver="lm",
                        constraint_violation=_max_violation(prob, th))
