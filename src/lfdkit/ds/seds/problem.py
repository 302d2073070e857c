"""The SEDS learning problem as a CasADi graph: cost, eigenvalue-bound constraints, derivatives.

Objectives (Khansari-Zadeh & Billard 2011, in normalised coordinates, see
:mod:`lfdkit.ds.seds.parametrization` for ``theta``): the mean squared velocity error
``J = (1/N) sum_n |f(xi_n) - xi_dot_n|^2`` with ``f(xi) = sum_k h_k(xi) A_k xi``
(``"mse"``, plus an optional ridge term ``ridge sum_k |A_k|_F^2``), or the mean negative
log-likelihood of the joint GMM over ``[xi, xi_dot]`` (``"likelihood"``).

Eigenvalue bounds ``lower <= eig(S_k) <= upper`` on the position covariances enter as the
smooth equality constraints

    vech(S_k - lower I - R_k R_k^T) = 0,   vech(upper I - S_k - U_k U_k^T) = 0,

with slack Cholesky factors ``R_k``, ``U_k``: they hold exactly when ``S_k - lower I`` and
``upper I - S_k`` are positive semi-definite, i.e. when every eigenvalue of ``S_k`` lies in
``[lower, upper]``.  Unlike expressions in the eigenvalues themselves they stay
differentiable when eigenvalues coincide; their Jacobian has full row rank through ``B_k``.

The whole problem is a CasADi ``MX`` graph of a few hundred matrix operations over all
samples at once; CasADi's algorithmic differentiation supplies the exact gradient of the
cost and the Jacobian of the constraints (no finite differences).  For the MSE objective the
cost is a callback into the compiled kernel of :mod:`lfdkit.ds.seds._kernels` with its
hand-derived reverse mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from lfdkit.ds.seds.parametrization import STABILITY_EPS, layout, ntri, tril_indices, triu_strict_indices

__all__ = ["SEDSProblem", "build_problem", "CostFunctions", "data_matrix"]


@dataclass(frozen=True)
class SEDSProblem:
    """Layout of ``theta`` and the compiled CasADi objects for one problem shape."""

    K: int
    D: int
    N: int
    objective: str
    bounds: tuple[float | None, float | None]
    eps: float
    ridge: float
    n_theta: int
    n_g: int
    offsets: dict
    small: Any  # casadi Function theta -> component quantities
    f_fun: Any  # casadi Function (theta, data) -> cost (reference MX graph)
    g_fun: Any  # (theta) -> g
    jac_g_fun: Any  # (theta) -> dg/dtheta (dense)
    param_fun: Any  # (theta) -> priors, means, covs(flat), A(flat), Ecov(flat)


def _tri_from(ca, vec, D: int, log_diag: bool):
    M = ca.SX.zeros(D, D)
    for n, (i, j) in enumerate(tril_indices(D)):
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
    t = ntri(D)
    ts = triu_strict_indices(D)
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
        diag_idx = [n for n, (i, j) in enumerate(tril_indices(D)) if i == j]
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
            gs.append(ca.vertcat(*[G[i, j] for (i, j) in tril_indices(D)]))
        if bounds[1] is not None:
            o = offsets["U"][0] + k * t
            Uf = _tri_from(ca, theta[o : o + t], D, log_diag=False)
            G = bounds[1] * eye - S - Uf @ Uf.T
            gs.append(ca.vertcat(*[G[i, j] for (i, j) in tril_indices(D)]))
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
    ridge: float = 0.0,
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
        Stability rate: ``A_k + A_k^T <= -2 eps I`` (normalised units).
    ridge : float
        Weight of the ridge term ``ridge sum_k |A_k|_F^2`` added to the MSE cost
        (normalised units; see :func:`lfdkit.ds.seds.gauss_newton.ridge_term`).
    """
    import casadi as ca

    if objective not in ("mse", "likelihood"):
        raise ValueError(f"objective must be 'mse' or 'likelihood', got {objective!r}")
    offsets, n_theta = layout(K, D, objective, bounds)
    th = ca.SX.sym("theta", n_theta)
    eps, ridge = float(eps), float(ridge)
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps!r}")
    if not ridge >= 0:
        raise ValueError(f"ridge must be >= 0, got {ridge!r}")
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
        ridge=ridge,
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
            if prob.ridge > 0:
                J = J + prob.ridge * ca.sumsqr(res[3])
        else:
            self._cb = None
            J = prob.f_fun(theta, ca.DM(data_matrix(X, Y)))
        self.expr = (theta, J)
        self.cost = ca.Function("seds_cost", [theta], [J])
        self.cost_grad = ca.Function("seds_cost_grad", [theta], [J, ca.gradient(J, theta)])


def data_matrix(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The ``(2 D, N)`` data argument of the reference cost graph: rows ``xi`` then ``xi_dot``."""
    return np.ascontiguousarray(np.vstack([X.T, Y.T]))

