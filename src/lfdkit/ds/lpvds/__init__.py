"""LPV-DS (positions) and the orientation DS on unit quaternions (seed 000 §4.5).

* :class:`LPVDS`: ``xdot = sum_k gamma_k(x) (A_k x + b_k)`` under QLF / P-QLF
  constraints solved as SDPs (cvxpy + Clarabel/SCS), mixing weights from a
  directionality-aware clustering;
* :class:`CLFDM`: GMR velocities made globally stable by a learned WSAQF
  control-Lyapunov function and a closed-form run-time correction (CLF-DM);
* :class:`QuaternionDS`: the discrete orientation DS (4.38) in the tangent
  space of the attractor, GMM on the sphere (4.39-4.42), constraint (4.43),
  labels by Algorithm 2 and angular-velocity references by Algorithm 1.
"""

from lfdkit.ds.lpvds.clustering import cluster_demonstrations, gmm_from_labels, mixing_weights
from lfdkit.ds.lpvds.model import LPVDS, lpvds_velocity
from lfdkit.ds.lpvds.optimization import SolverError, estimate_lyapunov_matrix, lyapunov_margins, solve_local_matrices

__all__ = [
    "LPVDS",
    "lpvds_velocity",
    "SolverError",
    "estimate_lyapunov_matrix",
    "solve_local_matrices",
    "lyapunov_margins",
    "cluster_demonstrations",
    "gmm_from_labels",
    "mixing_weights",
    "fit_lasa_lpvds",
]


def fit_lasa_lpvds(train, rng=None):
    """Stable DS for the LASA benchmark (dsopt protocol): the candidate of
    :data:`~lfdkit.ds.lpvds.selection.LASA_CANDIDATES` (CLF-DM, P-QLF LPV-DS K=12, or LPV-DS
    with a degree-2 polynomial V) with the smallest mean of training and perturbed-start DTWD,
    among those that reach the attractor from 100 random starts."""
    from lfdkit.ds.lpvds.selection import fit_select_by_training_dtw

    return fit_select_by_training_dtw(train, rng=rng)
