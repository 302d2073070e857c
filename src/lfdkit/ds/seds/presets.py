"""The SEDS pre-processing of Khansari-Zadeh & Billard 2011 as a ready pipeline."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

from lfdkit.core import preprocessing as pp

__all__ = ["khansari2011_preprocessing"]


def khansari2011_preprocessing(
    window_s: float = 0.15,
    start_speed: float = 0.1,
    end_speed: float = 0.01,
    n_points: int = 300,
    drop_radius: float | None = 0.1,
    drop_demos: Sequence[int] | None = None,
) -> pp.Pipeline:
    """The SEDS pre-processing (Khansari-Zadeh & Billard 2011) as a :class:`~lfdkit.core.preprocessing.Pipeline`.

    Steps: shift every demonstration to end at the origin (``xi = x - x[-1]``, the
    attractor's frame); centred moving average of ``window_s`` (150 ms); numerical
    differentiation; truncation of the motionless start (speed first above
    ``start_speed``, 0.1 m/s) and end (below ``end_speed``, 0.01 m/s); down-sampling to
    about ``n_points`` (300) per demonstration; and, for the demonstrations ``drop_demos``
    (0-based; ``None``: none), removal of the samples within ``drop_radius`` (10 cm) of
    the attractor.  Speeds and radii are in the data's units (metres for robot data).
    The shift is recorded in ``meta["origin_offsets"]``, so :meth:`SEDS.fit
    <lfdkit.ds.seds.SEDS.fit>` expresses its model in the raw data's frame.

    Returns
    -------
    Pipeline
    """
    steps = [
        pp.shift_to_origin,
        partial(pp.moving_average, window_s=window_s),
        pp.differentiate,
        partial(pp.truncate_motionless, start_speed=start_speed, end_speed=end_speed),
        partial(pp.downsample, n_points=n_points),
    ]
    if drop_radius is not None and drop_demos:
        steps.append(partial(pp.drop_near_attractor, radius=drop_radius, demo_indices=list(drop_demos)))
    return pp.Pipeline(steps)
