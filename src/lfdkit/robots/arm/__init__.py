"""Simulated arms in MuJoCo: set-up, simulation and controller, policies, closed-loop runner, inverse kinematics.

* :mod:`~lfdkit.robots.arm.setup` -- :class:`ArmSetup` and the presets of :func:`arm_setup`;
* :mod:`~lfdkit.robots.arm.mjcf` -- the MuJoCo model of a D-H chain;
* :mod:`~lfdkit.robots.arm.simulation` -- :class:`ArmSimulation`, :func:`tracking_torque`;
* :mod:`~lfdkit.robots.arm.policies` -- :class:`DSPolicy`, :class:`AccelerationPolicy`, :class:`PosePolicy`;
* :mod:`~lfdkit.robots.arm.runner` -- :func:`run_reach` and its record :class:`SimResult`;
* :mod:`~lfdkit.robots.arm.ik` -- :func:`inverse_kinematics`, :func:`pose_inverse_kinematics`.

Perturbations of a reach are :class:`lfdkit.core.perturbations.MoveGoal` and
:class:`lfdkit.core.perturbations.ForcePush`.
"""

from lfdkit.robots.arm.ik import inverse_kinematics, pose_inverse_kinematics
from lfdkit.robots.arm.policies import (
    AccelerationPolicy,
    DSPolicy,
    PosePolicy,
    flow_derivatives_fd,
    orientation_error_deg,
    policy_for,
)
from lfdkit.robots.arm.runner import SimResult, run_reach, settle_time
from lfdkit.robots.arm.setup import (
    ICUB_HOME,
    ICUB_OBJECT,
    WAM7_HOME,
    WAM_HOME,
    WAM_TARGET,
    ArmSetup,
    arm_setup,
    default_target,
)
from lfdkit.robots.arm.simulation import ArmSimulation, tracking_torque

__all__ = [
    "ArmSetup",
    "arm_setup",
    "default_target",
    "WAM_HOME",
    "WAM7_HOME",
    "ICUB_HOME",
    "WAM_TARGET",
    "ICUB_OBJECT",
    "ArmSimulation",
    "tracking_torque",
    "DSPolicy",
    "AccelerationPolicy",
    "PosePolicy",
    "policy_for",
    "flow_derivatives_fd",
    "orientation_error_deg",
    "SimResult",
    "run_reach",
    "settle_time",
    "inverse_kinematics",
    "pose_inverse_kinematics",
]
