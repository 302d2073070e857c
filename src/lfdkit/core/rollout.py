"""One integrator for every policy kind.

:func:`rollout` integrates a policy from one or many start states at once:

* first order (``order=1``): ``xdot = f(x, t)`` with ``x`` of shape (n, D)
  (GMR-DS, SEDS, LPV-DS; a time-invariant DS simply ignores ``t``);
* second order (``order=2``): ``xddot = f(x, xdot, t)``, state ``(x, xdot)``
  (DMPs and closed-loop DMPs; phase-driven policies compute their phase
  from ``t``).

``f`` is called once per integration stage with the states of all starts that
are still running, stacked as rows.  Explicit Euler (one call per step) and
classical fourth-order Runge-Kutta (four calls per step; for ``order=2`` the
pair ``(x, xdot)`` is integrated jointly) are provided.

Stopping (:class:`StopRule`), perturbations (:class:`Hold`, :class:`Push`,
:class:`MoveGoal`, from :mod:`lfdkit.core.perturbations`) and the result
(:class:`RolloutResult`) are frozen dataclasses.  Every model's ``rollout``
returns a :class:`RolloutResult`.

Sample ``k`` of the result is the state at time ``t0 + k dt``; ``xdot[:, k]``
is the velocity *at* that state (for ``order=1`` the policy output
``f(x_k, t_k)``, for ``order=2`` the velocity state) and ``xddot[:, k]`` the
acceleration ``f(x_k, xdot_k, t_k)``.  A start that stops at step ``k`` (see
:class:`StopRule`) is frozen there: its ``n_steps_taken`` is ``k`` and the
samples after ``k`` repeat sample ``k`` (padding, trimmed away by
:meth:`RolloutResult.trajectories`).

The memory of a rollout is bounded before it starts: the time-major buffers and
the returned start-major arrays take ``2 * m * (n_steps + 1) * n_starts * D * 8``
bytes (``m = 2`` arrays for ``order=1``, 3 for ``order=2``); above ``max_bytes``
(default :data:`MAX_ROLLOUT_BYTES`, 2 GiB) :func:`rollout` raises ``ValueError``
naming the figure.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.perturbations import ForcePush, Hold, MoveGoal, Push
from lfdkit.core.validation import check_array, check_finite_float, check_positive, check_work_bytes

__all__ = [
    "StopRule", "Hold", "Push", "MoveGoal", "ForcePush", "RolloutResult", "rollout", "MAX_ROLLOUT_BYTES",
    "rollout_bytes",
]

MAX_ROLLOUT_BYTES = 2 * 2**30
"""Default cap (2 GiB) on the memory of one rollout (:func:`rollout_bytes`), checked before any work;
override it per call with ``max_bytes=`` (``float("inf")`` for no limit)."""


def rollout_bytes(n_steps: float, n_starts: int, n_dims: int, n_arrays: int, copies: int = 2) -> float:
    """Bytes a rollout allocates: ``copies * n_arrays * (n_steps + 1) * n_starts * n_dims * 8``.

    A float, so that an absurd request (``n_steps = 1e15``) is still compared, not overflowed.

    Parameters
    ----------
    n_steps : float
        Integration steps (T = n_steps + 1 samples).
    n_starts, n_dims : int
    n_arrays : int
        Arrays of shape (T, n_starts, D) in the result (positions, velocities, ...).
    copies : int, default 2
        How many times each is held at the peak (a time-major buffer and its start-major result).
    """
    try:
        steps = float(n_steps)
    except OverflowError:  # an int beyond float64
        steps = float("inf")
    return float(copies) * n_arrays * (steps + 1.0) * n_starts * n_dims * 8.0

_METHODS = ("euler", "rk4")
_TIME_EPS = 1e-9  # relative slack when mapping event times to steps


@dataclass(frozen=True)
class StopRule:
    """When a rollout (or all of them) stops before ``n_steps``.

    A start is *done* at step ``k`` when any of the criteria that are set holds:

    * ``velocity_tol``: every velocity component has stayed below
      ``velocity_tol`` in absolute value for the last ``patience`` samples
      (samples while a :class:`Hold` is active do not count and reset the
      streak);
    * ``goal_tol``: the Euclidean distance to the (current) goal is below
      ``goal_tol`` (needs ``goal=`` in :func:`rollout`).

    Parameters
    ----------
    velocity_tol : float, optional
        Velocity threshold (position units per second).
    patience : int, default 1
        Number of consecutive samples the velocity criterion must hold.
    goal_tol : float, optional
        Distance-to-goal threshold (position units).
    all_together : bool, default False
        If True, no start stops until every running start is done; then all
        stop at once (the ds-opt ``Simulation`` convention used by the LASA
        protocol).  If False, each start stops as soon as it is done.
    """

    velocity_tol: float | None = None
    patience: int = 1
    goal_tol: float | None = None
    all_together: bool = False

    def __post_init__(self) -> None:
        if self.velocity_tol is not None:
            object.__setattr__(self, "velocity_tol", check_positive(self.velocity_tol, "velocity_tol"))
        if self.goal_tol is not None:
            object.__setattr__(self, "goal_tol", check_positive(self.goal_tol, "goal_tol"))
        if isinstance(self.patience, bool) or int(self.patience) != self.patience or self.patience < 1:
            raise ValueError(f"patience must be an integer >= 1, got {self.patience!r}")
        object.__setattr__(self, "patience", int(self.patience))
        if self.velocity_tol is None and self.goal_tol is None:
            raise ValueError("a StopRule needs velocity_tol or goal_tol (or both), got neither")


@dataclass(frozen=True, eq=False)
class RolloutResult:
    """Integrated trajectories of ``n_starts`` start states.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times ``t0 + k dt``; ``T - 1`` is the largest number of steps
        any start took.
    x : ndarray, shape (n_starts, T, D)
        Positions.  Samples after a start's ``n_steps_taken`` repeat its last one.
    xdot : ndarray, shape (n_starts, T, D)
        Velocities at the samples.
    xddot : ndarray, shape (n_starts, T, D) or None
        Accelerations (``order=2`` only).
    n_steps_taken : ndarray of int, shape (n_starts,)
        Steps each start took before it stopped (its trajectory has
        ``n_steps_taken + 1`` samples).
    converged : ndarray of bool, shape (n_starts,)
        The stop rule's criterion held at the start's last sample (always
        False without a stop rule, and for diverged starts).
    diverged : ndarray of bool, shape (n_starts,)
        The policy returned, or the integration produced, non-finite values;
        the start was frozen at its last finite sample.
    goals : ndarray, shape (n_starts, T, D), optional
        The goal (attractor) in force at every sample, when the model has one
        that can move during the rollout (DMPs); None otherwise.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray | None
    n_steps_taken: np.ndarray
    converged: np.ndarray
    diverged: np.ndarray
    goals: np.ndarray | None = None

    @property
    def n_starts(self) -> int:
        """Number of start states."""
        return self.x.shape[0]

    @property
    def n_dims(self) -> int:
        """State dimension D."""
        return self.x.shape[2]

    def trajectories(self, field: str = "x") -> list[np.ndarray]:
        """Per-start arrays trimmed to where each start stopped.

        Parameters
        ----------
        field : {"x", "xdot", "xddot", "t"}

        Returns
        -------
        list of ndarray, shape (n_steps_taken[i] + 1, D) (or (n_steps_taken[i] + 1,) for "t")
        """
        if field not in ("x", "xdot", "xddot", "t"):
            raise ValueError(f"field must be one of 'x', 'xdot', 'xddot', 't', got {field!r}")
        if field == "t":
            return [self.t[: n + 1] for n in self.n_steps_taken]
        arr = getattr(self, field)
        if arr is None:
            raise ValueError(f"this rollout has no {field!r} (first-order rollouts have no xddot)")
        return [arr[i, : n + 1] for i, n in enumerate(self.n_steps_taken)]

    def final(self) -> np.ndarray:
        """Each start's last position, shape (n_starts, D)."""
        return self.x[np.arange(self.n_starts), self.n_steps_taken]


def rollout(
    f: Callable[..., Any],
    x0: Any,
    dt: float,
    n_steps: int,
    order: int = 1,
    method: str = "euler",
    xdot0: Any = None,
    t0: float = 0.0,
    stop: StopRule | None = None,
    perturbations: Sequence[Hold | Push | MoveGoal] = (),
    goal: Any = None,
    max_bytes: float = MAX_ROLLOUT_BYTES,
) -> RolloutResult:
    """Integrate a policy from one or many start states.

    Parameters
    ----------
    f : callable
        ``order=1``: ``f(x, t) -> xdot``; ``order=2``: ``f(x, xdot, t) -> xddot``;
        ``x``, ``xdot`` of shape (n, D) (the running starts), ``t`` a float,
        output of shape (n, D).  If ``f`` has a parameter named ``goal`` it
        receives the current goal, shape (n, D), whenever ``goal`` is known.
    x0 : array_like, shape (n_starts, D) or (D,)
        Start positions.
    dt : float
        Integration step in seconds, > 0.
    n_steps : int
        Maximum number of steps, >= 1.
    order : {1, 2}
        Order of the policy.
    method : {"euler", "rk4"}
        Explicit Euler or classical Runge-Kutta 4.
    xdot0 : array_like, shape (n_starts, D) or (D,), optional
        Start velocities for ``order=2`` (zero by default).
    t0 : float, default 0
        Time of the first sample.
    stop : StopRule, optional
        Early stopping; without one every start runs ``n_steps``.
    perturbations : sequence of Hold, Push, MoveGoal
        Events applied during the rollout.
    goal : array_like, shape (D,) or (n_starts, D), optional
        The initial goal (attractor).  Needed by ``StopRule.goal_tol`` and by
        :class:`MoveGoal` with a policy that does not take ``goal``.
    max_bytes : float, default :data:`MAX_ROLLOUT_BYTES`
        Cap on the rollout's memory (:func:`rollout_bytes`), checked before any work;
        ``float("inf")`` for no limit.

    Returns
    -------
    RolloutResult

    Raises
    ------
    ValueError
        For invalid arguments, and when the rollout would need more than ``max_bytes``.
    """
    # ---- validation (all of it before any work) -----------------------------
    if not callable(f):
        raise ValueError(f"f must be callable, got {type(f).__name__}")
    if order not in (1, 2) or isinstance(order, bool):
        raise ValueError(f"order must be 1 or 2, got {order!r}")
    if not isinstance(method, str) or method.lower() not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    method = method.lower()
    dt = check_positive(dt, "dt")
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
    n_steps = int(n_steps)
    t0 = check_finite_float(t0, "t0")
    x = check_array(x0, "x0")
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(f"x0 must have shape (D,) or (n_starts, D) with n_starts, D >= 1, got {np.shape(x0)}")
    n, d = x.shape
    check_work_bytes(
        rollout_bytes(n_steps, n, d, order + 1), max_bytes,
        f"a rollout of {n_steps + 1} samples x {n} starts x {d} dimensions",
        "use fewer steps (a larger dt or a smaller n_steps) or fewer starts, or raise max_bytes",
    )
    x = x.copy()
    if order == 1:
        if xdot0 is not None:
            raise ValueError("xdot0 is only used with order=2 (a first-order policy sets its own velocity)")
        v = None
    else:
        v = np.zeros((n, d)) if xdot0 is None else _per_start(xdot0, "xdot0", n, d).copy()
    if stop is not None and not isinstance(stop, StopRule):
        raise ValueError(f"stop must be a StopRule or None, got {type(stop).__name__}")
    goal0 = None if goal is None else _per_start(goal, "goal", n, d)
    if stop is not None and stop.goal_tol is not None and goal0 is None:
        raise ValueError("StopRule.goal_tol needs the goal: pass goal=(D,) to rollout")

    T = n_steps + 1
    held, pushes, moves = _schedule(perturbations, t0, dt, T, n, d)
    goal_kw = _accepts_goal(f)
    if moves and not goal_kw and goal0 is None:
        raise ValueError(
            "MoveGoal with a policy that has no 'goal' parameter shifts the policy by "
            "(goal_now - goal_0): pass the initial goal as goal=(D,) to rollout"
        )
    shift_mode = bool(moves) and not goal_kw

    # ---- preallocated outputs ------------------------------------------------
    X = np.empty((T, n, d))  # time-major while integrating: one contiguous block per step
    V = np.empty((T, n, d))
    A = np.empty((T, n, d)) if order == 2 else None
    active = np.ones(n, dtype=bool)
    taken = np.full(n, n_steps, dtype=np.int64)
    last_ok = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    streak = np.zeros(n, dtype=np.int64)
    goal_now = goal0
    move_i = 0

    def call(idx: np.ndarray, xs: np.ndarray, vs: np.ndarray | None, t: float) -> np.ndarray:
        g = None if goal_now is None else goal_now[idx]
        if shift_mode:
            xs = xs - (g - goal0[idx])
        args = (xs, t) if order == 1 else (xs, vs, t)
        out = f(*args, goal=g) if (goal_kw and g is not None) else f(*args)
        out = np.asarray(out, dtype=np.float64)
        if out.shape != (len(idx), d):
            raise ValueError(
                f"the policy must return shape ({len(idx)}, {d}) for {len(idx)} states, got {out.shape}"
            )
        return out

    def stop_at(sel: np.ndarray, k: int) -> None:
        active[sel] = False
        taken[sel] = k

    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(T):
            tk = t0 + k * dt
            while move_i < len(moves) and moves[move_i][0] <= k:
                goal_now = moves[move_i][1]
                move_i += 1
            for p_off, p_voff in pushes.get(k, ()):
                x[active] += p_off[active]
                if v is not None and p_voff is not None:
                    v[active] += p_voff[active]
            idx = np.flatnonzero(active)
            sel = slice(None) if idx.size == n else idx  # cheap views while every start runs
            xs = x.copy() if idx.size == n else x[idx]  # the policy never sees our state buffer
            if held[k]:
                deriv = np.zeros((len(idx), d))
                if v is not None:
                    v[sel] = 0.0
            else:
                deriv = call(idx, xs, None if v is None else v[sel], tk)
            vel = deriv if order == 1 else v[sel]
            X[k, sel] = xs
            V[k, sel] = vel
            if A is not None:
                A[k, sel] = deriv

            # non-finite policy output: freeze there, flag as diverged
            bad = ~np.isfinite(deriv).all(axis=1)
            if bad.any():
                diverged[idx[bad]] = True
                stop_at(idx[bad], k)
            # stop criteria
            if stop is not None:
                ok_idx = idx[~bad]
                if held[k]:
                    streak[ok_idx] = 0
                    last_ok[ok_idx] = False
                elif ok_idx.size:
                    keep = ~bad
                    ok = _criteria(stop, xs[keep], vel[keep], streak, ok_idx,
                                   None if goal_now is None else goal_now[ok_idx])
                    last_ok[ok_idx] = ok
                    if stop.all_together:
                        if ok.all():
                            stop_at(ok_idx, k)
                    elif ok.any():
                        stop_at(ok_idx[ok], k)
            if k == n_steps:
                break
            keep = active[idx]
            if not keep.any():
                break
            if not keep.all():
                idx, xs, deriv = idx[keep], xs[keep], deriv[keep]
                sel = idx
            if held[k]:
                continue  # x stays, v is already zero
            if order == 1:
                x_new = _step1(call, idx, xs, deriv, tk, dt, method)
                v_new = None
            else:
                x_new, v_new = _step2(call, idx, xs, v[sel], deriv, tk, dt, method)
            finite = np.isfinite(x_new).all(axis=1)
            if v_new is not None:
                finite &= np.isfinite(v_new).all(axis=1)
            if not finite.all():
                diverged[idx[~finite]] = True
                last_ok[idx[~finite]] = False
                stop_at(idx[~finite], k)
                sel, x_new = idx[finite], x_new[finite]
                v_new = None if v_new is None else v_new[finite]
            x[sel] = x_new
            if v_new is not None:
                v[sel] = v_new

    # ---- trim and pad ------------------------------------------------------------
    T_used = int(taken.max()) + 1
    X, V = _start_major(X, taken, T_used), _start_major(V, taken, T_used)
    if A is not None:
        A = _start_major(A, taken, T_used)
    return RolloutResult(
        t=t0 + np.arange(T_used) * dt,
        x=X,
        xdot=V,
        xddot=A,
        n_steps_taken=taken,
        converged=last_ok & ~diverged,
        diverged=diverged,
    )


def _start_major(buf: np.ndarray, taken: np.ndarray, T_used: int) -> np.ndarray:
    """(T, n, D) buffer -> (n, T_used, D), each start padded with its last sample."""
    out = np.ascontiguousarray(buf[:T_used].transpose(1, 0, 2))
    for i in np.flatnonzero(taken < T_used - 1):
        out[i, taken[i] + 1 :] = out[i, taken[i]]
    return out


# ---- integration steps ----------------------------------------------------------------
def _step1(call, idx, x, k1, t, dt, method):
    """One explicit step of ``xdot = f(x, t)``; ``k1 = f(x, t)`` is given."""
    if method == "euler":
        return x + dt * k1
    h = 0.5 * dt
    k2 = call(idx, x + h * k1, None, t + h)
    k3 = call(idx, x + h * k2, None, t + h)
    k4 = call(idx, x + dt * k3, None, t + dt)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _step2(call, idx, x, v, a1, t, dt, method):
    """One explicit step of ``(x, v)' = (v, f(x, v, t))``; ``a1 = f(x, v, t)`` is given."""
    if method == "euler":
        return x + dt * v, v + dt * a1
    h = 0.5 * dt
    x2, v2 = x + h * v, v + h * a1
    a2 = call(idx, x2, v2, t + h)
    x3, v3 = x + h * v2, v + h * a2
    a3 = call(idx, x3, v3, t + h)
    x4, v4 = x + dt * v3, v + dt * a3
    a4 = call(idx, x4, v4, t + dt)
    x_new = x + (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_new = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return x_new, v_new


def _criteria(stop: StopRule, x, vel, streak, idx, goal) -> np.ndarray:
    """Evaluate the stop rule for the running starts ``idx`` (updates ``streak``)."""
    ok = np.zeros(len(idx), dtype=bool)
    if stop.velocity_tol is not None:
        below = np.all(np.abs(vel) < stop.velocity_tol, axis=1)
        s = np.where(below, streak[idx] + 1, 0)
        streak[idx] = s
        ok |= s >= stop.patience
    if stop.goal_tol is not None:
        ok |= np.linalg.norm(x - goal, axis=1) < stop.goal_tol
    return ok


# ---- perturbation schedule --------------------------------------------------------------
def _step_index(t: float, t0: float, dt: float) -> int:
    """First step k with ``t0 + k dt >= t`` (0 for times before t0)."""
    return max(0, math.ceil((t - t0) / dt - _TIME_EPS))


def _schedule(perturbations, t0, dt, T, n, d):
    """Turn perturbation events into per-step data.

    Returns ``held`` (bool, (T,)), ``pushes`` ({k: [(offset (n, D), voffset or None)]})
    and ``moves`` (sorted [(k, goal (n, D))]).  Events after the horizon are ignored.
    """
    if isinstance(perturbations, (Hold, Push, MoveGoal)):
        perturbations = (perturbations,)
    try:
        events = tuple(perturbations)
    except TypeError:
        raise ValueError(
            f"perturbations must be a sequence of Hold, Push or MoveGoal, got {type(perturbations).__name__}"
        ) from None
    held = np.zeros(T, dtype=bool)
    pushes: dict[int, list] = {}
    moves = []
    for i, ev in enumerate(events):
        if isinstance(ev, Hold):
            a = _step_index(ev.t_start, t0, dt)
            b = _step_index(ev.t_start + ev.duration, t0, dt)
            held[min(a, T) : min(b, T)] = True
        elif isinstance(ev, Push):
            off = _per_start(ev.offset, f"perturbations[{i}].offset", n, d)
            voff = None
            if ev.velocity_offset is not None:
                voff = _per_start(ev.velocity_offset, f"perturbations[{i}].velocity_offset", n, d)
            pushes.setdefault(_step_index(ev.t, t0, dt), []).append((off, voff))
        elif isinstance(ev, MoveGoal):
            moves.append((_step_index(ev.t, t0, dt), _per_start(ev.new_goal, f"perturbations[{i}].new_goal", n, d)))
        elif isinstance(ev, ForcePush):
            raise ValueError(
                f"perturbations[{i}] is a ForcePush, which needs a simulated robot; "
                "a state-space rollout takes Push (a state offset)"
            )
        else:
            raise ValueError(
                f"perturbations[{i}] must be a Hold, Push or MoveGoal, got {type(ev).__name__}"
            )
    moves.sort(key=lambda m: m[0])
    return held, pushes, moves


# ---- small helpers -----------------------------------------------------------------------
def _per_start(value: Any, name: str, n: int, d: int) -> np.ndarray:
    """Broadcast a (D,) or (n_starts, D) array to (n_starts, D)."""
    arr = check_array(value, name)
    if arr.shape == (d,):
        return np.broadcast_to(arr, (n, d)).copy()
    if arr.shape == (n, d):
        return arr
    raise ValueError(
        f"{name} must have shape ({d},) or ({n}, {d}) (like x0: {n} start(s) of {d} dimension(s)), got {arr.shape}"
    )


def _accepts_goal(f: Callable[..., Any]) -> bool:
    """True when ``f`` has a parameter named ``goal`` that can be passed by keyword."""
    try:
        sig = inspect.signature(f)
    except (TypeError, ValueError):
        return False
    p = sig.parameters.get("goal")
    return p is not None and p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
