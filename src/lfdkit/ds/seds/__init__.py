"""SEDS: stable estimator of dynamical systems (Khansari-Zadeh & Billard 2011; seed 000 §4).

Notation (shared by the submodules): ``xi = x - x*`` is the position in the
frame of the attractor ``x*``; ``K`` Gaussians with priors ``pi_k``, means
``mu_k`` and covariances ``S_k = Sigma_k^{xi xi}`` weight ``K`` linear systems
``A_k xi + b_k``:

    xi_dot = f(xi) = sum_k h_k(xi) (A_k xi + b_k)                 (eq. 4.4)

with ``h_k`` the GMM activations (eq. 4.5), ``b_k = -A_k xi* = 0`` and
``A_k + A_k^T`` negative definite (global asymptotic stability, Lyapunov
function ``V = xi^T xi``, eq. 4.7).

* :mod:`~lfdkit.ds.seds.model`: the vector field, activations and exact time
  derivatives along the flow (acceleration 4.21, jerk 4.25, snap 4.32);
* :mod:`~lfdkit.ds.seds.optimization`: parameterisation, cost, eigenvalue-bound
  constraints (4.33-4.34), IPOPT (CasADi) and trust-constr solvers;
* :class:`SEDS`: the estimator; :func:`seed_preprocessing`: the seed's
  pre-processing pipeline (§5.1.3).
"""

from lfdkit.ds.seds.estimator import SEDS, bic_n_components, check_eig_bounds
from lfdkit.ds.seds.model import (
    SEDSParams,
    activation_derivatives,
    activations,
    precompute,
    seds_flow_derivatives,
    seds_velocity,
)
from lfdkit.ds.seds.presets import seed_preprocessing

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
    "seed_preprocessing",
]
