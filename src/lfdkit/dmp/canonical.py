"""The canonical (phase) system of the classic DMP (Ijspeert et al. 2013; METU 2010 eq. 2.13-2.15).

``s_0 = 1``, ``ds/dt = -alpha s / tau``  =>  ``s(t) = exp(-alpha t / tau)``.

``tau`` is the movement duration in seconds (the demonstration's duration when
learning); ``alpha`` is fixed by requiring ``s(tau) = s_end`` (the thesis imposes
``s = s_f`` "when a convergence criterion is met").
"""

from __future__ import annotations

import numpy as np

from lfdkit.core.validation import check_positive

__all__ = ["phase_alpha", "phase"]


def phase_alpha(s_end: float = 0.01) -> float:
    """Decay constant ``alpha`` with ``s(tau) = s_end`` (eq. 2.15 solved for alpha).

    Parameters
    ----------
    s_end : float in (0, 1)
        Phase value at the end of the movement.
    """
    s_end = check_positive(s_end, "s_end")
    if s_end >= 1.0:
        raise ValueError(f"s_end must be in (0, 1), got {s_end!r}")
    return float(-np.log(s_end))


def phase(t: np.ndarray, tau: float, alpha: float) -> np.ndarray:
    """Phase ``s(t) = exp(-alpha t / tau)`` (eq. 2.15 with t_0 = 0).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times since the start of the movement, seconds.
    tau : float
        Movement duration, seconds.
    alpha : float
        Decay constant from :func:`phase_alpha`.

    Returns
    -------
    s : ndarray, shape (N,), values in (0, 1]
    """
    return np.exp(-alpha * np.asarray(t, dtype=float) / tau)
