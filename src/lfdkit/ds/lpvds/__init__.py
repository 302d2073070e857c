"""LPV-DS for positions (Figueroa & Billard 2018) and the selection of a stable DS on training data.

* :class:`LPVDS`: ``xdot = sum_k gamma_k(x) A_k (x - x*)`` under QLF / P-QLF
  constraints ``A_k^T P + P A_k <= -r P`` solved as SDPs (cvxpy + Clarabel/SCS),
  mixing weights ``gamma_k`` from a directionality-aware clustering, or with a
  learned polynomial Lyapunov function and a run-time projection;
* :func:`select_stable_ds`: among CLF-DM (Khansari-Zadeh & Billard 2014) and
  LPV-DS variants, the model whose rollouts follow the training demonstrations
  best (what ``lfdkit fit lpvds`` fits by default).

The orientation DS on unit quaternions is :class:`lfdkit.ds.orientation.QuaternionDS`.
"""

from lfdkit.ds.lpvds.clustering import cluster_demonstrations, gmm_from_labels, mixing_weights
from lfdkit.ds.lpvds.model import AUTO_RATE_FACTOR, LPVDS, auto_stability_rate, lpvds_velocity
from lfdkit.ds.lpvds.optimization import SolverError, estimate_lyapunov_matrix, lyapunov_margins, solve_local_matrices
from lfdkit.ds.lpvds.selection import default_candidates, select_stable_ds

__all__ = [
    "LPVDS",
    "lpvds_velocity",
    "auto_stability_rate",
    "AUTO_RATE_FACTOR",
    "SolverError",
    "estimate_lyapunov_matrix",
    "solve_local_matrices",
    "lyapunov_margins",
    "cluster_demonstrations",
    "gmm_from_labels",
    "mixing_weights",
    "select_stable_ds",
    "default_candidates",
]
