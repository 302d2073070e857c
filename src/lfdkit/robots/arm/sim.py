"""Simulated arms in MuJoCo: set-ups, a torque-level tracking controller and a closed-loop policy runner.

Pieces
------
* :class:`ArmSetup` -- the static description of a simulated arm: a D-H chain,
  which joints move (the others are locked), link masses, motor limits, actuator
  lag, joint damping, the null-space gains (seed 000 eq. 5.7-5.9) and the
  velocity gain of the controller.  :func:`arm_setup` gives the presets
  ``"wam"`` (Barrett WAM, joints 6-7 locked as in seed 000 §5.2), ``"icub-right"``,
  ``"icub-left"`` (seed 003 Appendix B, torso locked), or a chain of your own.
* :class:`ArmSimulation` -- the MuJoCo model (:func:`lfdkit.robots.arm.mjcf.build_model`)
  and its data; :meth:`~ArmSimulation.reset`, :meth:`~ArmSimulation.step`.
* :func:`tracking_torque` -- the controller standing in for the seed's ESP
  controller, which had no position term (§5.2.1: "q_d = q"):

      u = h(q, qdot) + D_j qdot + M(q) [qddot_ref + K_v (qdot_ref - qdot)] + T M(q) q3_ref

  ``h`` gravity + Coriolis (``qfrc_bias``), ``D_j`` the joint damping, ``M`` the
  joint-space inertia, ``K_v`` the velocity gain, ``T`` the actuator lag (the jerk
  feed-forward inverts the first-order lag).  With velocity-only references
  (§5.3.2) ``qddot_ref = q3_ref = 0``.
* Policies queried every control period with the simulated state:
  :class:`DSPolicy` (a first-order DS such as :class:`lfdkit.ds.seds.SEDS`: velocity,
  and acceleration / jerk along the flow, exact for SEDS, finite differences
  otherwise; an optional speed scale, seed 000 §5.3.1) and
  :class:`AccelerationPolicy` (second-order policies such as
  :class:`lfdkit.dmp.ClosedLoopDMP`: the acceleration is integrated to a
  Cartesian velocity, seed 003 §5.8).
* :class:`PosePolicy` -- full pose: a position DS plus an orientation DS
  (:class:`lfdkit.ds.lpvds.QuaternionDS`) give 6-D references (linear and
  world-frame angular velocity, acceleration, jerk) executed with the full
  6 x n Jacobian (preset ``"wam7"``: all 7 WAM joints, :func:`pose_inverse_kinematics`).
* :func:`run_reach` -- the closed loop: measured joint state -> FK, Jacobian and
  its derivatives (:mod:`lfdkit.robots.derivatives`) -> policy -> joint references
  (:func:`lfdkit.control.references.cartesian_to_joint_references`) -> torques ->
  physics, with perturbations (:class:`MoveTarget`, :class:`Push`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lfdkit.control._kernels import torque_command
from lfdkit.control.references import DLS_DAMPING, RAMP_FACTORS, NullSpaceGains
from lfdkit.core.validation import check_array, check_positive
from lfdkit.robots.chains import ICUB_LINK_MASSES, WAM_LINK_MASSES, ReducedChain, get_robot
from lfdkit.robots.dh import DHChain
from lfdkit.robots._kernels import quat_from_rotation, task_kinematics
from lfdkit.robots.arm.mjcf import build_model

__all__ = [
    "ArmSetup",
    "arm_setup",
    "ArmSimulation",
    "tracking_torque",
    "DSPolicy",
    "AccelerationPolicy",
    "PosePolicy",
    "orientation_error_deg",
    "pose_inverse_kinematics",
    "flow_derivatives_fd",
    "MoveTarget",
    "Push",
    "SimResult",
    "run_reach",
    "inverse_kinematics",
    "settle_time",
    "WAM7_HOME",
]


# --------------------------------------------------------------------------- set-up
@dataclass(frozen=True, eq=False)
class ArmSetup:
    """Static description of a simulated arm (see the module docstring).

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
    plate), joints 6-7 locked at 0 (seed 000 §5.2: "joints 6 and 7 had to be kept
    constant"), the seed's null-space gains (eq. 5.7-5.8) with :data:`WAM_HOME`
    as ``q_nominal`` and start, published link masses, motor limits
    ``[60, 60, 30, 30, 10, 10, 3] N m``, gravity ``-z``.

    ``"icub-right"`` / ``"icub-left"``: seed 003 Table B.1 / B.2, torso locked at 0,
    the 4 arm joints active, iCub-like masses and limits ``[..., 12, 12, 8, 6] N m``,
    gravity ``-y`` (Appendix B: y is up).

    Keyword arguments override any :class:`ArmSetup` field.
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
"""Home of the 5 active WAM joints: the seed's ``q_nominal`` (eq. 5.9) is neoDavid's and would leave
the WAM almost stretched (smallest singular value of J 0.08), so the elbow is bent to 100 deg."""

WAM7_HOME = np.deg2rad([0.0, 25.0, 0.0, 100.0, 0.0, -30.0, 0.0])
"""Home of the 7-joint WAM (``"wam7"``, full-pose tasks): :data:`WAM_HOME` with the wrist pitched by
-30 deg, away from the wrist singularity at 0."""

ICUB_HOME = np.deg2rad([-20.0, 20.0, 10.0, 50.0])
"""Home of the 4 iCub arm joints in the seed's table convention (hand in front of the chest)."""


# --------------------------------------------------------------------------- simulation
class ArmSimulation:
    """MuJoCo model and data of an :class:`ArmSetup` (the model is static, the data is the state)."""

    def __init__(self, setup: ArmSetup) -> None:
        import mujoco

        self._mj = mujoco
        self.setup = setup
        self.model = build_model(
            setup.chain, link_masses=setup.link_masses, damping=setup.damping, armature=setup.armature,
            torque_limits=setup.torque_limits, actuator_lag=setup.actuator_lag, timestep=setup.timestep,
            gravity=setup.gravity, locked=setup.locked(), name=setup.name,
        )
        self.data = mujoco.MjData(self.model)
        self.site = self.model.site("tool").id
        self.tool_body = int(self.model.site_bodyid[self.site])
        self.n = self.model.nv
        act = setup.active
        self.damping = setup.damping[act]
        self.torque_limits = setup.torque_limits[act]
        self._M = np.zeros((self.n, self.n))

    def reset(self, q0: Any = None) -> None:
        """Set the active joints to ``q0`` (default ``q_home``) at rest, motors holding gravity."""
        q0 = self.setup.q_home if q0 is None else check_array(q0, "q0", shape=(self.n,))
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        mj.mj_forward(self.model, self.data)
        if self.model.na:
            self.data.act[:] = np.clip(self.data.qfrc_bias, -self.torque_limits, self.torque_limits)
        self.data.ctrl[:] = self.data.act if self.model.na else np.clip(self.data.qfrc_bias, -self.torque_limits, self.torque_limits)
        mj.mj_forward(self.model, self.data)

    def forward(self) -> None:
        self._mj.mj_forward(self.model, self.data)

    def mass_matrix(self) -> np.ndarray:
        """Joint-space inertia M(q) (n, n) at the last :meth:`forward`."""
        self._mj.mj_fullM(self.model, self.data, self._M)
        return self._M

    def step(self, ctrl: np.ndarray, n_steps: int = 1, push: tuple[np.ndarray, float] | None = None) -> None:
        """Hold ``ctrl`` for ``n_steps`` physics steps; ``push = (force (3,), until_time)`` at the tool point."""
        d = self.data
        d.ctrl[:] = ctrl
        for _ in range(n_steps):
            d.qfrc_applied[:] = 0.0
            if push is not None and d.time < push[1]:
                self._mj.mj_applyFT(self.model, d, push[0], np.zeros(3), d.site_xpos[self.site].copy(), self.tool_body, d.qfrc_applied)
            self._mj.mj_step(self.model, d)
        d.qfrc_applied[:] = 0.0


def tracking_torque(
    M: np.ndarray, bias: np.ndarray, qdot: np.ndarray, qdot_ref: np.ndarray, Kv: np.ndarray,
    qddot_ref: np.ndarray | None = None, q3_ref: np.ndarray | None = None, lag: float = 0.0,
    damping: np.ndarray | None = None,
) -> np.ndarray:
    """Motor command of the velocity-tracking controller (module docstring), shape (n,).

    ``u = bias + damping qdot + M (qddot_ref + Kv (qdot_ref - qdot)) + lag M q3_ref``.
    """
    acc = Kv * (qdot_ref - qdot)
    if qddot_ref is not None:
        acc = acc + qddot_ref
    u = bias + M @ acc
    if damping is not None:
        u = u + damping * qdot
    if q3_ref is not None and lag > 0:
        u = u + lag * (M @ q3_ref)
    return u


# --------------------------------------------------------------------------- policies
def flow_derivatives_fd(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, order: int = 3, h: float = 1e-4):
    """Velocity, acceleration and jerk along the flow of ``xdot = f(x)`` by central differences.

    ``a = Df f`` and ``j = D(Df f) f``, each a directional difference along ``f``.
    """
    x = np.asarray(x, dtype=float)

    def acc(y):
        v = f(y)
        s = h / max(np.linalg.norm(v), 1e-12)
        return (f(y + s * v) - f(y - s * v)) / (2 * s), v

    if order == 1:
        return [f(x)]
    a, v = acc(x)
    if order == 2:
        return [v, a]
    s = h / max(np.linalg.norm(v), 1e-12)
    j = (acc(x + s * v)[0] - acc(x - s * v)[0]) / (2 * s)
    return [v, a, j]


class DSPolicy:
    """A first-order DS ``xdot = c f(x - g + x*)`` queried in closed loop (SEDS, GMR-DS, linear DS, ...).

    Parameters
    ----------
    model : object
        Has ``velocity(X)`` and ``attractor_`` (or pass ``attractor``); SEDS's
        ``derivatives(X, order)`` gives exact acceleration and jerk along the flow
        (eq. 4.21, 4.25), other models get :func:`flow_derivatives_fd`.
    scale : float, default 1
        Speed factor ``c`` (seed 000 §5.3: 5); acceleration scales with ``c^2``,
        jerk with ``c^3``.
    attractor : array_like (D,), optional
        The model's own attractor when it has no ``attractor_``.
    """

    order = 1

    def __init__(self, model: Any, scale: float = 1.0, attractor: Any = None) -> None:
        self.model = model
        self.scale = check_positive(scale, "scale")
        att = attractor if attractor is not None else getattr(model, "attractor_", None)
        if att is None:
            raise ValueError("the model has no attractor_; pass attractor=")
        self.attractor = check_array(att, "attractor", ndim=1)
        self.n_dims = self.attractor.shape[0]
        self._exact = hasattr(model, "derivatives")
        self._powers = self.scale ** np.arange(1, 5, dtype=float)[:, None]
        self._seds = _seds_fast_path(model, self.attractor)

    def reset(self, x0: np.ndarray, xdot0: np.ndarray) -> None:
        pass

    def step(self, x: np.ndarray, xdot: np.ndarray, t: float, dt: float, target: np.ndarray, order: int = 3):
        """``[v, a, j][:order]`` at measured position ``x`` for the current ``target``."""
        if self._seds is not None:  # lean single-state path: no validation, one compiled call
            fn, terms, shift = self._seds
            out = fn((x - target + shift)[None, :], terms, order)
            return [out[k][0] * self._powers[k, 0] for k in range(order)]
        y = x - target + self.attractor
        if self._exact:
            out = self.model.derivatives(y, order)
        else:
            out = flow_derivatives_fd(lambda z: np.asarray(self.model.velocity(z), dtype=float), y, order)
        c = self.scale
        return [np.asarray(o, dtype=float) * c ** (k + 1) for k, o in enumerate(out)]


def _seds_fast_path(model: Any, attractor: np.ndarray):
    """``(flow_derivatives_fast, terms, shift)`` of a fitted SEDS (public :mod:`lfdkit.ds.seds.model` API), or None.

    The shifted-frame state is ``x - target + shift`` (``shift`` = policy attractor minus
    the model's, usually 0); the path is checked once against
    ``model.derivatives`` and dropped (the validated method is used) if anything differs.
    """
    params = getattr(model, "params_", None)
    if params is None or not hasattr(model, "derivatives"):
        return None
    try:
        from lfdkit.ds.seds.model import SEDSParams, flow_derivatives_fast, precompute

        if not isinstance(params, SEDSParams):
            return None
        terms = precompute(params)
        att = np.asarray(getattr(model, "attractor_", attractor), dtype=float)
        probe = att + 0.1 * np.linspace(-1.0, 1.0, att.shape[0])
        fast = flow_derivatives_fast((probe - att)[None, :], terms, 3)
        ref = model.derivatives(probe, 3)
        for f, r in zip(fast, ref):
            if not np.allclose(f[0], r, rtol=1e-9, atol=1e-12):
                return None
        return flow_derivatives_fast, terms, attractor - att
    except Exception:  # any change of the SEDS internals: fall back to the public method
        return None


class AccelerationPolicy:
    """A second-order policy ``xddot = a(x, xdot, g)`` (closed-loop DMP, DMP, ...) turned into velocity references.

    Every control period the acceleration is evaluated at the measured position
    and the commanded Cartesian velocity, then integrated (explicit Euler) to the
    new velocity reference (seed 003 §5.8: "Cartesian velocities are obtained
    from simple integration"); the jerk reference is the backward difference of
    the acceleration.

    Parameters
    ----------
    accel : callable or object with ``acceleration(X, Xdot, goal)``
        ``(x (D,), xdot (D,), goal (D,)) -> xddot (D,)``.
    n_dims : int
    time_scale : float, default 1
        Speed factor ``c``: the policy is evaluated at ``xdot / c`` and its
        acceleration multiplied by ``c^2`` (a time-scaled copy).
    """

    order = 2

    def __init__(self, accel: Any, n_dims: int, time_scale: float = 1.0) -> None:
        if hasattr(accel, "acceleration"):
            model = accel
            self._fn = lambda x, v, g: np.asarray(model.acceleration(x[None], v[None], g), dtype=float)[0]
        elif callable(accel):
            self._fn = accel
        else:
            raise ValueError(f"accel must be callable or have an acceleration method, got {type(accel).__name__}")
        self.n_dims = int(n_dims)
        self.c = check_positive(time_scale, "time_scale")
        self._v = np.zeros(self.n_dims)
        self._a = None

    def reset(self, x0: np.ndarray, xdot0: np.ndarray) -> None:
        self._v = np.asarray(xdot0, dtype=float).copy()
        self._a = None

    def step(self, x: np.ndarray, xdot: np.ndarray, t: float, dt: float, target: np.ndarray, order: int = 3):
        c = self.c
        a = c * c * self._fn(x, self._v / c, target)
        j = np.zeros_like(a) if self._a is None else (a - self._a) / dt
        self._a = a
        self._v = self._v + a * dt
        return [self._v.copy(), a, j][:order]


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products of quaternions (w, x, y, z), broadcasting over leading axes."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw], axis=-1)


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _qexp(r: np.ndarray) -> np.ndarray:
    """Quaternions of rotation vectors ``r (..., 3)``."""
    a = np.linalg.norm(r, axis=-1, keepdims=True)
    k = np.where(a > 1e-12, np.sin(0.5 * a) / np.maximum(a, 1e-300), 0.5)
    return np.concatenate([np.cos(0.5 * a), k * r], axis=-1)


def _qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(q) v`` for quaternions (..., 4) and vectors (..., 3)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def orientation_error_deg(q: Any, goal: Any) -> np.ndarray:
    """Rotation angle (degrees) between orientations ``q (..., 4)`` and ``goal (4,)``: ``2 acos |q . goal|``."""
    q = np.asarray(q, dtype=float)
    g = np.asarray(goal, dtype=float)
    c = np.abs(q @ g) / (np.linalg.norm(q, axis=-1) * np.linalg.norm(g))
    return np.degrees(2.0 * np.arccos(np.clip(c, 0.0, 1.0)))


class PosePolicy:
    """Full-pose policy: a position DS and an orientation DS giving 6-D references ``[v; omega]``.

    The position part is a :class:`DSPolicy` (SEDS, LPV-DS, ...; exact SEDS
    derivatives).  The orientation part is a
    :class:`lfdkit.ds.lpvds.QuaternionDS` (seed 000 §4.5, Algorithm 1: body-frame
    ``omega_b(q)``).  Its attractor ``q_att`` is moved to ``goal_orientation``
    by left multiplication, ``q -> C q`` with ``C = q_att goal*`` (body-frame
    angular velocities are unchanged by it), and the reference is the
    world-frame angular velocity ``omega = R(q) c_r omega_b(C q)`` that the
    angular rows of the geometric Jacobian produce.  The angular acceleration
    along the orientation flow is a central difference along ``q -> exp(s omega) q``
    (step ``fd_step`` rad), as in :func:`flow_derivatives_fd`; the angular jerk
    reference is zero (see :meth:`rotation_derivatives`).

    Parameters
    ----------
    position_model : object with ``velocity`` (and ``attractor_``), or a DSPolicy
    orientation_model : object with ``angular_velocity(Q (n, 4)) -> (n, 3)`` and ``q_att_``
    scale : float
        Speed factor of the position DS (seed 000 §5.3.1).
    orientation_scale : float, optional
        Speed factor of the orientation DS (default ``scale``).
    goal_orientation : array_like (4,), optional
        Goal (w, x, y, z) in the robot base frame (default the model's ``q_att_``).
    """

    order = 1
    task = "pose"
    n_dims = 6

    def __init__(self, position_model: Any, orientation_model: Any, scale: float = 1.0,
                 orientation_scale: float | None = None, goal_orientation: Any = None, attractor: Any = None,
                 fd_step: float = 1e-3) -> None:
        self.position = position_model if isinstance(position_model, DSPolicy) else DSPolicy(position_model, scale, attractor)
        if self.position.n_dims != 3:
            raise ValueError(f"the position model must be 3-D, got {self.position.n_dims}-D")
        if not hasattr(orientation_model, "angular_velocity"):
            raise ValueError(f"orientation_model must have angular_velocity(q), got {type(orientation_model).__name__}")
        q_att = getattr(orientation_model, "q_att_", None)
        if q_att is None:
            raise ValueError("orientation_model has no q_att_ (is it fitted?)")
        self.orientation = orientation_model
        self.q_att = np.asarray(q_att, dtype=float) / np.linalg.norm(q_att)
        goal = self.q_att if goal_orientation is None else check_array(goal_orientation, "goal_orientation", shape=(4,))
        nrm = np.linalg.norm(goal)
        if not abs(nrm - 1.0) < 1e-6:
            raise ValueError(f"goal_orientation must be a unit quaternion (w, x, y, z), got norm {nrm:.6g}")
        self.goal = goal / nrm
        self._C = _qmul(self.q_att, _qconj(self.goal))
        self.c_rot = check_positive(self.position.scale if orientation_scale is None else orientation_scale,
                                    "orientation_scale")
        self.h = check_positive(fd_step, "fd_step")

    def reset(self, x0: np.ndarray, xdot0: np.ndarray) -> None:
        pass

    def angular_velocity(self, Q: np.ndarray) -> np.ndarray:
        """World-frame angular-velocity references (n, 3) at orientations ``Q (n, 4)``."""
        wb = np.asarray(self.orientation.angular_velocity(_qmul(self._C, Q)), dtype=float).reshape(-1, 3)
        return _qrotate(Q, self.c_rot * wb)

    def rotation_derivatives(self, quat: np.ndarray, order: int) -> list[np.ndarray]:
        """``[omega, omega_dot, 0][:order]`` (3,) along the orientation flow at ``quat (4,)``.

        ``omega_dot`` is the central difference of ``omega`` between
        ``exp(+-s omega) q`` (``s |omega| = fd_step``; the trajectory's curvature
        cancels in the difference), one batched model call of 3 orientations.
        The angular jerk reference is 0 (the orientation DS is queried once per
        period; its second difference along the geodesic would be biased).
        """
        Q = quat[None, :]
        if order == 1:
            return [self.angular_velocity(Q)[0]]
        W0 = self.angular_velocity(Q)[0]  # sets the difference step
        s = self.h / max(float(np.linalg.norm(W0)), 1e-12)
        W = self.angular_velocity(np.vstack([Q, _qmul(_qexp(s * W0), quat), _qmul(_qexp(-s * W0), quat)]))
        out = [W[0], (W[1] - W[2]) / (2.0 * s)]
        if order == 3:
            out.append(np.zeros(3))
        return out

    def step_pose(self, x: np.ndarray, quat: np.ndarray, t: float, dt: float, target: np.ndarray, order: int = 3):
        """6-D ``[v; omega]``, ``[a; omega_dot]``, ``[j; omega_ddot]`` (first ``order``) at the measured pose."""
        lin = self.position.step(x, None, t, dt, target, order)
        rot = self.rotation_derivatives(quat, order)
        return [np.concatenate([a, b]) for a, b in zip(lin, rot)]


# --------------------------------------------------------------------------- perturbations
@dataclass(frozen=True)
class MoveTarget:
    """Move the attractor by ``delta (3,)`` at time ``t`` (seed 000 §5.3.5)."""

    t: float
    delta: np.ndarray


@dataclass(frozen=True)
class Push:
    """A force ``force (3,)`` (N) at the tool point from ``t`` for ``duration`` s (impulse = force x duration)."""

    t: float
    force: np.ndarray
    duration: float = 0.1


# --------------------------------------------------------------------------- runner
@dataclass(frozen=True)
class SimResult:
    """Record of a closed-loop run, one row per control period.

    Attributes
    ----------
    t : (T,); x, xdot : (T, 3) measured tool position / velocity; target : (T, 3);
    v_ref, a_ref, j_ref : (T, m) task references from the policy (m = 3, or 6 for a pose
    policy: linear then world-frame angular);
    q, qdot, qddot : (T, n) measured; qdot_ref, qddot_ref, q3_ref : (T, n) joint references;
    tau : (T, n) motor commands; saturated : (T,) bool, any command clipped;
    wall_time : float seconds; refs : str; final_error : float (m); residual : float
    (distance left at the end, reported when the target is unreachable).
    quat : (T, 4) measured tool orientation (w, x, y, z), omega : (T, 3) measured angular
    velocity, goal_quat : (4,) -- pose runs only (else None).
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    target: np.ndarray
    v_ref: np.ndarray
    a_ref: np.ndarray
    j_ref: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    qdot_ref: np.ndarray
    qddot_ref: np.ndarray
    q3_ref: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray
    wall_time: float
    refs: str
    control_dt: float
    quat: np.ndarray | None = None
    omega: np.ndarray | None = None
    goal_quat: np.ndarray | None = None

    @property
    def orientation_error_deg(self) -> np.ndarray | None:
        """Angle (deg) between the tool orientation and the goal orientation, (T,) (pose runs only)."""
        if self.quat is None or self.goal_quat is None:
            return None
        return orientation_error_deg(self.quat, self.goal_quat)

    @property
    def final_orientation_error_deg(self) -> float | None:
        """Orientation error at the end, degrees (pose runs only)."""
        e = self.orientation_error_deg
        return None if e is None else float(e[-1])

    @property
    def final_error(self) -> float:
        """Distance of the tool to the (final) target at the end, metres."""
        return float(np.linalg.norm(self.x[-1] - self.target[-1]))

    @property
    def peak_speed(self) -> float:
        return float(np.max(np.linalg.norm(self.xdot, axis=1)))

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.t[-1] / max(self.wall_time, 1e-12))

    def joint_errors(self) -> dict[str, float]:
        """RMS joint velocity and acceleration tracking errors (rad/s, rad/s^2) and their maxima."""
        ev = self.qdot_ref - self.qdot
        ea = self.qddot_ref - self.qddot
        return {
            "qdot_rms": float(np.sqrt(np.mean(ev**2))),
            "qdot_max": float(np.max(np.abs(ev))),
            "qddot_rms": float(np.sqrt(np.mean(ea**2))),
            "qddot_max": float(np.max(np.abs(ea))),
        }


def settle_time(res: SimResult, radius: float = 0.01) -> float:
    """First time after which the tool stays within ``radius`` of the target (inf if never)."""
    d = np.linalg.norm(res.x - res.target, axis=1)
    outside = np.nonzero(d > radius)[0]
    if outside.size == 0:
        return 0.0
    k = outside[-1] + 1
    return float(res.t[k]) if k < res.t.size else float("inf")


def _check_refs(refs: str) -> str:
    if refs not in ("velocity", "full", "velocity+acc"):
        raise ValueError(f"refs must be 'velocity', 'velocity+acc' or 'full', got {refs!r}")
    return refs


def run_reach(
    sim: ArmSimulation,
    policy: DSPolicy | AccelerationPolicy | PosePolicy,
    target: Any,
    duration: float = 3.0,
    q0: Any = None,
    control_dt: float = 1e-3,
    refs: str = "full",
    perturbations: Sequence[MoveTarget | Push] = (),
    damping: float = DLS_DAMPING,
    ramp: tuple[float, float, float] | None = RAMP_FACTORS,
    null_space: bool = True,
) -> SimResult:
    """Run a policy in closed loop on the simulated arm.

    Parameters
    ----------
    sim : ArmSimulation
    policy : DSPolicy, AccelerationPolicy or PosePolicy
        Queried every ``control_dt`` with the measured tool position (and
        velocity); a :class:`PosePolicy` (``task = "pose"``) also gets the measured
        tool orientation and gives 6-D references, executed with the full 6 x n
        Jacobian (position and orientation rows).
    target : array_like (3,)
        Attractor / goal position in the robot's base frame (metres); a pose
        policy holds its goal orientation itself.
    duration : float
        Simulated seconds.
    q0 : array_like (n_active,), optional
        Start configuration (default ``setup.q_home``).
    control_dt : float
        Control period, a multiple of the physics step (1 ms default; 10 ms for
        the seed 003 set-up): the physics takes ``control_dt / timestep`` steps per period.
    refs : {"velocity", "velocity+acc", "full"}
        Reference signals given to the controller: velocity only (seed 000
        §5.3.2), velocity and acceleration, or velocity, acceleration and jerk (§5.3.3).
    perturbations : sequence of MoveTarget / Push
    damping : float
        ``lambda`` of the damped pseudo-inverse.
    ramp : (6, 20, 50) or None
        Ramp-up factors (eq. 5.10).
    null_space : bool
        Add the null-space PD term (eq. 5.3, 5.6) with ``setup.null_gains``.

    Returns
    -------
    SimResult

    Notes
    -----
    One control period is ``mj_step1`` (kinematics, inertia, bias forces at
    the measured state), two compiled kernels around the policy query
    (:func:`lfdkit.robots._kernels.task_kinematics`;
    :func:`lfdkit.control._kernels.torque_command`: eq. 5.1-5.6, 5.10 and
    :func:`tracking_torque`), ``mj_step2`` and, for ``control_dt`` longer than
    the physics step, one ``mj_step`` call for the remaining sub-steps.  The
    measured acceleration is MuJoCo's ``qacc`` of the last physics step.
    """
    refs = _check_refs(refs)
    setup = sim.setup
    target = check_array(target, "target", ndim=1).copy()
    pose_task = getattr(policy, "task", "position") == "pose"
    m = 6 if pose_task else 3
    if target.shape[0] != 3:
        raise ValueError(f"target must have 3 entries (the task space of {setup.name}), got {target.shape[0]}")
    if policy.n_dims != m:
        raise ValueError(
            f"the policy works in {policy.n_dims}-D but the robot's task space is {m}-D "
            f"({'position and orientation' if pose_task else 'Cartesian position'})"
        )
    n = sim.n
    if pose_task and n < 6:
        raise ValueError(f"a pose task needs at least 6 active joints, {setup.name} has {n}")
    check_positive(duration, "duration")
    check_positive(control_dt, "control_dt")
    if not damping > 0:
        raise ValueError(
            f"damping must be > 0 in closed loop (the undamped pseudo-inverse is unbounded near singularities), got {damping!r}"
        )
    n_sub = int(round(control_dt / setup.timestep))
    if n_sub < 1 or abs(n_sub * setup.timestep - control_dt) > 1e-9:
        raise ValueError(f"control_dt must be a multiple of the physics step {setup.timestep}, got {control_dt}")
    for p in perturbations:
        if not isinstance(p, (MoveTarget, Push)):
            raise ValueError(f"perturbations must be MoveTarget or Push, got {type(p).__name__}")
    moves = sorted((float(p.t), check_array(p.delta, "MoveTarget.delta", shape=(3,))) for p in perturbations if isinstance(p, MoveTarget))
    pushes = [(float(p.t), check_array(p.force, "Push.force", shape=(3,)), check_positive(p.duration, "Push.duration")) for p in perturbations if isinstance(p, Push)]

    mj, model = sim._mj, sim.model
    sim.reset(q0)
    d = sim.data
    T = int(round(duration / control_dt)) + 1
    rec = {k: np.zeros((T, 3)) for k in ("x", "xdot", "target")}
    recm = np.zeros((3, T, m))  # v_ref, a_ref, j_ref
    recn = np.zeros((T, 7, n))  # q, qdot, qddot | qdot_ref, qddot_ref, q3_ref, tau
    quats = np.zeros((T, 4)) if pose_task else None
    omegas = np.zeros((T, 3)) if pose_task else None
    sat = np.zeros(T, dtype=bool)
    gains = setup.null_gains if null_space else None
    order = {"velocity": 1, "velocity+acc": 2, "full": 3}[refs]
    chain = setup.chain
    table, modified = chain.table, chain.convention == "modified"
    base, tool = np.ascontiguousarray(chain.base), np.ascontiguousarray(chain.tool)
    act = np.ascontiguousarray(setup.active, dtype=np.int64)
    qf = setup.q_locked.copy()
    qdf, qddf = np.zeros(chain.n_joints), np.zeros(chain.n_joints)
    use_null = gains is not None
    null = np.zeros((3, n))
    if use_null:
        if gains.n_joints != n:
            raise ValueError(f"null-space gains are for {gains.n_joints} joints, the arm has {n} active joints")
        null[0], null[1], null[2] = gains.K, gains.D, gains.q_nominal
    Kv = np.ascontiguousarray(setup.Kv, dtype=float)
    dampj = np.ascontiguousarray(sim.damping, dtype=float)
    lim = np.ascontiguousarray(sim.torque_limits, dtype=float)
    scal = np.array([float(damping), 1.0, 1.0, 1.0, float(setup.actuator_lag), 0.0])
    kv, ka, kj = ramp if ramp is not None else (np.inf, np.inf, np.inf)
    sig = np.zeros((3, m))
    M = sim._M
    qpos, qvel, qacc, ctrl, qfrc_applied = d.qpos, d.qvel, d.qacc, d.ctrl, d.qfrc_applied
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    step1, step2, mj_step, fullM = mj.mj_step1, mj.mj_step2, mj.mj_step, mj.mj_fullM
    kin_order = 2 if order >= 2 else 1
    started = False
    t0 = time.perf_counter()
    mi = 0
    for k in range(T):
        t = d.time
        while mi < len(moves) and t >= moves[mi][0] - 1e-12:
            target = target + moves[mi][1]
            mi += 1
        step1(model, d)
        fullM(model, d, M)
        q, qd, qdd = qpos.copy(), qvel.copy(), qacc.copy()
        pose, J, Jd, Jdd, xd6 = task_kinematics(table, modified, base, tool, act, qf, qdf, qddf, q, qd, qdd, m, kin_order)
        x = pose[:3, 3].copy()
        xd = xd6[:3]
        if not started:
            policy.reset(x, xd)
            started = True
        if pose_task:
            quat = quat_from_rotation(pose[:3, :3], quat)
            out = policy.step_pose(x, quat, t, control_dt, target, order=order)
            quats[k], omegas[k] = quat, xd6[3:]
        else:
            out = policy.step(x, xd, t, control_dt, target, order=order)
        for i in range(len(out)):
            sig[i] = out[i]
        if ramp is not None:
            scal[1], scal[2], scal[3] = min(1.0, kv * t), min(1.0, ka * t), min(1.0, kj * t)
        row = recn[k]
        row[0], row[1], row[2] = q, qd, qdd
        sat[k] = torque_command(J, Jd, Jdd, sig, order, q, qd, null, use_null, scal, M, d.qfrc_bias, Kv, dampj, lim, row[3:])
        rec["x"][k], rec["xdot"][k], rec["target"][k] = x, xd, target
        recm[:, k] = sig
        if k == T - 1:
            break
        ctrl[:] = row[6]
        push = None
        for tp, f, dur in pushes:
            if tp - 1e-12 <= t < tp + dur:
                push = (f, tp + dur)
        if push is None:
            step2(model, d)
            if n_sub > 1:
                mj_step(model, d, n_sub - 1)
        else:
            for s_ in range(n_sub):
                qfrc_applied[:] = 0.0
                if d.time < push[1]:
                    mj.mj_applyFT(model, d, push[0], np.zeros(3), d.site_xpos[sim.site].copy(), sim.tool_body, qfrc_applied)
                if s_ == 0:
                    step2(model, d)
                else:
                    mj_step(model, d)
            qfrc_applied[:] = 0.0
    wall = time.perf_counter() - t0
    extra = {}
    if pose_task:
        extra = {"quat": quats, "omega": omegas, "goal_quat": np.asarray(policy.goal, dtype=float).copy()}
    return SimResult(
        t=np.arange(T) * control_dt, saturated=sat, wall_time=wall, refs=refs, control_dt=control_dt,
        v_ref=recm[0], a_ref=recm[1], j_ref=recm[2],
        q=recn[:, 0], qdot=recn[:, 1], qddot=recn[:, 2], qdot_ref=recn[:, 3], qddot_ref=recn[:, 4],
        q3_ref=recn[:, 5], tau=recn[:, 6], **rec, **extra,
    )


def inverse_kinematics(
    task: ReducedChain, x_target: Any, q0: Any, max_iter: int = 200, tol: float = 1e-6, damping: float = 1e-3,
    joint_limits: bool = True,
) -> tuple[np.ndarray, float]:
    """Damped least-squares IK for the tool position; returns ``(q, residual)`` -- it never fails silently.

    The residual (m) is the distance left when the target is out of reach; the
    caller decides what to do with it.
    """
    x_target = check_array(x_target, "x_target", shape=(task.n_rows,))
    q = check_array(q0, "q0", shape=(task.n_joints,)).copy()
    lim = task.joint_limits if joint_limits else None
    for _ in range(max_iter):
        k = task.kinematics(q)
        e = x_target - k.position
        if np.linalg.norm(e) < tol:
            break
        J = k.J
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(J.shape[0]), e)
        q = q + np.clip(dq, -0.2, 0.2)
        if lim is not None:
            q = np.clip(q, lim[:, 0], lim[:, 1])
    res = float(np.linalg.norm(x_target - task.kinematics(q).position))
    return q, res


def pose_inverse_kinematics(
    task: ReducedChain, x_target: Any, quat_target: Any, q0: Any, max_iter: int = 300, tol: float = 1e-7,
    damping: float = 1e-3, joint_limits: bool = True,
) -> tuple[np.ndarray, float, float]:
    """Damped least-squares IK for the full tool pose (position and orientation).

    Parameters
    ----------
    task : ReducedChain
        With ``rows="full"`` (6 x n Jacobian).
    x_target : array_like (3,)
    quat_target : array_like (4,)
        Goal orientation (w, x, y, z) in the base frame.
    q0 : array_like (n_active,)

    Returns
    -------
    q : ndarray (n_active,)
    position_residual : float (m)
    orientation_residual : float (degrees)
    """
    if task.n_rows != 6:
        raise ValueError(f"pose IK needs a task with all 6 Jacobian rows (rows='full'), got {task.n_rows} rows")
    x_target = check_array(x_target, "x_target", shape=(3,))
    qt = check_array(quat_target, "quat_target", shape=(4,))
    qt = qt / np.linalg.norm(qt)
    q = check_array(q0, "q0", shape=(task.n_joints,)).copy()
    lim = task.joint_limits if joint_limits else None
    ref = qt.copy()

    def error(qq):
        k = task.kinematics(qq)
        qc = quat_from_rotation(np.ascontiguousarray(k.pose[:3, :3]), ref)
        dq = _qmul(qt, _qconj(qc))  # world-frame rotation from current to target
        dq = dq if dq[0] >= 0 else -dq
        ang = 2.0 * np.arctan2(np.linalg.norm(dq[1:]), dq[0])
        axis = dq[1:] / max(np.linalg.norm(dq[1:]), 1e-300)
        return np.concatenate([x_target - k.position, ang * axis]), k.J

    for _ in range(max_iter):
        e, J = error(q)
        if np.linalg.norm(e) < tol:
            break
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), e)
        q = q + np.clip(dq, -0.2, 0.2)
        if lim is not None:
            q = np.clip(q, lim[:, 0], lim[:, 1])
    e, _ = error(q)
    return q, float(np.linalg.norm(e[:3])), float(np.degrees(np.linalg.norm(e[3:])))
