"""The HOAP-2-like humanoid: spec (geometry, joints, servos), MJCF model, black-box simulator, leg kinematics."""

from lfdkit.robots.humanoid.kinematics import frontal_hip_roll, leg_ik, level_ankles
from lfdkit.robots.humanoid.mjcf import humanoid_mjcf
from lfdkit.robots.humanoid.sim import HumanoidSim
from lfdkit.robots.humanoid.spec import ARM_JOINTS, JOINT_NAMES, LEG_JOINTS, SIDES, SOLE_FORWARD, HumanoidSpec, joint_range

__all__ = [
    "HumanoidSpec",
    "JOINT_NAMES",
    "LEG_JOINTS",
    "ARM_JOINTS",
    "SIDES",
    "SOLE_FORWARD",
    "joint_range",
    "humanoid_mjcf",
    "HumanoidSim",
    "leg_ik",
    "frontal_hip_roll",
    "level_ankles",
]
