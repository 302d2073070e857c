"""Simulated arms in MuJoCo: set-ups, a torque-level tracking controller and a closed-loop policy runner.

Pieces
------
* :class:`ArmSetup` -- the static description of a simulated arm: a D-H chain,
  which joints move (the others are locked), link masses, motor limits, actuator
  lag, joint damping, the null-space gains (seed 000 eq. 5.7-5.9) and the
  velocity gain of the controller.  :func:`arm_setup` gives the presets
  ``"wam"`` (Barrett WAM, joints 6-7 locked as in seed 000 §5.2), ``"icub-right"``,
  ``"icub-left"`` (seed 003 Appendix B, torso locked), or a chain of your own.
* :class:`ArmSimulation` -- the MuJoCo model (:func:`lfdkit.robots.mjcf.build_model`)
  and its data; :meth:`~ArmSimulation.reset`, :meth:`~ArmSimulation.step`.
* :func:`tracking_torque` -- the controller standing in for the seed's ESP
  controller, which had no position term (§5.2.1: "q_d = q"):

      u = h(q, qdot) + D_j qdot + M(q) [qddot_ref + K_v (qdot_ref - qdot)] + T M(q) q3_ref

  ``h`` gravity + Coriolis (``qfrc_bias``), ``D_j`` the joint damping, ``M`` the
  joint-space inertia, ``K_v`` the velocity gain, ``T`` the actuator lag (the jerk
  feed-forward inverts the first-order lag).  With velocity-only references
  (§5.3.2) ``qddot_ref = q3_ref = 0``.
* Policies queried every control period with the simulated state:
  :class:`DSPolicy` (a first-order DS such as :class:`lfdkit.seds.SEDS`: velocity,
  and acceleration / jerk along the flow, exact for SEDS, finite differences
  otherwise; an optional speed scale, seed 000 §5.3.1) and
  :class:`AccelerationPolicy` (second-order policies such as
  :class:`lfdkit.dmp.ClosedLoopDMP`: the acceleration is integrated to a
  Cartesian velocity, seed 003 §5.8).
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

from ..control._kernels import references_single
from ..control.references import DLS_DAMPING, RAMP_FACTORS, NullSpaceGains
from ..core.validation import check_array, check_positive
from .chains import ICUB_LINK_MASSES, WAM_LINK_MASSES, ReducedChain, get_robot
from .dh import DHChain
from ._kernels import kinematics_single
from .mjcf import build_model

__all__ = [
    "ArmSetup",
    "arm_setup",
    "ArmSimulation",
    "tracking_torque",
    "DSPolicy",
    "AccelerationPolicy",
    "flow_derivatives_fd",
    "MoveTarget",
    "Push",
    "SimResult",
    "run_reach",
    "inverse_kinematics",
    "settle_time",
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

    def reset(self, x0: np.ndarray, xdot0: np.ndarray) -> None:
        pass

    def step(self, x: np.ndarray, xdot: np.ndarray, t: float, dt: float, target: np.ndarray, order: int = 3):
        """``[v, a, j][:order]`` at measured position ``x`` for the current ``target``."""
        y = x - target + self.attractor
        if self._exact:
            out = self.model.derivatives(y, order)
        else:
            out = flow_derivatives_fd(lambda z: np.asarray(self.model.velocity(z), dtype=float), y, order)
        c = self.scale
        return [np.asarray(o, dtype=float) * c ** (k + 1) for k, o in enumerate(out)]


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
    v_ref, a_ref, j_ref : (T, 3) Cartesian references from the policy;
    q, qdot, qddot : (T, n) measured; qdot_ref, qddot_ref, q3_ref : (T, n) joint references;
    tau : (T, n) motor commands; saturated : (T,) bool, any command clipped;
    wall_time : float seconds; refs : str; final_error : float (m); residual : float
    (distance left at the end, reported when the target is unreachable).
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
    policy: DSPolicy | AccelerationPolicy,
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
    policy : DSPolicy or AccelerationPolicy
        Queried every ``control_dt`` with the measured tool position (and velocity).
    target : array_like (3,)
        Attractor / goal in the robot's base frame (metres).
    duration : float
        Simulated seconds.
    q0 : array_like (n_active,), optional
        Start configuration (default ``setup.q_home``).
    control_dt : float
        Control period, a multiple of the physics step (1 ms default; 10 ms for
        the seed 003 set-up).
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
    """
    refs = _check_refs(refs)
    setup = sim.setup
    target = check_array(target, "target", ndim=1).copy()
    task = setup.reduced("position")
    if target.shape[0] != task.n_rows:
        raise ValueError(f"target must have {task.n_rows} entries (the task space of {setup.name}), got {target.shape[0]}")
    if policy.n_dims != task.n_rows:
        raise ValueError(
            f"the policy works in {policy.n_dims}-D but the robot's task space is {task.n_rows}-D (Cartesian position)"
        )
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

    sim.reset(q0)
    d = sim.data
    T = int(round(duration / control_dt)) + 1
    n = sim.n
    rec = {k: np.zeros((T, 3)) for k in ("x", "xdot", "target", "v_ref", "a_ref", "j_ref")}
    recn = {k: np.zeros((T, n)) for k in ("q", "qdot", "qddot", "qdot_ref", "qddot_ref", "q3_ref", "tau")}
    sat = np.zeros(T, dtype=bool)
    gains = setup.null_gains if null_space else None
    order = {"velocity": 1, "velocity+acc": 2, "full": 3}[refs]
    lag = setup.actuator_lag
    lim = sim.torque_limits
    started = False
    chain = setup.chain
    table, modified = chain.table, chain.convention == "modified"
    base, tool = np.ascontiguousarray(chain.base), np.ascontiguousarray(chain.tool)
    act = np.asarray(setup.active)
    qf = setup.q_locked.copy()
    qdf, qddf = np.zeros(chain.n_joints), np.zeros(chain.n_joints)
    use_null = gains is not None
    if use_null:
        if gains.n_joints != n:
            raise ValueError(f"null-space gains are for {gains.n_joints} joints, the arm has {n} active joints")
        K_null, D_null, qn = gains.K, gains.D, gains.q_nominal
    else:
        K_null = D_null = qn = np.zeros(n)
    t0 = time.perf_counter()
    mi = 0
    for k in range(T):
        t = d.time
        while mi < len(moves) and t >= moves[mi][0] - 1e-12:
            target = target + moves[mi][1]
            mi += 1
        sim.forward()
        q, qd, qdd = d.qpos.copy(), d.qvel.copy(), d.qacc.copy()
        qf[act], qdf[act], qddf[act] = q, qd, qdd
        pose, Jf, Jdf, Jddf = kinematics_single(table, modified, base, tool, qf, qdf, qddf, 2 if order >= 2 else 1)
        J = np.ascontiguousarray(Jf[:3, act])
        Jd = np.ascontiguousarray(Jdf[:3, act])
        Jdd = np.ascontiguousarray(Jddf[:3, act])
        x = pose[:3, 3].copy()
        xd = J @ qd
        if not started:
            policy.reset(x, xd)
            started = True
        sig = policy.step(x, xd, t, control_dt, target, order=order)
        v = np.asarray(sig[0], dtype=float)
        a = np.asarray(sig[1], dtype=float) if len(sig) > 1 else np.zeros(3)
        j = np.asarray(sig[2], dtype=float) if len(sig) > 2 else np.zeros(3)
        if ramp is None:
            psi = (1.0, 1.0, 1.0)
        else:
            psi = tuple(min(1.0, max(0.0, kap * t)) for kap in ramp)
        jr_qdot, jr_qddot, jr_q3 = references_single(
            J, Jd, Jdd, v, a, j, order, q, qd, K_null, D_null, qn, use_null, float(damping), *psi
        )
        M = sim.mass_matrix()
        u = tracking_torque(
            M, d.qfrc_bias, qd, jr_qdot, setup.Kv, jr_qddot if order >= 2 else None, jr_q3 if order >= 3 else None,
            lag, sim.damping,
        )
        uc = np.clip(u, -lim, lim)
        sat[k] = bool(np.any(uc != u))
        rec["x"][k], rec["xdot"][k], rec["target"][k] = x, xd, target
        rec["v_ref"][k], rec["a_ref"][k], rec["j_ref"][k] = v, a, j
        recn["q"][k], recn["qdot"][k], recn["qddot"][k] = q, qd, qdd
        recn["qdot_ref"][k], recn["qddot_ref"][k], recn["q3_ref"][k], recn["tau"][k] = jr_qdot, jr_qddot, jr_q3, uc
        if k == T - 1:
            break
        push = None
        for tp, f, dur in pushes:
            if tp - 1e-12 <= t < tp + dur:
                push = (f, tp + dur)
        sim.step(uc, n_sub, push)
    wall = time.perf_counter() - t0
    return SimResult(
        t=np.arange(T) * control_dt, saturated=sat, wall_time=wall, refs=refs, control_dt=control_dt, **rec, **recn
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
