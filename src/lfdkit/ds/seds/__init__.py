"""SEDS: stable estimator of dynamical systems (Khansari-Zadeh & Billard 2011).

Notation (shared by the submodules): ``xi = x - x*`` is the position in the
frame of the attractor ``x*``; ``K`` Gaussians with priors ``pi_k``, means
``mu_k`` and covariances ``S_k = Sigma_k^{xi xi}`` weight ``K`` linear systems
``A_k xi + b_k``:

    xi_dot = f(xi) = sum_k h_k(xi) (A_k xi + b_k),
    h_k(xi) = pi_k N(xi | mu_k, S_k) / sum_i pi_i N(xi | mu_i, S_i),

with ``b_k = -A_k xi* = 0`` and ``A_k + A_k^T`` negative definite: then
``V = xi^T xi`` is a Lyapunov function and ``x*`` is globally asymptotically stable.

* :class:`SEDS` (:mod:`~lfdkit.ds.seds.estimator`): the estimator;
* :mod:`~lfdkit.ds.seds.model`: the vector field, activations and exact time
  derivatives along the flow (acceleration, jerk, snap);
* :mod:`~lfdkit.ds.seds.parametrization`: the parameter vector, stable by construction;
* :mod:`~lfdkit.ds.seds.problem`: cost and eigenvalue-bound constraints as a CasADi graph;
* :mod:`~lfdkit.ds.seds.gauss_newton`: direct MSE cost, gradient and Gauss-Newton matrix;
* :mod:`~lfdkit.ds.seds.solvers`: Levenberg-Marquardt, IPOPT and trust-constr;
* :mod:`~lfdkit.ds.seds.restarts`: one run from a GMM initialisation;
* :mod:`~lfdkit.ds.seds.selection`: K by the training rollouts or by BIC, and the automatic stability rate;
* :func:`khansari2011_preprocessing`: the published pre-processing pipeline.
"""

from lfdkit.ds.seds.estimator import SEDS
from lfdkit.ds.seds.model import (
    SEDSParams,
    activation_derivatives,
    activations,
    precompute,
    seds_flow_derivatives,
    seds_velocity,
)
from lfdkit.ds.seds.presets import khansari2011_preprocessing
from lfdkit.ds.seds.restarts import check_eig_bounds
from lfdkit.ds.seds.selection import bic_n_components

__all__ = [
    "SEDS",
    "SEDSParams",
    "check_eig_bounds",
    "bic_n_components",
    "precompute",
    "activations",
    "activation_derivatives",
    "seds_velocity",
    "seds_flow_derivatives",
    "khansari2011_preprocessing",
]
