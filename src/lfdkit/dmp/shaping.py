"""Shaping of the closed-loop DMP's forcing term near the goal and far from the training data.

Neither is part of eq. 3.1 of the closed-loop DMP thesis (METU 2010); the
:class:`~lfdkit.dmp.ClosedLoopDMP` parameters ``goal_fade``, ``rest_clamp``, ``rest_speed`` and
``envelope`` set them.

Goal-side shaping (:func:`shape_forcing`, on by default): the network
alone can cancel the spring at rest, ``f([e, 0]) = -e``, an equilibrium short of the goal, and
``f(0, 0) != 0`` makes the goal itself no equilibrium.  The forcing term is therefore
(1) faded smoothly to 0 at the goal, ``f <- f (1 - exp(-|e|^2 / r^2))`` with ``r`` the larger
of ``goal_fade x`` the motion's extent and the spread of the demonstrated goals (a smooth dead zone
relative to the data scale; within the spread of the goals the forcing term, learnt relative to
each demonstration's own goal, is no guide to any single goal), and (2) at
rest its component against the spring is clamped, ``f <- f + w(xdot) relu(-<f, e_hat> -
rest_clamp |e|) e_hat``, ``w = exp(-|xdot|^2 / (rest_speed s)^2)``, s the mean demonstration
speed, so that at zero velocity the acceleration has a component ``>= (1 - rest_clamp) K |e|``
toward the goal: the goal is the only equilibrium.

Safety envelope (:func:`envelope_factor`, off by default): outside the box spanned by the
standardised training inputs the forcing term is faded out as ``exp(-d^2 / (2 w^2))``, ``d`` the
distance to the box, so far from the data the system is the stable spring-damper
``K (g - x) - D xdot``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["envelope_factor", "shape_forcing"]


def envelope_factor(U: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: float) -> np.ndarray:
    """Safety envelope ``exp(-d^2 / (2 width^2))``, d the distance of each row of U outside the box [lo, hi].

    Parameters
    ----------
    U : (n, I) standardised inputs; lo, hi : (I,) box; width : float > 0.

    Returns
    -------
    ndarray (n,), 1 inside the box, decaying smoothly to 0 away from it.
    """
    out = np.maximum(U - hi, 0.0) + np.maximum(lo - U, 0.0)
    return np.exp(-0.5 * np.sum(out * out, axis=1) / (width * width))


def shape_forcing(F: np.ndarray, E: np.ndarray, V: np.ndarray, fade_radius: float | None,
                  clamp_alpha: float | None, rest_speed: float) -> np.ndarray:
    """Goal fade and rest clamp of the forcing term (module docstring; not part of eq. 3.1).

    Parameters
    ----------
    F : (n, D) forcing values; E : (n, D) ``g - x``; V : (n, D) velocities.
    fade_radius : float or None
        ``r`` of the fade ``1 - exp(-|e|^2 / r^2)`` (position units); None: no fade.
    clamp_alpha : float in [0, 1) or None
        Largest component of f against the spring at rest, as a fraction of ``|e|``; None: no clamp.
    rest_speed : float > 0
        Width of the rest gate ``exp(-|v|^2 / rest_speed^2)`` (velocity units).

    Returns
    -------
    ndarray (n, D), the shaped forcing term.
    """
    F = np.array(F, dtype=float)
    r2 = np.sum(E * E, axis=1)
    if fade_radius is not None:
        F *= (1.0 - np.exp(-r2 / float(fade_radius) ** 2))[:, None]
    if clamp_alpha is not None:
        en = np.sqrt(r2)
        ok = en > 0
        e_hat = np.zeros_like(E)
        e_hat[ok] = E[ok] / en[ok, None]
        excess = np.maximum(-np.sum(F * e_hat, axis=1) - float(clamp_alpha) * en, 0.0)
        w = np.exp(-np.sum(V * V, axis=1) / float(rest_speed) ** 2)
        F += (w * excess)[:, None] * e_hat
    return F
