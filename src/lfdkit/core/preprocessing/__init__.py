"""Pre-processing of demonstrations: small pure steps ``DemoSet -> DemoSet`` and :class:`Pipeline`.

Every step ``step(demos: DemoSet, **params) -> DemoSet`` returns a *new* set
and leaves its input as it was; most have a per-demonstration function
underneath (``*_demo(demo, ...) -> Demonstration``).  Steps compose with
:class:`Pipeline`, a frozen list of callables ``DemoSet -> DemoSet``;
parameters are bound with :func:`functools.partial`.

* transforms of the samples: :func:`shift_to_origin` (``x - x[-1]``),
  :func:`scale`, :func:`moving_average`, :func:`differentiate` (central
  differences), :func:`lowpass_velocity` (brick-wall FFT filter, positions
  re-integrated);
* removal of samples: :func:`truncate_motionless`, :func:`downsample`,
  :func:`drop_near_attractor`;
* time alignment: :func:`dtw_align` (dynamic time warping, Sakoe & Chiba 1978).

The pre-processing of SEDS demonstrations (Khansari-Zadeh & Billard 2011) in
the SEDS-on-neoDavid thesis reads::

    from functools import partial
    from lfdkit.core import preprocessing as pp

    seds_prep = pp.Pipeline([
        pp.shift_to_origin,                                  # end every demo at 0
        partial(pp.moving_average, window_s=0.15),           # 150 ms centred window
        pp.differentiate,                                    # velocities, accelerations
        partial(pp.truncate_motionless, start_speed=0.1, end_speed=0.01),   # m/s
        partial(pp.downsample, n_points=300),
        partial(pp.drop_near_attractor, radius=0.1, demo_indices=[3, 7]),   # 10 cm
    ])
    train = seds_prep(raw)

and that of the closed-loop DMPs of the METU thesis (2010)::

    inputs = pp.Pipeline([pp.differentiate,
                          partial(pp.truncate_motionless, start_speed=0.05, end_speed=0.05)])(raw)
    targets = pp.lowpass_velocity(inputs, cutoff_hz=10.0)

The networks there are trained on *unfiltered* inputs (positions, velocities)
and *filtered* targets: since every step returns a new set, keep both
(``inputs`` and ``targets`` above).

Speeds and radii are in the set's position units (per second): the thresholds
above (0.1 / 0.01 / 0.05 m/s, 10 cm) assume metres.  Each step appends a line to
``meta["preprocessing"]`` of the returned set, a record of what was done.

Import every name from this package; ``_pipeline``, ``_filters``, ``_trimming``
and ``_alignment`` are its parts.
"""

from lfdkit.core.preprocessing._alignment import dtw_align
from lfdkit.core.preprocessing._filters import (
    UNIFORM_SAMPLING_RTOL,
    differentiate,
    differentiate_demo,
    lowpass_velocity,
    lowpass_velocity_demo,
    moving_average,
    moving_average_demo,
    scale,
    shift_to_origin,
)
from lfdkit.core.preprocessing._pipeline import Pipeline
from lfdkit.core.preprocessing._trimming import (
    downsample,
    downsample_demo,
    drop_near_attractor,
    truncate_motionless,
    truncate_motionless_demo,
)

__all__ = [
    "Pipeline",
    "shift_to_origin",
    "moving_average",
    "differentiate",
    "lowpass_velocity",
    "truncate_motionless",
    "downsample",
    "drop_near_attractor",
    "dtw_align",
    "scale",
    "moving_average_demo",
    "differentiate_demo",
    "lowpass_velocity_demo",
    "truncate_motionless_demo",
    "downsample_demo",
    "UNIFORM_SAMPLING_RTOL",
]
