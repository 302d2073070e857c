r"""Dynamic movement primitives: classic DMPs and closed-loop (modified) DMPs (seed 003).

Notation (shared by every module here)
--------------------------------------
* ``x, xdot, xddot`` -- position, velocity, acceleration of the D controlled DOFs, shape (..., D);
* ``g`` -- goal; ``x0`` -- start; ``K``, ``D`` -- diagonal stiffness and damping (D = 2 sqrt K);
* ``s`` -- phase, ``s = exp(-alpha t / tau)`` (eq. 2.15); ``tau`` -- movement duration (s);
* ``f`` -- forcing term: ``f(s) = sum psi_i w_i / sum psi_i * s`` (eq. 2.11) for the classic DMP,
  ``f(z)`` a tanh network of ``z = [g - x, xdot]`` (eq. 3.2) for the modified DMP;
* transformation system ``xddot = K (g - x) - D xdot + K f`` (eq. 2.10 / 3.1).

Public API
----------
* :class:`DMP` -- classic DMP, formulations ``"seed"`` (K f) and ``"ijspeert2013"``
  ((g - x0) f), goal changes, temporal scaling, obstacle coupling, holds;
* :func:`fit_dmp_optimization`, :func:`fit_dmp_averaging` -- multi-demo baselines (§5.5);
* :class:`ClosedLoopDMP` -- modified DMP with a network trained by Levenberg-Marquardt
  (optional weight decay, early stopping on held-out demonstrations, input noise),
  incremental :meth:`~ClosedLoopDMP.partial_fit`, dead zone, optional safety envelope
  (:func:`envelope_factor`) that fades the forcing term out far from the training data, and
  rollout refinement (:class:`RolloutRefinement`: LM on the multiple-shooting rollout error);
* :func:`select_stiffness` (Algorithm 1), :func:`select_network` (Algorithm 2);
* :func:`levenberg_marquardt`; :func:`scale_to_robot` (§5.8);

Both models are registered for ``model.save`` / ``lfdkit.load`` ("DMP", "ClosedLoopDMP").
"""

from lfdkit.dmp._rollout import DMPRollout, mean_path_error
from lfdkit.dmp.basis import basis_centers_widths, forcing_features, gaussian_basis
from lfdkit.dmp.canonical import phase, phase_alpha
from lfdkit.dmp.closed_loop import ClosedLoopDMP, envelope_factor, training_pairs
from lfdkit.dmp.correspondence import scale_to_robot
from lfdkit.dmp.dmp import DMP, FORMULATIONS, fit_forcing_weights, least_squares_weights
from lfdkit.dmp.forcing import Kinematics, demo_kinematics, forcing_targets
from lfdkit.dmp.lm import LMResult, levenberg_marquardt
from lfdkit.dmp.multi_demo import dmp_set_errors, fit_dmp_averaging, fit_dmp_optimization, fit_dmp_per_demo
from lfdkit.dmp.refinement import RolloutRefinement, ShootingSegments, refine_network, shooting_segments
from lfdkit.dmp.network import MLPParams, mlp_forward, mlp_init, mlp_pack, mlp_residuals_jacobian, mlp_unpack
from lfdkit.dmp.selection import NetworkSelection, StiffnessSelection, select_network, select_stiffness

__all__ = [
    "DMP", "FORMULATIONS", "ClosedLoopDMP", "DMPRollout",
    "fit_dmp_optimization", "fit_dmp_averaging", "fit_dmp_per_demo", "dmp_set_errors",
    "select_stiffness", "StiffnessSelection", "select_network", "NetworkSelection",
    "levenberg_marquardt", "LMResult", "MLPParams", "mlp_init", "mlp_forward", "mlp_pack", "mlp_unpack",
    "mlp_residuals_jacobian", "phase", "phase_alpha", "basis_centers_widths", "gaussian_basis",
    "forcing_features", "least_squares_weights", "fit_forcing_weights", "forcing_targets",
    "demo_kinematics", "Kinematics", "training_pairs", "RolloutRefinement", "ShootingSegments", "refine_network",
    "shooting_segments", "envelope_factor", "mean_path_error", "scale_to_robot",
]
