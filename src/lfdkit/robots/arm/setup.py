"""Static description of a simulated arm: D-H chain, moving and locked joints, masses, motors, gains.

:func:`arm_setup` gives the presets ``"wam"`` (Barrett WAM, joints 6-7 locked),
``"wam7"`` (all 7 WAM joints, for full-pose tasks), ``"icub-right"`` and
``"icub-left"`` (torso locked), or a set-up for a chain of your own.  The
null-space gains (:class:`lfdkit.control.NullSpaceGains`) and the controller's
velocity gain ``Kv`` are part of the set-up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.control.references import NullSpaceGains
from lfdkit.core.validation import check_array
from lfdkit.robots.chains import ICUB_LINK_MASSES, WAM_LINK_MASSES, ReducedChain, get_robot
from lfdkit.robots.dh import DHChain

__all__ = ["ArmSetup", "arm_setup", "WAM_HOME", "WAM7_HOME", "ICUB_HOME", "WAM_TARGET", "ICUB_OBJECT", "default_target"]


@dataclass(frozen=True, eq=False)
class ArmSetup:
    """Static description of a simulated arm.

    Attributes
    ----------
    chain : DHChain
    active : ndarray of int
        Moving joints (0-based); the others are locked at ``q_locked``.
    q_locked : ndarray (n,)
    q_home : ndarray (n_active,)
        Start / rest configuration of the active joints.
    gravity : ndarray (3,)
    link_masses, torque_limits, damping, armature : ndarray (n,)
    actuator_lag : float
        Motor time constant (s).
    null_gains : NullSpaceGains or None
    Kv : ndarray (n_active,)
        Velocity gain of :func:`tracking_torque` (1/s).
    timestep : float
        Physics step (s).
    """

    chain: DHChain
    active: np.ndarray
    q_locked: np.ndarray
    q_home: np.ndarray
    gravity: np.ndarray
    link_masses: np.ndarray
    torque_limits: np.ndarray
    damping: np.ndarray
    armature: np.ndarray
    actuator_lag: float = 0.01
    null_gains: NullSpaceGains | None = None
    Kv: np.ndarray = field(default_factory=lambda: np.array([]))
    timestep: float = 1e-3
    name: str = ""

    @property
    def n_active(self) -> int:
        return int(len(self.active))

    def reduced(self, rows: Any = "position") -> ReducedChain:
        """The task chain: active joints, selected Jacobian rows."""
        return ReducedChain(self.chain, np.asarray(self.active), self.q_locked, rows)

    def locked(self) -> dict[int, float]:
        act = set(int(i) for i in self.active)
        return {i: float(self.q_locked[i]) for i in range(self.chain.n_joints) if i not in act}


def _arr(v: Any, n: int, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
    return a


def arm_setup(robot: str | DHChain = "wam", **overrides: Any) -> ArmSetup:
    """A simulated arm by name (``"wam"``, ``"icub-right"``, ``"icub-left"``, a D-H table path) or chain.

    Presets
    -------
    ``"wam7"``: the same WAM with all 7 joints active (no locked joints), for
    full-pose (position + orientation) tasks with the 6 x 7 Jacobian; home
    :data:`WAM7_HOME`, null-space gains of :meth:`NullSpaceGains.for_joints` (7).

    ``"wam"``: Barrett WAM (7-DOF, standard D-H, tool 0.12 m past the wrist
    plate), joints 6-7 locked at 0 (as the wrist joints of neoDavid were held
    constant in the SEDS-on-neoDavid thesis), the null-space gains of that thesis
    (:meth:`NullSpaceGains.for_joints`) with :data:`WAM_HOME` as ``q_nominal``
    and start, published link masses, motor limits
    ``[60, 60, 30, 30, 10, 10, 3] N m``, gravity ``-z``.

    ``"icub-right"`` / ``"icub-left"``: the iCub arm D-H tables of the
    closed-loop DMP thesis (METU 2010, Appendix B; :func:`lfdkit.robots.icub_arm`),
    torso locked at 0, the 4 arm joints active, iCub-like masses and limits
    ``[..., 12, 12, 8, 6] N m``, gravity ``-y`` (y is up in those tables).

    Parameters
    ----------
    robot : str or DHChain
        A preset name, a D-H table file (:func:`lfdkit.robots.get_robot`) or a chain
        (all joints active, unit masses, 30 N m limits).
    **overrides
        Any :class:`ArmSetup` field (per-joint arrays may be given as scalars).

    Returns
    -------
    ArmSetup
    """
    if isinstance(robot, DHChain):
        chain = robot
        n = chain.n_joints
        base = dict(
            chain=chain, active=np.arange(n), q_locked=np.zeros(n), q_home=np.zeros(n), gravity=np.array([0, 0, -9.81]),
            link_masses=np.full(n, 1.0), torque_limits=np.full(n, 30.0), damping=np.full(n, 0.5),
            armature=np.full(n, 0.02), name=chain.name or "chain",
        )
    elif robot == "wam":
        chain = get_robot("wam", tool_length=0.12)
        base = dict(
            chain=chain, active=np.arange(5), q_locked=np.zeros(7), q_home=WAM_HOME.copy(),
            gravity=np.array([0, 0, -9.81]), link_masses=WAM_LINK_MASSES + np.array([0, 0, 0, 0, 0, 0, 0.5]),
            torque_limits=np.array([60.0, 60.0, 30.0, 30.0, 10.0, 10.0, 3.0]), damping=np.full(7, 0.5),
            armature=np.array([0.2, 0.2, 0.1, 0.1, 0.02, 0.02, 0.005]), name="wam",
        )
    elif robot == "wam7":
        chain = get_robot("wam", tool_length=0.12)
        base = dict(
            chain=chain, active=np.arange(7), q_locked=np.zeros(7), q_home=WAM7_HOME.copy(),
            gravity=np.array([0, 0, -9.81]), link_masses=WAM_LINK_MASSES + np.array([0, 0, 0, 0, 0, 0, 0.5]),
            torque_limits=np.array([60.0, 60.0, 30.0, 30.0, 10.0, 10.0, 3.0]), damping=np.full(7, 0.5),
            armature=np.array([0.2, 0.2, 0.1, 0.1, 0.02, 0.02, 0.005]), name="wam7",
        )
    elif robot in ("icub-right", "icub-left"):
        chain = get_robot(robot)
        base = dict(
            chain=chain, active=np.arange(3, 7), q_locked=np.zeros(7), q_home=ICUB_HOME.copy(),
            gravity=np.array([0, -9.81, 0]), link_masses=ICUB_LINK_MASSES.copy(),
            torque_limits=np.array([20.0, 20.0, 20.0, 12.0, 12.0, 8.0, 6.0]), damping=np.full(7, 0.1),
            armature=np.array([0.05, 0.05, 0.05, 0.02, 0.02, 0.01, 0.01]), name=robot,
        )
    else:
        chain = get_robot(robot)
        return arm_setup(chain, **overrides)
    base.update(overrides)
    n = base["chain"].n_joints
    for key in ("link_masses", "torque_limits", "damping", "armature", "q_locked"):
        base[key] = _arr(base[key], n, key)
    active = np.asarray(base["active"], dtype=int)
    base["active"] = active
    base["q_home"] = _arr(base["q_home"], active.size, "q_home")
    if base.get("null_gains", None) is None and "null_gains" not in overrides:
        base["null_gains"] = NullSpaceGains.for_joints(active.size, base["q_home"])
    base["Kv"] = _arr(overrides.get("Kv", 25.0), active.size, "Kv")
    base["gravity"] = check_array(base["gravity"], "gravity", shape=(3,))
    return ArmSetup(**base)


WAM_HOME = np.deg2rad([0.0, 25.0, 0.0, 100.0, 0.0])
"""Home of the 5 active WAM joints (the null-space ``q_nominal``): elbow bent to 100 deg, which keeps the
smallest singular value of the position Jacobian well above zero (neoDavid's nominal posture would leave
the WAM almost stretched, smallest singular value 0.08)."""

WAM7_HOME = np.deg2rad([0.0, 25.0, 0.0, 100.0, 0.0, -30.0, 0.0])
"""Home of the 7-joint WAM (``"wam7"``, full-pose tasks): :data:`WAM_HOME` with the wrist pitched by
-30 deg, away from the wrist singularity at 0."""

ICUB_HOME = np.deg2rad([-20.0, 20.0, 10.0, 50.0])
"""Home of the 4 iCub arm joints in the convention of the D-H tables (hand in front of the chest)."""


WAM_TARGET = np.array([0.5, 0.0, 0.55])
"""Default reach target of the WAM presets in the WAM base frame (m): a C-shape reach's 35 cm rise and
+-20 cm sideways sweep around it stay in a well-conditioned region (smallest singular value of J > 0.2)."""

ICUB_OBJECT = np.array([-0.007, -0.142, 0.292])
"""Default reach target of the iCub presets: an object in the iCub root frame of the right-arm D-H table (m),
in front of the chest and within reach of the right hand."""


def default_target(robot: str) -> np.ndarray:
    """The preset reach target of a robot name: :data:`ICUB_OBJECT` for ``"icub-*"``, else :data:`WAM_TARGET` (a copy)."""
    return (ICUB_OBJECT if str(robot).startswith("icub") else WAM_TARGET).copy()
