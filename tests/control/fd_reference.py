"""Reference derivatives for tests: Richardson-extrapolated central differences with an error bound.

For ``f`` evaluated with rounding error ``delta``, the central difference
``D(h) = (f(t + h) - f(t - h)) / (2 h) = f' + h^2 f''' / 6 + h^4 f^(5) / 120 + ...``
is off by about ``h^2 |f'''| / 6 + delta / h``: its truncation falls with ``h``
but its rounding error grows as ``1 / h``.  ``delta`` is not ``eps |f|`` when
``f`` itself is computed through an ill-conditioned solve: ``N'`` of a damped
pseudo-inverse of a nearly singular Jacobian (``cond(J J^T + lambda I) ~ 1e4``)
carries ``delta ~ 1e-10``, so at ``h = 1e-5`` the rounding term alone is
``1e-5``, and its exact value depends on the BLAS kernel.

The extrapolation ``R(h) = (4 D(h/2) - D(h)) / 3`` cancels the ``h^2`` term
(truncation ``h^4 |f^(5)| / 480``, rounding at most ``3 delta / h``), so a
larger ``h`` (1e-3) gives both small truncation and small rounding.  Its error
is bounded by

    |R(h) - R(2h)|  +  3 delta / h,

the first term because ``R(2h)`` truncates 16 times more than ``R(h)`` (the
difference is about 15 times the truncation of ``R(h)`` and carries the
rounding of both), the second with ``delta`` measured as the noise of ``f`` at
``t``, ``max |f(t + eta) + f(t - eta) - 2 f(t)| / 2`` at ``eta = 1e-8`` (the
second difference's truncation ``eta^2 |f''|`` is below 1e-15 there).
"""

from __future__ import annotations

import numpy as np

__all__ = ["derivative_reference", "SAFETY"]

SAFETY = 4.0
"""Factor on the error bound in assertions: ``delta`` is measured from one sample of rounding noise."""


def derivative_reference(f, t: float, h: float = 1e-3, eta: float = 1e-8) -> tuple[np.ndarray, float]:
    """``f'(t)`` by Richardson-extrapolated central differences and a bound on its error.

    Parameters
    ----------
    f : callable, float -> ndarray
    t : float
    h : float
        Outer step of the extrapolation (``D(h)`` and ``D(h/2)``).
    eta : float
        Step of the rounding-noise probe.

    Returns
    -------
    deriv : ndarray
        ``R(h)``.
    bound : float
        ``max |R(h) - R(2h)| + 3 delta / h``.
    """

    def D(s: float) -> np.ndarray:
        return (f(t + s) - f(t - s)) / (2.0 * s)

    def R(s: float) -> np.ndarray:
        return (4.0 * D(s / 2.0) - D(s)) / 3.0

    r1, r2 = R(h), R(2.0 * h)
    delta = float(np.abs(f(t + eta) + f(t - eta) - 2.0 * f(t)).max()) / 2.0
    return r1, float(np.abs(r1 - r2).max()) + 3.0 * delta / h
