"""Hypothesis helpers shared by the fuzz tests (tests/fuzz/): settings, strategies, demonstrations and checks."""

import warnings

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from lfdkit.core.demonstration import DemoSet


def fuzz_settings(max_examples):
    """Seeded, no example database, bounded examples."""
    return settings(
        max_examples=max_examples,
        derandomize=True,
        database=None,
        deadline=5000,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
    )


SPECIAL = st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -1.0, 1e300, -1e300, 1e-300, 5e-324])
ARRAY = hnp.arrays(
    dtype=st.sampled_from(["<f8", "<f4", "<i8", "|b1"]),
    shape=hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4),
)
FLOATS = hnp.arrays("<f8", hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4),
                    elements=st.floats(allow_nan=True, allow_infinity=True, width=64))


def check_from_dict(from_dict, params, arrays, query):
    """``from_dict(params, arrays)`` raises ``ValueError`` or gives a model whose ``query(model)`` is finite
    (or raises ``ValueError``)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = from_dict(params, arrays)
    except ValueError:
        return
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = query(model)
    except ValueError:
        return
    assert np.all(np.isfinite(out))


def spiral_demos():
    """Three 2-D demonstrations spiralling into the origin, with velocities."""
    t = np.linspace(0.0, 1.0, 60)
    xs = [np.c_[(2.0 + 0.2 * i) * np.cos(2.0 * t) * (1 - t) ** 2, (1.0 - 0.1 * i) * np.sin(3.0 * t) * (1 - t) ** 2]
          for i in range(3)]
    return DemoSet.from_arrays(xs, dt=t[1], velocities=[np.gradient(x, t[1], axis=0) for x in xs])


def check_rollout_and_stability(model, X, dt, n_steps):
    """``rollout`` and ``check_stability`` (box from ``X``) answer finitely or raise ``ValueError``."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            res = model.rollout(X, dt=dt, n_steps=n_steps)
        except ValueError:
            pass
        else:
            assert np.all(np.isfinite(res.x[~res.diverged]))
        try:
            box = np.sort(np.atleast_2d(X)[:2], axis=0) if np.ndim(X) == 2 and len(X) >= 2 else X
            rep = model.check_stability(50, box=box)
        except ValueError:
            pass
        else:
            assert rep["n_violations"] >= rep["n_nonfinite"] >= 0
