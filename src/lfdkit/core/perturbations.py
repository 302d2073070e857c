"""Perturbations applied during a rollout, shared by every policy and the robot simulators.

* :class:`Push` -- an instantaneous state offset ``x += offset`` (and ``xdot += velocity_offset``);
* :class:`Hold` -- the state held still for a while ("stopping the end-effector", the closed-loop
  DMP robustness test of Ijspeert et al. 2013 and the METU 2010 thesis);
* :class:`MoveGoal` -- the goal (attractor) moved during execution (Khansari-Zadeh & Billard 2011);
* :class:`ForcePush` -- a force on a simulated robot's tool for a duration (impulse = force x
  duration); state-space integrators refuse it.
"""

from __future__ import annotations


from dataclasses import dataclass
from typing import Any


from lfdkit.core.validation import check_array, check_finite_float, check_positive

__all__ = ["Hold", "Push", "MoveGoal", "ForcePush"]


@dataclass(frozen=True)
class Hold:
    """Hold the state still for ``duration`` seconds from ``t_start``.

    While held, ``x`` is fixed, the velocity is zero and time passes
    (the "stopping the end-effector" perturbation of the closed-loop DMP experiments).
    Held steps are those whose time ``t_k`` satisfies
    ``t_start <= t_k < t_start + duration``; after the hold a second-order
    system restarts from zero velocity.
    """

    t_start: float
    duration: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_start", check_finite_float(self.t_start, "Hold.t_start"))
        object.__setattr__(self, "duration", check_positive(self.duration, "Hold.duration"))


@dataclass(frozen=True, eq=False)
class Push:
    """Displace the state at time ``t``: ``x += offset`` (and ``xdot += velocity_offset``).

    Applied once, at the first step with ``t_k >= t``, before the policy is
    evaluated there.  ``offset`` has shape (D,) (same for every start) or
    (n_starts, D).  ``velocity_offset`` is only meaningful for ``order=2``.
    """

    t: float
    offset: Any
    velocity_offset: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_finite_float(self.t, "Push.t"))
        object.__setattr__(self, "offset", check_array(self.offset, "Push.offset"))
        if self.velocity_offset is not None:
            object.__setattr__(
                self, "velocity_offset", check_array(self.velocity_offset, "Push.velocity_offset")
            )


@dataclass(frozen=True, eq=False)
class MoveGoal:
    """From time ``t`` on, the goal (attractor) is ``new_goal``.

    The moving-target experiment of Khansari-Zadeh & Billard (2011).  If ``f`` accepts a
    keyword argument ``goal``, the current goal is passed to it; otherwise the
    policy is taken to be learned in attractor-relative coordinates and is
    evaluated at ``x - (goal_now - goal_0)``, which needs the initial goal
    ``goal=`` in :func:`rollout`.  ``new_goal`` has shape (D,) or (n_starts, D).
    """

    t: float
    new_goal: Any

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_finite_float(self.t, "MoveGoal.t"))
        object.__setattr__(self, "new_goal", check_array(self.new_goal, "MoveGoal.new_goal"))


@dataclass(frozen=True, eq=False)
class ForcePush:
    """A force ``force`` (N, shape (3,)) on a simulated robot's tool from ``t`` for ``duration`` seconds."""

    t: float
    force: Any
    duration: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_finite_float(self.t, "ForcePush.t"))
        object.__setattr__(self, "force", check_array(self.force, "ForcePush.force"))
        object.__setattr__(self, "duration", check_positive(self.duration, "ForcePush.duration"))
