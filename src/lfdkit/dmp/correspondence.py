"""Correspondence scaling (METU 2010 §5.8): demonstrator-to-robot size ratio."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.validation import check_array, check_positive

__all__ = ["scale_to_robot"]


def scale_to_robot(demos: DemoSet, ratio: float, origin: Any = None) -> DemoSet:
    """Scale demonstrations by ``1 / ratio`` about ``origin`` (positions, velocities, accelerations).

    The closed-loop DMP thesis (METU 2010) divides the human's Cartesian positions by the ratio of the
    demonstrator's arm length to the robot's (1.5 for the iCub); velocities and
    accelerations scale the same way.

    Parameters
    ----------
    demos : DemoSet
    ratio : float > 0
        Demonstrator size / robot size.
    origin : array_like (D,), optional
        Fixed point of the scaling (e.g. the shoulder); default the coordinate origin.
    """
    ratio = check_positive(ratio, "ratio")
    o = np.zeros(demos.n_dims) if origin is None else check_array(origin, "origin", shape=(demos.n_dims,))

    def one(d):
        return d.replace(
            x=o + (d.x - o) / ratio,
            xdot=None if d.xdot is None else d.xdot / ratio,
            xddot=None if d.xddot is None else d.xddot / ratio,
        )

    out = demos.map(one)
    meta = dict(demos.meta)
    if "objects" in meta:
        meta["objects"] = o + (np.asarray(meta["objects"], dtype=float) - o) / ratio
    return out.replace(meta=meta)
