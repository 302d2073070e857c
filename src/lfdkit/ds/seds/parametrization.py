"""Parameterisation of the SEDS learning problem: ``theta`` and the model it encodes.

SEDS (Khansari-Zadeh & Billard 2011) learns ``xi_dot = sum_k h_k(xi) A_k xi`` with
``A_k + A_k^T`` negative definite.  Everything here works in *normalised* coordinates
(positions divided by one scale ``s_x``, velocities by ``s_v``, attractor at the origin);
the estimator maps the result back to the data's units.

Parameter vector ``theta`` (per Gaussian k = 1..K, D = dim):

* ``K - 1`` prior logits (the first fixed at 0; priors = softmax of the logits);
* ``D`` entries of ``nu_k = U_k mu_k^xi`` (the mean in whitened coordinates);
* ``D (D + 1) / 2`` entries of the lower-triangular factor ``U_k`` of the
  precision, ``S_k^-1 = U_k^T U_k`` with ``S_k = Sigma_k^{xi xi} = B_k B_k^T``,
  ``B_k = U_k^-1`` its Cholesky factor (row-major lower triangle, the diagonal
  stored as its logarithm, so ``S_k`` is positive definite for every ``theta``).
  The log-activations ``log pi_k + sum log diag U_k - |U_k xi - nu_k|^2 / 2`` are
  then quadratic in ``(U_k, nu_k)``, which conditions the problem better than the
  covariance factor itself;
* the linear system ``A_k = Sigma_k^{xi_dot xi} S_k^-1``, written as

      A_k = -(M_k M_k^T + eps I) + (W_k - W_k^T)

  with ``M_k`` lower triangular (``D (D + 1) / 2`` entries) and ``W_k`` strictly
  upper triangular (``D (D - 1) / 2`` entries).  Then ``A_k + A_k^T = -2 (M_k M_k^T + eps I)``
  is negative definite for **every** ``theta``: the SEDS stability conditions
  (``b_k = -A_k xi* = 0`` and ``A_k + A_k^T < 0``, which make ``V = xi^T xi`` a Lyapunov
  function) hold by construction at every iterate instead of as constraints.  The map
  is onto the stable set ``{A : A + A^T <= -2 eps I}``, so no stable model is excluded,
  and ``eps`` (``stability_rate``) bounds the decay rate of ``|xi|^2`` from below.  The
  corresponding joint GMM has ``mu_k^{xi_dot} = A_k mu_k^xi`` and
  ``Sigma_k^{xi_dot xi} = A_k S_k``;
* for the likelihood objective also the Cholesky factor ``E_k`` (log
  diagonal) of the conditional covariance ``Sigma_k^{xi_dot | xi} = E_k E_k^T``;
  ``Sigma_k^{xi_dot xi_dot} = A_k S_k A_k^T + E_k E_k^T`` keeps the joint
  covariance positive definite;
* with eigenvalue bounds ``lower <= eig(S_k) <= upper``, slack Cholesky factors
  ``R_k`` and ``U_k`` (``D (D + 1) / 2`` entries each) of ``S_k - lower I`` and
  ``upper I - S_k`` (the constraints themselves are in :mod:`lfdkit.ds.seds.problem`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from lfdkit.ds.seds.problem import SEDSProblem

__all__ = [
    "STABILITY_EPS",
    "THETA_BOX",
    "ntri",
    "layout",
    "tril_indices",
    "triu_strict_indices",
    "components_from_theta",
    "theta_gradient",
    "stable_A_factors",
    "pack_theta",
    "unpack_theta",
    "theta_bounds",
]

STABILITY_EPS = 0.05
"""Default ``eps`` of ``A_k + A_k^T <= -2 eps I`` (normalised units): a guaranteed contraction
rate ``eps * s_v / s_x`` of ``|xi|^2``."""


def ntri(D: int) -> int:
    """Entries of a ``D x D`` lower triangle, ``D (D + 1) / 2``."""
    return D * (D + 1) // 2


def layout(K: int, D: int, objective: str, bounds: tuple) -> tuple[dict[str, tuple[int, int]], int]:
    """Where each block of ``theta`` sits: ``{name: (start, stop)}`` and the total length.

    Blocks: ``logits``, ``mu`` (the ``nu_k``), ``B`` (the ``U_k``), ``M``, ``W``, and ``E``
    (likelihood objective), ``R`` / ``U`` (lower / upper eigenvalue bound slacks).
    """
    t = ntri(D)
    sizes = [
        ("logits", K - 1),
        ("mu", K * D),
        ("B", K * t),
        ("M", K * t),
        ("W", K * (D * (D - 1) // 2)),
    ]
    if objective == "likelihood":
        sizes.append(("E", K * t))
    if bounds[0] is not None:
        sizes.append(("R", K * t))
    if bounds[1] is not None:
        sizes.append(("U", K * t))
    offsets, pos = {}, 0
    for name, n in sizes:
        offsets[name] = (pos, pos + n)
        pos += n
    return offsets, pos


def tril_indices(D: int) -> list[tuple[int, int]]:
    """``(i, j)`` of the lower triangle, row-major (the storage order of triangular factors)."""
    return [(i, j) for i in range(D) for j in range(i + 1)]


def triu_strict_indices(D: int) -> list[tuple[int, int]]:
    """``(i, j)`` of the strict upper triangle, row-major (the storage order of ``W_k``)."""
    return [(i, j) for i in range(D) for j in range(i + 1, D)]


def components_from_theta(prob: SEDSProblem, theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """The kernel's component quantities of ``theta`` in plain numpy (MSE objective).

    Returns
    -------
    c : ndarray (K,)
        ``log pi_k + sum_i log U_k[i, i] - D/2 log 2 pi``.
    U : ndarray (K, D, D)
        Lower-triangular precision factors (``S_k^-1 = U_k^T U_k``).
    nu : ndarray (K, D)
        ``U_k mu_k``.
    A : ndarray (K, D, D)
        ``-(M_k M_k^T + eps I) + (W_k - W_k^T)``.
    M : ndarray (K, D, D)
        The lower-triangular factors (kept for the gradient).
    """
    K, D = prob.K, prob.D
    t = ntri(D)
    theta = np.asarray(theta, dtype=np.float64)
    ri, ci = np.tril_indices(D)  # row-major lower triangle, same order as tril_indices
    diag = ri == ci
    lo, hi = prob.offsets["logits"]
    logits = np.concatenate([[0.0], theta[lo:hi]])
    m = logits.max()
    log_pi = logits - (m + np.log(np.sum(np.exp(logits - m))))
    bv = theta[prob.offsets["B"][0] : prob.offsets["B"][1]].reshape(K, t)
    U = np.zeros((K, D, D))
    U[:, ri, ci] = bv
    with np.errstate(over="ignore"):  # a trial step may overflow: its cost is inf and it is rejected
        U[:, ri[diag], ci[diag]] = np.exp(bv[:, diag])
    c = log_pi + bv[:, diag].sum(axis=1) - 0.5 * D * np.log(2.0 * np.pi)
    nu = theta[prob.offsets["mu"][0] : prob.offsets["mu"][1]].reshape(K, D).copy()
    M = np.zeros((K, D, D))
    M[:, ri, ci] = theta[prob.offsets["M"][0] : prob.offsets["M"][1]].reshape(K, t)
    W = np.zeros((K, D, D))
    ui, uj = np.triu_indices(D, 1)
    W[:, ui, uj] = theta[prob.offsets["W"][0] : prob.offsets["W"][1]].reshape(K, len(ui))
    A = -(M @ M.transpose(0, 2, 1)) - prob.eps * np.eye(D) + (W - W.transpose(0, 2, 1))
    return c, U, nu, A, M, log_pi


def theta_gradient(
    prob: SEDSProblem,
    comps: tuple[np.ndarray, ...],
    dc: np.ndarray,
    dU: np.ndarray,
    dnu: np.ndarray,
    dA: np.ndarray,
) -> np.ndarray:
    """Chain rule from the gradient w.r.t. ``(c, U, nu, A)`` to ``dJ/dtheta`` (MSE layout).

    With ``G = dJ/dA_k``: ``dJ/dM_k = -(G + G^T) M_k``, ``dJ/dW_k[i, j] = G_ij - G_ji``
    (``i < j``); the log-diagonal entries of ``U_k`` get ``U_k[i, i] dJ/dU_k[i, i] + dJ/dc_k``;
    the logits get ``dc_j - pi_j sum_k dc_k``.
    """
    K, D = prob.K, prob.D
    _, U, _, _, M, log_pi = comps
    ri, ci = np.tril_indices(D)
    diag = ri == ci
    ui, uj = np.triu_indices(D, 1)
    g = np.zeros(prob.n_theta)
    lo, hi = prob.offsets["logits"]
    g[lo:hi] = (dc - np.exp(log_pi) * dc.sum())[1:]
    gb = dU[:, ri, ci]
    gb[:, diag] = gb[:, diag] * U[:, ri[diag], ci[diag]] + dc[:, None]
    g[prob.offsets["B"][0] : prob.offsets["B"][1]] = gb.ravel()
    g[prob.offsets["mu"][0] : prob.offsets["mu"][1]] = dnu.ravel()
    dM = -((dA + dA.transpose(0, 2, 1)) @ M)
    g[prob.offsets["M"][0] : prob.offsets["M"][1]] = dM[:, ri, ci].ravel()
    g[prob.offsets["W"][0] : prob.offsets["W"][1]] = (dA[:, ui, uj] - dA[:, uj, ui]).ravel()
    return g


def stable_A_factors(A: np.ndarray, eps: float = STABILITY_EPS, margin: float = 1e-2) -> tuple[np.ndarray, np.ndarray]:
    """Factors ``(M, W)`` with ``-(M M^T + eps I) + (W - W^T)`` close to ``A`` and stable.

    The symmetric part of ``A`` has its eigenvalues clipped to ``<= -(eps + margin)``
    (projection onto the stable set); the skew-symmetric part is kept.
    """
    D = A.shape[0]
    sym = 0.5 * (A + A.T)
    skew = 0.5 * (A - A.T)
    w, V = np.linalg.eigh(sym)
    w = np.minimum(w, -(eps + margin))
    Msq = -(V * w) @ V.T - eps * np.eye(D)
    M = np.linalg.cholesky(0.5 * (Msq + Msq.T))
    W = np.triu(skew, 1)
    return M, W


def pack_theta(
    prob: SEDSProblem,
    priors: np.ndarray,
    means: np.ndarray,
    covs: np.ndarray,
    A: np.ndarray,
    cond_covs: np.ndarray | None = None,
) -> np.ndarray:
    """Parameter vector ``theta`` of a (stable, bounded) model; projects onto the feasible set.

    Covariance eigenvalues are clipped into the problem's bounds (with a small
    inner margin) and ``A_k`` projected onto the stable set first.
    """
    K, D = prob.K, prob.D
    tri = tril_indices(D)
    ts = triu_strict_indices(D)
    th = np.zeros(prob.n_theta)
    lp = np.log(np.maximum(priors, 1e-300))
    lo, hi = prob.offsets["logits"]
    th[lo:hi] = lp[1:] - lp[0]

    lower, upper = prob.bounds

    def tri_vec(L: np.ndarray, log_diag: bool) -> np.ndarray:
        return np.array([np.log(L[i, j]) if (log_diag and i == j) else L[i, j] for (i, j) in tri])

    t = ntri(D)
    for k in range(K):
        S = 0.5 * (covs[k] + covs[k].T)
        w, V = np.linalg.eigh(S)
        lo_b = lower * (1.0 + 1e-3) if lower is not None else 1e-6
        hi_b = upper * (1.0 - 1e-3) if upper is not None else np.inf
        w = np.clip(w, lo_b, hi_b)
        S = (V * w) @ V.T
        B = np.linalg.cholesky(S)
        U = np.linalg.solve(B, np.eye(D))  # lower triangular, S^-1 = U^T U
        U = np.tril(U)
        o = prob.offsets["B"][0] + k * t
        th[o : o + t] = tri_vec(U, True)
        o = prob.offsets["mu"][0] + k * D
        th[o : o + D] = U @ np.asarray(means[k])
        M, W = stable_A_factors(A[k], eps=prob.eps)
        o = prob.offsets["M"][0] + k * t
        th[o : o + t] = tri_vec(M, False)
        o = prob.offsets["W"][0] + k * len(ts)
        th[o : o + len(ts)] = [W[i, j] for (i, j) in ts]
        if "E" in prob.offsets:
            C = cond_covs[k] if cond_covs is not None else np.eye(D)
            E = np.linalg.cholesky(0.5 * (C + C.T))
            o = prob.offsets["E"][0] + k * t
            th[o : o + t] = tri_vec(E, True)
        if "R" in prob.offsets:
            R = np.linalg.cholesky(S - lower * np.eye(D))
            o = prob.offsets["R"][0] + k * t
            th[o : o + t] = tri_vec(R, False)
        if "U" in prob.offsets:
            U = np.linalg.cholesky(upper * np.eye(D) - S)
            o = prob.offsets["U"][0] + k * t
            th[o : o + t] = tri_vec(U, False)
    return th


def unpack_theta(prob: SEDSProblem, theta: np.ndarray) -> dict[str, np.ndarray]:
    """Model parameters of ``theta``: priors (K,), means (K,D), covs (K,D,D), A (K,D,D)[, cond_covs]."""
    K, D = prob.K, prob.D
    pri, mu, cov, A, E = (np.asarray(v).ravel() for v in prob.param_fun(theta))
    out = {
        "priors": pri,
        "means": mu.reshape(K, D),
        # casadi's vec is column-major: reshape each block (D, D) in Fortran order
        "covs": cov.reshape(K, D, D).transpose(0, 2, 1).copy(),
        "A": A.reshape(K, D, D).transpose(0, 2, 1).copy(),
    }
    if prob.objective == "likelihood":
        out["cond_covs"] = E.reshape(K, D, D).transpose(0, 2, 1).copy()
    return out


THETA_BOX = {
    "logits": 30.0,  # priors within a factor e^30 of the first
    "mu": 1e6,  # nu_k = U_k mu_k
    "B_logdiag": (np.log(1e-2), np.log(1e4)),  # diagonal of the precision factor U_k
    "B_off": 1e6,
    "M": 1e2,  # |A_k| up to ~1e4 in normalised units
    "W": 1e4,
    "E_logdiag": (np.log(1e-6), np.log(1e2)),
    "E_off": 1e2,
    "slack": 1e2,
}
"""Box bounds of ``theta`` (normalised units); they keep interior-point trial steps finite."""


def theta_bounds(prob: SEDSProblem) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper box bounds of ``theta``, each shape (n_theta,) (see :data:`THETA_BOX`)."""
    lo = np.empty(prob.n_theta)
    hi = np.empty(prob.n_theta)
    D, t = prob.D, ntri(prob.D)
    diag = np.array([i == j for (i, j) in tril_indices(D)])
    for name, (a, b) in prob.offsets.items():
        if name in ("B", "E"):
            ld = THETA_BOX[f"{name}_logdiag"]
            off = THETA_BOX[f"{name}_off"]
            d = np.tile(diag, (b - a) // t)
            lo[a:b] = np.where(d, ld[0], -off)
            hi[a:b] = np.where(d, ld[1], off)
        else:
            r = THETA_BOX["slack" if name in ("R", "U") else name]
            lo[a:b], hi[a:b] = -r, r
    return lo, hi


