"""Robot models: D-H chains with forward kinematics and geometric Jacobians (uses :mod:`lfdkit.control`)."""

from .dh import WAM_DH_TABLE, DHChain, wam

__all__ = ["DHChain", "wam", "WAM_DH_TABLE"]
