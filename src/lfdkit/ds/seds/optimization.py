"""The SEDS learning problem: parameterisation, cost, constraints and solvers.

Everything here works in *normalised* coordinates (positions divided by one
scale ``s_x``, velocities by ``s_v``, attractor at the origin); the estimator
maps the result back to the data's units.

Parameter vector ``theta`` (seed 000 §4.1.2; per Gaussian k = 1..K, D = dim):

* ``K - 1`` prior logits (the first fixed at 0; priors = softmax of the logits);
* ``D`` entries of ``nu_k = U_k mu_k^xi`` (the mean in whitened coordinates);
* ``D (D + 1) / 2`` entries of the lower-triangular factor ``U_k`` of the
  precision, ``S_k^-1 = U_k^T U_k`` with ``S_k = Sigma_k^{xi xi} = B_k B_k^T``,
  ``B_k = U_k^-1`` its Cholesky factor (row-major lower triangle, the diagonal
  stored as its logarithm, so ``S_k`` is positive definite for every ``theta``).
  The log-activations ``log pi_k + sum log diag U_k - |U_k xi - nu_k|^2 / 2`` are
  then quadratic in ``(U_k, nu_k)``: much better conditioned for the
  quasi-Newton solver than the covariance factor itself (fewer line-search
  trials);
* the linear system ``A_k = Sigma_k^{xi_dot xi} S_k^-1``, written as

      A_k = -(M_k M_k^T + eps I) + (W_k - W_k^T)

  with ``M_k`` lower triangular (``D (D + 1) / 2`` entries) and ``W_k`` strictly
  upper triangular (``D (D - 1) / 2`` entries).  Then ``A_k + A_k^T = -2 (M_k M_k^T + eps I)``
  is negative definite for **every** ``theta``: the SEDS stability conditions
  (``b_k = -A_k xi* = 0`` and ``A_k + A_k^T < 0``) hold by construction, at every
  iterate, instead of as constraints.  The map is onto the stable set
  ``{A : A + A^T <= -2 eps I}``, so no stable model is excluded.  The
  corresponding joint GMM has ``mu_k^{xi_dot} = A_k mu_k^xi`` and
  ``Sigma_k^{xi_dot xi} = A_k S_k``;
* for the likelihood objective also the Cholesky factor ``E_k`` (log
  diagonal) of the conditional covariance ``Sigma_k^{xi_dot | xi} = E_k E_k^T``;
  ``Sigma_k^{xi_dot xi_dot} = A_k S_k A_k^T + E_k E_k^T`` keeps the joint
  covariance positive definite;
* with eigenvalue bounds ``lower <= eig(S_k) <= upper`` (eq. 4.33, 4.34), slack
  Cholesky factors ``R_k`` and ``U_k`` (``D (D + 1) / 2`` entries each) and the
  smooth equality constraints

      vech(S_k - lower I - R_k R_k^T) = 0,   vech(upper I - S_k - U_k U_k^T) = 0,

  which hold exactly when ``S_k - lower I`` and ``upper I - S_k`` are positive
  semi-definite, i.e. when every eigenvalue of ``S_k`` lies in ``[lower, upper]``.
  Unlike eigenvalue expressions (eq. 4.35-4.37) they stay differentiable when
  eigenvalues coincide; their Jacobian has full row rank through ``B_k``.

Objectives: the mean squared velocity error ``mean_n |f(xi_n) - xi_dot_n|^2``
(``"mse"``) or the mean negative log-likelihood of the joint GMM
(``"likelihood"``).  The whole problem is a CasADi ``MX`` graph of a few
hundred matrix operations over all samples at once; CasADi's algorithmic
differentiation supplies the exact gradient of the cost and Jacobian of the
constraints (no finite differences).  IPOPT (interior point, limited-memory
Hessian) solves it; scipy's ``trust-constr`` with the same exact derivatives
is the fallback.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

__all__ = [
    "SEDSProblem",
    "SolverResult",
    "IPOPT_DEFAULTS",
    "LM_DEFAULTS",
    "STABILITY_EPS",
    "components_from_theta",
    "theta_gradient",
    "mse_value_and_grad",
    "mse_gauss_newton_theta",
    "ridge_term",
    "build_problem",
    "CostFunctions",
    "pack_theta",
    "unpack_theta",
    "stable_A_factors",
    "theta_bounds",
    "solve",
]

STABILITY_EPS = 0.05
"""``eps`` of ``A_k + A_k^T <= -2 eps I`` in normalised units: a guaranteed contraction rate
``eps * s_v / s_x`` of ``|xi|^2`` that keeps far-away starts from spiralling in too slowly
for finite-time convergence tests (with 1e-3, 3 of 26 LASA shapes reached only 90-98 %
of 1000 random starts within the protocol's horizon; 0.05 gives 100 % at the same accuracy)."""

IPOPT_DEFAULTS: dict[str, Any] = {
    # seed 000 §5.1.4 (fmincon settings) mapped to IPOPT:
    "max_iter": 2000,  # MaxIter 2000
    "constr_viol_tol": 1e-12,  # TolCon 1e-12
    "acceptable_obj_change_tol": 1e-12,  # FunctionTolerance 1e-12
    "tol": 1e-6,  # fmincon's default OptimalityTolerance (the seed keeps it)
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
"""IPOPT options used by default (override any of them with ``solver_options``)."""

LM_DEFAULTS: dict[str, Any] = {
    "max_iter": 100,  # each iteration is a Gauss-Newton step: ~20 reach IPOPT's 2000-iteration cost (K=35)
    "ftol": 1e-4,  # relative cost decrease below this on 3 accepted steps in a row: stalled
    "gtol": 1e-10,  # |dJ/dtheta|_inf
    "lambda0": 1e-3,  # initial Marquardt damping (relative to the scaled diagonal)
}
"""Options of the Levenberg-Marquardt solver (``solver="lm"``)."""


def _ntri(D: int) -> int:
    return D * (D + 1) // 2


@dataclass(frozen=True)
class SEDSProblem:
    """Layout of ``theta`` and the compiled CasADi objects for one problem shape."""

    K: int
    D: int
    N: int
    objective: str
    bounds: tuple[float | None, float | None]
    eps: float
    reg: float
    n_theta: int
    n_g: int
    offsets: dict
    small: Any  # casadi Function theta -> component quantities
    f_fun: Any  # casadi Function (theta, data) -> cost (reference MX graph)
    g_fun: Any  # (theta) -> g
    jac_g_fun: Any  # (theta) -> dg/dtheta (dense)
    param_fun: Any  # (theta) -> priors, means, covs(flat), A(flat), Ecov(flat)


def _layout(K: int, D: int, objective: str, bounds) -> tuple[dict, int]:
    t = _ntri(D)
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


def _tril_indices(D: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(D) for j in range(i + 1)]


def _triu_strict_indices(D: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(D) for j in range(i + 1, D)]


def _tri_from(ca, vec, D: int, log_diag: bool):
    M = ca.SX.zeros(D, D)
    for n, (i, j) in enumerate(_tril_indices(D)):
        M[i, j] = ca.exp(vec[n]) if (log_diag and i == j) else vec[n]
    return M


def _lower_inv(ca, B, D: int):
    """Inverse of a lower-triangular SX matrix by forward substitution."""
    X = ca.SX.zeros(D, D)
    for c in range(D):
        for i in range(c, D):
            s = 1.0 if i == c else 0.0
            for m in range(c, i):
                s = s - B[i, m] * X[m, c]
            X[i, c] = s / B[i, i]
    return X


def _param_graph(ca, theta, K: int, D: int, objective: str, bounds, offsets, eps: float):
    """SX expressions of the model parameters and constraints from ``theta``."""
    t = _ntri(D)
    ts = _triu_strict_indices(D)
    lo, hi = offsets["logits"]
    logits = ca.vertcat(ca.SX(0.0), theta[lo:hi]) if K > 1 else ca.SX(0.0)
    lse = ca.log(ca.sum1(ca.exp(logits - ca.mmax(logits)))) + ca.mmax(logits)
    log_pi = logits - lse
    eye = ca.SX.eye(D)
    mus, nus, Bs, Binvs, As, logdetS, Einvs, logdetE, gs = [], [], [], [], [], [], [], [], []
    for k in range(K):
        o = offsets["mu"][0] + k * D
        mu = theta[o : o + D]
        o = offsets["B"][0] + k * t
        bvec = theta[o : o + t]
        U = _tri_from(ca, bvec, D, log_diag=True)  # precision factor: S^-1 = U^T U
        B = _lower_inv(ca, U, D)  # Cholesky factor of S = B B^T
        o = offsets["M"][0] + k * t
        Mf = _tri_from(ca, theta[o : o + t], D, log_diag=False)
        W = ca.SX.zeros(D, D)
        nw = len(ts)
        o = offsets["W"][0] + k * nw
        for n, (i, j) in enumerate(ts):
            W[i, j] = theta[o + n]
        A = -(Mf @ Mf.T + eps * eye) + (W - W.T)
        diag_idx = [n for n, (i, j) in enumerate(_tril_indices(D)) if i == j]
        logdetS.append(-2.0 * sum(bvec[n] for n in diag_idx))
        mus.append(B @ mu)  # theta holds nu_k = U_k mu_k
        nus.append(mu)
        Bs.append(B)
        Binvs.append(U)
        As.append(A)
        S = B @ B.T
        if objective == "likelihood":
            o = offsets["E"][0] + k * t
            evec = theta[o : o + t]
            E = _tri_from(ca, evec, D, log_diag=True)
            Einvs.append(_lower_inv(ca, E, D))
            logdetE.append(2.0 * sum(evec[n] for n in diag_idx))
        if bounds[0] is not None:
            o = offsets["R"][0] + k * t
            Rf = _tri_from(ca, theta[o : o + t], D, log_diag=False)
            G = S - bounds[0] * eye - Rf @ Rf.T
            gs.append(ca.vertcat(*[G[i, j] for (i, j) in _tril_indices(D)]))
        if bounds[1] is not None:
            o = offsets["U"][0] + k * t
            Uf = _tri_from(ca, theta[o : o + t], D, log_diag=False)
            G = bounds[1] * eye - S - Uf @ Uf.T
            gs.append(ca.vertcat(*[G[i, j] for (i, j) in _tril_indices(D)]))
    return dict(
        log_pi=log_pi,
        mus=mus,
        nus=nus,
        Bs=Bs,
        Binvs=Binvs,
        As=As,
        logdetS=logdetS,
        Einvs=Einvs,
        logdetE=logdetE,
        g=ca.vertcat(*gs) if gs else ca.SX(0, 1),
    )


def _sparse_dm(ca, M: np.ndarray):
    """A CasADi constant with the sparsity of ``M`` (so products skip its zeros)."""
    from scipy.sparse import csc_matrix

    return ca.DM(csc_matrix(M))


@lru_cache(maxsize=16)
def build_problem(
    K: int,
    D: int,
    N: int,
    objective: str = "mse",
    bounds: tuple = (None, None),
    eps: float = STABILITY_EPS,
    reg: float = 0.0,
) -> SEDSProblem:
    """Build (once per shape, cached) the CasADi graph of the SEDS problem.

    Parameters
    ----------
    K, D, N : int
        Number of Gaussians, dimension, number of training samples.
    objective : {"mse", "likelihood"}
    bounds : (lower or None, upper or None)
        Eigenvalue bounds on ``S_k`` in normalised units.
    eps : float
        Stability margin: ``A_k + A_k^T <= -2 eps I`` (normalised units).
    reg : float
        Weight of the ridge term ``reg sum_k |A_k|_F^2`` added to the MSE cost
        (normalised units; see :func:`ridge_term`).
    """
    import casadi as ca

    if objective not in ("mse", "likelihood"):
        raise ValueError(f"objective must be 'mse' or 'likelihood', got {objective!r}")
    offsets, n_theta = _layout(K, D, objective, bounds)
    th = ca.SX.sym("theta", n_theta)
    eps, reg = float(eps), float(reg)
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    if not reg >= 0:
        raise ValueError(f"reg must be >= 0, got {reg!r}")
    pg = _param_graph(ca, th, K, D, objective, bounds, offsets, eps)
    # One SX function for all small per-component quantities.
    Binv_stack = ca.vertcat(*pg["Binvs"])  # (K D, D)
    Binv_mu = ca.vertcat(*pg["nus"])  # (K D, 1): U_k mu_k
    A_stack = ca.vertcat(*pg["As"])  # (K D, D)
    c = ca.vertcat(*[pg["log_pi"][k] - 0.5 * pg["logdetS"][k] for k in range(K)]) - 0.5 * D * np.log(2 * np.pi)
    outs = [c, Binv_stack, Binv_mu, A_stack]
    if objective == "likelihood":
        Einv_bd = ca.diagcat(*pg["Einvs"])  # (K D, K D) block diagonal
        cE = ca.vertcat(*[-0.5 * pg["logdetE"][k] for k in range(K)]) - 0.5 * D * np.log(2 * np.pi)
        outs += [Einv_bd, cE]
    small = ca.Function("seds_small", [th], outs)

    # Reference cost: MX matrix operations over all N samples (used for the
    # likelihood objective and as an independent check of the MSE kernel).
    theta = ca.MX.sym("theta", n_theta)
    data = ca.MX.sym("data", 2 * D, N)  # rows: xi (D), xi_dot (D)
    X = data[:D, :]
    Y = data[D:, :]
    res = small(theta)
    c_m, Binv_m, Bmu_m, A_m = res[0], res[1], res[2], res[3]
    ones_N = ca.DM.ones(1, N)
    sumD = _sparse_dm(ca, np.kron(np.eye(K), np.ones((1, D))))  # (K, K D) sums blocks of D rows
    Z = Binv_m @ X - Bmu_m @ ones_N  # (K D, N)
    logit = c_m @ ones_N - 0.5 * (sumD @ (Z * Z))  # (K, N)
    AX = A_m @ X  # (K D, N)
    if objective == "likelihood":
        Einv_m, cE_m = res[4], res[5]
        Wz = Einv_m @ (ca.repmat(Y, K, 1) - AX)
        logit = logit + cE_m @ ones_N - 0.5 * (sumD @ (Wz * Wz))
    m = logit[0, :]  # column-wise log-sum-exp with a running maximum
    for k in range(1, K):
        m = ca.fmax(m, logit[k, :])
    Ex = ca.exp(logit - ca.repmat(m, K, 1))
    den = ca.sum1(Ex)  # (1, N)
    if objective == "mse":
        H = Ex / ca.repmat(den, K, 1)
        expand = _sparse_dm(ca, np.kron(np.eye(K), np.ones((D, 1))))  # (K D, K)
        sumK = _sparse_dm(ca, np.kron(np.ones((1, K)), np.eye(D)))  # (D, K D)
        V = sumK @ ((expand @ H) * AX)
        cost = ca.sum2(ca.sum1((V - Y) * (V - Y))) / N
    else:
        cost = -ca.sum2(m + ca.log(den)) / N
    cov_flat = ca.vertcat(*[ca.vec(B @ B.T) for B in pg["Bs"]])
    A_flat = ca.vertcat(*[ca.vec(A) for A in pg["As"]])
    Ecov = (
        ca.vertcat(*[ca.vec(ca.inv(Ei) @ ca.inv(Ei).T) for Ei in pg["Einvs"]])
        if objective == "likelihood"
        else ca.SX(0, 1)
    )
    return SEDSProblem(
        K=K,
        D=D,
        N=N,
        objective=objective,
        bounds=tuple(bounds),
        eps=eps,
        reg=reg,
        n_theta=n_theta,
        n_g=int(pg["g"].numel()),
        offsets=offsets,
        small=small,
        f_fun=ca.Function("seds_cost_ref", [theta, data], [cost]),
        g_fun=ca.Function("seds_g", [th], [pg["g"]]),
        jac_g_fun=ca.Function("seds_jac_g", [th], [ca.densify(ca.jacobian(pg["g"], th))]),
        param_fun=ca.Function(
            "seds_params", [th], [ca.exp(pg["log_pi"]), ca.vertcat(*pg["mus"]), cov_flat, A_flat, Ecov]
        ),
    )


def _callback_classes():
    """The CasADi callbacks of the compiled MSE kernel (defined lazily: casadi is imported on use)."""
    import casadi as ca

    from lfdkit.ds.seds._kernels import mse_cost_grad

    class MSECost(ca.Callback):
        """``J(s)`` of the component quantities ``s = [c, vec(Binv), Bmu, vec(A)]``; exact reverse mode."""

        def __init__(self, X: np.ndarray, Y: np.ndarray, K: int, D: int) -> None:
            ca.Callback.__init__(self)
            self.X = np.ascontiguousarray(X)
            self.Y = np.ascontiguousarray(Y)
            self.K, self.D = K, D
            self.ns = K + 2 * K * D * D + K * D
            self._key = None
            self._val = None
            self._rev = None
            self.construct("seds_mse", {"enable_fd": False})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.ns, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(1, 1)

        def _split(self, s: np.ndarray):
            K, D = self.K, self.D
            o = 0
            c = s[o : o + K]
            o += K
            Binv = s[o : o + K * D * D].reshape((K * D, D), order="F").reshape(K, D, D)
            o += K * D * D
            Bmu = s[o : o + K * D].reshape(K, D)
            o += K * D
            A = s[o : o + K * D * D].reshape((K * D, D), order="F").reshape(K, D, D)
            return np.ascontiguousarray(c), np.ascontiguousarray(Binv), np.ascontiguousarray(Bmu), np.ascontiguousarray(A)

        def value_and_grad(self, s: np.ndarray, want_grad: bool):
            # CasADi may recompute s along a different (mathematically equal)
            # path for the gradient: accept a match to within rounding
            if self._key is not None and np.allclose(s, self._key, rtol=1e-14, atol=1e-300):
                if self._val[1] is not None or not want_grad:
                    return self._val
            key = s.copy()
            c, Binv, Bmu, A = self._split(s)
            cost, dc, dBinv, dBmu, dA = mse_cost_grad(self.X, self.Y, c, Binv, Bmu, A, want_grad)
            grad = None
            if want_grad:
                K, D = self.K, self.D
                grad = np.concatenate(
                    [
                        dc,
                        dBinv.reshape(K * D, D).ravel(order="F"),
                        dBmu.ravel(),
                        dA.reshape(K * D, D).ravel(order="F"),
                    ]
                )
            self._key, self._val = key, (cost, grad)
            return cost, grad

        def eval(self, arg):
            s = np.asarray(arg[0], dtype=np.float64).ravel()
            # line searches evaluate many trial points: the cost alone here,
            # the gradient (cost + gradient pass) only when asked for
            return [self.value_and_grad(s, False)[0]]

        def has_reverse(self, nadj):
            return nadj == 1

        def get_reverse(self, nadj, name, inames, onames, opts):
            self._rev = MSEReverse(self, name, opts)
            return self._rev

    class MSEReverse(ca.Callback):
        """Adjoint of :class:`MSECost`: ``(s, J, seed) -> seed * dJ/ds``."""

        def __init__(self, parent, name: str, opts: dict) -> None:
            ca.Callback.__init__(self)
            self.parent = parent
            self.construct(name, {"enable_fd": False})

        def get_n_in(self):
            return 3

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.parent.ns, 1) if i == 0 else ca.Sparsity.dense(1, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(self.parent.ns, 1)

        def eval(self, arg):
            s = np.asarray(arg[0], dtype=np.float64).ravel()
            seed = float(arg[2])
            _, grad = self.parent.value_and_grad(s, True)
            return [grad * seed]

    return MSECost


class CostFunctions:
    """The cost of one training set as CasADi functions of ``theta``.

    Attributes
    ----------
    cost : casadi.Function
        ``theta -> J``.
    cost_grad : casadi.Function
        ``theta -> (J, dJ/dtheta)`` by exact algorithmic differentiation
        (through the hand-derived reverse mode of the compiled MSE kernel).
    expr : tuple
        ``(theta_mx, J_mx)`` symbolic expressions for building the NLP.
    """

    def __init__(self, prob: SEDSProblem, X: np.ndarray, Y: np.ndarray) -> None:
        import casadi as ca

        theta = ca.MX.sym("theta", prob.n_theta)
        if prob.objective == "mse":
            self._cb = _callback_classes()(X, Y, prob.K, prob.D)  # keep a reference
            res = prob.small(theta)
            s = ca.vertcat(res[0], ca.vec(res[1]), res[2], ca.vec(res[3]))
            J = self._cb(s)
            if prob.reg > 0:
                J = J + prob.reg * ca.sumsqr(res[3])
        else:
            self._cb = None
            J = prob.f_fun(theta, ca.DM(_data_matrix(X, Y)))
        self.expr = (theta, J)
        self.cost = ca.Function("seds_cost", [theta], [J])
        self.cost_grad = ca.Function("seds_cost_grad", [theta], [J, ca.gradient(J, theta)])


# ----------------------------------------------------------------------------- direct MSE (no CasADi)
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
    t = _ntri(D)
    theta = np.asarray(theta, dtype=np.float64)
    ri, ci = np.tril_indices(D)  # row-major lower triangle, same order as _tril_indices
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


def mse_value_and_grad(
    prob: SEDSProblem, X: np.ndarray, Y: np.ndarray, theta: np.ndarray, weights: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """The MSE cost ``J(theta)`` and its exact gradient, shape (n_theta,), without CasADi.

    ``weights`` (N,), optional: per-sample weights of the weighted MSE (default all 1).

    The same function as :class:`CostFunctions` for ``objective="mse"`` (compiled kernel of
    :mod:`lfdkit.ds.seds._kernels` plus :func:`theta_gradient`); valid for any ``bounds`` (the
    slack parameters do not enter the cost and get a zero gradient).
    """
    from lfdkit.ds.seds._kernels import mse_cost_grad

    if prob.objective != "mse":
        raise ValueError(f"mse_value_and_grad needs objective 'mse', got {prob.objective!r}")
    comps = components_from_theta(prob, theta)
    c, U, nu, A = comps[:4]
    cost, dc, dU, dnu, dA = mse_cost_grad(X, Y, c, U, nu, A, True, weights)
    r, dr = ridge_term(prob, A)
    return float(cost) + r, theta_gradient(prob, comps, dc, dU, dnu, dA + dr)


def ridge_term(prob: SEDSProblem, A: np.ndarray) -> tuple[float, np.ndarray]:
    """``reg sum_k |A_k|_F^2`` and its gradient ``2 reg A`` (K, D, D).

    Without it, nearly degenerate demonstrations (a straight line) let a Gaussian
    collapse across the data and its ``A_k`` grow without bound to fit the training
    velocities exactly, which wrecks the velocities just beside the demonstrations.
    """
    return prob.reg * float(np.sum(A * A)), 2.0 * prob.reg * A


def _component_jacobians(prob: SEDSProblem, comps: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``d s_k / d theta`` for the kernel's component vectors ``s_k = [c, vec(U), nu, vec(A)]``.

    Returns
    -------
    T : ndarray (K, S, P)
        Per-component Jacobians w.r.t. the component's own parameters
        ``[nu_k (D), U_k entries (t), M_k entries (t), W_k entries (D(D-1)/2)]``.
    idx : ndarray (K, P) of int
        Where those parameters sit in ``theta``.
    Lg : ndarray (K, K - 1)
        ``d c_k / d logit_j = delta_kj - pi_j`` (only ``c_k`` depends on the logits).
    """
    K, D = prob.K, prob.D
    _, U, _, _, M, log_pi = comps
    t = _ntri(D)
    tri = _tril_indices(D)
    ts = _triu_strict_indices(D)
    nw = len(ts)
    S = 1 + 2 * D * D + D
    P = D + 2 * t + nw
    oU, onu, oA = 1, 1 + D * D, 1 + D * D + D
    T = np.zeros((K, S, P))
    for i in range(D):
        T[:, onu + i, i] = 1.0
    for n, (i, j) in enumerate(tri):
        col = D + n
        if i == j:
            T[:, 0, col] = 1.0
            T[:, oU + i * D + j, col] = U[:, i, i]
        else:
            T[:, oU + i * D + j, col] = 1.0
        # dA[a, b] / dM[i, j] = -(delta_ai M[b, j] + delta_bi M[a, j])
        col = D + t + n
        for b in range(D):
            T[:, oA + i * D + b, col] -= M[:, b, j]
            T[:, oA + b * D + i, col] -= M[:, b, j]
    for n, (i, j) in enumerate(ts):
        col = D + 2 * t + n
        T[:, oA + i * D + j, col] = 1.0
        T[:, oA + j * D + i, col] = -1.0
    idx = np.empty((K, P), dtype=np.int64)
    for k in range(K):
        idx[k, :D] = prob.offsets["mu"][0] + k * D + np.arange(D)
        idx[k, D : D + t] = prob.offsets["B"][0] + k * t + np.arange(t)
        idx[k, D + t : D + 2 * t] = prob.offsets["M"][0] + k * t + np.arange(t)
        idx[k, D + 2 * t :] = prob.offsets["W"][0] + k * nw + np.arange(nw)
    pi = np.exp(log_pi)
    Lg = (np.eye(K) - pi[None, :])[:, 1:]
    return T, idx, Lg


def mse_gauss_newton_theta(
    prob: SEDSProblem, X: np.ndarray, Y: np.ndarray, theta: np.ndarray, weights: np.ndarray | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """MSE cost, exact gradient and Gauss-Newton matrix ``(2/N) J_theta^T W J_theta`` in ``theta``.

    ``weights`` (N,), optional: per-sample weights ``w_n`` (``W``) of the weighted MSE
    ``(1/N) sum_n w_n |f_n - xi_dot_n|^2`` (default all 1).

    ``J_theta = J_s ds/dtheta`` with ``J_s`` the residual Jacobian in the component
    quantities (compiled, :func:`lfdkit.ds.seds._kernels.mse_gauss_newton`) and ``ds/dtheta``
    from :func:`_component_jacobians`; ``theta`` entries of the bound slacks (if any) get zeros.

    Returns
    -------
    cost : float
    grad : ndarray (n_theta,)
    H : ndarray (n_theta, n_theta)
    """
    from lfdkit.ds.seds._kernels import mse_gauss_newton

    comps = components_from_theta(prob, theta)
    c, U, nu, A = comps[:4]
    cost, gs, Hs = mse_gauss_newton(X, Y, c, U, nu, A, weights)
    K, D = prob.K, prob.D
    if prob.reg > 0:  # the ridge term is quadratic in A: exact second derivative 2 reg I
        P0 = gs.shape[1] - D * D
        r, dr = ridge_term(prob, A)
        cost += r
        gs[:, P0:] += dr.reshape(K, D * D)
        for k in range(K):
            Hs[k, P0:, k, P0:] += 2.0 * prob.reg * np.eye(D * D)
    T, idx, Lg = _component_jacobians(prob, comps)
    # blocks T_k^T Hs[k, l] T_l, then the logits through the c rows
    S, Pk = T.shape[1], T.shape[2]
    Kp = K * Pk
    TH = np.matmul(T.transpose(0, 2, 1), Hs.reshape(K, S, K * S))  # (K, P, K S): T_k^T Hs[k, l]
    TH = TH.reshape(Kp, K, S).transpose(1, 0, 2)  # (K_l, K P, S)
    Hc = np.matmul(TH, T).transpose(1, 0, 2)  # (K P, K_l, P): ... T_l
    n = prob.n_theta
    H = np.zeros((n, n))
    flat = idx.ravel()
    H[np.ix_(flat, flat)] = Hc.reshape(Kp, Kp)
    grad = np.zeros(n)
    grad[flat] = np.einsum("ksp,ks->kp", T, gs).ravel()
    lo, hi = prob.offsets["logits"]
    if hi > lo:
        Hcs = Hs[:, 0]  # (K, K, S): rows c_k
        cross = Lg.T @ np.matmul(Hcs.transpose(1, 0, 2), T).transpose(1, 0, 2).reshape(K, Kp)  # (K-1, K P)
        H[lo:hi, flat] = cross
        H[flat, lo:hi] = cross.T
        H[lo:hi, lo:hi] = Lg.T @ Hs[:, 0, :, 0] @ Lg
        grad[lo:hi] = Lg.T @ gs[:, 0]
    return float(cost), grad, H


# ----------------------------------------------------------------------------- packing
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
    tri = _tril_indices(D)
    ts = _triu_strict_indices(D)
    th = np.zeros(prob.n_theta)
    lp = np.log(np.maximum(priors, 1e-300))
    lo, hi = prob.offsets["logits"]
    th[lo:hi] = lp[1:] - lp[0]

    lower, upper = prob.bounds

    def tri_vec(L: np.ndarray, log_diag: bool) -> np.ndarray:
        return np.array([np.log(L[i, j]) if (log_diag and i == j) else L[i, j] for (i, j) in tri])

    t = _ntri(D)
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
    D, t = prob.D, _ntri(prob.D)
    diag = np.array([i == j for (i, j) in _tril_indices(D)])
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


# ----------------------------------------------------------------------------- solving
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


def _data_matrix(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.vstack([X.T, Y.T]))


def solve(
    prob: SEDSProblem,
    X: np.ndarray,
    Y: np.ndarray,
    theta0: np.ndarray,
    solver: str = "ipopt",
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
        A feasible start (see :func:`pack_theta`).
    solver : {"lm", "ipopt", "trust-constr"}
        ``"lm"``: Levenberg-Marquardt (:func:`_solve_lm`; MSE objective without
        eigenvalue bounds only, where the problem is unconstrained).
    solver_options : dict, optional
        IPOPT options (merged over :data:`IPOPT_DEFAULTS`), :data:`LM_DEFAULTS`
        overrides, or scipy ``minimize`` options for ``trust-constr``.
    weights : ndarray, shape (N,), optional
        Per-sample weights of a weighted MSE objective (``solver="lm"`` only).
    """
    opts = dict(solver_options or {})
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
    if solver == "trust-constr":
        return _solve_trust_constr(prob, costs, theta0, opts)
    raise ValueError(f"solver must be 'lm', 'ipopt' or 'trust-constr', got {solver!r}")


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
    opts = dict(opts)
    if "max_iter" in opts:  # accept IPOPT's spelling
        opts["maxiter"] = opts.pop("max_iter")
    options = {"maxiter": 2000, "gtol": 1e-8, "xtol": 1e-15, "verbose": 0, **opts}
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

    Gauss-Newton matrix and exact gradient from :func:`mse_gauss_newton_theta`; Marquardt's
    scaling by the running maximum of the matrix's diagonal (Moré 1978; on the 3-D
    C-shape data, K = 35, it reaches in 20 iterations a cost the current diagonal needs
    well over 40 for) and Nielsen's damping update.  Stability needs no constraint;
    iterates are clipped into the wide box :func:`theta_bounds` only so that a Gaussian
    cannot collapse without limit across degenerate data.  The problem
    is unconstrained (no box: clipping steps at a box stalls Levenberg-Marquardt; the
    damping keeps steps finite and the ridge term bounds the ``A_k``).  Stops when the cost's
    relative decrease stays below ``ftol`` for 3 accepted steps, or ``|grad|_inf < gtol``.
    """
    from scipy.linalg import LinAlgError, cho_factor, cho_solve

    from lfdkit.ds.seds._kernels import mse_cost_grad

    opts = dict(opts)
    max_iter = int(opts.pop("max_iter", opts.pop("maxiter", LM_DEFAULTS["max_iter"])))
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
