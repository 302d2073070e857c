"""Forcing-term targets and the filtered / unfiltered kinematics of a demonstration.

Equation numbers refer to the closed-loop DMP thesis (METU 2010): the targets are eq. 2.16,
``f = (xddot - K (g - x) + D xdot) / K``, on low-pass filtered signals (§5.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet

__all__ = ["Kinematics", "demo_kinematics", "kinematics_of", "forcing_targets", "average_forcing_work", "spring_damper"]


@dataclass(frozen=True, eq=False)
class Kinematics:
    """One demonstration's signals as used for learning (§5.1).

    Attributes
    ----------
    t : (N,) time since the first sample, seconds.
    x, xdot : (N, D) unfiltered positions and velocities (network inputs, eq. 3.2).
    x_f, xdot_f, xddot_f : (N, D) low-pass filtered signals (forcing targets, eq. 2.16).
    goal : (D,) goal of this demonstration.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    x_f: np.ndarray
    xdot_f: np.ndarray
    xddot_f: np.ndarray
    goal: np.ndarray


def demo_kinematics(demo: Demonstration, cutoff_hz: float | None = 10.0, goal: np.ndarray | None = None) -> Kinematics:
    """Unfiltered and filtered kinematics of one demonstration (§5.1).

    Velocities are the recorded ``xdot`` when present, otherwise central
    differences of ``x``.  The filtered signals come from an ideal low-pass
    filter at ``cutoff_hz`` on the velocities (positions re-integrated,
    accelerations differentiated; :func:`lfdkit.core.preprocessing.lowpass_velocity_demo`,
    ``mode="reflect"``); ``cutoff_hz=None`` skips the filter.  The goal defaults
    to the last recorded position.
    """
    from lfdkit.core.preprocessing import differentiate_demo, lowpass_velocity_demo

    raw = demo if demo.xdot is not None else differentiate_demo(demo, accelerations=False)
    if cutoff_hz is None:
        filt = raw.replace(xddot=np.gradient(raw.xdot, raw.t, axis=0))
    else:
        filt = lowpass_velocity_demo(raw, cutoff_hz, mode="reflect")
    g = raw.x[-1].copy() if goal is None else np.asarray(goal, dtype=float).reshape(-1)
    if g.shape != (demo.n_dims,):
        raise ValueError(f"goal must have shape ({demo.n_dims},), got {g.shape}")
    for name, arr in (("filtered positions", filt.x), ("filtered accelerations", filt.xddot)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(
                f"{name} contain NaN/inf after low-pass filtering at {cutoff_hz} Hz; "
                "check the time stamps (uniform sampling) and the recorded values"
            )
    return Kinematics(
        t=raw.t - raw.t[0], x=raw.x, xdot=raw.xdot, x_f=filt.x, xdot_f=filt.xdot, xddot_f=filt.xddot, goal=g
    )


def forcing_targets(
    x: np.ndarray, xdot: np.ndarray, xddot: np.ndarray, goal: np.ndarray, stiffness: np.ndarray,
    damping: np.ndarray,
) -> np.ndarray:
    """Forcing term ``f = (xddot - K (g - x) + D xdot) / K`` (eq. 2.16).

    Parameters
    ----------
    x, xdot, xddot : ndarray, shape (N, D)
    goal : ndarray, shape (D,) or (N, D)
    stiffness, damping : ndarray, shape (D,)
        Diagonals of K and D.

    Returns
    -------
    f : ndarray, shape (N, D)
    """
    K, D = stiffness, damping
    return (xddot - K * (goal - x) + D * xdot) / K


def average_forcing_work(kin: Kinematics, stiffness: float, damping: float) -> float:
    """Mean over samples of ``|K f|`` (the non-linear part's work, Algorithm 1), filtered signals.

    ``K f = xddot - K (g - x) + D xdot`` with ``K = stiffness``, ``D = damping``.
    """
    K, D = stiffness, damping
    Kf = kin.xddot_f - K * (kin.goal - kin.x_f) + D * kin.xdot_f
    return float(np.mean(np.linalg.norm(Kf, axis=1)))


def spring_damper(x: np.ndarray, xdot: np.ndarray, goal: np.ndarray, stiffness: np.ndarray,
                  damping: np.ndarray) -> np.ndarray:
    """Canonical part of eq. 2.10, ``K (g - x) - D xdot`` (``K = stiffness``, ``D = damping``), shape like ``x``."""
    return stiffness * (goal - x) - damping * xdot


def kinematics_of(demos: DemoSet, cutoff_hz: float | None, goals: np.ndarray | None) -> list[Kinematics]:
    """:func:`demo_kinematics` of every demonstration; ``goals`` (n_demos, D) or None."""
    if goals is not None:
        goals = np.asarray(goals, dtype=float)
        if goals.shape != (len(demos), demos.n_dims):
            raise ValueError(f"goals must have shape ({len(demos)}, {demos.n_dims}), got {goals.shape}")
    return [demo_kinematics(d, cutoff_hz, None if goals is None else goals[i]) for i, d in enumerate(demos)]
