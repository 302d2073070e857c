"""Convex programs of LPV-DS: the Lyapunov matrix P and the local matrices A_k.

Notation: n samples, D dimensions, K components; ``x~ = x - x*`` (positions
relative to the attractor), ``gamma (n, K)`` the mixing weights, ``A (K, D, D)``.

The joint problem of LPV-DS with a parametric quadratic Lyapunov function
(P-QLF, ``V(x) = x~^T P x~``) is non-convex in ``(A_k, P)``.  It is split into
two convex steps (the "O2" variant of Figueroa & Billard 2018):

1. :func:`estimate_lyapunov_matrix`: P from the data alone, minimising the
   hinge loss of the normalised Lyapunov derivative
   ``xdot_i^T P x~_i / (|xdot_i| |x~_i|)`` over the samples (an SDP in P);
2. :func:`solve_local_matrices`: with P fixed, the weighted least-squares fit
   of the velocities, ``sum_i w_i |xdot_i - sum_k gamma_ik A_k x~_i|^2 +
   lam sum_k |A_k|_F^2``, under the LMIs ``A_k^T P + P A_k <= -r P``
   (an SDP in the A_k, ``r`` the stability rate).  With ``P = I`` this is the QLF variant.

Optionally the two steps alternate (:func:`refine_lyapunov_matrix` picks the P
that the unconstrained fit's matrices violate least, then step 2 runs again);
each step is convex, the pair is a block-coordinate heuristic for the
non-convex joint problem, not a global optimum.

The solver is an open-source conic one through cvxpy (Clarabel, SCS as a
fallback).  A solve that does not end ``optimal`` raises :class:`SolverError`
with the solver's status.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

__all__ = [
    "SolverError",
    "estimate_lyapunov_matrix",
    "refine_lyapunov_matrix",
    "solve_local_matrices",
    "lyapunov_margins",
    "monomial_exponents",
    "monomials",
    "estimate_polynomial_lyapunov",
    "polynomial_lyapunov",
    "solve_local_matrices_sampled",
]


class SolverError(RuntimeError):
    """The conic solver did not return an optimal solution (its status is in the message)."""


def _solve(problem, what: str) -> None:
    import cvxpy as cp

    errors = []
    for solver in ("CLARABEL", "SCS"):
        if solver not in cp.installed_solvers():
            continue
        try:
            with warnings.catch_warnings():
                # "optimal_inaccurate" is accepted below: the callers restore their constraints exactly
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                problem.solve(solver=solver)
        except cp.error.SolverError as exc:  # the solver crashed
            errors.append(f"{solver}: {exc}")
            continue
        if problem.status in ("optimal", "optimal_inaccurate") and problem.value is not None:
            return
        errors.append(f"{solver}: status {problem.status}")
    raise SolverError(f"{what}: no optimal solution ({'; '.join(errors) or 'no conic solver installed'})")


def estimate_lyapunov_matrix(
    X: np.ndarray,
    V: np.ndarray,
    attractor: np.ndarray,
    min_cos: float = 0.0,
    cond_max: float = 100.0,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Lyapunov matrix P of a P-QLF estimated from demonstrations (convex step 1).

    Solves ``min_P sum_i w_i max(0, xdot_i^T P x~_i / (|xdot_i| |x~_i|) + min_cos)``
    subject to ``I <= P <= cond_max I`` (the scale of P is irrelevant, the lower
    bound fixes it and the upper one bounds its condition number).

    Parameters
    ----------
    X, V : ndarray, shape (n, D)
        Positions and velocities.
    attractor : ndarray, shape (D,)
    min_cos : float, default 0
        Required normalised decrease (a cosine) before a sample stops counting.
    cond_max : float, default 100
    weights : ndarray, shape (n,), optional

    Returns
    -------
    P : ndarray, shape (D, D), symmetric positive definite, ``lambda_min = 1``.
    """
    import cvxpy as cp

    n, d = X.shape
    Xt = X - attractor
    nx = np.linalg.norm(Xt, axis=1)
    nv = np.linalg.norm(V, axis=1)
    keep = (nx > 1e-9 * max(nx.max(), 1e-300)) & (nv > 1e-9 * max(nv.max(), 1e-300))
    Xt, Vk = Xt[keep] / nx[keep, None], V[keep] / nv[keep, None]
    w = np.ones(len(Xt)) if weights is None else np.asarray(weights, dtype=float)[keep]
    # xdot^T P x = <P, x xdot^T>: linear in P
    S = 0.5 * (np.einsum("ni,nj->nij", Vk, Xt) + np.einsum("ni,nj->nij", Xt, Vk))
    Sf = S.reshape(len(Xt), d * d)
    P = cp.Variable((d, d), symmetric=True)
    lin = Sf @ cp.vec(P, order="C")
    objective = cp.Minimize(w @ cp.pos(lin + float(min_cos)) / max(w.sum(), 1e-300))
    cons = [P >> np.eye(d), P << float(cond_max) * np.eye(d)]
    prob = cp.Problem(objective, cons)
    _solve(prob, "Lyapunov matrix estimation")
    Pv = 0.5 * (P.value + P.value.T)
    return Pv / np.linalg.eigvalsh(Pv)[0]


def refine_lyapunov_matrix(A: np.ndarray, cond_max: float = 100.0) -> np.ndarray:
    """The P that the matrices ``A_k`` violate least: ``min t`` s.t. ``A_k^T P + P A_k <= t P``-like.

    Solves the convex ``min_{P, t} t`` subject to ``A_k^T P + P A_k <= t I`` for
    every k and ``I <= P <= cond_max I``; ``t < 0`` certifies a common P-QLF.

    Parameters
    ----------
    A : ndarray, shape (K, D, D)
    cond_max : float

    Returns
    -------
    P : ndarray, shape (D, D), ``lambda_min = 1``.
    """
    import cvxpy as cp

    k, d, _ = A.shape
    P = cp.Variable((d, d), symmetric=True)
    t = cp.Variable()
    cons = [P >> np.eye(d), P << float(cond_max) * np.eye(d)]
    for Ak in A:
        M = Ak.T @ P + P @ Ak
        cons.append(0.5 * (M + M.T) << t * np.eye(d))
    prob = cp.Problem(cp.Minimize(t), cons)
    _solve(prob, "Lyapunov matrix refinement")
    Pv = 0.5 * (P.value + P.value.T)
    return Pv / np.linalg.eigvalsh(Pv)[0]


def solve_local_matrices(
    X: np.ndarray,
    V: np.ndarray,
    gamma: np.ndarray,
    attractor: np.ndarray,
    P: np.ndarray,
    stability_rate: float = 2e-3,
    ridge: float = 1e-6,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Local matrices ``A_k`` of LPV-DS under the P-QLF constraints (convex step 2).

    ``min_A sum_i w_i |xdot_i - sum_k gamma_ik A_k x~_i|^2 / sum w + ridge * m sum_k |A_k|_F^2``
    subject to ``A_k^T P + P A_k <= -r P`` for every k, ``r = stability_rate`` (then
    ``dV/dt <= -r V`` for ``V = x~^T P x~``: global exponential stability
    of ``x*`` for any mixing weights that sum to one).  ``m`` is the mean
    diagonal entry of the Gram matrix below (makes ``ridge`` unit-free).

    The objective is rewritten exactly as a small least-squares problem: with
    ``Z[i, (k, e)] = gamma_ik x~_ie`` and row ``d`` of every ``A_k`` stacked
    into ``Theta[:, d]``, the residual is ``Z Theta - V``, so only the
    (K D x K D) Gram matrix ``Z^T W Z`` enters the SDP.  The conic solver's
    tolerance is removed afterwards by a (tiny) shift ``A_k - delta_k I``, so
    the returned matrices satisfy the LMIs exactly.

    Parameters
    ----------
    X, V : ndarray, shape (n, D)
    gamma : ndarray, shape (n, K)
    attractor : ndarray, shape (D,)
    P : ndarray, shape (D, D), symmetric positive definite
    stability_rate : float, default 2e-3
        Guaranteed exponential decay rate ``r`` of V (1/s).
    ridge : float, default 1e-6
        Ridge weight (relative).
    weights : ndarray, shape (n,), optional

    Returns
    -------
    A : ndarray, shape (K, D, D)
    """
    import cvxpy as cp

    n, d = X.shape
    k = gamma.shape[1]
    Xt = X - attractor
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    w = w / w.sum()
    Z = (gamma[:, :, None] * Xt[:, None, :]).reshape(n, k * d)
    M = Z.T @ (w[:, None] * Z)
    M = 0.5 * (M + M.T) + (ridge + 1e-12) * np.trace(M) / (k * d) * np.eye(k * d)
    H = Z.T @ (w[:, None] * V)  # (K D, D)
    L = scipy.linalg.cholesky(M, lower=True)
    R = scipy.linalg.solve_triangular(L, H, lower=True)  # objective = |L^T Theta - R|^2 + const
    # scale rows so the conic problem is well conditioned
    s = float(np.sqrt(np.mean(R**2))) or 1.0
    Theta = cp.Variable((k * d, d))
    objective = cp.Minimize(cp.sum_squares(L.T @ Theta / s - R / s))
    Pn = P / np.linalg.norm(P, 2)
    cons = []
    for j in range(k):
        Aj = Theta[j * d : (j + 1) * d, :].T
        Mj = Aj.T @ Pn + Pn @ Aj
        cons.append(0.5 * (Mj + Mj.T) << -float(stability_rate) * Pn)
    prob = cp.Problem(objective, cons)
    _solve(prob, "LPV-DS local matrices")
    Th = Theta.value
    A = np.stack([Th[j * d : (j + 1) * d, :].T for j in range(k)])
    return _enforce_continuous_lmis(A, P, float(stability_rate))


def _enforce_continuous_lmis(A: np.ndarray, P: np.ndarray, rate: float) -> np.ndarray:
    """Shift ``A_k <- A_k - delta_k I`` by the solver's residual so ``A_k^T P + P A_k <= -rate P`` holds exactly."""
    w, U = np.linalg.eigh(P)
    Pmh = U @ np.diag(w**-0.5) @ U.T
    out = A.copy()
    for j, Aj in enumerate(A):
        M = Pmh @ (Aj.T @ P + P @ Aj + rate * P) @ Pmh
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))[-1]
        if lam > 0:
            out[j] = Aj - (0.5 * lam * (1 + 1e-9) + 1e-15) * np.eye(A.shape[1])
    return out


def lyapunov_margins(A: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of ``A_k^T P + P A_k`` for each k (negative = constraint holds), shape (K,)."""
    M = np.einsum("kji,jl->kil", A, P) + np.einsum("ij,kjl->kil", P, A)
    return np.linalg.eigvalsh(0.5 * (M + M.transpose(0, 2, 1)))[:, -1]


# ----------------------------------------------------------------------------- polynomial Lyapunov functions
def monomial_exponents(n_dims: int, degree: int) -> np.ndarray:
    """Exponents of all monomials of degree 1..``degree`` in ``n_dims`` variables, shape (m, n_dims)."""
    import itertools

    rows = []
    for p in range(1, int(degree) + 1):
        for combo in itertools.combinations_with_replacement(range(n_dims), p):
            e = np.zeros(n_dims, dtype=int)
            for i in combo:
                e[i] += 1
            rows.append(e)
    return np.array(rows)


def monomials(Y: np.ndarray, E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Monomials ``z(y)`` (n, m) and their Jacobian ``dz/dy`` (n, m, D)."""
    n, d = Y.shape
    Z = np.prod(Y[:, None, :] ** E[None], axis=2)
    J = np.empty((n, len(E), d))
    for j in range(d):
        Ej = E.copy()
        c = Ej[:, j].astype(float)
        Ej[:, j] = np.maximum(Ej[:, j] - 1, 0)
        J[:, :, j] = c * np.prod(Y[:, None, :] ** Ej[None], axis=2)
    return Z, J


def estimate_polynomial_lyapunov(
    X: np.ndarray, V: np.ndarray, attractor: np.ndarray, degree: int = 2, mu: float = 1e-3
) -> tuple[np.ndarray, np.ndarray, float]:
    """A star-shaped polynomial Lyapunov function ``V(x) = z(y)^T Q z(y)``, ``y = (x - x*) / s``, from data.

    ``z`` holds the monomials of degree 1..``degree``; ``Dg = diag(degrees)``.
    By Euler's theorem ``grad V(x) . (x - x*) = z^T (Q Dg + Dg Q) z / ...``, so the
    LMIs ``Q >= mu I`` and ``Q Dg + Dg Q >= mu I`` make V positive definite,
    radially unbounded and free of critical points other than ``x*`` (its level
    sets are star-shaped around ``x*``).  Q minimises the hinge loss of the
    normalised derivative ``grad V(x_i) . xdot_i / (|xdot_i| |y_i|)`` over the
    samples, with ``trace Q = 1`` (an SDP).

    Returns
    -------
    Q : ndarray, shape (m, m)
    E : ndarray of int, shape (m, D)
        Monomial exponents.
    scale : float
        ``s``, the RMS distance of the samples to the attractor.
    """
    import cvxpy as cp

    Xt = X - attractor
    s = float(np.sqrt(np.mean(np.sum(Xt**2, axis=1)))) or 1.0
    Y = Xt / s
    E = monomial_exponents(X.shape[1], degree)
    Z, J = monomials(Y, E)
    nv = np.linalg.norm(V, axis=1)
    ny = np.linalg.norm(Y, axis=1)
    keep = (nv > 1e-9 * max(nv.max(), 1e-300)) & (ny > 1e-6)
    Jv = np.einsum("nmd,nd->nm", J[keep], V[keep] / nv[keep, None])
    S = np.einsum("ni,nj->nij", Z[keep], Jv)
    S = (S + S.transpose(0, 2, 1)) / ny[keep, None, None]
    m = len(E)
    Dg = np.diag(E.sum(axis=1).astype(float))
    Q = cp.Variable((m, m), symmetric=True)
    lin = S.reshape(len(S), -1) @ cp.vec(Q, order="C")
    cons = [Q >> mu * np.eye(m), Q @ Dg + Dg @ Q >> mu * np.eye(m), cp.trace(Q) == 1]
    _solve(cp.Problem(cp.Minimize(cp.sum(cp.pos(lin)) / len(S)), cons), "polynomial Lyapunov function")
    Qv = 0.5 * (Q.value + Q.value.T)
    # the solver's tolerance: make the LMIs hold strictly
    w = np.linalg.eigvalsh(Qv)[0]
    w2 = np.linalg.eigvalsh(Qv @ Dg + Dg @ Qv)[0]
    shift = max(0.0, mu - w, (mu - w2) / (2 * Dg.diagonal().min()))
    return Qv + shift * np.eye(m), E, s


def polynomial_lyapunov(X: np.ndarray, Q: np.ndarray, E: np.ndarray, scale: float, attractor: np.ndarray):
    """``V(x)`` (n,) and ``grad V(x)`` (n, D) of :func:`estimate_polynomial_lyapunov`'s function."""
    Z, J = monomials((X - attractor) / scale, E)
    QZ = Z @ Q
    return np.einsum("ni,ni->n", QZ, Z), 2.0 * np.einsum("ni,nid->nd", QZ, J) / scale


def solve_local_matrices_sampled(
    X: np.ndarray,
    V: np.ndarray,
    gamma: np.ndarray,
    attractor: np.ndarray,
    C: np.ndarray,
    gamma_c: np.ndarray,
    lyap_c: tuple[np.ndarray, np.ndarray],
    stability_rate: float,
    ridge: float = 1e-6,
) -> np.ndarray:
    """``A_k`` by least squares with ``grad V(c) . f(c) <= -r V(c)`` imposed at sample points ``c``.

    A convex QP (linear constraints in the A_k); the guarantee everywhere else
    comes from the run-time projection of :class:`~lfdkit.ds.lpvds.model.LPVDS`.

    Parameters
    ----------
    X, V, gamma, attractor : as :func:`solve_local_matrices`
    C : ndarray, shape (m, D)
        Constraint points.
    gamma_c : ndarray, shape (m, K)
        Mixing weights at ``C``.
    lyap_c : (ndarray (m,), ndarray (m, D))
        V and grad V at ``C``.
    stability_rate : float
        Decay rate ``r`` of V (1/s).
    ridge : float, default 1e-6
        Ridge weight (relative).

    Returns
    -------
    A : ndarray, shape (K, D, D)
    """
    import cvxpy as cp

    n, d = X.shape
    k = gamma.shape[1]
    Xt = X - attractor
    Z = (gamma[:, :, None] * Xt[:, None, :]).reshape(n, k * d)
    M = Z.T @ Z / n
    M = 0.5 * (M + M.T) + (ridge + 1e-12) * np.trace(M) / (k * d) * np.eye(k * d)
    L = scipy.linalg.cholesky(M, lower=True)
    R = scipy.linalg.solve_triangular(L, Z.T @ V / n, lower=True)
    Vc, Gc = lyap_c
    Ct = C - attractor
    far = np.linalg.norm(Ct, axis=1) > 1e-6 * max(np.abs(Ct).max(), 1e-300)
    Ct, Vc, Gc, gc = Ct[far], Vc[far], Gc[far], gamma_c[far]
    row = np.einsum("ck,ce,cd->cked", gc, Ct, Gc).reshape(len(Ct), -1)
    nr = np.linalg.norm(Gc, axis=1) * np.linalg.norm(Ct, axis=1)
    s = float(np.sqrt(np.mean(R**2))) or 1.0
    Th = cp.Variable((k * d, d))
    cons = [(row / nr[:, None]) @ cp.vec(Th, order="C") <= -float(stability_rate) * Vc / nr]
    _solve(cp.Problem(cp.Minimize(cp.sum_squares(L.T @ Th / s - R / s)), cons), "LPV-DS local matrices (sampled)")
    T = Th.value
    return np.stack([T[j * d : (j + 1) * d, :].T for j in range(k)])
