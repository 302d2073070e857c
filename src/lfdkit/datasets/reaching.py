"""SYNTHETIC reaching demonstrations following the recording protocol of the closed-loop DMP thesis (METU 2010).

This is **not** recorded human data.  The thesis recorded a wrist marker at
100 Hz while a person reached an object hanging in the air in three styles;
those recordings are not available, so this module generates human-like
demonstrations with the same protocol:

* a start region relative to the object: +-30 cm left/right (axis 0, + = right),
  +-20 cm up/down (axis 1, + = up), 20-45 cm away from the object (axis 2, towards
  the demonstrator);
* three actions: ``"R"`` reach the object from its right, ``"D"`` reach it
  directly, ``"L"`` from its left.  Each ends at an action-specific offset from
  the object (the per-action goal offsets of the protocol) and passes a via point on the
  side it approaches from;
* each movement is the **minimum-jerk trajectory through a via point**
  (Flash & Hogan 1985: two quintic pieces, C4-continuous at the via point,
  rest-to-rest) on a warped time axis (velocity peak at about 25 % of the movement,
  as in human reaching), lasting 1-1.4 s, sampled at 100 Hz, with trial-to-trial
  variation of the via point, goal and duration and white measurement noise;
* training grid: 3 x 3 x 3 starts (limits and mid-points of the region) x 5
  repetitions = 135 demonstrations per action; test set: 50 random starts per
  action performed by a second "demonstrator" (another parameter set: other
  speed, curvature and noise).

Positions are in metres.  ``DemoSet.meta`` carries ``action``, ``objects``
(n, 3) object positions, ``starts`` (n, 3) nominal starts and ``synthetic=True``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.validation import check_array, check_rng

__all__ = [
    "ACTIONS", "START_REGION", "Demonstrator", "TRAIN_DEMONSTRATOR", "TEST_DEMONSTRATOR",
    "GOAL_OFFSETS", "minimum_jerk_via", "reaching_trajectory", "training_starts", "random_starts",
    "reaching_training_set", "reaching_test_set",
]

ACTIONS = ("R", "D", "L")
START_REGION = np.array([[-0.30, 0.30], [-0.20, 0.20], [0.20, 0.45]])
"""(3, 2) bounds of the start region relative to the object, metres."""

GOAL_OFFSETS = {
    "R": np.array([0.05, 0.0, 0.015]),
    "D": np.array([0.0, 0.0, 0.05]),
    "L": np.array([-0.05, 0.0, 0.015]),
}
"""Final hand position relative to the object for each action, metres."""


@dataclass(frozen=True)
class Demonstrator:
    """Parameters of one synthetic demonstrator.

    duration : (min, max) movement time in seconds; curvature : scale of the
    via-point excursion; via_time : (min, max) fraction of the movement at the via
    point; noise_std : measurement noise (m); via_jitter, goal_jitter : trial-to-trial
    standard deviations (m); lift : upward via-point bump of the direct reach (m);
    time_warp : exponent gamma of the time warp ``t -> T (t/T)^gamma`` applied to the
    minimum-jerk profile: gamma < 1 moves the velocity peak before mid-movement
    (at 25 % of the movement for 0.5; chosen so that the stiffness selection of
    :func:`lfdkit.dmp.select_stiffness` finds K close to the thesis's 10, 26, 10) with a long deceleration, as in human reaching
    (MacKenzie et al. 1987), instead of the symmetric bell of pure minimum jerk.
    """

    name: str
    duration: tuple[float, float] = (1.0, 1.4)
    curvature: float = 1.0
    via_time: tuple[float, float] = (0.45, 0.55)
    noise_std: float = 0.0003
    via_jitter: float = 0.008
    goal_jitter: float = 0.004
    lift: float = 0.03
    time_warp: float = 0.5


TRAIN_DEMONSTRATOR = Demonstrator("train")
TEST_DEMONSTRATOR = Demonstrator(
    "test", duration=(0.95, 1.3), curvature=1.15, via_time=(0.42, 0.58), noise_std=0.0005,
    via_jitter=0.012, goal_jitter=0.006, lift=0.04, time_warp=0.55,
)


def minimum_jerk_via(p0: np.ndarray, via: np.ndarray, goal: np.ndarray, t_via: float, T: float,
                     t: np.ndarray) -> np.ndarray:
    """Rest-to-rest minimum-jerk trajectory through a via point at time ``t_via`` (Flash & Hogan 1985).

    Two quintic pieces on [0, t_via] and [t_via, T] with zero velocity and
    acceleration at both ends, passing ``via`` at ``t_via`` and continuous up to
    the 4th derivative there (the optimality condition of the via-point problem).

    Returns
    -------
    x : ndarray, shape (len(t), D)
    """
    if not 0.0 < t_via < T:
        raise ValueError(f"t_via must be in (0, T={T}), got {t_via}")

    def rows(tt: float, order: int) -> np.ndarray:
        r = np.zeros(6)
        for k in range(order, 6):
            c = 1.0
            for m in range(order):
                c *= k - m
            r[k] = c * tt ** (k - order)
        return r

    A = np.zeros((12, 12))
    b = np.zeros((12, len(p0)))
    eq = 0
    for order, val in ((0, p0), (1, 0.0), (2, 0.0)):  # start of piece 1 (local time 0)
        A[eq, :6] = rows(0.0, order)
        b[eq] = val
        eq += 1
    T2 = T - t_via
    for order, val in ((0, goal), (1, 0.0), (2, 0.0)):  # end of piece 2 (local time T2)
        A[eq, 6:] = rows(T2, order)
        b[eq] = val
        eq += 1
    A[eq, :6] = rows(t_via, 0)
    b[eq] = via
    eq += 1
    A[eq, 6:] = rows(0.0, 0)
    b[eq] = via
    eq += 1
    for order in (1, 2, 3, 4):  # continuity at the via point
        A[eq, :6] = rows(t_via, order)
        A[eq, 6:] = -rows(0.0, order)
        eq += 1
    C = np.linalg.solve(A, b)
    t = np.asarray(t, dtype=float)
    out = np.empty((t.size, len(p0)))
    first = t <= t_via
    powers1 = t[first, None] ** np.arange(6)
    powers2 = (t[~first, None] - t_via) ** np.arange(6)
    out[first] = powers1 @ C[:6]
    out[~first] = powers2 @ C[6:]
    return out


def _via_point(action: str, p0: np.ndarray, goal: np.ndarray, dem: Demonstrator) -> np.ndarray:
    mid = 0.5 * (p0 + goal)
    c = dem.curvature
    if action == "D":
        return mid + np.array([0.0, dem.lift * c, 0.0])
    side = 1.0 if action == "R" else -1.0
    # pass the object on the chosen side, in front of it, half-way in height
    return np.array([goal[0] + side * 0.14 * c, mid[1] + 0.5 * dem.lift * c, goal[2] + 0.35 * (p0[2] - goal[2]) + 0.04 * c])


def _check_action(action: str) -> str:
    if action not in ACTIONS:
        raise ValueError(f"unknown reaching action {action!r}; expected one of {ACTIONS}")
    return action


def reaching_trajectory(
    action: str,
    start: Any,
    object_position: Any = (0.0, 0.0, 0.0),
    demonstrator: Demonstrator = TRAIN_DEMONSTRATOR,
    rng: Any = None,
    dt: float = 0.01,
) -> Demonstration:
    """One synthetic reach of ``action`` from ``start`` (absolute position, m) to the object.

    Returns
    -------
    Demonstration with ``t`` (N,) at ``dt`` and noisy positions ``x`` (N, 3); no velocities
    (motion capture records positions only).
    """
    _check_action(action)
    rng = check_rng(rng)
    p0 = check_array(start, "start", shape=(3,))
    obj = check_array(object_position, "object_position", shape=(3,))
    goal = obj + GOAL_OFFSETS[action] + rng.normal(0.0, demonstrator.goal_jitter, 3)
    via = _via_point(action, p0, goal, demonstrator) + rng.normal(0.0, demonstrator.via_jitter, 3)
    T = rng.uniform(*demonstrator.duration)
    T = round(T / dt) * dt
    t = np.arange(int(round(T / dt)) + 1) * dt
    t_via = rng.uniform(*demonstrator.via_time) * T
    warped = T * (t / T) ** demonstrator.time_warp
    x = minimum_jerk_via(p0, via, goal, t_via, T, warped)
    x = x + rng.normal(0.0, demonstrator.noise_std, x.shape)
    return Demonstration(t=t, x=x)


def training_starts(object_position: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The 3 x 3 x 3 grid of training starts (limits and mid-points), shape (27, 3)."""
    obj = check_array(object_position, "object_position", shape=(3,))
    axes = [np.linspace(lo, hi, 3) for lo, hi in START_REGION]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return g + obj


def random_starts(n: int, rng: Any = None, object_position: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    """``n`` starts drawn uniformly in the start region, shape (n, 3)."""
    rng = check_rng(rng)
    obj = check_array(object_position, "object_position", shape=(3,))
    return rng.uniform(START_REGION[:, 0], START_REGION[:, 1], size=(int(n), 3)) + obj


def _demoset(action, starts, obj, dem, rng, dt, name) -> DemoSet:
    demos = tuple(reaching_trajectory(action, s, obj, dem, rng, dt) for s in starts)
    meta = {"action": action, "objects": np.repeat(obj[None], len(starts), axis=0), "starts": np.asarray(starts),
            "synthetic": True, "demonstrator": dem.name}
    return DemoSet(demos, name=name, units="m", dt=dt, meta=meta)


def reaching_training_set(
    action: str,
    object_position: Any = (0.0, 0.0, 0.0),
    n_repeats: int = 5,
    demonstrator: Demonstrator = TRAIN_DEMONSTRATOR,
    rng: Any = 0,
    dt: float = 0.01,
) -> DemoSet:
    """Training set of one action: 27 grid starts x ``n_repeats`` (135 by default), SYNTHETIC."""
    _check_action(action)
    rng = check_rng(rng)
    obj = check_array(object_position, "object_position", shape=(3,))
    starts = np.repeat(training_starts(obj), int(n_repeats), axis=0)
    return _demoset(action, starts, obj, demonstrator, rng, dt, f"reaching:{action}:train")


def reaching_test_set(
    action: str,
    n: int = 50,
    object_position: Any = (0.0, 0.0, 0.0),
    demonstrator: Demonstrator = TEST_DEMONSTRATOR,
    rng: Any = 1,
    dt: float = 0.01,
) -> DemoSet:
    """Test set of one action: ``n`` random starts by the second demonstrator, SYNTHETIC."""
    _check_action(action)
    rng = check_rng(rng)
    obj = check_array(object_position, "object_position", shape=(3,))
    starts = random_starts(n, rng, obj)
    return _demoset(action, starts, obj, demonstrator, rng, dt, f"reaching:{action}:test")
