"""Lateral pushes during walking: how robust a gait controller is (survival of random pushes).

A push is a horizontal force on the torso, perpendicular to its heading at the
moment the push starts, held for ``duration`` seconds: the force is
``F = (J / duration) * direction * (-sin psi, cos psi, 0)`` (world frame, torso
heading ``psi``, impulse ``J`` in N s, ``direction = +1`` pushes to the
robot's left).  A free-floating robot of mass ``m`` would gain the lateral
centre-of-mass velocity ``J / m``; with a foot on the floor, friction takes part
of the impulse.

:func:`push_trials` runs one episode per push, as push-recovery studies of
humanoid balance do (e.g. Pratt et al. 2006; Stephens & Atkeson 2010): random
impulses at random times, survival = no fall until the end.  Every push is
drawn from ``numpy.random.default_rng(seed)``, so two controllers compared with
the same seed meet exactly the same pushes.  The gyro feedback
of :mod:`lfdkit.subspace.balance` (ankle strategy, foot placement) raises the survival of a walk.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from lfdkit.core.validation import check_finite_float, check_positive

__all__ = ["LateralPush", "PushRecord", "PushReport", "push_trials", "DEFAULT_IMPULSE_RANGE", "DEFAULT_TIME_RANGE"]

DEFAULT_IMPULSE_RANGE = (0.5, 2.5)
"""Impulses (N s) of :func:`push_trials` (see its docstring for the calibration)."""
DEFAULT_TIME_RANGE = (3.0, 6.0)
"""Push start times (s from the episode start; the pattern ramps up over the first 2 s)."""


class LateralPush:
    """A hook of :func:`~lfdkit.subspace.learning.run_episode`: one lateral push on the torso.

    Parameters
    ----------
    impulse : float
        ``J >= 0`` (N s); the force is ``J / duration``.
    t : float
        Start (s from the episode start): the push begins at the first control
        step whose time is ``>= t``.
    duration : float, default 0.1
        Seconds the force acts.
    direction : {+1, -1}, default +1
        +1 pushes towards the torso's left (its +y axis at the start of the push), -1 to its right.

    Attributes
    ----------
    applied_t : float or None
        Time the push actually started (None before it did).
    force : ndarray (3,) or None
        World-frame force applied (N).
    """

    def __init__(self, impulse: float, t: float, duration: float = 0.1, direction: int = 1):
        self.impulse = check_positive(impulse, "LateralPush.impulse", strict=False)
        self.t = check_positive(check_finite_float(t, "LateralPush.t"), "LateralPush.t", strict=False)
        self.duration = check_positive(duration, "LateralPush.duration")
        if isinstance(direction, bool) or direction not in (1, -1):
            raise ValueError(f"LateralPush.direction must be +1 (left) or -1 (right), got {direction!r}")
        self.direction = int(direction)
        self.applied_t: float | None = None
        self.force: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"LateralPush(impulse={self.impulse:g}, t={self.t:g}, duration={self.duration:g}, direction={self.direction:+d})"

    def reset(self, sim: Any) -> None:
        self.applied_t, self.force = None, None

    def before_step(self, t: int, sim: Any) -> None:
        now = t * sim.control_dt
        if self.applied_t is not None or now < self.t - 1e-9:
            return
        psi = sim.torso_heading()
        unit = self.direction * np.array([-np.sin(psi), np.cos(psi), 0.0])
        force = unit * (self.impulse / self.duration)
        applied = sim.push(force, self.duration)
        if abs(applied - self.duration) > 1e-12:  # the simulator rounds to whole physics steps: keep the impulse
            force = unit * (self.impulse / applied)
            sim.push(force, applied)
        self.applied_t, self.force = now, force


@dataclass(frozen=True)
class PushRecord:
    """One push of :func:`push_trials` and its outcome."""

    impulse: float
    t: float
    direction: int
    survived: bool
    fall_time: float | None

    def to_dict(self) -> dict:
        return {
            "impulse": float(self.impulse),
            "t": float(self.t),
            "direction": int(self.direction),
            "survived": bool(self.survived),
            "fall_time": None if self.fall_time is None else float(self.fall_time),
        }


@dataclass
class PushReport:
    """Outcome of :func:`push_trials`.

    Attributes
    ----------
    pushes : list of PushRecord
    mass : float
        Robot mass (kg), so an impulse ``J`` is ``J / mass`` m/s of lateral velocity.
    impulse_range, time_range : (float, float)
    duration, after_s : float
    seed : int
    """

    pushes: list = field(default_factory=list)
    mass: float = float("nan")
    impulse_range: tuple = DEFAULT_IMPULSE_RANGE
    time_range: tuple = DEFAULT_TIME_RANGE
    duration: float = 0.1
    after_s: float = 4.0
    seed: int = 0

    @property
    def survival(self) -> float:
        """Fraction of the pushes survived (nan without pushes)."""
        return float(np.mean([p.survived for p in self.pushes])) if self.pushes else float("nan")

    def to_dict(self) -> dict:
        return {
            "survival": self.survival,
            "n_pushes": len(self.pushes),
            "mass_kg": float(self.mass),
            "impulse_range": [float(v) for v in self.impulse_range],
            "time_range": [float(v) for v in self.time_range],
            "duration": float(self.duration),
            "after_s": float(self.after_s),
            "seed": int(self.seed),
            "pushes": [p.to_dict() for p in self.pushes],
        }


def _check_range(value: Any, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (lo, hi) of numbers, got {value!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
        raise ValueError(f"{name} must be finite with 0 <= lo <= hi, got {value!r}")
    return lo, hi


def push_trials(
    sim: Any,
    gait: Any,
    make_controller: Callable[[], Any],
    scale: float,
    n_pushes: int = 20,
    impulse_range: tuple[float, float] = DEFAULT_IMPULSE_RANGE,
    time_range: tuple[float, float] = DEFAULT_TIME_RANGE,
    seed: int = 0,
    after_s: float = 4.0,
    duration: float = 0.1,
    ramp_s: float = 2.0,
    hooks: Sequence[Any] = (),
) -> PushReport:
    """Survival of random lateral pushes: one episode per push, each from a fresh controller.

    Push ``i`` has impulse ``J_i ~ U(impulse_range)``, start ``t_i ~ U(time_range)``
    and a random side, drawn in that order push by push from
    ``numpy.random.default_rng(seed)`` (the first k pushes of a longer trial are
    those of a shorter one).  Its episode lasts ``t_i + after_s`` seconds and
    survives when the robot has not fallen by then (the ``sim.is_fallen()``
    rule of :func:`~lfdkit.subspace.learning.run_episode`).

    The default range is calibrated on the unoptimised ``balanced`` walk at
    scale 1.0 (the robot of :func:`lfdkit.subspace.walk.make_spec`, mass
    7.36 kg): impulses 0.5-2.5 N s, i.e. ``J / m`` = 0.07-0.34 m/s, as
    5-25 N over 0.1 s, starting 3-6 s into the episode (1-4 s after the 2 s
    ramp-up; 0.8-3.2 gait cycles of 1.27 s).  That walk survives 55, 45 and
    35 % of 20 pushes (seeds 0, 1, 2); fixed impulses of 0.5, 1.0, 1.5, 2.0 and
    2.5 N s it survives 97, 67, 30, 10 and 0 % of the time (30 pushes each), so
    over this range the outcome depends on the controller.  With the heading
    feedback of :class:`lfdkit.subspace.heading.HeadingFeedback` it survives
    35, 35 and 40 %.  While a foot is
    on the floor, friction takes 5-30 % of the impulse (the centre of mass
    gains 0.7-0.95 ``J / m`` sideways).

    Parameters
    ----------
    sim : HumanoidSim-like
        :func:`run_episode`'s simulator plus ``push(force, duration)`` and ``torso_heading()``.
    gait : GaitModel
    make_controller : callable
        ``make_controller()`` returns a fresh controller (controllers keep state).
    scale : float
        Recorded by the episodes (the controller already carries it).
    n_pushes : int, default 20
    impulse_range : (float, float), default (0.5, 2.5)
        N s.
    time_range : (float, float), default (3.0, 6.0)
        Seconds from the episode start.
    seed : int, default 0
    after_s : float, default 4.0
        Seconds an episode runs after its push starts.
    duration : float, default 0.1
        Seconds each push lasts.
    ramp_s : float, default 2.0
        Ramp-up of the pattern (:func:`run_episode`).
    hooks : sequence, optional
        Further hooks of every episode (e.g. a heading feedback), before the push.

    Returns
    -------
    PushReport
    """
    from lfdkit.subspace.episodes import run_episode

    if isinstance(n_pushes, bool) or not isinstance(n_pushes, (int, np.integer)) or n_pushes < 1:
        raise ValueError(f"n_pushes must be an integer >= 1, got {n_pushes!r}")
    impulse_range = _check_range(impulse_range, "impulse_range")
    time_range = _check_range(time_range, "time_range")
    after_s = check_positive(after_s, "after_s")
    duration = check_positive(duration, "duration")
    check_positive(ramp_s, "ramp_s", strict=False)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if not callable(make_controller):
        raise ValueError(f"make_controller must be a callable returning a fresh controller, got {type(make_controller).__name__}")
    rng = np.random.default_rng(int(seed))
    draws = [(rng.uniform(*impulse_range), rng.uniform(*time_range), 1 if rng.random() < 0.5 else -1) for _ in range(int(n_pushes))]
    report = PushReport([], float(getattr(sim, "mass", float("nan"))), impulse_range, time_range, duration, after_s, int(seed))
    for impulse, t, direction in draws:
        push = LateralPush(impulse, t, duration, direction)
        ep = run_episode(sim, gait, make_controller(), scale, t + after_s, ramp_s=ramp_s, hooks=(*hooks, push))
        report.pushes.append(PushRecord(float(impulse), float(t), direction, not ep.fell, ep.fall_time))
    return report
