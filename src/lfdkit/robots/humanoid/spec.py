"""Geometry, joint layout and servo parameters of a small HOAP-2-like humanoid.

The robot has HOAP-2's proportions (about 0.5 m tall, about 7 kg) and joint
layout: 6-DOF legs (hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle
roll) and 4-DOF arms (shoulder pitch, shoulder roll, shoulder yaw, elbow).
Every joint is driven by a position servo (proportional gain, joint damping,
reflected rotor inertia and a torque limit).

Frames: world z up, robot facing +x, +y to its left.  All joint frames are
aligned with the world in the zero posture (standing straight, arms down), so
a pitch joint turns about +y, a roll joint about +x and a yaw joint about +z.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["HumanoidSpec", "JOINT_NAMES", "LEG_JOINTS", "ARM_JOINTS", "SIDES", "SOLE_FORWARD", "joint_range"]

SIDES = ("left", "right")
"""The two sides, in the order of :data:`JOINT_NAMES`."""
SOLE_FORWARD = 0.012
"""The sole's centre is this far ahead of the ankle axis (m)."""
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
JOINT_NAMES: tuple[str, ...] = tuple(f"{s}_{j}" for s in SIDES for j in LEG_JOINTS) + tuple(
    f"{s}_{j}" for s in SIDES for j in ARM_JOINTS
)
"""The 20 actuated joints, in actuator order."""

_AXES = {
    "hip_yaw": "0 0 1",
    "hip_roll": "1 0 0",
    "hip_pitch": "0 1 0",
    "knee": "0 1 0",
    "ankle_pitch": "0 1 0",
    "ankle_roll": "1 0 0",
    "shoulder_pitch": "0 1 0",
    "shoulder_roll": "1 0 0",
    "shoulder_yaw": "0 0 1",
    "elbow": "0 1 0",
}

# joint ranges (radians) for the left side; the right side mirrors roll / yaw
_RANGES_LEFT = {
    "hip_yaw": (-0.8, 0.8),
    "hip_roll": (-0.4, 0.8),
    "hip_pitch": (-1.8, 0.6),
    "knee": (0.0, 2.3),
    "ankle_pitch": (-1.0, 1.0),
    "ankle_roll": (-0.5, 0.5),
    "shoulder_pitch": (-3.0, 1.5),
    "shoulder_roll": (-0.2, 1.6),
    "shoulder_yaw": (-1.6, 1.6),
    "elbow": (-2.3, 0.0),
}


def joint_range(name: str) -> tuple[float, float]:
    """Range ``(lower, upper)`` (rad) of a joint of :data:`JOINT_NAMES`; the right side mirrors roll and yaw."""
    side, joint = name.split("_", 1)
    lo, hi = _RANGES_LEFT[joint]
    if side == "right" and joint in ("hip_yaw", "hip_roll", "ankle_roll", "shoulder_roll", "shoulder_yaw"):
        lo, hi = -hi, -lo
    return lo, hi


@dataclass(frozen=True)
class HumanoidSpec:
    """Geometry, masses and servo parameters of the HOAP-2-like robot (SI units).

    Defaults give a 0.53 m tall, 7.0 kg robot whose legs are 0.24 m from hip
    to ankle.  Servo torque limits follow the size of HOAP-2's geared DC
    servos (a few newton-metres).  ``leg_kv`` / ``arm_kv`` add a velocity term
    to the (torque-limited) servo; ``foot_condim = 4`` adds torsional sole
    friction (``torsional_friction``, m).  Both default off (plain
    proportional servos, point-contact sole friction).
    """

    torso_size: tuple[float, float, float] = (0.09, 0.14, 0.15)
    torso_mass: float = 2.8
    head_radius: float = 0.045
    head_mass: float = 0.45
    hip_offset: tuple[float, float] = (0.039, -0.035)  # lateral, vertical from the pelvis origin
    thigh_length: float = 0.12
    shin_length: float = 0.12
    thigh_mass: float = 0.65
    shin_mass: float = 0.45
    hip_link_mass: float = 0.15
    foot_size: tuple[float, float, float] = (0.12, 0.075, 0.015)
    foot_mass: float = 0.25
    ankle_height: float = 0.035  # ankle axis above the sole
    shoulder_offset: tuple[float, float] = (0.085, 0.13)  # lateral, vertical from the pelvis origin
    upper_arm_length: float = 0.09
    forearm_length: float = 0.09
    upper_arm_mass: float = 0.2
    forearm_mass: float = 0.15
    leg_kp: float = 100.0
    arm_kp: float = 20.0
    leg_torque: float = 6.0
    arm_torque: float = 2.0
    leg_damping: float = 3.0
    arm_damping: float = 0.5
    leg_kv: float = 0.0
    arm_kv: float = 0.0
    armature: float = 0.004
    friction: float = 1.0
    foot_condim: int = 3
    torsional_friction: float = 0.02
    timestep: float = 0.002
