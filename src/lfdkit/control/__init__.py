"""Control laws on models handed in (pure maths, no robot).

* :mod:`.problem`: the double-integrator system, LQR weights and cost;
* :mod:`.finite_horizon`: backward Riccati recursion and the exact tracking optimum (Calinon et al. 2014, eq. 5);
* :mod:`.infinite_horizon`: stationary gains of the algebraic Riccati equation (eq. 6);
* :mod:`.tracking`: tracking laws along a flow tube (eq. 4), the constant-gain baseline, simulation;
* :mod:`.references`: Cartesian-to-joint reference signals (SEDS-on-neoDavid thesis, eqs. 5.1-5.10);
* :mod:`.kinematics`: pseudo-inverses, precision pull-back, pan-tilt Jacobians;
* :func:`torque_command`: the compiled per-period joint references and tracking torque (for simulators).
"""

from lfdkit.control.kinematics import (
    damped_pinv,
    pan_tilt_jacobian,
    pullback_precision,
    pushforward_covariance,
    skew,
    task_to_joint_acceleration,
    track_task_reference,
)
from lfdkit.control.references import (
    DLS_DAMPING,
    RAMP_FACTORS,
    JointReferences,
    NullSpaceGains,
    SingularJacobianWarning,
    cartesian_to_joint_references,
    joint_references,
    null_space_projection,
    null_space_references,
    pseudo_inverse,
    pseudo_inverse_derivatives,
    ramp_up,
)
from lfdkit.control.problem import (
    check_weight_matrix,
    double_integrator,
    matrix_sqrt_factors,
    position_cost,
    precision_from_covariance,
    quadratic_cost,
    stiffness_matched_R,
)
from lfdkit.control.finite_horizon import (
    LQRSolution,
    TrackingLQRSolution,
    double_integrator_tracking_lqr,
    finite_horizon_lqr,
    finite_horizon_tracking_lqr,
)
from lfdkit.control.infinite_horizon import (
    double_integrator_care_gain,
    double_integrator_dare_gain,
    infinite_horizon_gain,
    infinite_horizon_gains,
    infinite_horizon_preview,
)
from lfdkit.control.tracking import (
    TrackingLaw,
    TrackingResult,
    cumulated_acceleration_jerk,
    pd_gains,
    reference_velocity,
    simulate_law,
    simulate_tracking,
    split_gains,
    tracking_gains,
    tracking_law,
)
from lfdkit.control._kernels import torque_command

__all__ = [
    "stiffness_matched_R",
    "LQRSolution",
    "TrackingLaw",
    "TrackingLQRSolution",
    "TrackingResult",
    "check_weight_matrix",
    "cumulated_acceleration_jerk",
    "double_integrator",
    "double_integrator_care_gain",
    "double_integrator_dare_gain",
    "double_integrator_tracking_lqr",
    "finite_horizon_lqr",
    "finite_horizon_tracking_lqr",
    "infinite_horizon_gain",
    "infinite_horizon_gains",
    "infinite_horizon_preview",
    "matrix_sqrt_factors",
    "pd_gains",
    "position_cost",
    "precision_from_covariance",
    "quadratic_cost",
    "reference_velocity",
    "simulate_law",
    "simulate_tracking",
    "split_gains",
    "tracking_gains",
    "tracking_law",
    "damped_pinv",
    "pan_tilt_jacobian",
    "pullback_precision",
    "pushforward_covariance",
    "skew",
    "task_to_joint_acceleration",
    "track_task_reference",
    "DLS_DAMPING",
    "RAMP_FACTORS",
    "JointReferences",
    "NullSpaceGains",
    "SingularJacobianWarning",
    "cartesian_to_joint_references",
    "joint_references",
    "null_space_projection",
    "null_space_references",
    "pseudo_inverse",
    "pseudo_inverse_derivatives",
    "ramp_up",
    "torque_command",
]
