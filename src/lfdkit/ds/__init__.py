"""First-order dynamical-system policies learned by regression (``xdot = f(x)``).

SEDS (:mod:`lfdkit.seds`) and LPV-DS add stability guarantees on top of the same interface
(:class:`lfdkit.core.policy.FirstOrderDS`).
"""

from .gmr import GMRDS

__all__ = ["GMRDS"]
